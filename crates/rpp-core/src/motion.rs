//! Validity of a configuration and of the motion between two nodes (SPEC §5.4).
//!
//! A configuration is valid when it is within the joint limits, non-singular (`|det J| > ε`, the
//! constraint of eq. 11) and collision-free (§3.3.1). A Cartesian motion follows the straight segment
//! with slerped orientation and tracks one IK branch from sample to sample; a joint motion is linear in
//! joint space. Both check every sample (SPEC §4: "a motion is free when every sample of it is free").

use crate::collision::{ClearanceProfile, CollisionChecker, ProfileCaps, MAX_SEGMENTS};
use crate::config::{Interpolation, MotionCheck, PlannerConfig};
use crate::robot::kinematics::ik::{nearest_branch, IkSolutions};
use crate::rounding::ceil_to_i64;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};

/// Parameters of validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionParams {
    /// Cartesian or joint interpolation.
    pub interpolation: Interpolation,
    /// Sample spacing along the segment, metres (default 0.1).
    pub step_m: f64,
    /// Largest joint change between two samples, radians (default 10°).
    pub max_joint_step: f64,
    /// Singular when `|det J| <= singularity_eps` (default 1e-3).
    pub singularity_eps: f64,
    /// Certified (SPEC §8.5, default) or sampled (§5.4's letter) motion between samples.
    pub motion_check: MotionCheck,
    /// Halvings of one interval before the certificate rejects it as `clearance` (default 8).
    pub certify_depth: u32,
}

impl MotionParams {
    /// The motion settings of a `[planner]` table (SPEC §5.4).
    pub fn from_config(p: &PlannerConfig) -> Self {
        MotionParams {
            interpolation: p.interpolation,
            step_m: p.motion_step_m,
            max_joint_step: p.max_joint_step_deg.to_radians(),
            singularity_eps: p.singularity_eps,
            motion_check: p.motion_check,
            certify_depth: p.certify_depth,
        }
    }
}

impl Default for MotionParams {
    fn default() -> Self {
        MotionParams {
            interpolation: Interpolation::Cartesian,
            step_m: 0.1,
            max_joint_step: 10f64.to_radians(),
            singularity_eps: 1e-3,
            motion_check: MotionCheck::Certified,
            certify_depth: 8,
        }
    }
}

/// Why a configuration or a motion is invalid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rejection {
    /// The pose has no IK solution.
    NoIk,
    /// Joint `joint` (1-based) out of its limits.
    Limits {
        /// 1-based joint.
        joint: u8,
    },
    /// `|det J| <= ε`.
    Singular,
    /// A capsule touches an obstacle.
    Collision {
        /// Segment label, as `"O2->M2"`.
        label: &'static str,
        /// Obstacle index.
        obstacle: usize,
    },
    /// The joints still jump after 6 halvings.
    Jump,
    /// The clearance certificate (SPEC §8.5) could not prove an interval free after
    /// `certify_depth` halvings (or found contact inside it).
    Clearance,
    /// Two capsules of the arm touch (SPEC §8.5).
    SelfCollision {
        /// The first segment's label, chain order.
        a: &'static str,
        /// The second's.
        b: &'static str,
    },
}

impl Rejection {
    /// The reason key of the plan JSON (SPEC §7): `no_ik`, `limits:j4`, `singular`,
    /// `collision:O2->M2`, `jump`.
    pub fn key(&self) -> String {
        match self {
            Rejection::NoIk => "no_ik".into(),
            Rejection::Limits { joint } => format!("limits:j{joint}"),
            Rejection::Singular => "singular".into(),
            Rejection::Collision { label, .. } => format!("collision:{label}"),
            Rejection::Jump => "jump".into(),
            Rejection::Clearance => "clearance".into(),
            Rejection::SelfCollision { a, b } => format!("self:{a}-{b}"),
        }
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejection::NoIk => write!(f, "no IK solution"),
            Rejection::Limits { joint } => write!(f, "joint {joint} out of its limits"),
            Rejection::Singular => write!(f, "singular configuration"),
            Rejection::Collision { label, obstacle } => write!(f, "link {label} touches obstacle {obstacle}"),
            Rejection::Jump => write!(f, "joint jump between samples"),
            Rejection::Clearance => write!(f, "motion between samples not certified free"),
            Rejection::SelfCollision { a, b } => write!(f, "link {a} touches link {b}"),
        }
    }
}

/// Halvings of one interval before a joint jump is final (SPEC §5.4).
pub const MAX_HALVINGS: u32 = 6;

/// Quaternion `w` (and axis components) at or below which a rotation counts as a half turn (1e-12 of
/// `cos(θ/2)` is 2e-12 rad of angle).
pub const HALF_TURN_TOL: f64 = 1e-12;

/// Upper bound on the intervals of one motion, so that a degenerate `step_m` (0, NaN) cannot hang.
pub(crate) const MAX_INTERVALS: usize = 100_000;

/// Limits, then `|det J| > ε`, then collision, at one configuration.
///
/// A non-finite joint value counts as out of its limits. The same as testing
/// [`crate::robot::Robot::first_limit_violation`], [`crate::robot::Robot::jacobian_det`] and
/// [`CollisionChecker::first_contact`] in turn, with one forward-kinematics pass for the last two.
#[inline]
pub fn check_configuration(checker: &CollisionChecker, q: &[f64; 6], eps: f64) -> Result<(), Rejection> {
    let robot = checker.robot();
    let non_finite = q.iter().position(|v| !v.is_finite());
    let outside = robot.first_limit_violation(q);
    if let Some(j) = match (non_finite, outside) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    } {
        return Err(Rejection::Limits { joint: j as u8 + 1 });
    }
    // One forward-kinematics pass serves both tests: the joint origins and axes give `det J` (closed
    // form, see `kinematics::jacobian`) and the capsules.
    let chain = robot.chain(q);
    // A NaN determinant is singular, not valid.
    let det = robot.jacobian_det_from_chain(&chain).abs();
    if det.is_nan() || det <= eps {
        return Err(Rejection::Singular);
    }
    if let Some(c) = checker.first_contact_chain(&chain) {
        return Err(Rejection::Collision { label: c.label, obstacle: c.obstacle });
    }
    match checker.first_self_contact_chain(&chain) {
        Some((a, b)) => Err(Rejection::SelfCollision { a, b }),
        None => Ok(()),
    }
}

/// The rotation from `from` to `to` expressed in `from`'s frame, as the geodesic the motion follows:
/// the quaternion with `w >= 0` (the shorter way round). A half turn has two geodesics of equal length;
/// a rotation within [`HALF_TURN_TOL`] of one (`|w| <= HALF_TURN_TOL`, so rounding of `cos 90°` cannot
/// flip the choice) runs about the axis whose first component larger than `HALF_TURN_TOL` in magnitude
/// is positive. Returns the unit axis and the angle in [0, π]; `None` for no rotation.
pub fn relative_rotation(from: &UnitQuaternion<f64>, to: &UnitQuaternion<f64>) -> Option<(Unit<Vector3<f64>>, f64)> {
    let rel = from.inverse() * to;
    let (mut w, mut v) = (rel.w, rel.imag());
    let flip = if w.abs() <= HALF_TURN_TOL {
        v.iter().copied().find(|c| c.abs() > HALF_TURN_TOL).unwrap_or(0.0) < 0.0
    } else {
        w < 0.0
    };
    if flip {
        w = -w;
        v = -v;
    }
    let sin_half = v.norm();
    if sin_half == 0.0 {
        return None;
    }
    Some((Unit::new_unchecked(v / sin_half), 2.0 * sin_half.atan2(w)))
}

/// Pose at fraction `s` in [0, 1] of the straight segment / slerp from `from` to `to`.
///
/// Position: `p(s) = (1 - s) p_from + s p_to`. Orientation: `R(s) = R_from · exp(s θ u)` with the axis `u`
/// and angle `θ` of [`relative_rotation`] (nalgebra's `slerp` is undefined at a half turn; this is not).
pub fn interpolate_pose(from: &Isometry3<f64>, to: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    let pf = from.translation.vector;
    let pt = to.translation.vector;
    let p = pf + (pt - pf) * s;
    let rot = match relative_rotation(&from.rotation, &to.rotation) {
        None => from.rotation,
        Some(_) if s == 1.0 => to.rotation,
        Some((axis, angle)) => from.rotation * UnitQuaternion::from_axis_angle(&axis, s * angle),
    };
    Isometry3::from_parts(Translation3::from(p), rot)
}

/// `ceil(x)` intervals, at least 1 and at most [`MAX_INTERVALS`] (NaN: 1). A ratio within 1e-9 above an
/// integer counts as that integer, so that 0.3 m at 0.1 m (`3.0000000000000004`) is 3 intervals, not 4.
fn intervals(x: f64) -> usize {
    if x.is_nan() || x <= 1.0 {
        1
    } else if x >= MAX_INTERVALS as f64 {
        MAX_INTERVALS
    } else {
        ceil_to_i64(x - 1e-9) as usize
    }
}

/// Largest joint change between two configurations.
fn max_step(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    (0..6).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

/// The IK solution of `pose` on the branch continuing `prev`: the one nearest `prev` joint-wise modulo
/// 2π (least largest wrapped difference, then least summed difference, then branch order), unwrapped to
/// `prev + wrap(q - prev)` so that a joint never crosses ±180° by wrapping.
pub fn continue_branch(checker: &CollisionChecker, pose: &Isometry3<f64>, prev: &[f64; 6]) -> Option<[f64; 6]> {
    checker.robot().ik_continue(pose, prev)
}

/// Cartesian motion from configuration `q_from` (at pose `from`) to pose `to`: returns every
/// sample's configuration, first `q_from`, last the configuration reached at `to` on the tracked branch.
///
/// Samples: `n = max(ceil(len / step_m), ceil(θ / max_joint_step), 1)` equal intervals, `len` the segment
/// length and `θ` the rotation angle (so a pure rotation is sampled too). Each sample is solved by
/// [`continue_branch`] from the previous one; an interval whose joints move more than `max_joint_step` is
/// halved (up to [`MAX_HALVINGS`] times, then [`Rejection::Jump`]); every sample, `q_from` included, must
/// pass [`check_configuration`]. The first failure along the motion is returned.
///
/// Only the samples are checked (SPEC §5.4). Near a singularity the nearest solution can belong to a
/// neighbouring branch while the joints move less than `max_joint_step`; such a motion is accepted, as
/// the rule says, although the arm would pass close to the singularity between those two samples.
pub fn cartesian_motion(
    checker: &CollisionChecker,
    params: &MotionParams,
    from: &Isometry3<f64>,
    q_from: &[f64; 6],
    to: &Isometry3<f64>,
) -> Result<Vec<[f64; 6]>, Rejection> {
    check_configuration(checker, q_from, params.singularity_eps)?;
    cartesian_motion_from_valid(checker, params, from, q_from, to)
}

/// [`cartesian_motion`] without the check of `q_from`, for a caller that has already passed `q_from`
/// through [`check_configuration`] with the same checker and `params.singularity_eps` (a node of the
/// plan, checked when it was admitted). Under that precondition the result is identical; without it
/// an invalid `q_from` is returned as the first sample instead of being rejected.
pub fn cartesian_motion_from_valid(
    checker: &CollisionChecker,
    params: &MotionParams,
    from: &Isometry3<f64>,
    q_from: &[f64; 6],
    to: &Isometry3<f64>,
) -> Result<Vec<[f64; 6]>, Rejection> {
    let len = (to.translation.vector - from.translation.vector).norm();
    let rotation = relative_rotation(&from.rotation, &to.rotation);
    let angle = rotation.map_or(0.0, |(_, a)| a);
    let n = intervals(len / params.step_m).max(intervals(angle / params.max_joint_step));
    let line = Line { from, to, rotation };
    let pose_at = |s: f64| if s == 1.0 { *to } else { line.pose(s) };
    curve_motion_from_valid(checker, params, &pose_at, n, q_from)
}

/// SPEC §8.5: `det J` of consecutive samples must not change sign (a sign change crosses a singular
/// configuration between them, however far from it both samples are). `|det J| <= ε` at a sample is
/// already rejected by [`check_configuration`].
fn no_singular_crossing(checker: &CollisionChecker, samples: &[[f64; 6]]) -> Result<(), Rejection> {
    let robot = checker.robot();
    let mut prev = robot.jacobian_det(&samples[0]);
    for q in &samples[1..] {
        let det = robot.jacobian_det(q);
        if det.signum() != prev.signum() {
            return Err(Rejection::Singular);
        }
        prev = det;
    }
    Ok(())
}

/// Certificate counts since the last [`take_certify_stats`]: intervals certified at once, intervals
/// certified after one or more halvings, intervals rejected. Diagnostics for benchmarks only; they
/// never influence a decision.
static CERTIFIED_AT_ONCE: AtomicU64 = AtomicU64::new(0);
static CERTIFIED_AFTER_HALVING: AtomicU64 = AtomicU64::new(0);
static CERTIFY_REJECTED: AtomicU64 = AtomicU64::new(0);

/// What the clearance certificate did since the last call (process-wide counters, reset by the call).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CertifyStats {
    /// Intervals between consecutive samples certified without halving.
    pub at_once: u64,
    /// Intervals certified only after halving.
    pub after_halving: u64,
    /// Intervals that could not be certified (motion rejected as `clearance`).
    pub rejected: u64,
}

/// Reads and resets the certificate counters (see [`CertifyStats`]).
pub fn take_certify_stats() -> CertifyStats {
    CertifyStats {
        at_once: CERTIFIED_AT_ONCE.swap(0, Ordering::Relaxed),
        after_halving: CERTIFIED_AFTER_HALVING.swap(0, Ordering::Relaxed),
        rejected: CERTIFY_REJECTED.swap(0, Ordering::Relaxed),
    }
}

/// Per-joint weights of one capsule's and one pair's motion bound: `w[j]` multiplies `|Δθ_j|`.
struct Bounds {
    capsules: Vec<[f64; 6]>,
    pairs: Vec<[f64; 6]>,
    caps: ProfileCaps,
}

impl Bounds {
    /// Capsule k moves by at most `Σ_j |Δθ_j| reach[k][j]` (joints beyond its link have reach 0). A
    /// pair's distance changes by at most `Σ_{j in (l_lo, l_hi]} |Δθ_j| reach[hi][j]`: joints up to
    /// the lower link move both capsules rigidly together, which keeps their distance.
    fn new(checker: &CollisionChecker, max_joint_step: f64) -> Self {
        let n = checker.n_capsules();
        let capsules: Vec<[f64; 6]> = (0..n).map(|k| checker.capsule_reach(k).expect("k < n")).collect();
        let pairs: Vec<[f64; 6]> = if checker.self_collision() {
            checker
                .self_pair_indices()
                .iter()
                .map(|&(a, b)| {
                    let (a, b) = (a as usize, b as usize);
                    let (lo, hi) = if checker.capsule_link(a) <= checker.capsule_link(b) { (a, b) } else { (b, a) };
                    let l_lo = checker.capsule_link(lo);
                    std::array::from_fn(|j| if j >= l_lo { capsules[hi][j] } else { 0.0 })
                })
                .collect()
        } else {
            Vec::new()
        };
        // Caps: twice the largest bound of an interval whose joints move at most `max_joint_step`,
        // so a capped value never decides an interval that the exact one would certify; capping
        // only lets the distance queries skip what lies beyond.
        let cap = |w: &[f64; 6]| 2.0 * max_joint_step * w.iter().sum::<f64>();
        let mut cc = [0.0; MAX_SEGMENTS];
        for (k, w) in capsules.iter().enumerate() {
            cc[k] = cap(w);
        }
        let caps = ProfileCaps { capsules: cc, pairs: pairs.iter().map(cap).collect() };
        Bounds { capsules, pairs, caps }
    }

    /// Whether the joint-linear motion `qa → qb` is proven free by the two profiles.
    fn certifies(&self, qa: &[f64; 6], qb: &[f64; 6], pa: &ClearanceProfile, pb: &ClearanceProfile) -> bool {
        let dq: [f64; 6] = std::array::from_fn(|j| (qb[j] - qa[j]).abs());
        let bound = |w: &[f64; 6]| (0..6).map(|j| dq[j] * w[j]).sum::<f64>();
        self.capsules.iter().enumerate().all(|(k, w)| pa.capsules[k] + pb.capsules[k] > bound(w))
            && self.pairs.iter().enumerate().all(|(i, w)| pa.pairs[i] + pb.pairs[i] > bound(w))
    }
}

/// Motion of the tool along a curve of poses, `pose_at(u)` for `u` in [0, 1] (a corner blend,
/// SPEC §8.6), from configuration `q_from` at `pose_at(0)`, which the caller has already passed
/// through [`check_configuration`] (the last sample of a valid motion). Checked exactly as
/// [`cartesian_motion_from_valid`] checks a straight segment: `intervals` equal steps of `u`
/// (the caller makes them no longer than `step_m` along the tool path and `max_joint_step` in
/// rotation), each sample on the branch continuing the previous one, halved on a joint jump, every
/// sample passing [`check_configuration`], and with `motion_check = "certified"` no sign change of
/// `det J` and the clearance certificate between samples (SPEC §8.5).
pub fn curve_motion_from_valid(
    checker: &CollisionChecker,
    params: &MotionParams,
    pose_at: &dyn Fn(f64) -> Isometry3<f64>,
    intervals: usize,
    q_from: &[f64; 6],
) -> Result<Vec<[f64; 6]>, Rejection> {
    let n = intervals.clamp(1, MAX_INTERVALS);
    let mut walk = CurveWalk { checker, params, pose_at, out: Vec::with_capacity(n + 1) };
    walk.out.push(*q_from);
    for i in 1..=n {
        let s0 = (i - 1) as f64 / n as f64;
        let s1 = if i == n { 1.0 } else { i as f64 / n as f64 };
        walk.interval(s0, s1, 0, None)?;
    }
    let out = walk.out;
    if params.motion_check == MotionCheck::Certified {
        no_singular_crossing(checker, &out)?;
        certify_samples(checker, params, &out)?;
    }
    Ok(out)
}

/// State of one [`curve_motion_from_valid`] (a Cartesian motion is one on its [`Line`]): samples
/// so far (the last is the current one).
struct CurveWalk<'a> {
    checker: &'a CollisionChecker,
    params: &'a MotionParams,
    pose_at: &'a dyn Fn(f64) -> Isometry3<f64>,
    out: Vec<[f64; 6]>,
}

impl CurveWalk<'_> {
    /// Extends the motion from the sample at `u0` (the last one) to `u1`, halving on jumps.
    /// `known`: the IK solutions of the pose at `u1` when the caller has them (the right half of a
    /// halved interval ends where the whole did: same `u1`, same pose, same solutions, so they are
    /// passed down instead of solved again).
    fn interval(&mut self, u0: f64, u1: f64, halvings: u32, known: Option<IkSolutions>) -> Result<(), Rejection> {
        let prev = *self.out.last().expect("the first sample is q_from");
        let robot = self.checker.robot();
        let (q, pose) = match &known {
            Some(sols) => (nearest_branch(sols, &prev), None),
            None => {
                let pose = (self.pose_at)(u1);
                (robot.ik_continue(&pose, &prev), Some(pose))
            }
        };
        let q = q.ok_or(Rejection::NoIk)?;
        if max_step(&prev, &q) > self.params.max_joint_step {
            if halvings >= MAX_HALVINGS {
                return Err(Rejection::Jump);
            }
            let sols = known.unwrap_or_else(|| robot.ik_raw(&pose.expect("computed without known solutions")));
            let mid = 0.5 * (u0 + u1);
            self.interval(u0, mid, halvings + 1, None)?;
            return self.interval(mid, u1, halvings + 1, Some(sols));
        }
        check_configuration(self.checker, &q, self.params.singularity_eps)?;
        self.out.push(q);
        Ok(())
    }
}

/// Whether any value of a profile shows contact (or NaN).
fn touches(p: &ClearanceProfile) -> bool {
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let bad = |v: &f64| !(*v > 0.0);
    p.capsules.iter().any(bad) || p.pairs.iter().any(bad)
}

/// SPEC §8.5's clearance certificate over consecutive samples (joint-linear between them): every
/// interval is certified, halving it up to `params.certify_depth` times, or the motion is rejected
/// as [`Rejection::Clearance`]. Each sample's profile is computed once.
pub fn certify_samples(
    checker: &CollisionChecker,
    params: &MotionParams,
    samples: &[[f64; 6]],
) -> Result<(), Rejection> {
    if samples.len() < 2 {
        return Ok(());
    }
    let bounds = Bounds::new(checker, params.max_joint_step);
    let mut pa = checker.clearance_profile(&samples[0], &bounds.caps);
    for w in samples.windows(2) {
        let pb = checker.clearance_profile(&w[1], &bounds.caps);
        if bounds.certifies(&w[0], &w[1], &pa, &pb) {
            CERTIFIED_AT_ONCE.fetch_add(1, Ordering::Relaxed);
        } else if certify_halving(checker, &bounds, &w[0], &w[1], &pa, &pb, params.certify_depth) {
            CERTIFIED_AFTER_HALVING.fetch_add(1, Ordering::Relaxed);
        } else {
            CERTIFY_REJECTED.fetch_add(1, Ordering::Relaxed);
            return Err(Rejection::Clearance);
        }
        pa = pb;
    }
    Ok(())
}

/// Halves `qa → qb` (not certified as a whole) and certifies both halves, `depth` halvings left.
fn certify_halving(
    checker: &CollisionChecker,
    bounds: &Bounds,
    qa: &[f64; 6],
    qb: &[f64; 6],
    pa: &ClearanceProfile,
    pb: &ClearanceProfile,
    depth: u32,
) -> bool {
    if depth == 0 {
        return false;
    }
    let mid: [f64; 6] = std::array::from_fn(|j| 0.5 * (qa[j] + qb[j]));
    let pm = checker.clearance_profile(&mid, &bounds.caps);
    if touches(&pm) {
        return false;
    }
    let half = |q0: &[f64; 6], q1: &[f64; 6], p0: &ClearanceProfile, p1: &ClearanceProfile| {
        bounds.certifies(q0, q1, p0, p1) || certify_halving(checker, bounds, q0, q1, p0, p1, depth - 1)
    };
    half(qa, &mid, pa, &pm) && half(&mid, qb, &pm, pb)
}

/// The straight segment of a Cartesian motion, with its relative rotation computed once.
struct Line<'a> {
    from: &'a Isometry3<f64>,
    to: &'a Isometry3<f64>,
    /// `relative_rotation(from, to)`.
    rotation: Option<(Unit<Vector3<f64>>, f64)>,
}

impl Line<'_> {
    /// Pose at fraction `s` in [0, 1): [`interpolate_pose`] with the rotation computed once.
    fn pose(&self, s: f64) -> Isometry3<f64> {
        let pf = self.from.translation.vector;
        let pt = self.to.translation.vector;
        let p = pf + (pt - pf) * s;
        let rot = match self.rotation {
            None => self.from.rotation,
            Some((axis, angle)) => self.from.rotation * UnitQuaternion::from_axis_angle(&axis, s * angle),
        };
        Isometry3::from_parts(Translation3::from(p), rot)
    }
}

/// Joint-space motion from `q_from` to `q_to`, collision-checked at the Cartesian density of
/// `params.step_m` (and no coarser than `max_joint_step`); returns the samples, both ends included.
///
/// `n = max(ceil(|p_to - p_from| / step_m), ceil(max |Δq| / max_joint_step), 1)` equal intervals, `p` the
/// end-effector positions by forward kinematics; sample `s` is `q_from + s (q_to - q_from)` (no
/// wrapping: the joints travel the way the two values say). The end-effector does not move on a straight
/// line here, so an interval across which it moves more than `step_m` is halved until it does not (at most
/// [`MAX_JOINT_SPLITS`] times): the samples are as dense along the tool's path as in Cartesian motion.
/// Every sample must pass [`check_configuration`].
pub fn joint_motion(
    checker: &CollisionChecker,
    params: &MotionParams,
    q_from: &[f64; 6],
    q_to: &[f64; 6],
) -> Result<Vec<[f64; 6]>, Rejection> {
    let robot = checker.robot();
    // Both ends first: a bad end rejects without walking the motion.
    check_configuration(checker, q_from, params.singularity_eps)?;
    check_configuration(checker, q_to, params.singularity_eps)?;
    let len = (robot.fk(q_to).translation.vector - robot.fk(q_from).translation.vector).norm();
    let n = intervals(len / params.step_m).max(intervals(max_step(q_from, q_to) / params.max_joint_step));
    let at = |s: f64| -> [f64; 6] { std::array::from_fn(|j| q_from[j] + (q_to[j] - q_from[j]) * s) };
    let mut walk = JointWalk { checker, params, at: &at, out: Vec::with_capacity(n + 1) };
    walk.out.push(*q_from);
    for i in 1..=n {
        let s0 = (i - 1) as f64 / n as f64;
        let s1 = if i == n { 1.0 } else { i as f64 / n as f64 };
        walk.interval(s0, s1, 0)?;
    }
    let mut out = walk.out;
    // The last sample is `q_to` itself, bit for bit.
    *out.last_mut().expect("at least one interval") = *q_to;
    if params.motion_check == MotionCheck::Certified {
        certify_samples(checker, params, &out)?;
    }
    Ok(out)
}

/// Most halvings of one interval of a joint motion (2^-12 of an interval).
pub const MAX_JOINT_SPLITS: u32 = 12;

/// State of one joint motion: samples so far.
struct JointWalk<'a> {
    checker: &'a CollisionChecker,
    params: &'a MotionParams,
    at: &'a dyn Fn(f64) -> [f64; 6],
    out: Vec<[f64; 6]>,
}

impl JointWalk<'_> {
    fn interval(&mut self, s0: f64, s1: f64, splits: u32) -> Result<(), Rejection> {
        let prev = *self.out.last().expect("the first sample is q_from");
        let q = (self.at)(s1);
        let robot = self.checker.robot();
        let moved = (robot.fk(&q).translation.vector - robot.fk(&prev).translation.vector).norm();
        if moved <= self.params.step_m * (1.0 + 1e-9) || splits >= MAX_JOINT_SPLITS {
            check_configuration(self.checker, &q, self.params.singularity_eps)?;
            self.out.push(q);
            return Ok(());
        }
        let mid = 0.5 * (s0 + s1);
        self.interval(s0, mid, splits + 1)?;
        self.interval(mid, s1, splits + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::pose_from_xyz_rpy;
    use std::f64::consts::PI;

    fn q(axis: Vector3<f64>, angle: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), angle)
    }

    #[test]
    fn interpolation_ends_and_middle() {
        let a = pose_from_xyz_rpy([1.0, 2.0, 3.0], [0.1, 0.2, 0.3]);
        let b = pose_from_xyz_rpy([-1.0, 0.0, 5.0], [0.5, -0.4, 1.3]);
        let p0 = interpolate_pose(&a, &b, 0.0);
        let p1 = interpolate_pose(&a, &b, 1.0);
        assert!(
            (p0.translation.vector - a.translation.vector).norm() < 1e-15 && p0.rotation.angle_to(&a.rotation) < 1e-12
        );
        assert!(
            (p1.translation.vector - b.translation.vector).norm() < 1e-15 && p1.rotation.angle_to(&b.rotation) < 1e-12
        );
        let m = interpolate_pose(&a, &b, 0.5);
        assert!((m.translation.vector - Vector3::new(0.0, 1.0, 4.0)).norm() < 1e-15);
        // Halfway in angle, on the geodesic: equal angles to both ends, summing to the whole.
        let total = a.rotation.angle_to(&b.rotation);
        let (da, db) = (m.rotation.angle_to(&a.rotation), m.rotation.angle_to(&b.rotation));
        assert!((da - total / 2.0).abs() < 1e-12 && (db - total / 2.0).abs() < 1e-12);
    }

    #[test]
    fn half_turn_picks_the_positive_axis() {
        // From identity to a half turn about z: both +z and -z are geodesics; the rule picks +z.
        let from = Isometry3::identity();
        let to = Isometry3::from_parts(Translation3::identity(), q(Vector3::z(), PI));
        let m = interpolate_pose(&from, &to, 0.5);
        assert!(m.rotation.angle_to(&q(Vector3::z(), PI / 2.0)) < 1e-12, "{m:?}");
        // The same half turn written as -z (quaternion with w = 0, imaginary part (0, 0, -1)).
        let to_neg = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(0.0, 0.0, 0.0, -1.0)),
        );
        let m = interpolate_pose(&from, &to_neg, 0.5);
        assert!(m.rotation.angle_to(&q(Vector3::z(), PI / 2.0)) < 1e-12);
        // A half turn about (-1, 1, 0) runs about (1, -1, 0).
        let (axis, angle) =
            relative_rotation(&UnitQuaternion::identity(), &q(Vector3::new(-1.0, 1.0, 0.0), PI)).unwrap();
        assert!((angle - PI).abs() < 1e-12 && axis.x > 0.0 && axis.y < 0.0);
    }

    #[test]
    fn shorter_way_round() {
        // 270° about x is 90° the other way.
        let (axis, angle) = relative_rotation(&UnitQuaternion::identity(), &q(Vector3::x(), 1.5 * PI)).unwrap();
        assert!((angle - PI / 2.0).abs() < 1e-12 && (axis.x + 1.0).abs() < 1e-12);
        assert!(relative_rotation(&q(Vector3::y(), 0.3), &q(Vector3::y(), 0.3)).is_none());
    }

    #[test]
    fn line_poses_are_interpolate_pose_bit_for_bit() {
        // A `Line` computes the relative rotation once; its poses must be the very poses
        // `interpolate_pose` gives, including at a half turn and without rotation.
        let a = pose_from_xyz_rpy([1.0, 2.0, 3.0], [0.1, 0.2, 0.3]);
        let ends = [
            pose_from_xyz_rpy([-1.0, 0.0, 5.0], [0.5, -0.4, 1.3]),
            a * Isometry3::from_parts(Translation3::new(0.3, 0.0, 0.0), q(Vector3::z(), PI)),
            Translation3::new(0.0, 0.5, 0.0) * a,
        ];
        for b in &ends {
            let line = Line { from: &a, to: b, rotation: relative_rotation(&a.rotation, &b.rotation) };
            for k in 0..64 {
                let s = k as f64 / 64.0 + 1e-3 * (k % 3) as f64;
                let (x, y) = (line.pose(s), interpolate_pose(&a, b, s));
                assert_eq!(x.translation, y.translation);
                assert_eq!(x.rotation.coords, y.rotation.coords, "s = {s}");
            }
        }
    }

    #[test]
    fn interval_counts() {
        assert_eq!(intervals(0.0), 1);
        assert_eq!(intervals(10.0), 10);
        assert_eq!(intervals(10.000001), 11);
        assert_eq!(intervals(0.30000000000000004 / 0.1), 3);
        assert_eq!(intervals(f64::NAN), 1);
        assert_eq!(intervals(f64::INFINITY), MAX_INTERVALS);
    }
}
