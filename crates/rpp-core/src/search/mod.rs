//! Phase 1: the end-effector path on the lattice (SPEC §5.2): Dyna-Q / Q-learning and exact A*.

pub mod astar;
mod chacha8;
pub mod dyna_q;

use crate::lattice::{composition_length, Lattice};
use std::fmt;

/// Which lattice states are blocked, asked one state at a time, so that a search can have blocking
/// evaluated lazily (SPEC §8.2: pruning only where Phase 1 looks). Answers must not change during
/// one search; a search that asks only some states then returns what it would with the full mask.
pub trait BlockedStates: Sync {
    /// Whether state `s` (`< lattice.len()`) can never be a node.
    fn is_blocked(&self, s: usize) -> bool;
    /// A hint that `states` are about to be asked; an implementation may evaluate them together
    /// (in parallel). The default does nothing.
    fn prefetch(&self, _states: &[usize]) {}
}

/// A full blocked mask (`mask[s]`: state `s` is blocked) as [`BlockedStates`].
#[derive(Clone, Copy, Debug)]
pub struct Mask<'a>(pub &'a [bool]);

impl BlockedStates for Mask<'_> {
    fn is_blocked(&self, s: usize) -> bool {
        self.0[s]
    }
}

/// One Phase-1 problem: a lattice, its blocked states, where the agent starts and its goal.
/// In reverse mode (RPP) `start` is the scene's target and `goal` the scene's start.
#[derive(Clone, Copy, Debug)]
pub struct Phase1Problem<'a> {
    /// The lattice the search walks (26-connected, SPEC §5.1).
    pub lattice: &'a Lattice,
    /// `blocked[s]`: state `s` can never be a node (obstacle, pruned, or blocked by Phase 2).
    pub blocked: &'a [bool],
    /// Where the agent starts.
    pub start: usize,
    /// The goal state.
    pub goal: usize,
}

impl Phase1Problem<'_> {
    /// Checks the problem's shape, then that start and goal are free.
    pub fn validate(&self) -> Result<(), Phase1Error> {
        let n = self.lattice.len();
        if self.blocked.len() != n {
            return Err(Phase1Error::InvalidProblem(format!(
                "the blocked mask has {} entries for {n} lattice states",
                self.blocked.len()
            )));
        }
        for (what, s) in [("start", self.start), ("goal", self.goal)] {
            if s >= n {
                return Err(Phase1Error::InvalidProblem(format!("{what} state {s} is not below {n}")));
            }
        }
        if self.blocked[self.start] {
            return Err(Phase1Error::StartBlocked);
        }
        if self.blocked[self.goal] {
            return Err(Phase1Error::GoalBlocked);
        }
        Ok(())
    }
}

/// A lattice path from the agent's start to its goal, both included.
#[derive(Clone, Debug, PartialEq)]
pub struct LatticePath {
    /// Lattice state indices from the agent's start to the goal.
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
    /// The problem is malformed: the mask does not have one entry per state, or the start or the
    /// goal is not a state of the lattice.
    InvalidProblem(String),
    /// After training, the greedy roll-out revisits a state or stops short of the goal.
    NotConverged {
        /// Episodes run.
        episodes: usize,
        /// What the roll-out did.
        detail: String,
    },
}

impl LatticePath {
    /// The path through `states`, its length computed from its composition of moves (see
    /// [`crate::lattice::composition_length`]). Consecutive states must be lattice neighbours.
    pub(crate) fn from_states(lattice: &Lattice, states: Vec<usize>) -> Self {
        let mut counts = [0u32; 3];
        for w in states.windows(2) {
            let (a, b) = (lattice.coords(w[0]), lattice.coords(w[1]));
            let axes = (0..3).filter(|&i| a[i] != b[i]).count();
            if axes > 0 {
                counts[axes - 1] += 1;
            }
        }
        LatticePath { states, length_m: composition_length(counts) * lattice.step() }
    }
}

impl std::error::Error for Phase1Error {}

impl fmt::Display for Phase1Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Phase1Error::StartBlocked => write!(f, "the Phase-1 start state is blocked"),
            Phase1Error::GoalBlocked => write!(f, "the Phase-1 goal state is blocked"),
            Phase1Error::Unreachable => write!(f, "no lattice path joins start and goal (walled off)"),
            Phase1Error::InvalidProblem(msg) => write!(f, "invalid Phase-1 problem: {msg}"),
            Phase1Error::NotConverged { episodes, detail } => {
                write!(f, "the greedy roll-out after {episodes} episodes does not reach the goal: {detail}")
            }
        }
    }
}
