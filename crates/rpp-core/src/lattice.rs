//! The Phase-1 state space (SPEC §5.1, paper §3.2.1–3.2.2, eq. 3 and 5): lattice points
//! `min + step * (i, j, k)` inside the box, and the 26 moves.

use crate::error::{Result, RppError};

/// The 26 actions `(dx, dy, dz) ∈ {-1,0,1}^3 \ 0` (paper eq. 5), in lexicographic order of
/// `(dx, dy, dz)` from `(-1, -1, -1)` to `(1, 1, 1)`, skipping `(0, 0, 0)`. Action `25 - a` is the
/// reverse of action `a`.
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

/// `MOVE_LENGTH[n]` is the length, in units of `step`, of a move along `n` axes at once:
/// 0, 1, √2, √3.
pub const MOVE_LENGTH: [f64; 4] = [0.0, 1.0, std::f64::consts::SQRT_2, 1.732_050_807_568_877_2];

/// How many axes `ACTIONS[action]` moves along (1 for a face move, 2 for an edge diagonal, 3 for
/// a space diagonal). Its length is `MOVE_LENGTH[action_axes(action)] * step`.
pub const fn action_axes(action: usize) -> usize {
    let d = ACTIONS[action];
    (d[0] != 0) as usize + (d[1] != 0) as usize + (d[2] != 0) as usize
}

/// The length, in units of `step`, of a path made of `counts[0]` face moves, `counts[1]` edge
/// diagonals and `counts[2]` space diagonals. Computing it from the counts (not by summing moves
/// in path order) makes two paths of the same composition bit-identical in length.
pub fn composition_length(counts: [u32; 3]) -> f64 {
    counts[0] as f64 * MOVE_LENGTH[1] + counts[1] as f64 * MOVE_LENGTH[2] + counts[2] as f64 * MOVE_LENGTH[3]
}

/// A regular grid of states. State indices are `i + nx * (j + ny * k)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lattice {
    min: [f64; 3],
    step: f64,
    dims: [usize; 3],
}

/// Slack (metres) with which the last point of an axis still counts as inside the box, so that
/// `min + step * n` equal to `max` up to rounding is kept.
const BOX_SLACK: f64 = 1e-9;

/// Tolerance, in units of `step`, within which a point counts as a lattice point.
pub(crate) const POINT_TOLERANCE: f64 = 1e-6;

/// More points than this on one axis is certainly a mistake (and would overflow the index maths).
const MAX_POINTS_PER_AXIS: f64 = 1e9;

impl Lattice {
    /// The grid of points `min + step * (i, j, k)` that lie inside `[min, max]` (with 1e-9 slack).
    ///
    /// Errors ([`RppError::InvalidInput`]): a non-finite bound or step, `step <= 0`, `min > max` on an
    /// axis, or a grid too large to index.
    pub fn new(min: [f64; 3], max: [f64; 3], step: f64) -> Result<Self> {
        if !step.is_finite() || step <= 0.0 {
            return Err(RppError::InvalidInput(format!("lattice step must be finite and > 0, got {step}")));
        }
        let mut dims = [0usize; 3];
        for axis in 0..3 {
            let (lo, hi) = (min[axis], max[axis]);
            if !lo.is_finite() || !hi.is_finite() {
                return Err(RppError::InvalidInput(format!(
                    "lattice box must be finite, got min {min:?}, max {max:?}"
                )));
            }
            if lo > hi {
                return Err(RppError::InvalidInput(format!("lattice box min > max on axis {axis}: {lo} > {hi}")));
            }
            // Largest i with lo + step * i <= hi + slack.
            let last = ((hi - lo + BOX_SLACK) / step).floor();
            if last >= MAX_POINTS_PER_AXIS {
                return Err(RppError::InvalidInput(format!(
                    "lattice of step {step} over [{lo}, {hi}] has too many points on axis {axis}"
                )));
            }
            dims[axis] = last as usize + 1;
        }
        if dims[0].checked_mul(dims[1]).and_then(|n| n.checked_mul(dims[2])).is_none() {
            return Err(RppError::InvalidInput(format!("lattice of dims {dims:?} has too many states to index")));
        }
        Ok(Lattice { min, step, dims })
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
    /// Lower corner of the box, metres (the point of index (0, 0, 0)).
    pub fn min(&self) -> [f64; 3] {
        self.min
    }
    /// Integer coordinates `(i, j, k)` of a state. `idx` must be `< len()`.
    pub fn coords(&self, idx: usize) -> [usize; 3] {
        let [nx, ny, _] = self.dims;
        [idx % nx, (idx / nx) % ny, idx / (nx * ny)]
    }
    /// The state at integer coordinates `(i, j, k)`, if inside the grid.
    pub fn index_at(&self, c: [usize; 3]) -> Option<usize> {
        let [nx, ny, nz] = self.dims;
        (c[0] < nx && c[1] < ny && c[2] < nz).then(|| c[0] + nx * (c[1] + ny * c[2]))
    }
    /// World position of a state. `idx` must be `< len()`.
    pub fn point(&self, idx: usize) -> [f64; 3] {
        let c = self.coords(idx);
        [
            self.min[0] + self.step * c[0] as f64,
            self.min[1] + self.step * c[1] as f64,
            self.min[2] + self.step * c[2] as f64,
        ]
    }
    /// The state at `p`, if `p` is a lattice point (within 1e-6 · step) inside the box.
    pub fn index_of(&self, p: [f64; 3]) -> Option<usize> {
        let mut c = [0usize; 3];
        for axis in 0..3 {
            let f = (p[axis] - self.min[axis]) / self.step;
            if !f.is_finite() {
                return None;
            }
            let r = f.round();
            if (f - r).abs() > POINT_TOLERANCE || r < 0.0 || r >= self.dims[axis] as f64 {
                return None;
            }
            c[axis] = r as usize;
        }
        self.index_at(c)
    }
    /// The state reached from `idx` by `ACTIONS[action]`, or `None` when it leaves the box
    /// (or when `idx` or `action` is out of range).
    pub fn neighbor(&self, idx: usize, action: usize) -> Option<usize> {
        if idx >= self.len() || action >= ACTIONS.len() {
            return None;
        }
        let c = self.coords(idx);
        let d = ACTIONS[action];
        let mut n = [0usize; 3];
        for axis in 0..3 {
            n[axis] = c[axis].checked_add_signed(d[axis] as isize)?;
        }
        self.index_at(n)
    }
    /// The neighbour of every state by every action, `table[s * 26 + a]`, with `u32::MAX` where the
    /// move leaves the box. Meant for lattices of fewer than `u32::MAX` states (callers check).
    pub fn neighbor_table(&self) -> Vec<u32> {
        let n = ACTIONS.len();
        let mut table = vec![u32::MAX; self.len() * n];
        for s in 0..self.len() {
            let c = self.coords(s);
            for (a, d) in ACTIONS.iter().enumerate() {
                let mut t = [0usize; 3];
                let inside = (0..3).all(|axis| match c[axis].checked_add_signed(d[axis] as isize) {
                    Some(v) if v < self.dims[axis] => {
                        t[axis] = v;
                        true
                    }
                    _ => false,
                });
                if inside {
                    table[s * n + a] = (t[0] + self.dims[0] * (t[1] + self.dims[1] * t[2])) as u32;
                }
            }
        }
        table
    }
    /// The corners of the lattice cell holding `p` (SPEC §8.2), nearest first, ties by the lower
    /// state index; a lattice point (within 1e-6 · step) is its own only corner. Points outside the
    /// box give the corners of the nearest cell (callers validate points first). On the box's upper
    /// face a cell has fewer than 8 corners.
    ///
    /// Distances are compared in lattice units from the fractional offsets `f = (p - min)/step - i`,
    /// rounded to 1e-9 step², so equal distances tie despite rounding and the index decides.
    pub fn cell_corners(&self, p: [f64; 3]) -> Vec<usize> {
        if let Some(s) = self.index_of(p) {
            return vec![s];
        }
        let mut lo = [0usize; 3];
        let mut frac = [0.0f64; 3];
        for axis in 0..3 {
            let f = ((p[axis] - self.min[axis]) / self.step).max(0.0);
            let i = (f.floor() as usize).min(self.dims[axis] - 1);
            lo[axis] = i;
            frac[axis] = f - i as f64;
        }
        let mut corners: Vec<(f64, usize)> = Vec::with_capacity(8);
        for corner in 0..8usize {
            let mut c = [0usize; 3];
            let mut d2 = 0.0;
            for axis in 0..3 {
                let up = (corner >> axis) & 1;
                c[axis] = lo[axis] + up;
                let d = frac[axis] - up as f64;
                d2 += d * d;
            }
            if let Some(s) = self.index_at(c) {
                corners.push((d2, s));
            }
        }
        // Distances equal up to rounding (1e-9 step²) tie: (5.3 - 5)² + … differs from an equal sum
        // of other squares in the last bits, and the rule's tie-break must still decide.
        let mut keyed: Vec<(i64, usize)> = corners.into_iter().map(|(d2, s)| ((d2 * 1e9).round() as i64, s)).collect();
        keyed.sort_unstable();
        keyed.into_iter().map(|(_, s)| s).collect()
    }
    /// The blocked-state mask (`len()` entries) with the states at `points` set: the paper's rule
    /// (eq. 4 and §3.2.1) that an end-effector node equal to an obstacle centre collides. Points
    /// that are not lattice points inside the box block nothing.
    pub fn mask_of_points(&self, points: &[[f64; 3]]) -> Vec<bool> {
        let mut mask = vec![false; self.len()];
        for &p in points {
            if let Some(i) = self.index_of(p) {
                mask[i] = true;
            }
        }
        mask
    }
}
