//! Dyna-Q and Q-learning on the lattice (SPEC §5.2; paper eq. 2, 6, 7, §3.2.5).
//! STUB: signatures are the contract; bodies are being written.

use super::{LatticePath, Phase1Error, Phase1Problem};
use serde::{Deserialize, Serialize};

/// The reward of SPEC §5.2.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reward {
    /// Eq. 7: +200 goal, -100 blocked, -5 out of box, +1 closer, -1 otherwise.
    #[default]
    Paper,
    /// Each step charged its length in steps (`-|s'-s|/step`), the goal move `+200 - |s'-s|/step`.
    Length,
}

/// Learning parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynaQParams {
    /// Episodes `N_Q` (default 10^4).
    pub episodes: usize,
    /// Simulated updates per real step `N_d` (default 80; 0 is plain Q-learning).
    pub planning_steps: usize,
    /// Learning rate α (default 0.05).
    pub alpha: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Reward variant.
    pub reward: Reward,
    /// Cap on the steps of one episode (default 1000).
    pub episode_step_limit: usize,
    /// Stop once converged.
    pub early_stop: bool,
    /// RNG seed.
    pub seed: u64,
}

impl Default for DynaQParams {
    fn default() -> Self {
        DynaQParams {
            episodes: 10_000,
            planning_steps: 80,
            alpha: 0.05,
            gamma: 0.9,
            reward: Reward::Paper,
            episode_step_limit: 1000,
            early_stop: false,
            seed: 1,
        }
    }
}

/// Statistics of one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStats {
    /// Real steps taken (the paper's Fig. 6 "number of nodes").
    pub steps: u32,
    /// Whether the episode reached the goal.
    pub reached_goal: bool,
    /// Number of moves of the greedy roll-out after the episode, when it reaches the goal.
    pub greedy_steps: Option<u32>,
}

/// Progress report, sent every few episodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Episodes done.
    pub episode: usize,
    /// Episodes planned.
    pub episodes: usize,
    /// Moves of the current greedy roll-out, when it reaches the goal.
    pub greedy_steps: Option<u32>,
}

/// What training produced.
#[derive(Clone, Debug, PartialEq)]
pub struct DynaQOutcome {
    /// The greedy roll-out from the agent's start.
    pub path: LatticePath,
    /// Episodes actually run.
    pub episodes_run: usize,
    /// First episode (1-based) from which the greedy roll-out reaches the goal with a length no
    /// later episode changes.
    pub converged_episode: Option<usize>,
    /// One entry per episode run.
    pub stats: Vec<EpisodeStats>,
}

/// Trains and returns the greedy path. `progress` is called every few episodes and at the end.
pub fn train(
    _problem: &Phase1Problem<'_>,
    _params: &DynaQParams,
    _progress: Option<&mut dyn FnMut(Progress)>,
) -> Result<DynaQOutcome, Phase1Error> {
    todo!("train")
}
