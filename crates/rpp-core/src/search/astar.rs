//! Exact shortest path on the lattice (26-connected, Euclidean step cost).
//! STUB: signatures are the contract; bodies are being written.

use super::{LatticePath, Phase1Error, Phase1Problem};

/// The shortest path by Euclidean length; ties broken deterministically (documented).
pub fn astar(_problem: &Phase1Problem<'_>) -> Result<LatticePath, Phase1Error> {
    todo!("astar")
}

/// The fewest moves from start to goal (the optimum of the paper's reward), `None` if unreachable.
pub fn min_steps(_problem: &Phase1Problem<'_>) -> Option<usize> {
    todo!("min_steps")
}
