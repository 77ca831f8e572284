//! Forward kinematics in modified DH (SPEC §2).

use crate::robot::{DhJoint, Robot};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// `T(i-1 -> i) = RotX(alpha) * TransX(a) * RotZ(theta + offset) * TransZ(d)`.
#[inline]
pub fn link_transform(j: &DhJoint, theta: f64) -> Isometry3<f64> {
    let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), j.alpha);
    let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta + j.offset);
    let rot = rx * rz;
    // Translation: RotX(alpha) * (a, 0, 0) + RotX(alpha) * RotZ * (0, 0, d) = (a, 0, 0) + rot * (0, 0, d).
    let t = Vector3::new(j.a, 0.0, 0.0) + rot * Vector3::new(0.0, 0.0, j.d);
    Isometry3::from_parts(Translation3::from(t), rot)
}

impl Robot {
    /// Frames 0..=6 in the world (frame 0 = base = world). Frame 6 is the flange, before the tool.
    pub fn frames(&self, q: &[f64; 6]) -> [Isometry3<f64>; 7] {
        let mut out = [Isometry3::identity(); 7];
        for i in 0..6 {
            out[i + 1] = out[i] * link_transform(&self.joints()[i], q[i]);
        }
        out
    }

    /// End-effector pose: frame 6 followed by the tool transform.
    pub fn fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for (i, j) in self.joints().iter().enumerate() {
            t *= link_transform(j, q[i]);
        }
        t * self.tool()
    }
}

#[cfg(test)]
mod tests {
    use crate::presets::paper_6dof;

    #[test]
    fn paper_arm_home_position() {
        // SPEC §3: at q = 0 the end-effector is at (-6, 0.06, -1.14).
        let t = paper_6dof().fk(&[0.0; 6]);
        let p = t.translation.vector;
        assert!((p.x + 6.0).abs() < 1e-12 && (p.y - 0.06).abs() < 1e-12 && (p.z + 1.14).abs() < 1e-12, "{p}");
    }
}
