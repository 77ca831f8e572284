//! Phase 1 (SPEC §5.2): one run of the lattice search the scene asks for.

use super::{PlanProgress, Stage};
use crate::config::{PlannerConfig, SearchKind};
use crate::search::dyna_q::{self, DynaQParams, EpisodeStats};
use crate::search::{astar, BlockedStates, LatticePath, Phase1Error, Phase1Problem};
use std::sync::atomic::{AtomicBool, Ordering};

/// What one Phase-1 run gives.
pub(crate) struct Phase1Run {
    pub path: LatticePath,
    /// Episodes run (0 for A*).
    pub episodes: usize,
    /// Convergence episode (None for A* or when it never converged).
    pub converged: Option<usize>,
    /// Per-episode statistics (empty for A*).
    pub curve: Vec<EpisodeStats>,
}

/// The Dyna-Q parameters of the `[planner]` table; each rerun `run` draws a fresh stream, still
/// fixed by the scene seed.
pub(crate) fn dyna_q_params(p: &PlannerConfig, seed: u64, run: usize) -> DynaQParams {
    DynaQParams {
        episodes: p.episodes,
        planning_steps: p.effective_planning_steps(),
        alpha: p.alpha,
        gamma: p.gamma(),
        reward: p.reward,
        episode_step_limit: p.episode_step_limit,
        early_stop: p.early_stop,
        seed: seed.wrapping_add(run as u64),
    }
}

/// One Phase-1 run on `problem`; `progress` sees the episodes of Dyna-Q, `cancel` (when set)
/// ends training before the next episode. A* asks `blocked` (which may prune lazily, SPEC §8.2);
/// Dyna-Q reads `problem.blocked`, which must then hold the pruning.
pub(crate) fn run(
    p: &PlannerConfig,
    seed: u64,
    problem: &Phase1Problem<'_>,
    blocked: &dyn BlockedStates,
    run: usize,
    progress: &mut Option<&mut (dyn FnMut(PlanProgress) + Send)>,
    cancel: Option<&AtomicBool>,
) -> Result<Phase1Run, Phase1Error> {
    let stop = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    match p.search {
        SearchKind::Astar => astar::astar_on(problem.lattice, blocked, problem.start, problem.goal)
            .map(|path| Phase1Run { path, episodes: 0, converged: None, curve: Vec::new() }),
        SearchKind::DynaQ | SearchKind::QLearning => {
            let params = dyna_q_params(p, seed, run);
            let out = match progress.as_deref_mut() {
                Some(cb) => {
                    let mut forward = |pr: dyna_q::Progress| {
                        cb(PlanProgress {
                            run,
                            episode: pr.episode,
                            episodes: pr.episodes,
                            greedy_steps: pr.greedy_steps,
                            stage: Stage::Phase1,
                            done: pr.episode,
                            total: pr.episodes,
                        })
                    };
                    dyna_q::train_until(problem, &params, Some(&mut forward), &stop)?
                }
                None => dyna_q::train_until(problem, &params, None, &stop)?,
            };
            Ok(Phase1Run {
                path: out.path,
                episodes: out.episodes_run,
                converged: out.converged_episode,
                curve: out.stats,
            })
        }
    }
}
