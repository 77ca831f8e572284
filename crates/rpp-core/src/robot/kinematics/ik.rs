//! Analytic inverse kinematics, all solutions (up to 8), for the two Pieper families (paper §3.3.3,
//! "the manipulator's kinematic inverse solutions must adhere to Pieper criteria").
//!
//! # The closed form
//!
//! Both families share the first step. Let `n = z2` (world) be the direction of joint 2's axis and
//! `P` the *wrist point* `O6 - d6 z6` (requires `a[5] = 0`, so `P` lies on axis 5). Axes 2 and 3
//! are parallel in both families, so every point fixed to frame 3 (spherical wrist: `P = O4`) or
//! frame 4 (parallel axes: `P = O5`) keeps a constant component along `n`:
//! `n · (P - O1) = K`, a constant of the DH table. `n` depends on θ1 only, so this is one equation
//! `r sin(θ1' - ψ) = c` with two roots, the **shoulder** branches. The rest is planar:
//!
//! * `ParallelAxes234` (UR family, the paper arm): the angle between `z4 = ±n` and `z6` fixes θ5
//!   (two roots: **wrist** branches), the direction of `n` seen from frame 6 fixes θ6, and then the
//!   three parallel joints 2, 3, 4 form a planar 3R chain (two **elbow** roots for θ3, then θ2 and
//!   θ4 = φ - θ2 - θ3 from the summed rotation φ).
//! * `SphericalWrist` (PUMA, KUKA, ABB): the wrist centre `O4` is positioned by the planar 2R chain
//!   of joints 2 and 3 (**elbow**), then `R36` is decomposed like a twisted Euler triple (θ5 from one
//!   entry, **wrist** ±, then θ4 and θ6).
//!
//! Every angle is carried as a `(cos, sin)` pair and turned into radians once, with `atan2`.
//!
//! # Branch order
//!
//! `branch = 4 * shoulder + 2 * wrist + elbow`, solutions listed by ascending `branch`:
//! `shoulder = 0` takes `cos(θ1' - ψ) >= 0`; `wrist = 0` takes `sin θ5' >= 0` (θ5' = θ5 + offset5);
//! `elbow = 0` takes the `+` root of the planar cosine law. A missing branch (out of reach) is
//! skipped; at a singular pose two branches can coincide and both are listed.
//!
//! # Singular flag
//!
//! `det J` of these arms factors into a shoulder, an elbow and a wrist term (each vanishes exactly
//! where two branches of that kind merge). `singular` is set when one of them, made dimensionless,
//! is below [`SINGULAR_TOL`]: `|cos(θ1' - ψ)| * r / L` (L = sum of |a| and |d| of the table),
//! `|sin|` of the elbow root, `|sin θ5'|` (exactly: the length of the projection of `z4` on the
//! x-y plane of frame 6). The planner's own test is `|det J| > ε` ([`Robot::jacobian_det`]).
//!
//! # Free angles
//!
//! When the closed form leaves an angle free (wrist aligned: θ4 and θ6 (spherical) or θ6 and the
//! sum θ2+θ3+θ4 (parallel) are coupled; wrist point on the joint-1 axis: θ1 free), θ6 = 0
//! (respectively θ1 = 0 and θ1 = π for the two shoulder branches) and the coupled angles take the
//! rest, so the pose is still reproduced.

use crate::error::{Result, RppError};
use crate::pose::wrap_angle;
use crate::robot::kinematics::fk::LinkConst;
use crate::robot::{DhJoint, Robot};
use crate::rounding::{ceil_to_i64, floor_to_i64, round_to_i64};
use nalgebra::{Isometry3, Matrix3, Vector3};
use std::f64::consts::PI;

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

/// Threshold of the dimensionless singularity factors behind [`IkSolution::singular`].
pub const SINGULAR_TOL: f64 = 1e-6;

/// A twist counts as `0 mod π` (parallel axes) below this `|sin alpha|`; lengths count as zero below
/// this many metres. Tight on purpose: a table that is only nearly of a family is rejected, because
/// the closed form would then reproduce poses only approximately.
const STRUCT_TOL: f64 = 1e-10;
/// A twist that must not be `0 mod π` needs `|sin alpha|` above this (else the closed form divides by
/// nearly zero).
const NONDEGENERATE_TOL: f64 = 1e-6;
/// Relative slack when a cosine (or sine) computed from a pose slightly exceeds 1 by rounding.
const CLAMP_TOL: f64 = 1e-10;
/// A vector shorter than this (dimensionless) has no usable direction: the angle it fixes is free.
const FREE_TOL: f64 = 1e-12;

fn parallel(alpha: f64) -> bool {
    alpha.sin().abs() < STRUCT_TOL
}

/// Detects the family from the DH table, or says why neither applies.
///
/// * `ParallelAxes234`: `alpha` of joints 3 and 4 are `0 mod π` (axes 2, 3, 4 parallel), and for the
///   closed form also `a[5] = 0` (axes 5 and 6 intersect), `alpha` of joints 2, 5, 6 not `0 mod π` and
///   `a` of joints 3 and 4 non-zero (else axes coincide and the arm has fewer than 6 DOF).
/// * `SphericalWrist`: `a` of joints 5 and 6 and `d5` are zero (axes 4, 5, 6 meet in one point), and
///   for the closed form axes 2 and 3 are parallel (`alpha` of joint 3 `0 mod π`); the general Pieper
///   case (quartic in θ3) is not implemented and is reported as such.
pub fn detect_family(joints: &[DhJoint; 6]) -> Result<IkFamily> {
    let j = joints;
    let deg = |x: f64| x.to_degrees();
    let scale: f64 = j.iter().map(|r| r.a.abs() + r.d.abs()).sum::<f64>().max(1.0);
    let par234 = parallel(j[2].alpha) && parallel(j[3].alpha);
    let spherical = j[4].a.abs() < STRUCT_TOL && j[5].a.abs() < STRUCT_TOL && j[4].d.abs() < STRUCT_TOL;
    let unsupported = |msg: String| Err(RppError::UnsupportedRobot(msg));
    let check_twist = |i: usize, why: &str| -> Result<()> {
        if j[i].alpha.sin().abs() < NONDEGENERATE_TOL {
            return Err(RppError::UnsupportedRobot(format!(
                "joint {} has alpha = {:.6}° (0 mod 180°): {why}, the arm has fewer than 6 degrees of freedom",
                i + 1,
                deg(j[i].alpha)
            )));
        }
        Ok(())
    };
    if par234 {
        check_twist(1, "axes 1 and 2 are parallel besides 2, 3, 4")?;
        check_twist(4, "axes 4 and 5 are parallel besides 2, 3, 4")?;
        check_twist(5, "axes 5 and 6 are parallel")?;
        if j[5].a.abs() >= STRUCT_TOL {
            return unsupported(format!(
                "axes 2, 3, 4 are parallel but a[5] (a of joint 6) = {} m != 0: axes 5 and 6 do not intersect, \
                 which the closed form needs",
                j[5].a
            ));
        }
        if j[2].a.abs() < STRUCT_TOL * scale || j[3].a.abs() < STRUCT_TOL * scale {
            return unsupported(format!(
                "axes 2, 3, 4 are parallel but a of joint 3 ({}) or of joint 4 ({}) is zero: two axes coincide",
                j[2].a, j[3].a
            ));
        }
        return Ok(IkFamily::ParallelAxes234);
    }
    if spherical {
        check_twist(4, "axes 4 and 5 coincide")?;
        check_twist(5, "axes 5 and 6 coincide")?;
        if !parallel(j[2].alpha) {
            return unsupported(format!(
                "spherical wrist found, but axes 2 and 3 are not parallel (alpha of joint 3 = {:.6}°): the general \
                 Pieper case needs a quartic, which is not implemented",
                deg(j[2].alpha)
            ));
        }
        check_twist(1, "axes 1, 2, 3 are parallel")?;
        let s3 = j[2].alpha.cos().signum();
        let b = (j[3].a.powi(2) + (s3 * j[3].alpha.sin() * j[3].d).powi(2)).sqrt();
        if j[2].a.abs() < STRUCT_TOL * scale || b < STRUCT_TOL * scale {
            return unsupported(format!(
                "spherical wrist with parallel axes 2, 3, but a of joint 3 ({}) is zero or the wrist centre lies on \
                 axis 3: two axes coincide",
                j[2].a
            ));
        }
        return Ok(IkFamily::SphericalWrist);
    }
    unsupported(format!(
        "neither Pieper family: axes 2, 3, 4 are not parallel (alpha of joints 3, 4 = {:.6}°, {:.6}°, need 0 or \
         180°) and the wrist is not spherical (a of joints 5, 6 = {} m, {} m and d5 = {} m, need all 0)",
        deg(j[2].alpha),
        deg(j[3].alpha),
        j[4].a,
        j[5].a,
        j[4].d
    ))
}

/// Constants of the closed form, derived once from the DH table (see the module docs).
#[derive(Clone, Copy, Debug)]
pub(crate) struct IkGeom {
    family: IkFamily,
    /// Inverse of `RotX(alpha1) TransX(a1) TransZ(d1)`: poses are first expressed in the frame that
    /// joint 1 rotates about its own z.
    pre_inv: Isometry3<f64>,
    pre_is_identity: bool,
    /// Twists of joints 5 and 6 are both ±90° (the usual wrist), which pairs the two wrist branches.
    right_twists: bool,
    /// `n · (P - O1)` (the module docs' `K`).
    k: f64,
    /// `cos alpha` of joint 3 and 4 rounded to ±1 (parallel family), and their product.
    s3: f64,
    s34: f64,
    /// Planar chain: first link length `a` of joint 3, second link the vector `b` (O4 seen from joint 3).
    a3: f64,
    b: (f64, f64),
    b_norm: f64,
    /// `arg b`.
    gamma: f64,
    /// Sum of |a| and |d|: the length scale of the arm.
    scale: f64,
    /// `(cos, sin)` of the offset of joints 1 and 6 (the value a free angle takes is joint value 0).
    o1: (f64, f64),
    o6: (f64, f64),
}

impl IkGeom {
    pub(crate) fn new(j: &[DhJoint; 6], l: &[LinkConst; 6], family: IkFamily) -> Self {
        let pre = Isometry3::rotation(Vector3::x() * j[0].alpha) * Isometry3::translation(j[0].a, 0.0, j[0].d);
        let s3 = if l[2].ca >= 0.0 { 1.0 } else { -1.0 };
        let s4 = if l[3].ca >= 0.0 { 1.0 } else { -1.0 };
        // n·(O4 - O1) = d2 + s3 (d3 + cos(alpha4) d4) in both families; the parallel family uses
        // P = O5 = O4 + a5 x4 + d5 z5, whose extra component along n = s3 s4 z4 is s3 s4 cos(alpha5) d5.
        let mut k = l[1].d + s3 * (l[2].d + l[3].ca * l[3].d);
        let b = match family {
            IkFamily::ParallelAxes234 => {
                k += s3 * s4 * l[4].ca * l[4].d;
                (l[3].a, 0.0)
            }
            IkFamily::SphericalWrist => (l[3].a, -s3 * l[3].sa * l[3].d),
        };
        let scale = j.iter().map(|r| r.a.abs() + r.d.abs()).sum::<f64>().max(f64::MIN_POSITIVE);
        IkGeom {
            family,
            pre_inv: pre.inverse(),
            pre_is_identity: pre == Isometry3::identity(),
            right_twists: l[4].ca.abs() < STRUCT_TOL && l[5].ca.abs() < STRUCT_TOL,
            k,
            s3,
            s34: s3 * s4,
            a3: l[2].a,
            b,
            b_norm: norm2(b.0, b.1),
            gamma: b.1.atan2(b.0),
            scale,
            o1: (j[0].offset.cos(), j[0].offset.sin()),
            o6: (j[5].offset.cos(), j[5].offset.sin()),
        }
    }
}

/// `RotX(alpha) RotZ(theta')` from cached `alpha` trigonometry and `(cos, sin)` of `theta'`.
#[inline(always)]
fn link_rot(l: &LinkConst, c: f64, s: f64) -> Matrix3<f64> {
    Matrix3::new(c, -s, 0.0, l.ca * s, l.ca * c, -l.sa, l.sa * s, l.sa * c, l.ca)
}

/// `RotZ(theta)` from `(cos, sin)`.
#[inline(always)]
fn rot_z(cs: (f64, f64)) -> Matrix3<f64> {
    Matrix3::new(cs.0, -cs.1, 0.0, cs.1, cs.0, 0.0, 0.0, 0.0, 1.0)
}

/// Translation of the link transform: `(a, -sin(alpha) d, cos(alpha) d)`.
#[inline(always)]
fn link_trans(l: &LinkConst) -> Vector3<f64> {
    Vector3::new(l.a, -l.sa * l.d, l.ca * l.d)
}

/// Unit `(cos, sin)` of the angle `arg(u) - arg(v)` of two planar vectors.
#[inline(always)]
fn angle_diff(u: (f64, f64), v: (f64, f64)) -> (f64, f64) {
    let c = u.0 * v.0 + u.1 * v.1;
    let s = u.1 * v.0 - u.0 * v.1;
    let h = norm2(c, s);
    if h > 0.0 {
        (c / h, s / h)
    } else {
        (1.0, 0.0)
    }
}

/// Joint value from `(cos, sin)` of `theta'`, removing the offset and wrapping to (-π, π].
#[inline(always)]
fn joint(cs: (f64, f64), offset: f64) -> f64 {
    wrap(cs.1.atan2(cs.0) - offset)
}

/// A joint angle in (-π, π]: a value already there (the common case here) as it is, any other
/// by [`wrap_angle`]. Not `wrap_angle` itself: its `a + 2π − 2π` moves most negative values in
/// range by an ulp, and the closed form's angles are defined by this function's bits.
#[inline(always)]
fn wrap(x: f64) -> f64 {
    if x > -PI && x <= PI {
        x
    } else {
        wrap_angle(x)
    }
}

/// `sqrt(x² + y²)`; libm's overflow-safe `hypot` is several times slower and the values here are
/// lengths of a few metres or unit vectors.
#[inline(always)]
fn norm2(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// θ5 from the cosine `c5` (twist form `cos(a5) cos(a6) - sin(a5) sin(a6) cos θ5'`) and the length
/// `xy` of the projection that equals `|sin θ5'|` exactly when both twists are ±90°.
#[inline(always)]
fn wrist_cos_sin(l5: &LinkConst, l6: &LinkConst, zz: f64, xy: f64) -> Option<(f64, f64)> {
    let c = (l5.ca * l6.ca - zz) / (l5.sa * l6.sa);
    if c.abs() > 1.0 + CLAMP_TOL {
        return None;
    }
    let c = c.clamp(-1.0, 1.0);
    // With ±90° twists `xy` is |sin θ5'| to full precision (no 1 - c² cancellation near θ5' = 0).
    let s = if l5.ca.abs() < STRUCT_TOL && l6.ca.abs() < STRUCT_TOL { xy } else { (1.0 - c * c).max(0.0).sqrt() };
    Some((c, s))
}

impl IkGeom {
    /// Shoulder roots: `(cos θ1', sin θ1', singular)` for `n · P = K`, `n = RotZ(θ1') (0, -sa2, ca2)`.
    #[inline(always)]
    fn shoulder(&self, l2: &LinkConst, p: &Vector3<f64>) -> [Option<(f64, f64, bool)>; 2] {
        let c = (self.k - l2.ca * p.z) / l2.sa;
        let r2 = p.x * p.x + p.y * p.y;
        let r = r2.sqrt();
        if r < FREE_TOL * self.scale {
            // Wrist point on the joint-1 axis: any θ1 satisfies the equation iff c = 0.
            if c.abs() > CLAMP_TOL * self.scale {
                return [None, None];
            }
            let (c1, s1) = self.o1;
            return [Some((c1, s1, true)), Some((-c1, -s1, true))];
        }
        if c.abs() > r * (1.0 + CLAMP_TOL) {
            return [None, None];
        }
        // r sin(θ1' - ψ) = c, r cos(θ1' - ψ) = ±h.
        let h = ((r - c.abs()) * (r + c.abs())).max(0.0).sqrt();
        let sing = h < SINGULAR_TOL * self.scale;
        let root = |hh: f64| {
            let (cc, ss) = (p.x * hh - p.y * c, p.y * hh + p.x * c);
            let n = norm2(cc, ss);
            Some((cc / n, ss / n, sing))
        };
        [root(h), root(-h)]
    }

    /// Planar 2R roots: `x = a3 e(θ2') + R(θ2' + β) b`, `b = |b| e(γ)`.
    #[inline(always)]
    fn planar(&self, px: f64, py: f64) -> [Option<Planar>; 2] {
        let bn = self.b_norm;
        // |p|² = a3² + |b|² + 2 a3 |b| cos δ with δ = β + γ: |b| (cos δ, sin δ) = (kk, ±h).
        let kk = (px * px + py * py - self.a3 * self.a3 - bn * bn) / (2.0 * self.a3);
        if kk.abs() > bn * (1.0 + CLAMP_TOL) {
            return [None, None];
        }
        let h = ((bn - kk.abs()) * (bn + kk.abs())).max(0.0).sqrt();
        let sing = h < SINGULAR_TOL * bn;
        // The second link then is (kk, ±h) in the frame of the first, so the whole chain points at
        // (a3 + kk, ±h): θ2' = arg p ∓ arg(a3 + kk, h). Three atan2 serve both roots.
        let arg_p = py.atan2(px);
        let delta = h.atan2(kk);
        let eps = h.atan2(self.a3 + kk);
        let root = |sign: f64| {
            let hh = sign * h;
            Some(Planar {
                th2: arg_p - sign * eps,
                beta: sign * delta - self.gamma,
                cs2: angle_diff((px, py), (self.a3 + kk, hh)),
                csb: angle_diff((kk, hh), self.b),
                sing,
            })
        };
        [root(1.0), root(-1.0)]
    }
}

/// One root of the planar 2R chain: θ2' and β = s3 θ3' in radians and as `(cos, sin)`.
#[derive(Clone, Copy)]
struct Planar {
    th2: f64,
    beta: f64,
    cs2: (f64, f64),
    csb: (f64, f64),
    sing: bool,
}

impl IkGeom {
    /// Whether the planar 2R chain reaches `(px, py)`.
    #[inline(always)]
    fn planar_reachable(&self, px: f64, py: f64) -> bool {
        let kk = (px * px + py * py - self.a3 * self.a3 - self.b_norm * self.b_norm) / (2.0 * self.a3);
        kk.abs() <= self.b_norm * (1.0 + CLAMP_TOL)
    }

    /// `(cos θ6', sin θ6')` for the aligned wrist of the parallel family when θ6 = 0 is out of reach:
    /// O4 = C + A cos θ6' + B sin θ6' (a circle, since O4 is affine in the rotation R46ᵀ); pick the
    /// point whose distance from the planar origin is the middle of the reach annulus, clamped.
    #[cold]
    fn free_theta6(&self, planar_at: &dyn Fn((f64, f64)) -> (f64, f64, Matrix3<f64>)) -> (f64, f64) {
        let (x0, y0, _) = planar_at((1.0, 0.0));
        let (x1, y1, _) = planar_at((0.0, 1.0));
        let (x2, y2, _) = planar_at((-1.0, 0.0));
        let (cx, cy) = (0.5 * (x0 + x2), 0.5 * (y0 + y2));
        let (ax, ay, bx, by) = (x0 - cx, y0 - cy, x1 - cx, y1 - cy);
        let rho2 = ax * ax + ay * ay;
        let cn = norm2(cx, cy);
        if rho2 < (FREE_TOL * self.scale).powi(2) || cn < FREE_TOL * self.scale {
            return self.o6; // θ6 does not move O4 (or every point of the circle is alike)
        }
        let rho = rho2.sqrt();
        let target = 0.5 * ((self.a3.abs() - self.b_norm).abs() + self.a3.abs() + self.b_norm);
        let ct = ((target * target - cn * cn - rho2) / (2.0 * cn * rho)).clamp(-1.0, 1.0);
        let st = (1.0 - ct * ct).sqrt();
        let (ux, uy) = (cx / cn, cy / cn);
        // Offset from the centre: rho (cos t u + sin t u⊥).
        let (dx, dy) = (rho * (ct * ux - st * uy), rho * (ct * uy + st * ux));
        angle_diff(((dx * ax + dy * ay) / rho2, (dx * bx + dy * by) / rho2), (1.0, 0.0))
    }
}

/// How far an IK solution's FK may be from its pose in `Robot::ik`: metres per metre of distance
/// from the base (plus one), and radians. The closed form reaches ~1e-12; 1e-6 only catches
/// answers that are wrong, not rounded.
pub const IK_CHECK_TOL: f64 = 1e-6;

impl Robot {
    /// Every closed-form solution of `pose` (TCP pose in the world: base and tool included), each joint wrapped to
    /// (-π, π], joint limits NOT applied, in a stable branch order. Out of reach: empty, never NaN.
    ///
    /// Branch order, singular flag and free angles: see the [module docs](self).
    pub fn ik_raw(&self, pose: &Isometry3<f64>) -> IkSolutions {
        let g = &self.kin().ik;
        let mut out = IkSolutions::empty();
        let Some(prep) = self.prepare(pose) else { return out };
        let mut slots: [Option<IkSolution>; 8] = [None; 8];
        for sh in self.shoulder_roots(&prep).into_iter().flatten() {
            match g.family {
                IkFamily::ParallelAxes234 => {
                    let Some(wrists) = self.wrists(&prep, &sh) else { continue };
                    for w in &wrists {
                        for sol in self.elbows(&prep, &sh, w).into_iter().flatten() {
                            slots[sol.branch as usize] = Some(sol);
                        }
                    }
                }
                IkFamily::SphericalWrist => self.spherical_solutions(&prep, &sh, &mut slots),
            }
        }
        for s in slots.into_iter().flatten() {
            out.push(s);
        }
        out
    }

    /// The solution of `pose` on the branch continuing `prev`: exactly
    /// `nearest_branch(&self.ik_raw(pose), prev)` (same solution, same bits), computed by branch and
    /// bound for the parallel family. A solution's largest wrapped joint difference from `prev`
    /// is at least that of any of its joints, so once a solution is known, a shoulder root whose
    /// joint 1 alone differs by more (or a wrist pair whose joints 1, 5 or 6 do) cannot be nearer,
    /// and its remaining angles (most of the `atan2` calls of the closed form) are never computed.
    /// Roots are tried nearest first, so along a tracked motion the continued branch is found
    /// first and the others stop at joint 1 or at the wrist.
    pub fn ik_continue(&self, pose: &Isometry3<f64>, prev: &[f64; 6]) -> Option<[f64; 6]> {
        let g = &self.kin().ik;
        if g.family != IkFamily::ParallelAxes234 {
            return nearest_branch(&self.ik_raw(pose), prev);
        }
        let prep = self.prepare(pose)?;
        let roots = self.shoulder_roots(&prep);
        let d1 = roots.map(|r| r.map(|r| wrap_angle(r.q1 - prev[0]).abs()));
        let mut best = Nearest::default();
        // Nearer root first; equal bounds keep the branch order.
        let order = if matches!((d1[0], d1[1]), (Some(a), Some(b)) if b < a) { [1, 0] } else { [0, 1] };
        for si in order {
            let (Some(sh), Some(lb1)) = (roots[si], d1[si]) else { continue };
            if best.excludes(lb1) {
                continue;
            }
            let Some(wrists) = self.wrists(&prep, &sh) else { continue };
            let lb = wrists.map(|w| lb1.max(wrap_angle(w.q5 - prev[4]).abs()).max(wrap_angle(w.q6 - prev[5]).abs()));
            for wi in if lb[1] < lb[0] { [1, 0] } else { [0, 1] } {
                if best.excludes(lb[wi]) {
                    continue;
                }
                for sol in self.elbows(&prep, &sh, &wrists[wi]).into_iter().flatten() {
                    best.offer(&sol, prev);
                }
            }
        }
        best.q
    }

    /// The flange pose in the frame joint 1 rotates in, `T' = RotZ(θ1') T16` (module docs), its
    /// rotation and the wrist point; `None` for a non-finite pose or one beyond the arm's reach.
    #[inline(always)]
    fn prepare(&self, pose: &Isometry3<f64>) -> Option<Prepared> {
        let g = &self.kin().ik;
        let l = &self.kin().links;
        if !pose.translation.vector.iter().all(|v| v.is_finite()) || !pose.rotation.coords.iter().all(|v| v.is_finite())
        {
            return None;
        }
        // (Identity pre-transform and tool are the common case: skip the products.)
        let mut t = *pose;
        if !self.base_is_identity() {
            t = *self.base_inv() * t;
        }
        if !g.pre_is_identity {
            t = g.pre_inv * t;
        }
        if *self.tool() != Isometry3::identity() {
            t *= self.tool().inverse();
        }
        let rot = t.rotation.to_rotation_matrix().into_inner();
        let z6 = rot.column(2).into_owned();
        let wp = t.translation.vector - l[5].d * z6;
        // No chain of these links reaches farther than the sum of their lengths; beyond it the
        // closed form would only turn lost digits (a 1e80 m pose) into NaN or wrong angles.
        let reach: f64 = l.iter().map(|k| k.a.abs() + k.d.abs()).sum();
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN norm is out of reach too
        if !(wp.norm() <= reach * (1.0 + 1e-9) + 1e-9) {
            return None;
        }
        Some(Prepared { t, rot, wp })
    }

    /// Both shoulder roots (module docs), with the planar frame each fixes and joint 1.
    #[inline(always)]
    fn shoulder_roots(&self, prep: &Prepared) -> [Option<ShoulderRoot>; 2] {
        let g = &self.kin().ik;
        let l = &self.kin().links;
        let roots = g.shoulder(&l[1], &prep.wp);
        let root = |si: usize| {
            let (c1, s1, sing) = roots[si]?;
            // G = RotZ(θ1') RotX(alpha2): its columns are x, y of the planar frame and n = z2.
            let gm =
                Matrix3::new(c1, -s1 * l[1].ca, s1 * l[1].sa, s1, c1 * l[1].ca, -c1 * l[1].sa, 0.0, l[1].sa, l[1].ca);
            let o2 = Vector3::new(l[1].a * c1, l[1].a * s1, 0.0);
            Some(ShoulderRoot { si, sing, gm, o2, q1: joint((c1, s1), l[0].offset) })
        };
        [root(0), root(1)]
    }

    /// Parallel family: the two wrist roots of a shoulder root, each up to joints 5 and 6; `None`
    /// when the wrist cannot reach `z4`.
    #[inline(always)]
    fn wrists(&self, prep: &Prepared, sh: &ShoulderRoot) -> Option<[Wrist; 2]> {
        let g = &self.kin().ik;
        let l = &self.kin().links;
        let z4 = g.s34 * sh.gm.column(2).into_owned();
        let n6 = prep.rot.tr_mul(&z4);
        let (c5, s5) = wrist_cos_sin(&l[4], &l[5], n6.z, norm2(n6.x, n6.y))?;
        let t5 = s5.atan2(c5);
        let mut first6: Option<f64> = None;
        let w0 = self.wrist_head(prep, sh, &n6, c5, (0, s5, t5), &mut first6);
        Some([w0, self.wrist_head(prep, sh, &n6, c5, (1, -s5, -t5), &mut first6)])
    }

    /// One wrist root of [`Robot::wrists`] up to joints 5 and 6: `(wi, sin θ5', θ5')`; `first6` is
    /// the first wrist's θ6', which the second reuses (+π) when the twists allow.
    #[inline(always)]
    fn wrist_head(
        &self,
        prep: &Prepared,
        sh: &ShoulderRoot,
        n6: &Vector3<f64>,
        c5: f64,
        (wi, s5, t5): (usize, f64, f64),
        first6: &mut Option<f64>,
    ) -> Wrist {
        let g = &self.kin().ik;
        let l = &self.kin().links;
        // u = R46ᵀ e_z with θ6' = 0: n6 is u rotated by -θ6'.
        let u = (l[4].sa * s5, l[5].ca * l[4].sa * c5 + l[5].sa * l[4].ca);
        let uxy = norm2(u.0, u.1);
        let mut w = Wrist { wi, c5, s5, uxy, cs6: g.o6, q5: 0.0, q6: 0.0 };
        if uxy < FREE_TOL {
            let frame = self.wrist_frame(&w);
            let at = |cs6| self.planar_at(prep, sh, &frame, cs6);
            let (px, py, _) = at(g.o6);
            if !g.planar_reachable(px, py) {
                // Wrist aligned: axes 2, 3, 4, 6 are parallel and θ6 trades off against the
                // planar chain, but O4 moves on a circle with θ6 (the offset between axes 4 and
                // 6), so θ6 = 0 may leave O4 out of the planar reach. Then θ6 puts O4 on the
                // circle where its distance is mid-way in the reach annulus (or nearest to it).
                w.cs6 = g.free_theta6(&at);
            }
        } else {
            w.cs6 = angle_diff(u, (n6.x, n6.y));
        }
        // With ±90° twists u flips with sin θ5', so the second wrist has θ6' + π: one atan2 less.
        let t6 = match (wi, g.right_twists && uxy >= FREE_TOL, *first6) {
            (1, true, Some(t)) => t + PI,
            _ => w.cs6.1.atan2(w.cs6.0),
        };
        if uxy >= FREE_TOL {
            *first6 = Some(t6);
        }
        (w.q5, w.q6) = (wrap(t5 - l[4].offset), wrap(t6 - l[5].offset));
        w
    }

    /// `R45` and `O4 → O6` in frame 4 of a wrist root (functions of θ5 alone).
    #[inline(always)]
    fn wrist_frame(&self, w: &Wrist) -> (Matrix3<f64>, Vector3<f64>) {
        let l = &self.kin().links;
        let r45 = link_rot(&l[4], w.c5, w.s5);
        (r45, link_trans(&l[4]) + r45 * link_trans(&l[5]))
    }

    /// O4 in the planar frame of `sh`, and `R04`, for a given `(cos θ6', sin θ6')` of a wrist
    /// root whose [`Robot::wrist_frame`] is `(r45, p46)`.
    #[inline(always)]
    fn planar_at(
        &self,
        prep: &Prepared,
        sh: &ShoulderRoot,
        (r45, p46): &(Matrix3<f64>, Vector3<f64>),
        cs6: (f64, f64),
    ) -> (f64, f64, Matrix3<f64>) {
        let l = &self.kin().links;
        let r04 = prep.rot * (r45 * link_rot(&l[5], cs6.0, cs6.1)).transpose();
        let d = prep.t.translation.vector - r04 * p46 - sh.o2;
        (sh.gm.column(0).dot(&d), sh.gm.column(1).dot(&d), r04)
    }

    /// Parallel family: the two elbow solutions of a wrist root (joints 2, 3, 4 of the planar
    /// 3R chain).
    #[inline(always)]
    fn elbows(&self, prep: &Prepared, sh: &ShoulderRoot, w: &Wrist) -> [Option<IkSolution>; 2] {
        let g = &self.kin().ik;
        let l = &self.kin().links;
        let (px, py, r04) = self.planar_at(prep, sh, &self.wrist_frame(w), w.cs6);
        // φ = θ2' + s3 θ3' + s34 θ4' from the x axis of frame 4 in the planar frame.
        let x4 = r04.column(0);
        let phi = sh.gm.column(1).dot(&x4).atan2(sh.gm.column(0).dot(&x4));
        let roots = g.planar(px, py);
        let elbow = |ei: usize| {
            let pl: Planar = roots[ei]?;
            let th4 = g.s34 * (phi - pl.th2 - pl.beta);
            let q = [
                sh.q1,
                wrap(pl.th2 - l[1].offset),
                wrap(g.s3 * pl.beta - l[2].offset),
                wrap(th4 - l[3].offset),
                w.q5,
                w.q6,
            ];
            let singular = sh.sing || pl.sing || w.uxy < SINGULAR_TOL;
            let branch = 4 * sh.si + 2 * w.wi + ei;
            Some(IkSolution { q, branch: branch as u8, singular })
        };
        [elbow(0), elbow(1)]
    }

    /// Spherical family: the (up to) four solutions of a shoulder root, into `slots` by branch.
    #[inline(always)]
    fn spherical_solutions(&self, prep: &Prepared, sh: &ShoulderRoot, slots: &mut [Option<IkSolution>; 8]) {
        let g = &self.kin().ik;
        let l = &self.kin().links;
        let (rot, wp, gm, o2, q1, si, sing_s) = (prep.rot, prep.wp, sh.gm, sh.o2, sh.q1, sh.si, sh.sing);
        let d = wp - o2;
        let (px, py) = (gm.column(0).dot(&d), gm.column(1).dot(&d));
        for (ei, pl) in g.planar(px, py).into_iter().enumerate() {
            let Some(pl) = pl else { continue };
            let (cs2, cs3) = (pl.cs2, (pl.csb.0, g.s3 * pl.csb.1));
            let (q2, q3) = (wrap(pl.th2 - l[1].offset), wrap(g.s3 * pl.beta - l[2].offset));
            let r03 = gm * rot_z(cs2) * link_rot(&l[2], cs3.0, cs3.1);
            // R' = RotX(alpha4)ᵀ R03ᵀ R06 = RotZ(θ4') RotX(a5) RotZ(θ5') RotX(a6) RotZ(θ6').
            let rp = link_rot(&l[3], 1.0, 0.0).tr_mul(&r03.tr_mul(&rot));
            let m = rp.column(2);
            let Some((c5, s5)) = wrist_cos_sin(&l[4], &l[5], m.z, norm2(m.x, m.y)) else { continue };
            let t5 = s5.atan2(c5);
            let mut first: Option<(f64, f64)> = None;
            for (wi, (s5, t5)) in [(s5, t5), (-s5, -t5)].into_iter().enumerate() {
                // v = RotX(a5) RotZ(θ5') RotX(a6) e_z: m is v rotated by θ4'.
                let v = (l[5].sa * s5, -l[4].ca * l[5].sa * c5 - l[4].sa * l[5].ca);
                let vxy = norm2(v.0, v.1);
                let r5 = link_rot(&l[4], c5, s5);
                let (t4, t6) = if let (1, true, Some((a, b))) = (wi, g.right_twists, first) {
                    // With ±90° twists the second wrist is (θ4 + π, -θ5, θ6 + π): RotZ(π) RotX(±90°)
                    // RotZ(-θ5) RotX(±90°) RotZ(π) = RotX(±90°) RotZ(θ5) RotX(±90°).
                    (a + PI, b + PI)
                } else if vxy < FREE_TOL {
                    // Wrist aligned: θ6 = 0, θ4 takes the whole rotation about z4.
                    let x = rp * (r5 * link_rot(&l[5], g.o6.0, g.o6.1)).transpose();
                    (x[(1, 0)].atan2(x[(0, 0)]), l[5].offset)
                } else {
                    let cs4 = angle_diff((m.x, m.y), v);
                    // θ6 from the whole rotation, so a rounding slip of θ4 is not passed on.
                    let y = (rot_z(cs4) * r5 * link_rot(&l[5], 1.0, 0.0)).tr_mul(&rp);
                    (cs4.1.atan2(cs4.0), y[(1, 0)].atan2(y[(0, 0)]))
                };
                if vxy >= FREE_TOL {
                    first = Some((t4, t6));
                }
                let q = [q1, q2, q3, wrap(t4 - l[3].offset), wrap(t5 - l[4].offset), wrap(t6 - l[5].offset)];
                let singular = sing_s || pl.sing || vxy < SINGULAR_TOL;
                let branch = 4 * si + 2 * wi + ei;
                slots[branch] = Some(IkSolution { q, branch: branch as u8, singular });
            }
        }
    }
}

/// The flange pose of [`Robot::prepare`].
struct Prepared {
    t: Isometry3<f64>,
    rot: Matrix3<f64>,
    wp: Vector3<f64>,
}

/// One shoulder root: its singular flag, the planar frame `G` and `O2`, and joint 1.
#[derive(Clone, Copy)]
struct ShoulderRoot {
    si: usize,
    sing: bool,
    gm: Matrix3<f64>,
    o2: Vector3<f64>,
    q1: f64,
}

/// Parallel family: one wrist root of a shoulder root, solved up to joints 5 and 6 (kept small:
/// the branch and bound passes these around; what else the elbows need is recomputed from them).
#[derive(Clone, Copy)]
struct Wrist {
    wi: usize,
    c5: f64,
    s5: f64,
    uxy: f64,
    cs6: (f64, f64),
    q5: f64,
    q6: f64,
}

/// The nearest solution so far of [`Robot::ik_continue`], under [`nearest_branch`]'s order.
#[derive(Default)]
struct Nearest {
    q: Option<[f64; 6]>,
    worst: f64,
    sum: f64,
    branch: u8,
}

impl Nearest {
    /// Whether a solution whose largest difference is at least `bound` cannot replace this one.
    #[inline(always)]
    fn excludes(&self, bound: f64) -> bool {
        self.q.is_some() && bound > self.worst
    }

    /// [`nearest_branch`]'s comparison, with the branch order made explicit so that solutions
    /// may be offered in any order: least largest difference, then least sum, then lower branch.
    #[inline(always)]
    fn offer(&mut self, sol: &IkSolution, prev: &[f64; 6]) {
        let (d, worst, sum) = branch_distance(&sol.q, prev);
        let better = self.q.is_none()
            || worst < self.worst
            || (worst == self.worst && (sum < self.sum || (sum == self.sum && sol.branch < self.branch)));
        if better {
            *self = Nearest { q: Some(std::array::from_fn(|i| prev[i] + d[i])), worst, sum, branch: sol.branch };
        }
    }
}

/// The wrapped differences of `q` from `prev`, their largest magnitude and their summed magnitude.
#[inline(always)]
fn branch_distance(q: &[f64; 6], prev: &[f64; 6]) -> ([f64; 6], f64, f64) {
    let d: [f64; 6] = std::array::from_fn(|i| wrap_angle(q[i] - prev[i]));
    let worst = d.iter().map(|x| x.abs()).fold(0.0, f64::max);
    let sum: f64 = d.iter().map(|x| x.abs()).sum();
    (d, worst, sum)
}

/// The IK solution among `sols` on the branch continuing `prev`: the one nearest `prev`
/// joint-wise modulo 2π (least largest wrapped difference, then least summed difference, then
/// branch order), unwrapped to `prev + wrap(q - prev)` so that a joint never crosses ±180° by
/// wrapping.
pub(crate) fn nearest_branch(sols: &IkSolutions, prev: &[f64; 6]) -> Option<[f64; 6]> {
    let mut best: Option<([f64; 6], f64, f64)> = None;
    for s in sols.iter() {
        let (d, worst, sum) = branch_distance(&s.q, prev);
        if best.as_ref().is_none_or(|b| worst < b.1 || (worst == b.1 && sum < b.2)) {
            best = Some((std::array::from_fn(|i| prev[i] + d[i]), worst, sum));
        }
    }
    best.map(|b| b.0)
}

impl Robot {
    /// All solutions within the joint limits; for a joint whose range is wider than 360°, every
    /// 2π-equivalent inside the limits is listed. Ordered by branch, then by equivalent.
    ///
    /// Equivalents are enumerated joint 1 first (most significant), each joint's values ascending.
    /// Every solution is checked by FK: one that does not reproduce `pose` (within
    /// [`IK_CHECK_TOL`]) is not returned.
    pub fn ik(&self, pose: &Isometry3<f64>) -> Vec<IkSolution> {
        let mut out = Vec::new();
        for s in self.ik_raw(pose).iter() {
            if !self.reproduces(pose, &s.q) {
                continue;
            }
            // Per joint: the equivalents q + 2πk, k in lo..=hi, inside [min, max] (1e-9 rad slack, as
            // `within_limits`).
            let ranges: [(i64, i64); 6] = std::array::from_fn(|i| self.equivalent_range(i, s.q[i]));
            if ranges.iter().any(|&(lo, hi)| lo > hi) {
                continue;
            }
            let mut k: [i64; 6] = std::array::from_fn(|i| ranges[i].0);
            'odometer: loop {
                let q = std::array::from_fn(|i| s.q[i] + 2.0 * PI * k[i] as f64);
                out.push(IkSolution { q, ..*s });
                // Joint 6 turns fastest.
                let mut i = 6;
                loop {
                    if i == 0 {
                        break 'odometer;
                    }
                    i -= 1;
                    k[i] += 1;
                    if k[i] <= ranges[i].1 {
                        break;
                    }
                    k[i] = ranges[i].0;
                }
            }
        }
        out
    }

    /// Whether FK of `q` is `pose` within [`IK_CHECK_TOL`] (metres, and radians of rotation).
    fn reproduces(&self, pose: &Isometry3<f64>, q: &[f64; 6]) -> bool {
        let f = self.fk(q);
        let scale = 1.0 + pose.translation.vector.norm();
        (f.translation.vector - pose.translation.vector).norm() <= IK_CHECK_TOL * scale
            && f.rotation.angle_to(&pose.rotation) <= IK_CHECK_TOL
    }

    /// The configuration equal to `q` modulo 2π per joint, inside the limits and, joint by joint,
    /// nearest to `reference`. `Err(j)` names the first (0-based) joint with no equivalent in its limits.
    pub fn nearest_equivalent(&self, q: &[f64; 6], reference: &[f64; 6]) -> std::result::Result<[f64; 6], usize> {
        let mut out = [0.0; 6];
        for i in 0..6 {
            if !q[i].is_finite() {
                return Err(i);
            }
            let (lo, hi) = self.equivalent_range(i, q[i]);
            if lo > hi {
                return Err(i);
            }
            // The equivalents are evenly spaced, so the nearest admissible one is the nearest one clamped.
            let k = if reference[i].is_finite() { round_to_i64((reference[i] - q[i]) / (2.0 * PI)) } else { 0 };
            out[i] = q[i] + 2.0 * PI * k.clamp(lo, hi) as f64;
        }
        Ok(out)
    }

    /// `nearest_equivalent(q, q)` bit for bit, without its three divisions and three libm roundings
    /// per joint when every joint is already inside its limits (the common case of a raw IK solution
    /// admitted at itself). With the reference equal to `q` the preferred shift is k = 0, and
    /// `equivalent_range` gives `lo <= 0 <= hi` exactly when `min - 1e-9 <= q <= max + 1e-9` (the sign
    /// of a rounded difference is the sign of the exact one); the result is then `q + 2π·0 = q + 0.0`.
    /// Anything else (outside the limits, non-finite) goes to `nearest_equivalent` itself.
    #[inline]
    pub(crate) fn nearest_equivalent_of_itself(&self, q: &[f64; 6]) -> std::result::Result<[f64; 6], usize> {
        let j = self.joints();
        if (0..6).all(|i| j[i].min - 1e-9 <= q[i] && q[i] <= j[i].max + 1e-9) {
            // `+ 0.0` turns -0.0 into 0.0, as `q + 2π·0` does.
            Ok(q.map(|v| v + 0.0))
        } else {
            self.nearest_equivalent(q, q)
        }
    }

    /// Range `lo..=hi` of `k` with `q + 2πk` inside the limits of joint `i` (empty when `lo > hi`).
    fn equivalent_range(&self, i: usize, q: f64) -> (i64, i64) {
        let j = &self.joints()[i];
        let lo = ceil_to_i64((j.min - 1e-9 - q) / (2.0 * PI));
        let hi = floor_to_i64((j.max + 1e-9 - q) / (2.0 * PI));
        // Limits are finite (validated), so these are small integers.
        (lo.clamp(-1_000_000, 1_000_000), hi.clamp(-1_000_000, 1_000_000))
    }
}

#[cfg(test)]
mod itself_tests {
    use crate::robot::Robot;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    proptest! {
        #[test]
        fn nearest_equivalent_of_itself_is_bitwise_nearest_equivalent(
            q in proptest::array::uniform6(-4.0 * PI..4.0 * PI),
            name in proptest::sample::select(vec!["paper-6dof", "ur5", "puma560"]),
        ) {
            let robot = Robot::preset(name).expect("preset");
            let want = robot.nearest_equivalent(&q, &q).map(|v| v.map(f64::to_bits));
            let got = robot.nearest_equivalent_of_itself(&q).map(|v| v.map(f64::to_bits));
            prop_assert_eq!(got, want);
        }
    }

    #[test]
    fn edges_of_the_limits_signed_zero_and_nan() {
        let robot = Robot::preset("paper-6dof").expect("preset");
        let j = robot.joints();
        let cases: [[f64; 6]; 6] = [
            std::array::from_fn(|i| j[i].min - 1e-9),
            std::array::from_fn(|i| j[i].max + 1e-9),
            std::array::from_fn(|i| j[i].max + 2e-9),
            std::array::from_fn(|i| j[i].min - 2e-9),
            [-0.0; 6],
            [f64::NAN; 6],
        ];
        for q in cases {
            let want = robot.nearest_equivalent(&q, &q).map(|v| v.map(f64::to_bits));
            assert_eq!(robot.nearest_equivalent_of_itself(&q).map(|v| v.map(f64::to_bits)), want, "q = {q:?}");
        }
    }
}

#[cfg(test)]
mod continue_tests {
    use super::nearest_branch;
    use crate::robot::Robot;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]
        /// The branch and bound finds exactly what the full solution set gives: along a tracked
        /// motion (the previous configuration near a solution, possibly 2π away), from anywhere,
        /// and at wrist-aligned, stretched and unreachable poses.
        #[test]
        fn ik_continue_is_the_nearest_of_all_solutions(
            q in proptest::array::uniform6(-PI..PI),
            kind in 0u8..4,
            offset in proptest::array::uniform6(-0.3f64..0.3),
            turns in proptest::array::uniform6(-1i32..=1),
            pick in 0usize..8,
            far in any::<bool>(),
            name in proptest::sample::select(vec!["paper-6dof", "ur5", "puma560"]),
        ) {
            let robot = Robot::preset(name).expect("preset");
            let mut q = q;
            match kind { 0 => q[4] = 0.0, 1 => q[2] = 0.0, _ => {} }
            let mut pose = robot.fk(&q);
            if kind == 3 {
                pose.translation.vector *= 1.7;
            }
            let sols = robot.ik_raw(&pose);
            let base = if far || sols.is_empty() { q } else { sols[pick % sols.len()].q };
            let spread = if far { 10.0 } else { 1.0 };
            let prev: [f64; 6] = std::array::from_fn(|i| base[i] + spread * offset[i] + 2.0 * PI * turns[i] as f64);
            let want = nearest_branch(&sols, &prev).map(|v| v.map(f64::to_bits));
            prop_assert_eq!(robot.ik_continue(&pose, &prev).map(|v| v.map(f64::to_bits)), want);
        }
    }
}
