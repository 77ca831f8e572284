//! Forward kinematics in modified DH (SPEC §2).
//!
//! The hot path ([`Robot::fk`], [`Robot::frames`]) uses the per-joint constants cached in the
//! robot (`KinCache`): the twist enters only through `cos`/`sin` of `alpha` and `alpha / 2`
//! computed once, so a call costs one `sin_cos` per joint.
//!
//! The validity check of every sample ([`crate::motion::check_configuration`]) needs neither the
//! orientation of the end-effector nor `θ6`: the crate-internal `Robot::chain` computes, with
//! rotation matrices and `fast_sin_cos`, only the joint origins `O1..O6`, the axes `z1..z6` and the
//! link points `M2`, `M3`, from which both the capsules (collision) and `det J` (singularity) follow.

use crate::robot::kinematics::ik::{IkFamily, IkGeom};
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

/// Index of each point of the chain in [`Chain::pts`]: `O1..O6` at 0..6, then `M2`, `M3`.
pub(crate) const O1: u8 = 0;
pub(crate) const O2: u8 = 1;
pub(crate) const O3: u8 = 2;
pub(crate) const O4: u8 = 3;
pub(crate) const O5: u8 = 4;
pub(crate) const O6: u8 = 5;
pub(crate) const M2: u8 = 6;
pub(crate) const M3: u8 = 7;

/// What one configuration check needs of the forward kinematics (world frame, flange before the tool).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Chain {
    /// `O1..O6, M2, M3`: joint origins (frame origins 1..6) and the points `M_i = O_i + a_i x_i` where
    /// the common normal of axes i and i+1 reaches axis i+1's foot (index by [`O1`]..[`M3`]).
    pub(crate) pts: [Vector3<f64>; 8],
    /// `z1..z6`: the joint axes (`z[i]` is joint i+1's).
    pub(crate) z: [Vector3<f64>; 6],
    /// `x6`, `y6` of the flange (with `z[5]` its rotation), computed only when the robot carries
    /// tool geometry (`tool_radius`, `tool_capsules`); zero otherwise.
    pub(crate) x6: Vector3<f64>,
    pub(crate) y6: Vector3<f64>,
}

/// `(sin x, cos x)` within about 1 ulp, several times faster than `f64::sin_cos` (two libm calls),
/// which would otherwise dominate a configuration check. Reduction by multiples of π/2 with the
/// two-part constant of fdlibm (`PIO2_HI` has 33 significant bits, so `n * PIO2_HI` is exact for the
/// small `n` of joint angles), then fdlibm's minimax kernels on [-π/4, π/4]. Outside ±2^20 (never a
/// joint angle) and for non-finite input it defers to the standard library.
// The fdlibm constants are kept digit for digit as published.
#[allow(clippy::excessive_precision)]
#[inline]
pub(crate) fn fast_sin_cos(x: f64) -> (f64, f64) {
    const PIO2_HI: f64 = 1.570_796_326_734_125_614_17e+00;
    const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;
    const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
    const S1: f64 = -1.666_666_666_666_663_243_48e-01;
    const S2: f64 = 8.333_333_333_322_489_461_24e-03;
    const S3: f64 = -1.984_126_982_985_794_931_34e-04;
    const S4: f64 = 2.755_731_370_707_006_767_89e-06;
    const S5: f64 = -2.505_076_025_340_686_341_95e-08;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    const C1: f64 = 4.166_666_666_666_660_190_37e-02;
    const C2: f64 = -1.388_888_888_887_410_957_49e-03;
    const C3: f64 = 2.480_158_728_947_672_941_78e-05;
    const C4: f64 = -2.755_731_435_139_066_330_35e-07;
    const C5: f64 = 2.087_572_321_298_174_827_90e-09;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    if x.is_nan() || x.abs() >= 1_048_576.0 {
        return x.sin_cos();
    }
    // Round to nearest by the 1.5 * 2^52 trick: `f64::round` is a libm call on baseline x86-64.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let n = (x * INV_PIO2 + SHIFT) - SHIFT;
    let r = (x - n * PIO2_HI) - n * PIO2_LO;
    let z = r * r;
    let w = z * z;
    let sr = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let sin_r = r + z * r * (S1 + z * sr);
    let cr = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let cos_r = one_minus + (((1.0 - one_minus) - hz) + z * cr);
    // Quadrant n mod 4: 0 (s, c), 1 (c, -s), 2 (-s, -c), 3 (-c, s); selects rather than a jump table.
    let quadrant = (n as i64) & 3;
    let (s, c) = if quadrant & 1 == 0 { (sin_r, cos_r) } else { (cos_r, sin_r) };
    let s = if quadrant & 2 == 0 { s } else { -s };
    let c = if (quadrant + 1) & 2 == 0 { c } else { -c };
    (s, c)
}

impl Robot {
    /// `O1..O6, M2, M3` and `z1..z6` at `q`: the modified-DH chain of SPEC §2 with rotation matrices,
    /// only as far as a configuration check needs it (`O6` and `z6` do not depend on `q6`, so five
    /// [`fast_sin_cos`]). Equal to [`Robot::frames`] to rounding (about 1e-15 m).
    #[inline(always)]
    pub(crate) fn chain(&self, q: &[f64; 6]) -> Chain {
        let links = &self.kin().links;
        // The five angles first, independent of each other, so their evaluation overlaps.
        let mut sc = [(0.0, 1.0); 5];
        for (i, v) in sc.iter_mut().enumerate() {
            *v = fast_sin_cos(q[i] + links[i].offset);
        }
        let mut pts = [Vector3::zeros(); 8];
        let mut zs = [Vector3::zeros(); 6];
        // Columns x, y, z of the rotation of frame i and its origin, from frame 0 = the base (for the
        // identity base these are exactly the unit vectors and zero, so the paper scenes are unchanged).
        let b = self.base_rot();
        let (mut x, mut y, mut z) = (b.column(0).into_owned(), b.column(1).into_owned(), b.column(2).into_owned());
        let mut p = self.base().translation.vector;
        for i in 0..6 {
            let l = &links[i];
            // T(i -> i+1) = RotX(alpha) TransX(a) RotZ(theta) TransZ(d): first along x_i by a (this point
            // is M_i), then rotate, then along z_{i+1} by d.
            let m = p + x * l.a;
            if i == 2 {
                pts[M2 as usize] = m;
            } else if i == 3 {
                pts[M3 as usize] = m;
            }
            let (ca, sa) = (l.ca, l.sa);
            let u = y * ca + z * sa;
            let z_next = z * ca - y * sa;
            p = m + z_next * l.d;
            pts[i] = p;
            zs[i] = z_next;
            if i < 5 {
                let (s, c) = sc[i];
                let x_next = x * c + u * s;
                y = u * c - x * s;
                x = x_next;
                z = z_next;
            } else if self.has_tool_geometry() {
                let (s, c) = fast_sin_cos(q[5] + l.offset);
                let x6 = x * c + u * s;
                let y6 = u * c - x * s;
                return Chain { pts, z: zs, x6, y6 };
            }
        }
        Chain { pts, z: zs, x6: Vector3::zeros(), y6: Vector3::zeros() }
    }

    /// Whether the robot carries tool capsules beyond the arm (`tool_radius` > 0 or `tool_capsules`).
    #[inline(always)]
    pub(crate) fn has_tool_geometry(&self) -> bool {
        self.tool_radius() > 0.0 || !self.tool_capsules().is_empty()
    }

    /// Frames 0..=6 in the world (frame 0 = the base, [`Robot::base`]). Frame 6 is the flange, before
    /// the tool.
    pub fn frames(&self, q: &[f64; 6]) -> [Isometry3<f64>; 7] {
        let links = &self.kin().links;
        let mut out = [Isometry3::identity(); 7];
        if !self.base_is_identity() {
            out[0] = *self.base();
        }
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

    /// End-effector (TCP) pose in the world: base, frame 6, then the tool transform.
    pub fn fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        let links = &self.kin().links;
        let mut rot = UnitQuaternion::identity();
        let mut pos = Vector3::zeros();
        for i in 0..6 {
            let (r, t) = link_fast(&links[i], q[i]);
            pos += rot * t;
            rot *= r;
        }
        let mut flange = Isometry3::from_parts(Translation3::from(pos), rot);
        if !self.base_is_identity() {
            flange = self.base() * flange;
        }
        if *self.tool() == Isometry3::identity() {
            flange
        } else {
            flange * self.tool()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::presets::{paper_6dof, puma560, ur5e};

    #[test]
    fn fast_sin_cos_matches_std() {
        // Dense over the joint range and beyond (±4π covers ±360° plus offsets), and the quadrant seams.
        let mut worst: f64 = 0.0;
        for i in -2_000_000..=2_000_000 {
            let x = i as f64 * (4.0 * std::f64::consts::PI / 2_000_000.0) + 1e-7 * (i % 7) as f64;
            let (s, c) = fast_sin_cos(x);
            worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
        }
        assert!(worst < 4e-16, "worst error {worst:e}");
        for k in -8..=8 {
            let x = k as f64 * std::f64::consts::FRAC_PI_4;
            let (s, c) = fast_sin_cos(x);
            assert!((s - x.sin()).abs() < 4e-16 && (c - x.cos()).abs() < 4e-16, "{x}");
        }
        let (s, c) = fast_sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        assert_eq!(fast_sin_cos(3e7), 3e7f64.sin_cos());
    }

    #[test]
    fn chain_matches_frames() {
        // Origins, axes and the M points of the matrix chain against the quaternion frames.
        for robot in [paper_6dof(), ur5e(), puma560()] {
            let q = [0.3, -1.1, 2.0, 0.7, -0.4, 1.9];
            let f = robot.frames(&q);
            let c = robot.chain(&q);
            for i in 0..6 {
                assert!((c.pts[i] - f[i + 1].translation.vector).norm() < 1e-12, "O{}", i + 1);
                assert!((c.z[i] - f[i + 1].rotation * Vector3::z()).norm() < 1e-12, "z{}", i + 1);
            }
            for (k, i) in [(M2, 2usize), (M3, 3)] {
                let m = f[i].translation.vector + f[i].rotation * Vector3::x() * robot.joints()[i].a;
                assert!((c.pts[k as usize] - m).norm() < 1e-12, "M{i}");
            }
        }
    }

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
