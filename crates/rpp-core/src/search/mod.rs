//! Phase 1: the end-effector path on the lattice (SPEC §5.2): Dyna-Q / Q-learning and exact A*.

pub mod astar;
pub mod dyna_q;

use crate::lattice::Lattice;
use std::fmt;

/// One Phase-1 problem: a lattice, its blocked states, where the agent starts and its goal.
/// In reverse mode (RPP) `start` is the scene's target and `goal` the scene's start.
#[derive(Clone, Copy, Debug)]
pub struct Phase1Problem<'a> {
    /// The grid.
    pub lattice: &'a Lattice,
    /// `blocked[s]`: state `s` can never be a node (obstacle, pruned, or blocked by Phase 2).
    pub blocked: &'a [bool],
    /// Where the agent starts.
    pub start: usize,
    /// The goal state.
    pub goal: usize,
}

/// A lattice path from the agent's start to its goal, both included.
#[derive(Clone, Debug, PartialEq)]
pub struct LatticePath {
    /// State indices.
    pub states: Vec<usize>,
    /// Euclidean length, metres.
    pub length_m: f64,
}

/// Why Phase 1 found no path.
#[derive(Clone, Debug, PartialEq)]
pub enum Phase1Error {
    /// The agent's start is blocked.
    StartBlocked,
    /// The goal is blocked.
    GoalBlocked,
    /// No lattice path joins start and goal.
    Unreachable,
    /// After training, the greedy roll-out revisits a state or stops short of the goal.
    NotConverged {
        /// Episodes run.
        episodes: usize,
        /// What the roll-out did.
        detail: String,
    },
}

impl fmt::Display for Phase1Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Phase1Error::StartBlocked => write!(f, "the Phase-1 start state is blocked"),
            Phase1Error::GoalBlocked => write!(f, "the Phase-1 goal state is blocked"),
            Phase1Error::Unreachable => write!(f, "no lattice path joins start and goal (walled off)"),
            Phase1Error::NotConverged { episodes, detail } => {
                write!(f, "the greedy roll-out after {episodes} episodes does not reach the goal: {detail}")
            }
        }
    }
}
