//! The Phase-1 state space (SPEC §5.1, paper §3.2.1–3.2.2, eq. 3 and 5): lattice points
//! `min + step * (i, j, k)` inside the box, and the 26 moves.
//! STUB: signatures are the contract; bodies are being written.

use crate::error::Result;

/// The 26 actions `(dx, dy, dz) ∈ {-1,0,1}^3 \ 0`, in a fixed documented order.
pub const ACTIONS: [[i8; 3]; 26] = {
    let mut out = [[0i8; 3]; 26];
    let mut n = 0;
    let mut dx = -1i8;
    while dx <= 1 {
        let mut dy = -1i8;
        while dy <= 1 {
            let mut dz = -1i8;
            while dz <= 1 {
                if !(dx == 0 && dy == 0 && dz == 0) {
                    out[n] = [dx, dy, dz];
                    n += 1;
                }
                dz += 1;
            }
            dy += 1;
        }
        dx += 1;
    }
    out
};

/// A regular grid of states. State indices are `i + nx * (j + ny * k)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lattice {
    min: [f64; 3],
    step: f64,
    dims: [usize; 3],
}

impl Lattice {
    /// The grid of points `min + step * (i, j, k)` that lie inside `[min, max]` (with 1e-9 slack).
    pub fn new(min: [f64; 3], max: [f64; 3], step: f64) -> Result<Self> {
        let _ = (min, max, step);
        todo!("Lattice::new")
    }
    /// Number of states.
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
    /// Whether the lattice has no state.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Points per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }
    /// Spacing, metres.
    pub fn step(&self) -> f64 {
        self.step
    }
    /// Lower corner.
    pub fn min(&self) -> [f64; 3] {
        self.min
    }
    /// World position of a state.
    pub fn point(&self, _idx: usize) -> [f64; 3] {
        todo!()
    }
    /// The state at `p`, if `p` is a lattice point (within 1e-6 · step) inside the box.
    pub fn index_of(&self, _p: [f64; 3]) -> Option<usize> {
        todo!()
    }
    /// The state reached from `idx` by `ACTIONS[action]`, or `None` when it leaves the box.
    pub fn neighbor(&self, _idx: usize, _action: usize) -> Option<usize> {
        todo!()
    }
}
