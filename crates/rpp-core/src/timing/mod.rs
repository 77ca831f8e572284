//! Time-optimal time parameterisation of a joint-space path under per-joint velocity and
//! acceleration limits: TOTG, T. Kunz and M. Stilman, "Time-optimal trajectory generation for path
//! following with bounded acceleration and velocity", RSS 2012.
//!
//! The structure is the paper's:
//! - [`path`] (§III): the polyline through the waypoints, each corner replaced by a circular blend
//!   that stays within `max_deviation` of it (radius bounded by half of each adjacent segment).
//!   Collinear corners get no blend; a corner that cannot be blended (a reversal, or
//!   `max_deviation == 0`) is a *stop*: the trajectory comes to rest there and the path on each
//!   side is timed on its own.
//! - [`phase_plane`] (§IV–VI): the acceleration and velocity limit curves in the `(s, ṡ)` plane,
//!   forward integration with the largest path acceleration, switching points, backward
//!   integration with the smallest, at rest at both ends.
//!
//! The result, [`Timed`], is exact between its knots: `s(t)` is piecewise quadratic, so
//! [`Timed::sample`] returns `q(s(t))` with the consistent `q̇ = f'(s) ṡ` and
//! `q̈ = f'(s) s̈ + f''(s) ṡ²`.
//!
//! **Limits.** The integration chooses each step's path acceleration at the step's start (as the
//! paper does); on a blend `f'` turns during the step, so the joint acceleration at its end can be
//! off by about the turn (≤ 1e-3 rad per step, see `MAX_TURN_PER_STEP`; an iterated corrector
//! re-chooses it so that the step's end is within the bounds too). After integration the
//! trajectory is checked at five points of every step, and if any ratio exceeds 1 the whole
//! trajectory is slowed uniformly in time by the factor that brings the worst ratio to 1
//! ([`Timed::time_stretch`]); straight segments need no stretch. The reported
//! [`Timed::max_velocity_ratio`] and [`Timed::max_acceleration_ratio`] are those checks after the
//! stretch (≤ 1 up to rounding); between check points the excess is second order in the step.
//!
//! **Cost.** Proportional to the number of integration steps: about `duration / time_step` on
//! straight stretches, more on blends (where the step is shortened to bound the tangent's turn).
//! On a dense path nearly every blend has a switching point and long stretches decelerate below
//! the limit curve; there the paper's loop (backward from the next switching point, forward, hit
//! again) integrates each lower backward curve over the ones before it, quadratic in the number of
//! switching points (172,000 steps for the 1,000-sample benchmark path). Before integrating from a
//! switching point, the solver therefore checks whether the next one's backward curve passes below
//! it (a short integration over the gap between them) and skips it if so: backward curves never
//! cross (§V), so the skipped curve could never be part of the profile, and the result is the same
//! (8,300 steps on that path, bit-identical duration). `benches/timing.rs`, old and new builds
//! alternated in one session on a shared 2-core machine: 1,000 samples 32–40 ms → 4.6–6.8 ms,
//! 200 samples 6.5–9.1 ms → 3.0–3.8 ms. What remains is per blend (the switching-point search,
//! with central-difference slopes of the limit curve) and per step (bounds, corrector, the
//! five-point check). The path derivatives of the last point are memoised, the limit curves are
//! not cached per segment.

mod path;
mod phase_plane;

use crate::error::{Result, RppError};
use path::{Corner, Path, Q};
use phase_plane::Plane;

/// Consecutive waypoints closer than this (Euclidean joint-space distance, radians) are merged.
pub const DUPLICATE_DISTANCE: f64 = 1e-9;

/// Per-joint limits, symmetric about zero.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// Largest `|q̇_j|` of each joint, rad/s, finite and > 0.
    pub max_velocity: [f64; 6],
    /// Largest `|q̈_j|` of each joint, rad/s², finite and > 0.
    pub max_acceleration: [f64; 6],
}

/// Tuning of TOTG.
#[derive(Clone, Debug, PartialEq)]
pub struct TimingOptions {
    /// Largest distance (joint space, Euclidean, radians) between a corner waypoint and the blend
    /// that cuts it (the paper's δ). Finite and ≥ 0; 0 follows the polyline exactly and stops at
    /// every corner that is not collinear. Default 1e-3.
    pub max_deviation: f64,
    /// Integration time step, seconds, finite and > 0 (shortened automatically on tight blends).
    /// Duration errors are of the order of this step times the number of switching points;
    /// default 1e-3.
    pub time_step: f64,
}

impl Default for TimingOptions {
    fn default() -> Self {
        TimingOptions { max_deviation: 1e-3, time_step: 1e-3 }
    }
}

/// A knot of the timed profile: from here to the next knot, `s̈ = acc` is constant.
#[derive(Clone, Copy, Debug)]
struct Knot {
    t: f64,
    s: f64,
    v: f64,
    acc: f64,
    seg: usize,
}

/// A stretch of the trajectory between two rests.
#[derive(Clone, Debug)]
struct Part {
    path: Path,
    /// Time at the part's start (its first knot has `t = t0`).
    t0: f64,
    knots: Vec<Knot>,
}

impl Part {
    fn duration(&self) -> f64 {
        self.knots.last().map_or(0.0, |k| k.t - self.t0)
    }

    /// Whether the piece from knot `i` to knot `i + 1` lies on a blend arc.
    fn is_arc(&self, i: usize) -> bool {
        matches!(self.path.segments[self.knots[i].seg].shape, path::Shape::Arc { .. })
    }

    /// `(s, ṡ, s̈, segment)` at absolute time `t` within the part.
    fn state(&self, t: f64) -> (f64, f64, f64, usize) {
        let i = self.knots.partition_point(|k| k.t <= t).saturating_sub(1).min(self.knots.len() - 1);
        let k = self.knots[i];
        if i + 1 == self.knots.len() {
            return (k.s, 0.0, 0.0, k.seg);
        }
        let tau = (t - k.t).max(0.0);
        let next = self.knots[i + 1];
        let s = (k.s + k.v * tau + 0.5 * k.acc * tau * tau).clamp(k.s, next.s);
        let v = (k.v + k.acc * tau).max(0.0);
        (s, v, k.acc, k.seg)
    }

    /// Time (absolute) at which the part passes path position `s`.
    fn time_at(&self, s: f64) -> f64 {
        let i = self.knots.partition_point(|k| k.s <= s).saturating_sub(1).min(self.knots.len() - 1);
        let k = self.knots[i];
        if i + 1 == self.knots.len() {
            return k.t;
        }
        let ds = (s - k.s).max(0.0);
        // Solve k.s + v τ + a τ²/2 = s in the cancellation-free form τ = 2Δs / (v + √(v² + 2aΔs)).
        let den = k.v + (k.v * k.v + 2.0 * k.acc * ds).max(0.0).sqrt();
        let tau = if den > 0.0 { 2.0 * ds / den } else { 0.0 };
        (k.t + tau).min(self.knots[i + 1].t)
    }
}

/// A time-parameterised trajectory: the blended path and its time-optimal timing.
#[derive(Clone, Debug)]
pub struct Timed {
    parts: Vec<Part>,
    /// The configuration for a trajectory without motion (and before the first part).
    start: Q,
    end: Q,
    duration: f64,
    waypoint_times: Vec<f64>,
    max_velocity_ratio: f64,
    max_acceleration_ratio: f64,
    time_stretch: f64,
    fallbacks: usize,
    max_velocity: Q,
    max_acceleration: Q,
}

fn invalid(msg: impl Into<String>) -> RppError {
    RppError::InvalidInput(msg.into())
}

/// Times `waypoints` (joint configurations, radians, in execution order) time-optimally along
/// their blended path within `limits`, starting and ending at rest (TOTG, see the module docs).
///
/// Consecutive waypoints within [`DUPLICATE_DISTANCE`] of each other are merged (they get the same
/// time); a single waypoint, or all identical, gives a trajectory of duration 0.
///
/// # Errors
/// [`RppError::InvalidInput`] when there is no waypoint, a waypoint coordinate is not finite, a
/// limit is not finite and > 0, `max_deviation` is not finite and ≥ 0, `time_step` is not finite
/// and > 0, or the integration fails to finish (a runaway guard, not expected).
pub fn time_parameterize(waypoints: &[[f64; 6]], limits: &Limits, options: &TimingOptions) -> Result<Timed> {
    if waypoints.is_empty() {
        return Err(invalid("time_parameterize: no waypoints"));
    }
    if let Some((i, _)) = waypoints.iter().enumerate().find(|(_, q)| q.iter().any(|x| !x.is_finite())) {
        return Err(invalid(format!("time_parameterize: waypoint {i} is not finite")));
    }
    for j in 0..6 {
        let (v, a) = (limits.max_velocity[j], limits.max_acceleration[j]);
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(format!(
                "time_parameterize: max_velocity of joint {} must be finite and > 0, got {v}",
                j + 1
            )));
        }
        if !(a.is_finite() && a > 0.0) {
            return Err(invalid(format!(
                "time_parameterize: max_acceleration of joint {} must be finite and > 0, got {a}",
                j + 1
            )));
        }
    }
    if !(options.max_deviation.is_finite() && options.max_deviation >= 0.0) {
        return Err(invalid(format!(
            "time_parameterize: max_deviation must be finite and >= 0, got {}",
            options.max_deviation
        )));
    }
    if !(options.time_step.is_finite() && options.time_step > 0.0) {
        return Err(invalid(format!("time_parameterize: time_step must be finite and > 0, got {}", options.time_step)));
    }

    // Merge consecutive duplicates; `index[i]` is the merged point of waypoint i.
    let mut points: Vec<Q> = Vec::with_capacity(waypoints.len());
    let mut index = Vec::with_capacity(waypoints.len());
    for q in waypoints {
        if points.last().is_none_or(|p| path::norm(&path::sub(q, p)) > DUPLICATE_DISTANCE) {
            points.push(*q);
        }
        index.push(points.len() - 1);
    }

    // Corners, and the parts between stops: part p covers merged points bounds[p]..=bounds[p+1].
    let n = points.len();
    let corners: Vec<Corner> = (1..n.saturating_sub(1))
        .map(|i| path::corner(&points[i - 1], &points[i], &points[i + 1], options.max_deviation))
        .collect();
    let mut bounds = vec![0usize];
    for (c, corner) in corners.iter().enumerate() {
        if matches!(corner, Corner::Stop) {
            bounds.push(c + 1);
        }
    }
    bounds.push(n - 1);

    let mut parts = Vec::new();
    let mut fallbacks = 0;
    let mut t0 = 0.0;
    // (part, index within part) of each merged point; a stop belongs to the part it ends.
    let mut where_ = vec![(usize::MAX, 0usize); n];
    if n >= 2 {
        for w in bounds.windows(2) {
            let (a, b) = (w[0], w[1]);
            let path = Path::new(&points[a..=b], &corners[a..b.saturating_sub(1)]);
            for (i, item) in where_.iter_mut().enumerate().take(b + 1).skip(a) {
                if item.0 == usize::MAX {
                    *item = (parts.len(), i - a);
                }
            }
            let profile = Plane::new(&path, limits.max_velocity, limits.max_acceleration, options.time_step)
                .solve()
                .map_err(|e| invalid(format!("time_parameterize: {e}")))?;
            fallbacks += profile.fallbacks;
            let knots = to_knots(&path, &profile.knots, t0)?;
            let part = Part { path, t0, knots };
            t0 += part.duration();
            parts.push(part);
        }
    }

    let mut timed = Timed {
        parts,
        start: points[0],
        end: points[n - 1],
        duration: t0,
        waypoint_times: Vec::new(),
        max_velocity_ratio: 0.0,
        max_acceleration_ratio: 0.0,
        time_stretch: 1.0,
        fallbacks,
        max_velocity: limits.max_velocity,
        max_acceleration: limits.max_acceleration,
    };
    let mut angles = Angles::default();
    let (vr, ar) = timed.measure_ratios(&mut angles, Sines::Record);
    let stretch = vr.max(ar.sqrt()).max(1.0);
    if stretch > 1.0 {
        timed.stretch(stretch);
    }
    // Unstretched, a second measurement would repeat the first exactly.
    let (vr, ar) = if stretch > 1.0 { timed.measure_ratios(&mut angles, Sines::Reuse) } else { (vr, ar) };
    timed.max_velocity_ratio = vr;
    timed.max_acceleration_ratio = ar;
    timed.time_stretch = stretch;

    let merged_times: Vec<f64> = (0..n)
        .map(|i| {
            let (p, k) = where_[i];
            if p == usize::MAX {
                return 0.0;
            }
            let part = &timed.parts[p];
            part.time_at(part.path.waypoint_s[k])
        })
        .collect();
    let mut last = 0.0f64;
    timed.waypoint_times = index
        .iter()
        .map(|&i| {
            last = last.max(merged_times[i]).min(timed.duration);
            last
        })
        .collect();
    if let Some(t) = timed.waypoint_times.last_mut() {
        *t = timed.duration;
    }
    Ok(timed)
}

/// Times the phase-plane knots: `Δt = 2 Δs / (ṡ₀ + ṡ₁)` for constant `s̈` on each piece.
fn to_knots(path: &Path, pts: &[phase_plane::Pt], t0: f64) -> Result<Vec<Knot>> {
    let mut knots: Vec<Knot> = Vec::with_capacity(pts.len());
    let mut t = t0;
    for p in pts {
        if let Some(prev) = knots.last_mut() {
            let ds = p.s - prev.s;
            if ds.is_nan() || ds <= 0.0 {
                continue;
            }
            let den = prev.v + p.v;
            if den.is_nan() || den <= 0.0 {
                return Err(invalid("time_parameterize: the profile stalls (zero speed inside the path)"));
            }
            let dt = 2.0 * ds / den;
            prev.acc = (p.v - prev.v) / dt;
            prev.seg = path.seg_at(prev.s + 0.5 * ds);
            t += dt;
        }
        knots.push(Knot { t, s: p.s, v: p.v, acc: 0.0, seg: path.segments.len() - 1 });
    }
    if let Some(k) = knots.last_mut() {
        k.v = 0.0;
    }
    Ok(knots)
}

impl Timed {
    /// Total time, seconds, from rest at the first waypoint to rest at the last.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The time (s) at which the trajectory passes each input waypoint — at the blend's point
    /// nearest to it (the arc's midpoint) when a blend cuts its corner. One entry per input
    /// waypoint (merged duplicates share a time), non-decreasing, first 0, last `duration()`.
    pub fn waypoint_times(&self) -> &[f64] {
        &self.waypoint_times
    }

    /// `(q, q̇, q̈)` at time `t` (s): radians, rad/s, rad/s². Before 0 (or for a NaN `t`) the start
    /// at rest, after `duration()` the end at rest. The three are consistent: `q̇ = dq/dt` and
    /// `q̈ = dq̇/dt` exactly between knots (`q̈` jumps at knots, as bang-bang control does).
    pub fn sample(&self, t: f64) -> ([f64; 6], [f64; 6], [f64; 6]) {
        let zero = [0.0; 6];
        if t.is_nan() || t <= 0.0 || self.parts.is_empty() {
            return (self.start, zero, zero);
        }
        if t >= self.duration {
            return (self.end, zero, zero);
        }
        let p = self.parts.partition_point(|p| p.t0 <= t).saturating_sub(1);
        let part = &self.parts[p];
        let (s, v, a, k) = part.state(t);
        let seg = &part.path.segments[k];
        let q = seg.config(s);
        let (d1, d2) = seg.derivs(s);
        (q, std::array::from_fn(|j| d1[j] * v), std::array::from_fn(|j| d1[j] * a + d2[j] * v * v))
    }

    /// Largest `|q̇_j| / max_velocity_j` over the trajectory, checked at five points of every
    /// integration step (≤ 1 up to rounding; see the module docs for between-point accuracy).
    pub fn max_velocity_ratio(&self) -> f64 {
        self.max_velocity_ratio
    }

    /// Largest `|q̈_j| / max_acceleration_j`, checked as [`Timed::max_velocity_ratio`].
    pub fn max_acceleration_ratio(&self) -> f64 {
        self.max_acceleration_ratio
    }

    /// The factor (≥ 1) by which the integrated timing was slowed uniformly to bring every checked
    /// ratio to ≤ 1 (see the module docs); 1 when no check exceeded its limit. A value much above
    /// 1 would mean the integration went wrong somewhere; the trajectory is still within limits.
    pub fn time_stretch(&self) -> f64 {
        self.time_stretch
    }

    /// How many numerical fallbacks the integration took (a backward curve above the limit curve,
    /// a forward curve stalled at a switching point, …). 0 on a well-conditioned input;
    /// diagnostic only.
    #[doc(hidden)]
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }

    /// Slows the timing uniformly by `c`: `t → c t`, `ṡ → ṡ / c`, `s̈ → s̈ / c²`.
    fn stretch(&mut self, c: f64) {
        for part in &mut self.parts {
            part.t0 *= c;
            for k in &mut part.knots {
                k.t *= c;
                k.v /= c;
                k.acc /= c * c;
            }
        }
        self.duration = self.parts.last().map_or(0.0, |p| p.knots.last().map_or(p.t0, |k| k.t));
    }

    /// `(max |q̇_j|/vmax_j, max |q̈_j|/amax_j)` at τ = 0, ¼, ½, ¾, 1 of every piece.
    ///
    /// The pieces are measured in parallel: a maximum of non-negative values does not depend on
    /// the order it is taken in, so the result is the same on any number of threads. `sines` says
    /// whether the arc points' `sin_cos` are recorded or taken from a recording ([`Angles`]).
    fn measure_ratios(&self, angles: &mut Angles, sines: Sines) -> (f64, f64) {
        use rayon::prelude::*;
        let max2 = |a: (f64, f64), b: (f64, f64)| (a.0.max(b.0), a.1.max(b.1));
        let pieces = |part: &Part| part.knots.len().saturating_sub(1);
        // One list per chunk of every part: a recording of another shape (or none) is brought to
        // this one, so that no piece goes unmeasured (a piece without entries computes its sines).
        let chunks: Vec<usize> = self.parts.iter().map(|p| pieces(p).div_ceil(MEASURE_CHUNK)).collect();
        if let Sines::Record = sines {
            angles.parts.clear();
        }
        angles.parts.resize_with(chunks.len(), Vec::new);
        for (lists, &n) in angles.parts.iter_mut().zip(&chunks) {
            lists.resize_with(n, Vec::new);
        }
        self.parts
            .iter()
            .zip(angles.parts.iter_mut())
            .map(|(part, chunks)| {
                // Chunks of pieces, each measured in order with its own last point.
                chunks
                    .par_iter_mut()
                    .enumerate()
                    .map(|(c, rec)| {
                        let range = c * MEASURE_CHUNK..((c + 1) * MEASURE_CHUNK).min(pieces(part));
                        if let Sines::Record = sines {
                            rec.reserve(range.len());
                        }
                        let (mut r, mut last, mut arcs, mut spare) = ((0.0, 0.0), None, 0, NO_ANGLES);
                        for i in range {
                            let slot = if !part.is_arc(i) {
                                &mut spare
                            } else {
                                arcs += 1;
                                match sines {
                                    Sines::Record => {
                                        rec.push(NO_ANGLES);
                                        rec.last_mut().expect("just pushed")
                                    }
                                    // (Short of entries, the piece computes its own sines.)
                                    Sines::Reuse => rec.get_mut(arcs - 1).unwrap_or(&mut spare),
                                }
                            };
                            r = self.piece_ratios(part, i, r, &mut last, raise, slot, sines);
                        }
                        r
                    })
                    .reduce(|| (0.0, 0.0), max2)
            })
            .fold((0.0, 0.0), max2)
    }

    /// [`Timed::measure_ratios`] over the piece from knot `i` to knot `i + 1` of `part`, raising
    /// the running maxima `(vr, ar)` by `raise(r, x, m) = max(r, x / m)`. `last` carries the
    /// derivatives of the previous piece's last point from one piece to the next ([`LastDerivs`]);
    /// `slot` records or supplies the `sin_cos` of the points at τ = ¼, ½, ¾, 1 ([`Angles`]).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn piece_ratios(
        &self,
        part: &Part,
        i: usize,
        (mut vr, mut ar): (f64, f64),
        last: &mut LastDerivs,
        raise: impl Fn(f64, f64, f64) -> f64,
        slot: &mut [Angle; 4],
        sines: Sines,
    ) -> (f64, f64) {
        let (k, next) = (part.knots[i], part.knots[i + 1]);
        let seg = &part.path.segments[k.seg];
        let h = next.t - k.t;
        if let path::Shape::Line { dir, .. } = &seg.shape {
            // f' is constant and f'' = 0: |q̇| is largest at an end of the piece (ṡ is
            // linear in τ) and |q̈| = |f'| |s̈| is constant, so the ends decide.
            let v = k.v.max((k.v + k.acc * h).max(0.0));
            for j in 0..6 {
                vr = raise(vr, (dir[j] * v).abs(), self.max_velocity[j]);
                ar = raise(ar, (dir[j] * k.acc).abs(), self.max_acceleration[j]);
            }
            return (vr, ar);
        }
        // The five points first, and the four angles that may need a `sin_cos` (they are
        // independent: their divisions overlap instead of each waiting for the last `sin_cos`).
        let tau = [0.0, 0.25, 0.5, 0.75, 1.0].map(|f| f * h);
        let at = tau.map(|tau| (k.s + k.v * tau + 0.5 * k.acc * tau * tau).clamp(k.s, next.s));
        let angles = seg.arc_angles(&[at[1], at[2], at[3], at[4]]);
        let (mut tv, mut ta) = (raise_below(vr, &self.max_velocity), raise_below(ar, &self.max_acceleration));
        for (n, f) in [0.0, 0.25, 0.5, 0.75, 1.0].into_iter().enumerate() {
            let (tau, s) = (tau[n], at[n]);
            let v = (k.v + k.acc * tau).max(0.0);
            // Only the first point can be the last piece's last one (the others lie inside).
            let reuse = f == 0.0 && matches!(last, Some((sk, sb, ..)) if *sk == k.seg && *sb == s.to_bits());
            let (d1, d2) = match last {
                Some((_, _, d1, d2)) if reuse => (*d1, *d2),
                _ if n == 0 => seg.derivs(s),
                _ => {
                    let angle = angles[n - 1];
                    let sc = match sines {
                        Sines::Reuse if slot[n - 1].0 == angle.to_bits() => (slot[n - 1].1, slot[n - 1].2),
                        Sines::Reuse => angle.sin_cos(),
                        Sines::Record => {
                            let sc = angle.sin_cos();
                            slot[n - 1] = (angle.to_bits(), sc.0, sc.1);
                            sc
                        }
                    };
                    seg.arc_derivs(sc)
                }
            };
            if f == 1.0 {
                *last = Some((k.seg, s.to_bits(), d1, d2));
            }
            let xv: path::Q = std::array::from_fn(|j| (d1[j] * v).abs());
            let xa: path::Q = std::array::from_fn(|j| (d1[j] * k.acc + d2[j] * v * v).abs());
            // Most points raise nothing: one vector test of all twelve filters instead of twelve
            // branches (a point that passes it would be left unchanged by every `raise`).
            if below_all(&xv, &tv) && below_all(&xa, &ta) {
                continue;
            }
            for j in 0..6 {
                vr = raise(vr, xv[j], self.max_velocity[j]);
                ar = raise(ar, xa[j], self.max_acceleration[j]);
            }
            (tv, ta) = (raise_below(vr, &self.max_velocity), raise_below(ar, &self.max_acceleration));
        }
        (vr, ar)
    }
}

/// The `sin_cos` of the arc points of the first measurement, four per arc piece (τ = ¼, ½, ¾,
/// 1), each with its angle's bits. The stretch that follows the first measurement scales `ṡ`,
/// `s̈` and `t`, so the second measurement's points are the first's in exact arithmetic, and
/// after rounding about two thirds of them are the same bits (a piece's duration is a difference
/// of stretched times, rounded at their scale, which moves the others by an ulp or so). Where the
/// angle's bits are the same, `sin_cos` is the same and is taken from here: a third of the second
/// measurement's `sin_cos` are left (exp1: 28.6 M instead of 30.8 M instructions for both).
///
/// Kept per part and per chunk of [`MEASURE_CHUNK`] pieces, the arc pieces in order (the stretch
/// changes no segment, so both measurements see the same arcs), each chunk's list filled by the
/// task that measures it. One array for all pieces (1.4 MB on fp) came fresh from the system on
/// every plan and took about 1 ms of page faults to fill; a chunk's list (at most 48 kB) comes
/// from the allocator's heap, which the planning before it has already touched.
#[derive(Default)]
struct Angles {
    parts: Vec<Vec<Vec<[Angle; 4]>>>,
}

/// `(σ/r as bits, sin, cos)` of one measured arc point (`u64::MAX` bits: none recorded).
type Angle = (u64, f64, f64);

/// A piece's slots with nothing recorded.
const NO_ANGLES: [Angle; 4] = [(u64::MAX, 0.0, 0.0); 4];

/// Whether a measurement records its arc points' `sin_cos` or takes them from a recording.
#[derive(Clone, Copy)]
enum Sines {
    Record,
    Reuse,
}

/// `(segment, s as bits, f'(s), f''(s))` of the last point a measurement evaluated. The next
/// piece's first point (τ = 0, its knot) is the same point whenever the last one was clamped to
/// that knot on the same segment: 89 % of the pieces on arcs of exp1, fp and exp3, each saving a
/// `sin_cos`. `f'` and `f''` are a function of the segment and `s`, so reusing them is exact.
type LastDerivs = Option<(usize, u64, path::Q, path::Q)>;

/// Pieces per parallel task of [`Timed::measure_ratios`] (a piece costs about 0.2 µs).
const MEASURE_CHUNK: usize = 512;

/// `max(r, x / m)` for `x ≥ 0` (or NaN) and a finite `m > 0`, bit for bit, dividing only when the
/// quotient can matter: `x < fl(fl(r m) (1 − 2⁻⁵⁰))` implies `x < r m` exactly (each rounding is
/// within a factor `1 + 2⁻⁵³`), so `x / m < r` and its rounding is at most `r`. Most of a
/// time-optimal trajectory is at some limit, so `r` is near 1 early and nearly every division
/// (the measurement's main cost) is skipped.
#[inline(always)]
fn raise(r: f64, x: f64, m: f64) -> f64 {
    if x < threshold(r, m) {
        r
    } else {
        r.max(x / m)
    }
}

/// [`raise`]'s filter `fl(fl(r m) (1 − 2⁻⁵⁰))`: `x` below it leaves `raise(r, x, m) = r`.
#[inline(always)]
fn threshold(r: f64, m: f64) -> f64 {
    const BELOW: f64 = 1.0 - 1.0 / (1u64 << 50) as f64;
    r * m * BELOW
}

/// [`threshold`] for the six joints, the vector that [`below_all`] tests a point against.
#[inline(always)]
fn raise_below(r: f64, m: &path::Q) -> path::Q {
    m.map(|m| threshold(r, m))
}

/// Whether `x[j] < t[j]` for every joint (false where either is NaN), as three SSE2 comparisons
/// (baseline on x86-64) and one mask instead of six branches.
#[inline(always)]
fn below_all(x: &path::Q, t: &path::Q) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_and_pd, _mm_cmplt_pd, _mm_loadu_pd, _mm_movemask_pd};
        // SAFETY: SSE2 is baseline on x86-64; the loads read elements 0..6 of six-element arrays.
        unsafe {
            let lt = |i: usize| _mm_cmplt_pd(_mm_loadu_pd(x.as_ptr().add(i)), _mm_loadu_pd(t.as_ptr().add(i)));
            _mm_movemask_pd(_mm_and_pd(_mm_and_pd(lt(0), lt(2)), lt(4))) == 0b11
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let mut all = true;
        for j in 0..6 {
            all &= x[j] < t[j];
        }
        all
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// One piece's measurement as it was before the division filter and the reuse of the last
    /// point's derivatives: every point evaluated, every quotient divided.
    fn piece_plain(t: &Timed, part: &Part, i: usize) -> (f64, f64) {
        let (k, next) = (part.knots[i], part.knots[i + 1]);
        let seg = &part.path.segments[k.seg];
        let h = next.t - k.t;
        let fs: &[f64] =
            if matches!(seg.shape, path::Shape::Line { .. }) { &[0.0, 1.0] } else { &[0.0, 0.25, 0.5, 0.75, 1.0] };
        let (mut vr, mut ar) = (0.0f64, 0.0f64);
        for &f in fs {
            let tau = f * h;
            let s = (k.s + k.v * tau + 0.5 * k.acc * tau * tau).clamp(k.s, next.s);
            let v = (k.v + k.acc * tau).max(0.0);
            let (d1, d2) = seg.derivs(s);
            for j in 0..6 {
                vr = vr.max((d1[j] * v).abs() / t.max_velocity[j]);
                ar = ar.max((d1[j] * k.acc + d2[j] * v * v).abs() / t.max_acceleration[j]);
            }
        }
        (vr, ar)
    }

    /// The whole measurement, [`piece_plain`] over the pieces in order on one thread.
    fn measure_plain(t: &Timed) -> (f64, f64) {
        let max2 = |a: (f64, f64), b: (f64, f64)| (a.0.max(b.0), a.1.max(b.1));
        t.parts
            .iter()
            .flat_map(|part| (0..part.knots.len() - 1).map(move |i| piece_plain(t, part, i)))
            .fold((0.0, 0.0), max2)
    }

    /// The first `n` of 300 points along a wavy curve, timed (with a reversal after point 150, which
    /// the path cannot blend: a stop, so two parts, when `n` reaches it).
    fn wavy_timed(n: usize) -> Timed {
        let mut pts: Vec<[f64; 6]> = (0..n)
            .map(|i| {
                let u = i as f64 / 299.0;
                [1.5 * u, 0.8 * (9.0 * u).sin(), -0.6 * u * u, 0.4 * (5.0 * u).cos(), 0.3 * u, -0.2 * (7.0 * u).sin()]
            })
            .collect();
        if n > 151 {
            // Back along the incoming segment.
            let (a, b) = (pts[149], pts[150]);
            pts.insert(151, std::array::from_fn(|j| b[j] - 0.5 * (b[j] - a[j])));
        }
        let limits =
            Limits { max_velocity: [2.0, 2.0, 2.0, 3.0, 3.0, 3.0], max_acceleration: [4.0, 4.0, 4.0, 8.0, 8.0, 8.0] };
        time_parameterize(&pts, &limits, &TimingOptions { max_deviation: 1e-4, time_step: 1e-3 }).unwrap()
    }

    /// A dense wavy path (many arcs, several thousand pieces) with a stop in the middle.
    fn wavy() -> Timed {
        wavy_timed(300)
    }

    /// The first third of [`wavy`]'s path alone: one part, fewer pieces.
    fn wavy_short() -> Timed {
        wavy_timed(100)
    }

    proptest! {
        #[test]
        fn raise_is_max_of_the_quotient(r in 0.0f64..4.0, x in 0.0f64..8.0, m in 1e-3f64..50.0, near in 0u8..3) {
            // Also quotients within a few ulps of r, where the filter must not decide wrongly.
            let x = match near { 0 => x, 1 => r * m, _ => f64::from_bits((r * m).to_bits() + 1) };
            prop_assert_eq!(raise(r, x, m).to_bits(), r.max(x / m).to_bits());
        }
    }

    proptest! {
        #[test]
        fn below_all_is_every_scalar_comparison(
            x in proptest::array::uniform6(prop_oneof![0.0f64..4.0, Just(f64::NAN), Just(f64::INFINITY)]),
            t in proptest::array::uniform6(prop_oneof![0.0f64..4.0, Just(f64::NAN)]),
            equal in proptest::array::uniform6(any::<bool>()),
        ) {
            // Equal pairs too, where `<` must say no.
            let x: path::Q = std::array::from_fn(|j| if equal[j] { t[j] } else { x[j] });
            prop_assert_eq!(below_all(&x, &t), (0..6).all(|j| x[j] < t[j]));
        }
    }

    #[test]
    fn below_all_fails_on_any_one_lane() {
        let t = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let x = t.map(|t| t * 0.5);
        assert!(below_all(&x, &t));
        for j in 0..6 {
            for (xj, tj) in [(t[j], t[j]), (t[j] * 2.0, t[j]), (f64::NAN, t[j]), (x[j], f64::NAN)] {
                let (mut x, mut t) = (x, t);
                (x[j], t[j]) = (xj, tj);
                assert!(!below_all(&x, &t), "lane {j}: {xj} against {tj}");
            }
        }
    }

    #[test]
    fn raise_edge_cases() {
        for (r, x, m) in [(0.0, 0.0, 1.0), (1.0, f64::NAN, 2.0), (1.0, f64::INFINITY, 2.0), (f64::INFINITY, 3.0, 1.0)] {
            assert_eq!(raise(r, x, m).to_bits(), r.max(x / m).to_bits(), "{r} {x} {m}");
        }
    }

    #[test]
    fn measurement_is_the_plain_one_on_any_thread_count() {
        let timed = wavy();
        let knots: usize = timed.parts.iter().map(|p| p.knots.len()).sum();
        assert!(timed.parts.len() >= 2 && knots > 4 * MEASURE_CHUNK, "{} parts, {knots} knots", timed.parts.len());
        let plain = measure_plain(&timed);
        assert!(plain.0 > 0.5 && plain.1 > 0.5, "{plain:?}");
        let bits = |r: (f64, f64)| (r.0.to_bits(), r.1.to_bits());
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut angles = Angles::default();
            let got = pool.install(|| timed.measure_ratios(&mut angles, Sines::Record));
            assert_eq!(bits(got), bits(plain), "{threads} threads");
        }
    }

    #[test]
    fn the_second_measurement_takes_the_first_ones_sines_and_is_the_plain_one() {
        let timed = wavy();
        let mut angles = Angles::default();
        timed.measure_ratios(&mut angles, Sines::Record);
        let mut stretched = timed.clone();
        stretched.stretch(1.0 + 3e-4);
        let plain = measure_plain(&stretched);
        let bits = |r: (f64, f64)| (r.0.to_bits(), r.1.to_bits());
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let got = pool.install(|| stretched.measure_ratios(&mut angles, Sines::Reuse));
            assert_eq!(bits(got), bits(plain), "{threads} threads");
        }
        // Most points of the second measurement are recorded ones (same angle bits)...
        let (mut recorded, mut same) = (0, 0);
        for (part, chunks) in stretched.parts.iter().zip(&angles.parts) {
            // One entry per arc piece, in order across the chunks.
            let mut slots = chunks.iter().flatten();
            for i in 0..part.knots.len() - 1 {
                if !part.is_arc(i) {
                    continue;
                }
                let slot = slots.next().expect("an entry for every arc piece");
                let (k, next) = (part.knots[i], part.knots[i + 1]);
                for (n, f) in [0.25, 0.5, 0.75, 1.0].into_iter().enumerate() {
                    if slot[n].0 != u64::MAX {
                        let tau = f * (next.t - k.t);
                        let s = (k.s + k.v * tau + 0.5 * k.acc * tau * tau).clamp(k.s, next.s);
                        recorded += 1;
                        same += usize::from(part.path.segments[k.seg].arc_angle(s).to_bits() == slot[n].0);
                    }
                }
            }
            assert!(slots.next().is_none(), "entries beyond the arc pieces");
        }
        assert!(recorded > 4 * MEASURE_CHUNK && same * 3 > recorded * 2 - recorded / 10, "{same} of {recorded} points");
        // ...and the recording is what it uses: with the sines spoilt (the angles kept) it moves.
        let mut spoilt = angles;
        for a in spoilt.parts.iter_mut().flatten().flatten().flatten() {
            (a.1, a.2) = (a.1 * 0.5, a.2 * 0.5);
        }
        let got = stretched.measure_ratios(&mut spoilt, Sines::Reuse);
        assert_ne!(bits(got), bits(plain), "spoilt sines changed nothing");
        // Without a recording, or with one of another trajectory, every piece is still measured.
        let got = stretched.measure_ratios(&mut Angles::default(), Sines::Reuse);
        assert_eq!(bits(got), bits(plain), "no recording");
        let mut short = Angles::default();
        wavy_short().measure_ratios(&mut short, Sines::Record);
        let got = stretched.measure_ratios(&mut short, Sines::Reuse);
        assert_eq!(bits(got), bits(plain), "another trajectory's recording");
    }

    #[test]
    fn every_piece_is_the_plain_one_with_the_last_point_reused() {
        let timed = wavy();
        let plain = |r: f64, x: f64, m: f64| r.max(x / m);
        let (mut pieces, mut reused) = (0, 0);
        for part in &timed.parts {
            let mut last = None;
            for i in 0..part.knots.len() - 1 {
                let carried = last;
                let mut slot = [(u64::MAX, 0.0, 0.0); 4];
                let got = timed.piece_ratios(part, i, (0.0, 0.0), &mut last, plain, &mut slot, Sines::Record);
                let want = piece_plain(&timed, part, i);
                assert_eq!((got.0.to_bits(), got.1.to_bits()), (want.0.to_bits(), want.1.to_bits()), "piece {i}");
                // Taken from the recording, the same piece is measured the same.
                let mut again = carried;
                let got = timed.piece_ratios(part, i, (0.0, 0.0), &mut again, plain, &mut slot, Sines::Reuse);
                assert_eq!((got.0.to_bits(), got.1.to_bits()), (want.0.to_bits(), want.1.to_bits()), "piece {i}");
                let k = part.knots[i];
                if matches!(part.path.segments[k.seg].shape, path::Shape::Arc { .. }) {
                    pieces += 1;
                    reused += usize::from(matches!(carried, Some((sk, sb, ..)) if sk == k.seg && sb == k.s.to_bits()));
                }
            }
        }
        // The reuse is exercised (most arc pieces start where the last one ended).
        assert!(reused * 2 > pieces, "{reused} of {pieces} arc pieces reused the last point");
    }
}
