//! Geometric Jacobian and the singularity measure of eq. 11 (`|det J| > ε`).
//! STUB: signatures are the contract; bodies are being written.

use crate::robot::Robot;
use nalgebra::Matrix6;

impl Robot {
    /// Geometric Jacobian in the world frame at the end-effector point (tool included):
    /// rows 0..3 linear velocity, rows 3..6 angular velocity; column i is joint i+1.
    pub fn jacobian(&self, _q: &[f64; 6]) -> Matrix6<f64> {
        todo!("jacobian")
    }

    /// `det J(q)`; its absolute value does not depend on the reference point.
    pub fn jacobian_det(&self, q: &[f64; 6]) -> f64 {
        self.jacobian(q).determinant()
    }
}
