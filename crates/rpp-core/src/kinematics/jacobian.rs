//! Geometric Jacobian and the singularity measure of eq. 11 (`|det J| > ε`).

use crate::robot::Robot;
use nalgebra::{Matrix6, Vector3};

impl Robot {
    /// Geometric Jacobian in the world frame at the end-effector point (tool included):
    /// rows 0..3 linear velocity, rows 3..6 angular velocity; column i is joint i+1.
    ///
    /// In modified DH joint i turns about `z_i` through `O_i` (frame i), so column i is
    /// `[z_i × (p_e - O_i); z_i]`.
    pub fn jacobian(&self, q: &[f64; 6]) -> Matrix6<f64> {
        let frames = self.frames(q);
        let pe = (frames[6] * self.tool()).translation.vector;
        let mut j = Matrix6::zeros();
        for i in 0..6 {
            let f = &frames[i + 1];
            let z = f.rotation * Vector3::z();
            let v = z.cross(&(pe - f.translation.vector));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        j
    }

    /// `det J(q)`; its absolute value does not depend on the reference point.
    pub fn jacobian_det(&self, q: &[f64; 6]) -> f64 {
        self.jacobian(q).determinant()
    }

    /// Yoshikawa's manipulability `sqrt(det(J Jᵀ))`, which for the square J of a 6R arm is `|det J|`
    /// (in m³ for these arms: three linear rows times lengths).
    pub fn manipulability(&self, q: &[f64; 6]) -> f64 {
        self.jacobian_det(q).abs()
    }
}
