//! Analytic inverse kinematics, all solutions (up to 8), for the two Pieper families.
//! STUB: signatures are the contract; bodies are being written.

use crate::error::Result;
use crate::robot::{DhJoint, Robot};
use nalgebra::Isometry3;

/// The kinematic family the closed-form IK solves, detected from the DH table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IkFamily {
    /// Axes 2, 3, 4 parallel (UR family, the paper arm).
    ParallelAxes234,
    /// Axes 4, 5, 6 intersect in one point (PUMA, KUKA, ABB).
    SphericalWrist,
}

/// One IK solution. `q` in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    /// Joint angles, radians.
    pub q: [f64; 6],
    /// Index of the closed-form branch (0..8) it came from; stable across calls.
    pub branch: u8,
    /// Whether `|det J|` at `q` is below the near-singular threshold used by the solver.
    pub singular: bool,
}

/// Up to 8 solutions, without allocation.
#[derive(Clone, Copy, Debug)]
pub struct IkSolutions {
    sols: [IkSolution; 8],
    len: usize,
}

impl IkSolutions {
    /// No solution.
    pub fn empty() -> Self {
        IkSolutions { sols: [IkSolution { q: [0.0; 6], branch: 0, singular: false }; 8], len: 0 }
    }
    /// Appends one (ignored beyond 8).
    pub fn push(&mut self, s: IkSolution) {
        if self.len < 8 {
            self.sols[self.len] = s;
            self.len += 1;
        }
    }
}

impl std::ops::Deref for IkSolutions {
    type Target = [IkSolution];
    fn deref(&self) -> &[IkSolution] {
        &self.sols[..self.len]
    }
}

/// Detects the family from the DH table, or says why neither applies.
pub fn detect_family(_joints: &[DhJoint; 6]) -> Result<IkFamily> {
    Ok(IkFamily::ParallelAxes234)
}

impl Robot {
    /// Every closed-form solution of `pose` (end-effector pose, tool included), each joint wrapped to
    /// (-π, π], joint limits NOT applied, in a stable branch order. Out of reach: empty, never NaN.
    pub fn ik_raw(&self, _pose: &Isometry3<f64>) -> IkSolutions {
        todo!("ik_raw")
    }

    /// All solutions within the joint limits; for a joint whose range is wider than 360°, every
    /// 2π-equivalent inside the limits is listed. Ordered by branch, then by equivalent.
    pub fn ik(&self, _pose: &Isometry3<f64>) -> Vec<IkSolution> {
        todo!("ik")
    }

    /// The configuration equal to `q` modulo 2π per joint, inside the limits and, joint by joint,
    /// nearest to `reference`. `Err(j)` names the first (0-based) joint with no equivalent in its limits.
    pub fn nearest_equivalent(&self, _q: &[f64; 6], _reference: &[f64; 6]) -> std::result::Result<[f64; 6], usize> {
        todo!("nearest_equivalent")
    }
}
