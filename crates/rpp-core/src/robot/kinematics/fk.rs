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

/// fdlibm's reduction constants and minimax kernels of `sin` and `cos` on [-π/4, π/4], shared by
/// [`fast_sin_cos`] and its AVX2 lanes (kept digit for digit as published).
#[allow(clippy::excessive_precision)]
mod fdlibm {
    pub(super) const PIO2_HI: f64 = 1.570_796_326_734_125_614_17e+00;
    pub(super) const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;
    pub(super) const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
    pub(super) const S1: f64 = -1.666_666_666_666_663_243_48e-01;
    pub(super) const S2: f64 = 8.333_333_333_322_489_461_24e-03;
    pub(super) const S3: f64 = -1.984_126_982_985_794_931_34e-04;
    pub(super) const S4: f64 = 2.755_731_370_707_006_767_89e-06;
    pub(super) const S5: f64 = -2.505_076_025_340_686_341_95e-08;
    pub(super) const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    pub(super) const C1: f64 = 4.166_666_666_666_660_190_37e-02;
    pub(super) const C2: f64 = -1.388_888_888_887_410_957_49e-03;
    pub(super) const C3: f64 = 2.480_158_728_947_672_941_78e-05;
    pub(super) const C4: f64 = -2.755_731_435_139_066_330_35e-07;
    pub(super) const C5: f64 = 2.087_572_321_298_174_827_90e-09;
    pub(super) const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    /// 1.5 · 2^52: `x + SHIFT - SHIFT` rounds `x` to an integer (and its low bits hold it).
    pub(super) const SHIFT: f64 = 6_755_399_441_055_744.0;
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
    use fdlibm::*;
    if x.is_nan() || x.abs() >= 1_048_576.0 {
        return x.sin_cos();
    }
    // Round to nearest by the 1.5 * 2^52 trick (`SHIFT`): `f64::round` is a libm call on baseline x86-64.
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

/// [`fast_sin_cos`] of five angles, as `(sines, cosines)`, one after another (the reference of the
/// AVX2 path, which computes four of them in one register).
#[inline(always)]
fn sin_cos5_scalar(x: &[f64; 5]) -> ([f64; 5], [f64; 5]) {
    let (mut s, mut c) = ([0.0; 5], [1.0; 5]);
    for i in 0..5 {
        (s[i], c[i]) = fast_sin_cos(x[i]);
    }
    (s, c)
}

/// The six links of [`Robot::chain_with`], written out (with constant indices every vector stays in
/// registers), for any representation of the chain's vectors: `$step` is that representation's
/// [`link_step`] and `$sc(i)` the `(sin, cos)` of joint `i`. Evaluates to `(pts, z, x5, u)`: the
/// points in [`Chain::pts`] order, the axes `z1..z6`, frame 5's `x` and the flange's `u` (for `x6`,
/// `y6`).
macro_rules! six_links {
    ($step:ident, $l:expr, $sc:expr, $p:ident, $x:ident, $y:ident, $z:ident) => {{
        let _ = $step(&$l[0], Some($sc(0)), &mut $p, &mut $x, &mut $y, &mut $z);
        let (o1, z1) = ($p, $z);
        let _ = $step(&$l[1], Some($sc(1)), &mut $p, &mut $x, &mut $y, &mut $z);
        let (o2, z2) = ($p, $z);
        let (m2, _) = $step(&$l[2], Some($sc(2)), &mut $p, &mut $x, &mut $y, &mut $z);
        let (o3, z3) = ($p, $z);
        let (m3, _) = $step(&$l[3], Some($sc(3)), &mut $p, &mut $x, &mut $y, &mut $z);
        let (o4, z4) = ($p, $z);
        let _ = $step(&$l[4], Some($sc(4)), &mut $p, &mut $x, &mut $y, &mut $z);
        let (o5, z5) = ($p, $z);
        let x5 = $x;
        let (_, u) = $step(&$l[5], None, &mut $p, &mut $x, &mut $y, &mut $z);
        ([o1, o2, o3, o4, o5, $p, m2, m3], [z1, z2, z3, z4, z5, $z], x5, u)
    }};
}

/// AVX2 lanes of [`fast_sin_cos`]: each line is the scalar kernel's operation on four lanes, in the
/// same order and without fused multiply-adds, so every lane rounds exactly as the scalar code does.
#[cfg(target_arch = "x86_64")]
pub(crate) mod simd {
    use super::{fast_sin_cos, Chain, LinkConst};
    use crate::robot::Robot;
    use nalgebra::Vector3;
    use std::arch::x86_64::*;

    /// One vector of four configurations, coordinate-major: `v[c]` holds coordinate `c` (x, y, z)
    /// with one configuration per lane.
    pub(crate) type V3x4 = [__m256d; 3];

    /// [`Chain`] of four configurations at once, one per lane ([`chain4`]).
    #[derive(Clone, Copy)]
    pub(crate) struct Chain4 {
        /// As [`Chain::pts`].
        pub(crate) pts: [V3x4; 8],
        /// As [`Chain::z`].
        pub(crate) z: [V3x4; 6],
        /// As [`Chain::x6`], [`Chain::y6`] (zero without tool geometry).
        pub(crate) x6: V3x4,
        pub(crate) y6: V3x4,
    }

    impl Chain4 {
        /// Point `k` ([`Chain::pts`] order) of lane `i` (0..4).
        ///
        /// # Safety
        /// The CPU must support AVX2.
        #[inline]
        #[target_feature(enable = "avx2")]
        pub(crate) unsafe fn point(&self, k: usize, i: usize) -> Vector3<f64> {
            lane_of(&self.pts[k], i)
        }

        /// The chain of lane `i` (0..4).
        ///
        /// # Safety
        /// The CPU must support AVX2.
        #[inline]
        #[target_feature(enable = "avx2")]
        pub(crate) unsafe fn lane(&self, i: usize) -> Chain {
            // Written out: a closure would not carry this function's target feature.
            let mut chain = Chain {
                pts: [Vector3::zeros(); 8],
                z: [Vector3::zeros(); 6],
                x6: Vector3::zeros(),
                y6: Vector3::zeros(),
            };
            for (o, v) in chain.pts.iter_mut().zip(&self.pts) {
                *o = lane_of(v, i);
            }
            for (o, v) in chain.z.iter_mut().zip(&self.z) {
                *o = lane_of(v, i);
            }
            (chain.x6, chain.y6) = (lane_of(&self.x6, i), lane_of(&self.y6, i));
            chain
        }
    }

    /// Lane `i` (0..4) of a coordinate-major vector.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn lane_of(v: &V3x4, i: usize) -> Vector3<f64> {
        let mut o = [[0.0; 4]; 3];
        for (c, r) in o.iter_mut().zip(v) {
            _mm256_storeu_pd(c.as_mut_ptr(), *r);
        }
        Vector3::new(o[0][i], o[1][i], o[2][i])
    }

    /// [`chain`] of four configurations, one per lane: the same operations on every coordinate in
    /// the same order, so each lane holds [`Robot::chain_with`] of its configuration bit for bit.
    /// Against four calls of [`chain`] it needs no broadcast of the sines, five vector sines instead
    /// of four vector and four scalar ones, and every lane of every register carries a coordinate.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn chain4(r: &Robot, qs: &[[f64; 6]; 4]) -> Chain4 {
        let l = &r.kin().links;
        // `q[i] + offset` rounded per lane as the scalar path rounds it; the five sines of the arm
        // side by side when every lane is in the kernel's range (they are independent).
        let xs: [__m256d; 6] =
            std::array::from_fn(|i| add(_mm256_set_pd(qs[3][i], qs[2][i], qs[1][i], qs[0][i]), k(l[i].offset)));
        let sc: [(__m256d, __m256d); 5] = if xs[..5].iter().all(|&x| in_kernel_range(x)) {
            // Written out: through `from_fn`'s closure the kernel was not inlined.
            [
                sin_cos4_kernel(xs[0]),
                sin_cos4_kernel(xs[1]),
                sin_cos4_kernel(xs[2]),
                sin_cos4_kernel(xs[3]),
                sin_cos4_kernel(xs[4]),
            ]
        } else {
            std::array::from_fn(|i| sin_cos4_v(xs[i]))
        };
        let angle = |i: usize| if i < 5 { sc[i] } else { sin_cos4_v(xs[i]) };
        let b = r.base_rot();
        let col = |j: usize| -> V3x4 { std::array::from_fn(|c| k(b[(c, j)])) };
        let (mut x, mut y, mut z) = (col(0), col(1), col(2));
        let t = r.base().translation.vector;
        let mut p: V3x4 = std::array::from_fn(|c| k(t[c]));
        let (pts, zs, x5, u) = six_links!(step4, l, angle, p, x, y, z);
        let zero = [_mm256_setzero_pd(); 3];
        let (x6, y6) = if r.has_tool_geometry() {
            let (s, c) = angle(5);
            (
                std::array::from_fn(|j| add(mul(x5[j], c), mul(u[j], s))),
                std::array::from_fn(|j| sub(mul(u[j], c), mul(x5[j], s))),
            )
        } else {
            (zero, zero)
        };
        Chain4 { pts, z: zs, x6, y6 }
    }

    /// [`step`] on four configurations (coordinate-major lanes; `sc` is `(sin, cos)` per lane):
    /// [`link_lanes`] on each coordinate, the coordinates being independent.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn step4(
        l: &LinkConst,
        sc: Option<(__m256d, __m256d)>,
        p: &mut V3x4,
        x: &mut V3x4,
        y: &mut V3x4,
        z: &mut V3x4,
    ) -> (V3x4, V3x4) {
        let (mut m, mut u) = ([_mm256_setzero_pd(); 3], [_mm256_setzero_pd(); 3]);
        for c in 0..3 {
            (m[c], u[c]) = link_lanes(l, sc, &mut p[c], &mut x[c], &mut y[c], &mut z[c]);
        }
        (m, u)
    }

    /// `Robot::chain_with` on `x, y, z` lanes (lane 3 carries zeros along).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn chain(r: &Robot, q: &[f64; 6]) -> Chain {
        let l = &r.kin().links;
        let (sn, cs) = sin_cos5_avx2(&std::array::from_fn(|i| q[i] + l[i].offset));
        let b = r.base_rot();
        let (mut x, mut y, mut z) =
            (ld(&b.column(0).into_owned()), ld(&b.column(1).into_owned()), ld(&b.column(2).into_owned()));
        let mut p = ld(&r.base().translation.vector);
        let (pts, zs, x5, u) = six_links!(step, l, |i: usize| (sn[i], cs[i]), p, x, y, z);
        let (x6, y6) = if r.has_tool_geometry() {
            let (s, c) = fast_sin_cos(q[5] + l[5].offset);
            let (s, c) = (_mm256_set1_pd(s), _mm256_set1_pd(c));
            (st(add(mul(x5, c), mul(u, s))), st(sub(mul(u, c), mul(x5, s))))
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        // Stored in this function's body (a closure would not carry its target feature).
        let mut chain = Chain { pts: [Vector3::zeros(); 8], z: [Vector3::zeros(); 6], x6, y6 };
        for (o, v) in chain.pts.iter_mut().zip(pts) {
            *o = st(v);
        }
        for (o, v) in chain.z.iter_mut().zip(zs) {
            *o = st(v);
        }
        chain
    }

    /// `super::link_step` on `x, y, z` lanes (the angle's sine and cosine broadcast).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn step(
        l: &LinkConst,
        sc: Option<(f64, f64)>,
        p: &mut __m256d,
        x: &mut __m256d,
        y: &mut __m256d,
        z: &mut __m256d,
    ) -> (__m256d, __m256d) {
        // A match, not `Option::map`: a closure would not carry this function's target feature.
        #[allow(clippy::manual_map)]
        let sc = match sc {
            Some((s, c)) => Some((k(s), k(c))),
            None => None,
        };
        link_lanes(l, sc, p, x, y, z)
    }

    /// `super::link_step`'s formula lane by lane, whatever the lanes hold (the coordinates of one
    /// configuration, or one coordinate of four), with the angle's `(sin, cos)` per lane.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn link_lanes(
        l: &LinkConst,
        sc: Option<(__m256d, __m256d)>,
        p: &mut __m256d,
        x: &mut __m256d,
        y: &mut __m256d,
        z: &mut __m256d,
    ) -> (__m256d, __m256d) {
        let m = add(*p, mul(*x, k(l.a)));
        let (ca, sa) = (k(l.ca), k(l.sa));
        let u = add(mul(*y, ca), mul(*z, sa));
        let z_next = sub(mul(*z, ca), mul(*y, sa));
        *p = add(m, mul(z_next, k(l.d)));
        if let Some((s, c)) = sc {
            let x_next = add(mul(*x, c), mul(u, s));
            *y = sub(mul(u, c), mul(*x, s));
            *x = x_next;
        }
        *z = z_next;
        (m, u)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn ld(v: &Vector3<f64>) -> __m256d {
        _mm256_set_pd(0.0, v.z, v.y, v.x)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn st(v: __m256d) -> Vector3<f64> {
        let mut o = [0.0; 4];
        _mm256_storeu_pd(o.as_mut_ptr(), v);
        Vector3::new(o[0], o[1], o[2])
    }

    /// `fast_sin_cos` of `x[0..4]` in vector lanes and of `x[4]` in scalar code.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    // The fdlibm constants are kept digit for digit as published (as in `fast_sin_cos`).
    #[allow(clippy::excessive_precision)]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sin_cos5_avx2(x: &[f64; 5]) -> ([f64; 5], [f64; 5]) {
        let (s4, c4) = sin_cos4(&[x[0], x[1], x[2], x[3]]);
        let (s, c) = super::fast_sin_cos(x[4]);
        ([s4[0], s4[1], s4[2], s4[3], s], [c4[0], c4[1], c4[2], c4[3], c])
    }

    /// `fast_sin_cos` of four angles.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[allow(clippy::excessive_precision)]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sin_cos4(x: &[f64; 4]) -> ([f64; 4], [f64; 4]) {
        let (s, c) = sin_cos4_v(_mm256_loadu_pd(x.as_ptr()));
        let (mut so, mut co) = ([0.0; 4], [0.0; 4]);
        _mm256_storeu_pd(so.as_mut_ptr(), s);
        _mm256_storeu_pd(co.as_mut_ptr(), c);
        (so, co)
    }

    /// [`sin_cos4`] in registers.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[allow(clippy::excessive_precision)]
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn sin_cos4_v(vx: __m256d) -> (__m256d, __m256d) {
        // NaN or |x| >= 2^20 in any lane: the scalar function (which defers to the standard library).
        if !in_kernel_range(vx) {
            return sin_cos4_scalar(vx);
        }
        sin_cos4_kernel(vx)
    }

    /// [`sin_cos4_v`] lane by lane, for the lanes its kernel does not cover. Out of line, so the
    /// kernel inlines into the chain.
    #[cold]
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    unsafe fn sin_cos4_scalar(vx: __m256d) -> (__m256d, __m256d) {
        let mut x = [0.0; 4];
        _mm256_storeu_pd(x.as_mut_ptr(), vx);
        let (mut s, mut c) = ([0.0; 4], [0.0; 4]);
        for i in 0..4 {
            (s[i], c[i]) = super::fast_sin_cos(x[i]);
        }
        (_mm256_loadu_pd(s.as_ptr()), _mm256_loadu_pd(c.as_ptr()))
    }

    /// All four lanes of `x` finite and below 2^20 in magnitude: the range of [`sin_cos4_kernel`].
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn in_kernel_range(vx: __m256d) -> bool {
        let ax = _mm256_andnot_pd(_mm256_set1_pd(-0.0), vx);
        _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(ax, _mm256_set1_pd(1_048_576.0))) == 0b1111
    }

    /// The lanes of [`super::fast_sin_cos`]'s kernel, for `x` in [`in_kernel_range`]: no branch, so
    /// several of them inline side by side.
    #[allow(clippy::excessive_precision)]
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn sin_cos4_kernel(vx: __m256d) -> (__m256d, __m256d) {
        use super::fdlibm::*;
        // y = x * 2/π + 1.5 * 2^52: its low mantissa bits hold n (two's complement), so the quadrant
        // is `bits & 3` with no float-to-int conversion.
        let y = add(mul(vx, k(INV_PIO2)), k(SHIFT));
        let n = sub(y, k(SHIFT));
        let r = sub(sub(vx, mul(n, k(PIO2_HI))), mul(n, k(PIO2_LO)));
        let z = mul(r, r);
        let w = mul(z, z);
        // sr = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6)
        let sr = add(add(k(S2), mul(z, add(k(S3), mul(z, k(S4))))), mul(mul(z, w), add(k(S5), mul(z, k(S6)))));
        // sin_r = r + z * r * (S1 + z * sr)
        let sin_r = add(r, mul(mul(z, r), add(k(S1), mul(z, sr))));
        // cr = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6))
        let cr = add(
            mul(z, add(k(C1), mul(z, add(k(C2), mul(z, k(C3)))))),
            mul(mul(w, w), add(k(C4), mul(z, add(k(C5), mul(z, k(C6)))))),
        );
        let hz = mul(k(0.5), z);
        let one_minus = sub(k(1.0), hz);
        let cos_r = add(one_minus, add(sub(sub(k(1.0), one_minus), hz), mul(z, cr)));
        let quadrant = _mm256_and_si256(_mm256_castpd_si256(y), _mm256_set1_epi64x(3));
        let odd = bit_set(quadrant, 1);
        let s = _mm256_blendv_pd(sin_r, cos_r, odd);
        let c = _mm256_blendv_pd(cos_r, sin_r, odd);
        let sign = k(-0.0);
        let s = _mm256_xor_pd(s, _mm256_and_pd(bit_set(quadrant, 2), sign));
        // (quadrant + 1) & 2: quadrants 1 and 2 negate the cosine.
        let q1 = _mm256_add_epi64(quadrant, _mm256_set1_epi64x(1));
        let neg_c = bit_set(q1, 2);
        let c = _mm256_xor_pd(c, _mm256_and_pd(neg_c, sign));
        (s, c)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn k(v: f64) -> __m256d {
        _mm256_set1_pd(v)
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add(a: __m256d, b: __m256d) -> __m256d {
        _mm256_add_pd(a, b)
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn sub(a: __m256d, b: __m256d) -> __m256d {
        _mm256_sub_pd(a, b)
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn mul(a: __m256d, b: __m256d) -> __m256d {
        _mm256_mul_pd(a, b)
    }
    /// All-ones lanes where `v & m == m`.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn bit_set(v: __m256i, m: i64) -> __m256d {
        let b = _mm256_set1_epi64x(m);
        _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(v, b), b))
    }
}

/// One link of the chain: from frame i's axes `x, y, z` and origin `p`, the point `M_i`, and frame
/// i+1's origin and axes (`y` and `z` updated in place, `x` too; `sc` is `(sin, cos)` of `θ_{i+1}'`).
/// Returns `(M_i, O_{i+1}, u)` with `u` the intermediate `y cos α + z sin α` (for the flange's x6, y6).
#[inline(always)]
fn link_step(
    l: &LinkConst,
    sc: Option<(f64, f64)>,
    p: &mut Vector3<f64>,
    x: &mut Vector3<f64>,
    y: &mut Vector3<f64>,
    z: &mut Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    // T(i -> i+1) = RotX(alpha) TransX(a) RotZ(theta) TransZ(d): first along x_i by a (this point is
    // M_i), then rotate, then along z_{i+1} by d.
    let m = *p + *x * l.a;
    let (ca, sa) = (l.ca, l.sa);
    let u = *y * ca + *z * sa;
    let z_next = *z * ca - *y * sa;
    *p = m + z_next * l.d;
    if let Some((s, c)) = sc {
        let x_next = *x * c + u * s;
        *y = u * c - *x * s;
        *x = x_next;
    }
    *z = z_next;
    (m, u)
}

impl Robot {
    /// `O1..O6, M2, M3` and `z1..z6` at `q`: the modified-DH chain of SPEC §2 with rotation matrices,
    /// only as far as a configuration check needs it (`O6` and `z6` do not depend on `q6`, so five
    /// [`fast_sin_cos`], four of them in one AVX2 register when the CPU has it). Equal to
    /// [`Robot::frames`] to rounding (about 1e-15 m).
    #[inline(always)]
    pub(crate) fn chain(&self, q: &[f64; 6]) -> Chain {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { self.chain_avx2(q) };
        }
        self.chain_with(q)
    }

    /// [`Robot::chain`] with AVX2: the sines four to a register, and each vector of the chain as the
    /// `x, y, z` lanes of one register (the same products and sums per coordinate, so the same bits).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn chain_avx2(&self, q: &[f64; 6]) -> Chain {
        simd::chain(self, q)
    }

    /// The chain without AVX2 (and the reference of the vector path). The six links are written
    /// out, not looped over: with constant indices every vector stays in registers (the loop built
    /// the arrays on the stack and copied them into the result, a 340-byte memcpy per call).
    #[inline(always)]
    pub(crate) fn chain_with(&self, q: &[f64; 6]) -> Chain {
        let l = &self.kin().links;
        // The five angles first, independent of each other, so their evaluation overlaps.
        let (sn, cs) = sin_cos5_scalar(&std::array::from_fn(|i| q[i] + l[i].offset));
        // Columns x, y, z of the rotation of frame i and its origin, from frame 0 = the base (for the
        // identity base these are exactly the unit vectors and zero, so the paper scenes are unchanged).
        let b = self.base_rot();
        let (mut x, mut y, mut z) = (b.column(0).into_owned(), b.column(1).into_owned(), b.column(2).into_owned());
        let mut p = self.base().translation.vector;
        let (pts, zs, x5, u) = six_links!(link_step, l, |i: usize| (sn[i], cs[i]), p, x, y, z);
        let (x6, y6) = if self.has_tool_geometry() {
            let (s, c) = fast_sin_cos(q[5] + l[5].offset);
            (x5 * c + u * s, u * c - x5 * s)
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        Chain { pts, z: zs, x6, y6 }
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

#[cfg(test)]
mod simd_tests {
    use super::*;
    use proptest::prelude::*;

    fn bits5(v: ([f64; 5], [f64; 5])) -> ([u64; 5], [u64; 5]) {
        (v.0.map(f64::to_bits), v.1.map(f64::to_bits))
    }

    /// Quadrant seams, signed zeros, the range edge and values the vector path hands to the scalar.
    const EDGES: [f64; 12] = [
        0.0,
        -0.0,
        std::f64::consts::FRAC_PI_4,
        -std::f64::consts::FRAC_PI_4,
        std::f64::consts::PI,
        -3.0 * std::f64::consts::FRAC_PI_2,
        1_048_575.9,
        1_048_576.0,
        -2e7,
        f64::NAN,
        f64::INFINITY,
        1e-300,
    ];

    #[test]
    fn sin_cos5_edges_match_scalar() {
        for (i, &a) in EDGES.iter().enumerate() {
            for &b in &EDGES[i..] {
                let x = [a, b, -a, b * 0.5, a + 1.0];
                assert_eq!(bits5(vector(&x)), bits5(sin_cos5_scalar(&x)), "{x:?}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]
        #[test]
        fn sin_cos5_vector_path_is_the_scalar_bit_for_bit(x in proptest::array::uniform5(-30.0f64..30.0)) {
            prop_assert_eq!(bits5(vector(&x)), bits5(sin_cos5_scalar(&x)));
        }

        #[test]
        fn chain_is_the_looped_chain_bit_for_bit(
            q in proptest::array::uniform6(-7.0f64..7.0),
            name in proptest::sample::select(vec!["paper-6dof", "ur5", "puma560", "kr6-r900-sixx"]),
            tool in proptest::bool::ANY,
            base in proptest::array::uniform3(-1.0f64..1.0),
        ) {
            let mut robot = Robot::preset(name).expect("preset");
            if tool {
                let t = Isometry3::new(Vector3::new(0.01, 0.02, 0.2), Vector3::new(0.1, 0.2, 0.3));
                robot = robot.with_tool(t).unwrap().with_tool_geometry(0.05, Vec::new()).unwrap();
                robot = robot.with_base(Isometry3::new(Vector3::from(base), Vector3::from(base) * 0.7)).unwrap();
            }
            let (got, want) = (robot.chain(&q), chain_reference(&robot, &q));
            prop_assert_eq!(chain_bits(&got), chain_bits(&want));
            prop_assert_eq!(chain_bits(&robot.chain_with(&q)), chain_bits(&want));
        }

        /// Each lane of the four-configuration chain is the one-configuration chain bit for bit
        /// (tool and base included, and an angle beyond the vector sines' range in some lanes).
        #[test]
        fn chain4_lanes_are_the_chain_bit_for_bit(
            qs in proptest::array::uniform4(proptest::array::uniform6(-7.0f64..7.0)),
            name in proptest::sample::select(vec!["paper-6dof", "ur5", "puma560", "kr6-r900-sixx"]),
            tool in proptest::bool::ANY,
            odd in proptest::option::weighted(0.1, (0usize..4, 0usize..6, proptest::sample::select(vec![f64::NAN, 3e7, -0.0]))),
        ) {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut qs = qs;
                if let Some((i, j, v)) = odd {
                    qs[i][j] = v;
                }
                let mut robot = Robot::preset(name).expect("preset");
                if tool {
                    let t = Isometry3::new(Vector3::new(0.01, 0.02, 0.2), Vector3::new(0.1, 0.2, 0.3));
                    robot = robot.with_tool(t).unwrap().with_tool_geometry(0.05, Vec::new()).unwrap();
                    robot = robot.with_base(Isometry3::new(Vector3::new(0.3, -0.2, 0.5), Vector3::new(0.2, 0.1, 0.4))).unwrap();
                }
                // SAFETY: checked just above.
                let four = unsafe { simd::chain4(&robot, &qs) };
                for (i, q) in qs.iter().enumerate() {
                    // SAFETY: as above.
                    let lane = unsafe { four.lane(i) };
                    prop_assert_eq!(chain_bits(&lane), chain_bits(&chain_reference(&robot, q)), "lane {}", i);
                }
            }
        }
    }

    /// The vector path where the CPU has AVX2, else the scalar one (nothing to compare then).
    fn vector(x: &[f64; 5]) -> ([f64; 5], [f64; 5]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: checked just above.
            return unsafe { simd::sin_cos5_avx2(x) };
        }
        sin_cos5_scalar(x)
    }

    fn chain_bits(c: &Chain) -> Vec<u64> {
        c.pts.iter().chain(&c.z).chain([&c.x6, &c.y6]).flat_map(|v| v.iter().map(|e| e.to_bits())).collect()
    }

    /// `Robot::chain` as it was before the vector sines and the unrolled links: the reference.
    fn chain_reference(r: &Robot, q: &[f64; 6]) -> Chain {
        let links = &r.kin().links;
        let mut sc = [(0.0, 1.0); 5];
        for (i, v) in sc.iter_mut().enumerate() {
            *v = fast_sin_cos(q[i] + links[i].offset);
        }
        let mut pts = [Vector3::zeros(); 8];
        let mut zs = [Vector3::zeros(); 6];
        let b = r.base_rot();
        let (mut x, mut y, mut z) = (b.column(0).into_owned(), b.column(1).into_owned(), b.column(2).into_owned());
        let mut p = r.base().translation.vector;
        for i in 0..6 {
            let l = &links[i];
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
            } else if r.has_tool_geometry() {
                let (s, c) = fast_sin_cos(q[5] + l.offset);
                let x6 = x * c + u * s;
                let y6 = u * c - x * s;
                return Chain { pts, z: zs, x6, y6 };
            }
        }
        Chain { pts, z: zs, x6: Vector3::zeros(), y6: Vector3::zeros() }
    }
}
