//! Forward kinematics in modified DH (SPEC §2).
//!
//! The hot path ([`Robot::fk`], [`Robot::frames`]) uses the per-joint constants cached in the
//! robot ([`KinCache`]): the twist enters only through `cos`/`sin` of `alpha` and `alpha / 2`
//! computed once, so a call costs one `sin_cos` per joint.

use crate::kinematics::ik::{IkFamily, IkGeom};
use crate::robot::{DhJoint, Robot};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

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

/// Constants of one DH row that FK and IK need on every call.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LinkConst {
    /// `cos(alpha / 2)`, `sin(alpha / 2)`: the quaternion of `RotX(alpha)`.
    pub(crate) chx: f64,
    pub(crate) shx: f64,
    /// `cos(alpha)`, `sin(alpha)`.
    pub(crate) ca: f64,
    pub(crate) sa: f64,
    pub(crate) a: f64,
    pub(crate) d: f64,
    pub(crate) offset: f64,
}

/// Everything the kinematics derives from the DH table once, when the robot is built.
#[derive(Clone, Copy, Debug)]
pub(crate) struct KinCache {
    pub(crate) links: [LinkConst; 6],
    pub(crate) ik: IkGeom,
}

impl KinCache {
    /// Caches the trigonometry of the table and the constants of the family's closed form.
    pub(crate) fn new(joints: &[DhJoint; 6], family: IkFamily) -> Self {
        let links = joints.map(|j| {
            let (shx, chx) = (0.5 * j.alpha).sin_cos();
            let (sa, ca) = j.alpha.sin_cos();
            LinkConst { chx, shx, ca, sa, a: j.a, d: j.d, offset: j.offset }
        });
        KinCache { links, ik: IkGeom::new(joints, &links, family) }
    }
}

/// The link transform from cached constants: `RotX(alpha) RotZ(theta')` as a quaternion product in
/// closed form, `(cx cz, sx cz, -sx sz, cx sz)` with half angles, and the translation
/// `(a, -sin(alpha) d, cos(alpha) d)`.
#[inline(always)]
fn link_fast(l: &LinkConst, theta: f64) -> (UnitQuaternion<f64>, Vector3<f64>) {
    let (sz, cz) = (0.5 * (theta + l.offset)).sin_cos();
    let q = Quaternion::new(l.chx * cz, l.shx * cz, -l.shx * sz, l.chx * sz);
    (UnitQuaternion::new_unchecked(q), Vector3::new(l.a, -l.sa * l.d, l.ca * l.d))
}

impl Robot {
    /// Frames 0..=6 in the world (frame 0 = base = world). Frame 6 is the flange, before the tool.
    pub fn frames(&self, q: &[f64; 6]) -> [Isometry3<f64>; 7] {
        let links = &self.kin().links;
        let mut out = [Isometry3::identity(); 7];
        for i in 0..6 {
            let (r, t) = link_fast(&links[i], q[i]);
            let prev = out[i];
            out[i + 1] = Isometry3::from_parts(
                Translation3::from(prev.translation.vector + prev.rotation * t),
                prev.rotation * r,
            );
        }
        out
    }

    /// End-effector pose: frame 6 followed by the tool transform.
    pub fn fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        let links = &self.kin().links;
        let mut rot = UnitQuaternion::identity();
        let mut pos = Vector3::zeros();
        for i in 0..6 {
            let (r, t) = link_fast(&links[i], q[i]);
            pos += rot * t;
            rot *= r;
        }
        let flange = Isometry3::from_parts(Translation3::from(pos), rot);
        if *self.tool() == Isometry3::identity() {
            flange
        } else {
            flange * self.tool()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::link_transform;
    use crate::presets::paper_6dof;

    #[test]
    fn paper_arm_home_position() {
        // SPEC §3: at q = 0 the end-effector is at (-6, 0.06, -1.14).
        let t = paper_6dof().fk(&[0.0; 6]);
        let p = t.translation.vector;
        assert!((p.x + 6.0).abs() < 1e-12 && (p.y - 0.06).abs() < 1e-12 && (p.z + 1.14).abs() < 1e-12, "{p}");
    }

    #[test]
    fn fast_chain_matches_the_textbook_product() {
        // The cached closed-form link product must equal RotX * TransX * RotZ * TransZ composed naively.
        let r = paper_6dof();
        let q = [0.3, -1.1, 2.0, 0.7, -2.5, 5.0];
        let mut t = nalgebra::Isometry3::identity();
        let frames = r.frames(&q);
        for i in 0..6 {
            t *= link_transform(&r.joints()[i], q[i]);
            let f = frames[i + 1];
            assert!((f.translation.vector - t.translation.vector).norm() < 1e-12);
            assert!(f.rotation.angle_to(&t.rotation) < 1e-12);
        }
        let e = r.fk(&q);
        assert!((e.translation.vector - t.translation.vector).norm() < 1e-12);
    }
}
