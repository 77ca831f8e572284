//! Phase-plane integration of TOTG (Kunz & Stilman 2012, §IV–VI): the limit curves in the
//! `(s, ṡ)` plane, the switching points, and the forward/backward integration that builds the
//! time-optimal `ṡ(s)` profile.
//!
//! Notation of the paper: `f'(s)`, `f''(s)` the path derivatives, `q̇ = f'(s) ṡ` and
//! `q̈ = f'(s) s̈ + f''(s) ṡ²` (§IV). Each joint `i` bounds `s̈` to an interval (§IV-B):
//! `(−q̈maxᵢ − f''ᵢ ṡ²)/f'ᵢ ≤ s̈ ≤ (q̈maxᵢ − f''ᵢ ṡ²)/f'ᵢ` for `f'ᵢ > 0` (ends swapped for `f'ᵢ < 0`);
//! `s̈_min(s, ṡ)`, `s̈_max(s, ṡ)` are the intersection's ends. The profile is a list of knots
//! `(s, ṡ)` with constant `s̈` between neighbours (so `ṡ²` is linear in `s` on every piece, which
//! makes intersections exact), and no piece straddles a segment boundary of the path, where `f''`
//! jumps.

use super::path::{div_pairs, Path, Segment, Shape, Q};
use rayon::prelude::*;
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::OnceLock;

/// `|f'ᵢ|` at or below this counts as zero (the joint does not move along the path there; it is
/// bounded only through the acceleration limit curve's `√(q̈maxᵢ / |f''ᵢ|)` term).
const ZERO_DERIV: f64 = 1e-12;

/// Largest rotation of the tangent (radians) along an arc within one integration step. The paper
/// integrates with a fixed time step; on a blend of radius `r` a step of `ṡ Δt` turns `f'` by
/// `ṡ Δt / r`, and the acceleration chosen at the start of the step is off by about that fraction
/// at its end. The iterated corrector makes every later step of a curve feasible at its other end
/// too, leaving an error second order in the step; the first step of a curve (prescribed
/// acceleration) keeps the finer [`MAX_TURN_FIRST_STEP`]. Measured: the uniform stretch that
/// absorbs the rest is ≤ 1.0085 on the test suite's random paths and 1.0004 on the dense benchmark
/// path (with 2.5e-4 everywhere, 4× the steps: ≤ 1.0032 and 1.0004).
const MAX_TURN_PER_STEP: f64 = 1e-3;

/// [`MAX_TURN_PER_STEP`] for the first step of a curve (from a switching point or the start): its
/// acceleration is prescribed (the switching point's) and not corrected, so its error is first
/// order in the step and it keeps the finer step.
const MAX_TURN_FIRST_STEP: f64 = 2.5e-4;

/// Passes of the step corrector (the bound re-evaluated at the other end of the step); the
/// fixed point is reached in one or two on every path of the tests.
const CORRECTOR_PASSES: usize = 4;

/// Upper bound on integration steps for one path (a guard against a runaway, never reached by a
/// sane input: 10⁸ steps of the default 1 ms is a day of motion).
const MAX_STEPS: usize = 100_000_000;

/// A knot of the phase-plane profile: path position `s` (rad) and path speed `v = ṡ` (rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pt {
    pub s: f64,
    pub v: f64,
}

/// A switching point (§V–VI): where the optimal profile touches the limit curve and the
/// integration restarts, with the path accelerations to use just before and just after it.
#[derive(Clone, Copy, Debug)]
struct Switch {
    s: f64,
    v: f64,
    acc_before: f64,
    acc_after: f64,
}

/// The time-optimal profile of one path, and how often a numerical fallback was taken.
pub(crate) struct Profile {
    pub knots: Vec<Pt>,
    pub fallbacks: usize,
}

/// What forward integration ended with.
enum Forward {
    /// The profile reached the end of the path.
    End,
    /// The profile would cross the limit curve after `s` (the last knot).
    Hit(f64),
}

/// The phase plane of one path under joint limits.
pub(crate) struct Plane<'a> {
    path: &'a Path,
    vmax: Q,
    amax: Q,
    dt: f64,
    fallbacks: usize,
    steps: usize,
    /// The last `(segment, s, f', f'')` evaluated (see [`Plane::derivs`]).
    memo: Cell<Option<(usize, f64, Q, Q, Q)>>,
    /// Whether [`Plane::solve`] integrates the pairs' backward curves ahead on another thread and
    /// replays them ([`Trail`]); off only in the tests that compare against the plain integration.
    replay: bool,
    /// Backward steps replayed from a trail instead of computed (what the tests check happens).
    replayed: usize,
}

/// The backward steps of one curve, each with the inputs it was computed from.
///
/// Before [`Plane::solve`] integrates the backward curve from a switching point, it tests whether
/// the next switching point's curve undercuts it: it integrates that curve down to the current
/// point ([`Plane::reach_back`], §V). Which pairs it tests depends on where the forward curves hit
/// the limit curve, but each test is a function of the pair alone (the curve's start and
/// [`Plane::back_step`] are functions of their inputs), so a helper on another thread integrates
/// the curve of every consecutive pair in order, ahead of the forward integration, which takes
/// them when it gets there ([`PairTrails`]): nearly every pair is tested on the paper scenes
/// (exp1: 6,278 steps for all of them against 5,461 tested).
/// And the backward curve `solve` integrates from a switching point is the one tested from it,
/// step for step until it meets the profile, so [`Plane::backward`] takes those steps instead of
/// computing them again. A step is only taken when its inputs match bit for bit; the profile is
/// the plain integration's, bit for bit.
type Trail = Vec<TrailStep>;

/// One step of a [`Trail`]: `back_step(k, s, v, acc, segment start)` was `st`.
#[derive(Clone, Copy)]
struct TrailStep {
    k: usize,
    s: u64,
    v: u64,
    acc: Option<u64>,
    st: BackStep,
}

impl TrailStep {
    fn is(&self, k: usize, s: f64, v: f64, acc: Option<f64>) -> bool {
        self.k == k && self.s == s.to_bits() && self.v == v.to_bits() && self.acc == acc.map(f64::to_bits)
    }
}

/// Where the backward curve of pair `w` starts: `(s, ṡ, first-step s̈)` of `switches[w + 1]`, or
/// of the path's end `(L, 0)` with `acc_end` for the last switching point.
fn pair_start(switches: &[Switch], w: usize, length: f64, acc_end: f64) -> (f64, f64, f64) {
    match switches.get(w + 1) {
        Some(n) => (n.s, n.v, n.acc_before),
        None => (length, 0.0, acc_end),
    }
}

/// One consecutive pair's [`Trail`], what [`Plane::reach_back`] returned, and the steps it took.
type PairTrail = Result<(Trail, Option<f64>, usize), String>;

/// The curves of the consecutive pairs of switching points (the last point's pair is the path's
/// end): entry `w` comes down from `switches[w + 1]` (or `(L, 0)` with `acc_end`) to
/// `switches[w].s`. The integration takes them as it needs them ([`PairTrails::get`]) while a
/// helper on another thread integrates them ahead of it ([`PairTrails::run_ahead`]); each is a
/// function of its pair alone, so whoever computes it, it is the same.
struct PairTrails<'p> {
    spec: (&'p Path, Q, Q, f64),
    switches: &'p [Switch],
    acc_end: f64,
    cells: Vec<OnceLock<PairTrail>>,
    /// The largest pair the integration has asked for: the helper skips the ones before it.
    at: AtomicUsize,
    /// Set when the integration is over: the helper stops.
    done: AtomicBool,
}

impl<'p> PairTrails<'p> {
    fn new(spec: (&'p Path, Q, Q, f64), switches: &'p [Switch], acc_end: f64) -> Self {
        let cells = switches.iter().map(|_| OnceLock::new()).collect();
        PairTrails { spec, switches, acc_end, cells, at: AtomicUsize::new(0), done: AtomicBool::new(false) }
    }

    fn compute(&self, w: usize) -> PairTrail {
        let (path, vmax, amax, dt) = self.spec;
        let (ns, nv, nacc) = pair_start(self.switches, w, path.length, self.acc_end);
        let mut plane = Plane::new(path, vmax, amax, dt);
        let mut trail = Vec::new();
        let reached = plane.reach_back(ns, nv, nacc, self.switches[w].s, &mut trail)?;
        Ok((trail, reached, plane.steps))
    }

    /// Pair `w`, computed here unless the helper has it (or is computing it: then it waits).
    fn get(&self, w: usize) -> &PairTrail {
        self.at.fetch_max(w, Ordering::Relaxed);
        self.cells[w].get_or_init(|| self.compute(w))
    }

    /// The steps of pair `w` if they are computed already (a replay is worth no wait).
    fn ready(&self, w: usize) -> &[TrailStep] {
        match self.cells[w].get() {
            Some(Ok((trail, ..))) => trail,
            _ => &[],
        }
    }

    /// Computes the pairs in order ahead of the integration, until it is done.
    fn run_ahead(&self) {
        let mut w = 0;
        while w < self.cells.len() && !self.done.load(Ordering::Relaxed) {
            w = w.max(self.at.load(Ordering::Relaxed));
            self.cells[w].get_or_init(|| self.compute(w));
            w += 1;
        }
    }
}

impl<'a> Plane<'a> {
    pub fn new(path: &'a Path, vmax: Q, amax: Q, dt: f64) -> Self {
        Plane { path, vmax, amax, dt, fallbacks: 0, steps: 0, memo: Cell::new(None), replay: true, replayed: 0 }
    }

    fn seg(&self, k: usize) -> &Segment {
        &self.path.segments[k]
    }

    /// `(f'(s), f''(s))` on segment `k` and the weights `q̈maxᵢ / |f'ᵢ|` of both limit tests (the
    /// bounds and the acceleration limit curve divide by the same `|f'ᵢ|` at the same point),
    /// remembering the last evaluation: an integration step asks for the same point several times
    /// (bounds, corrector, limit curve, the next step's start), and on an arc each evaluation
    /// costs a `sin_cos`. Bit-identical to [`Segment::derivs`] and the divisions it replaces.
    fn derivs(&self, k: usize, s: f64) -> (Q, Q, Q) {
        if let Some((mk, ms, d1, d2, w)) = self.memo.get() {
            if mk == k && ms.to_bits() == s.to_bits() {
                return (d1, d2, w);
            }
        }
        let (d1, d2) = self.seg(k).derivs(s);
        let w: Q = div_pairs(&self.amax, &d1.map(f64::abs));
        self.memo.set(Some((k, s, d1, d2, w)));
        (d1, d2, w)
    }

    /// `(s̈_min, s̈_max)` at `(s, ṡ)` on segment `k` (§IV-B, the joint-wise intervals intersected).
    fn acc_bounds(&self, k: usize, s: f64, v: f64) -> (f64, f64) {
        let (d1, d2, w) = self.derivs(k, s);
        let v2 = v * v;
        let c = div_pairs(&std::array::from_fn(|j| -d2[j] * v2), &d1);
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for j in 0..6 {
            if d1[j].abs() > ZERO_DERIV {
                lo = lo.max(c[j] - w[j]);
                hi = hi.min(c[j] + w[j]);
            }
        }
        (lo, hi)
    }

    /// Acceleration limit curve `ṡ_max_acc(s)` (§IV-B): the largest `ṡ` at which
    /// `s̈_min ≤ s̈_max`, i.e. the minimum over joint pairs `i < j` of
    /// `√((q̈maxᵢ/|f'ᵢ| + q̈maxⱼ/|f'ⱼ|) / |f''ᵢ/f'ᵢ − f''ⱼ/f'ⱼ|)` and, for joints with `f'ᵢ = 0`,
    /// of `√(q̈maxᵢ / |f''ᵢ|)`, from `f'(s)`, `f''(s)`. Infinite on a straight segment (`f'' = 0`).
    fn alc_of(&self, d1: &Q, d2: &Q, weights: &Q) -> f64 {
        // The minimum is taken over the squares and one square root taken at the end: √ is
        // monotone and correctly rounded, so this is the minimum of the roots.
        // The ratios f''ᵢ/f'ᵢ and weights q̈maxᵢ/|f'ᵢ| are computed once per joint.
        let r = div_pairs(d2, d1);
        let mut w = [0.0; 6];
        let mut moving = [false; 6];
        let mut m2 = f64::INFINITY;
        for i in 0..6 {
            if d1[i].abs() > ZERO_DERIV {
                moving[i] = true;
                w[i] = weights[i];
            } else if d2[i] != 0.0 {
                m2 = m2.min(self.amax[i] / d2[i].abs());
            }
        }
        // The 15 pairs compared by cross-multiplication, `(wᵢ + wⱼ) < m² · a`, and divided only
        // when one is smaller: the division was most of the cost of the limit curve. (Both sides
        // are ≥ 0, so the comparison is the quotient's up to rounding of the last bit.)
        for i in 0..6 {
            if !moving[i] {
                continue;
            }
            for j in i + 1..6 {
                if moving[j] {
                    let a = (r[i] - r[j]).abs();
                    let num = w[i] + w[j];
                    if a > 0.0 && num < m2 * a {
                        m2 = m2.min(num / a);
                    }
                }
            }
        }
        m2.sqrt()
    }

    /// Velocity limit curve `ṡ_max_vel(s) = minᵢ q̇maxᵢ / |f'ᵢ(s)|` from `f'(s)` (§IV-C).
    fn vlc_of(&self, d1: &Q) -> f64 {
        let q = div_pairs(&self.vmax, &d1.map(f64::abs));
        (0..6).filter(|&j| d1[j].abs() > ZERO_DERIV).map(|j| q[j]).fold(f64::INFINITY, f64::min)
    }

    /// The limit curve `min(ṡ_max_acc, ṡ_max_vel)` on segment `k`.
    fn mvc(&self, k: usize, s: f64) -> f64 {
        let (d1, d2, w) = self.derivs(k, s);
        match self.seg(k).shape {
            Shape::Line { .. } => self.vlc_of(&d1),
            Shape::Arc { .. } => self.alc_of(&d1, &d2, &w).min(self.vlc_of(&d1)),
        }
    }

    /// `d/ds` of the limit curve on segment `k` at `s`, by a central difference inside the
    /// segment (one-sided at its ends, so a boundary gets the derivative of its own side).
    fn mvc_slope(&self, k: usize, s: f64) -> f64 {
        let seg = self.seg(k);
        if let Shape::Line { .. } = seg.shape {
            return 0.0; // f' is constant: both curves are flat.
        }
        let h = 1e-6 * seg.len;
        let a = (s - h).max(seg.s0);
        let b = (s + h).min(seg.end());
        if b <= a {
            return 0.0;
        }
        (self.mvc(k, b) - self.mvc(k, a)) / (b - a)
    }

    /// The integration step on segment `k` at speed `v`: the option's time step, shortened on an
    /// arc so the tangent turns by at most [`MAX_TURN_PER_STEP`] ([`MAX_TURN_FIRST_STEP`] for the
    /// first step of a curve).
    fn step(&self, k: usize, v: f64, first: bool) -> f64 {
        let turn = if first { MAX_TURN_FIRST_STEP } else { MAX_TURN_PER_STEP };
        match self.seg(k).shape {
            Shape::Arc { radius, .. } if v > 0.0 => self.dt.min(turn * radius / v),
            _ => self.dt,
        }
    }

    fn count_step(&mut self) -> Result<(), String> {
        self.steps += 1;
        if self.steps > MAX_STEPS {
            return Err(format!("phase-plane integration exceeded {MAX_STEPS} steps"));
        }
        Ok(())
    }

    /// Does the profile continue admissibly from a switching point at `s` with speed `v` on the
    /// limit curve, backward along segment `kb` and forward along segment `ka`? Returns the path
    /// accelerations before and after (§VI: the backward curve must stay below the limit curve,
    /// `s̈_min/ṡ ≥ dṡ_lim/ds` on the left, and the curve must be followable or left downward on the
    /// right, `s̈_min/ṡ ≤ dṡ_lim/ds`; a jump of the curve replaces the test on the side it rises).
    fn switch_at(&self, s: f64, kb: usize, ka: usize, jump_left: bool, jump_right: bool) -> Option<Switch> {
        let v = self.mvc(kb, s).min(self.mvc(ka, s));
        if !(v > 0.0 && v.is_finite()) {
            return None;
        }
        // The bounds just inside each side: exactly at an arc's end a joint can have f'ᵢ = 0 and
        // drop out of the bounds, while next to it that joint is the one that binds.
        let (lo_b, hi_b) = self.acc_bounds(kb, (s - 1e-9 * self.seg(kb).len).max(self.seg(kb).s0), v);
        let (lo_a, hi_a) = self.acc_bounds(ka, (s + 1e-9 * self.seg(ka).len).min(self.seg(ka).end()), v);
        let slope_b = self.mvc_slope(kb, s);
        let slope_a = self.mvc_slope(ka, s);
        // Lenient: the slopes are central differences (relative error ~1e-6), and accepting a
        // marginal candidate costs at most a marginal excess, while missing one costs a lot.
        let tol = 1e-6 * (1.0 + slope_b.abs().max(slope_a.abs()) + (lo_b / v).abs().max((lo_a / v).abs()));
        let back_ok = jump_left || lo_b / v >= slope_b - tol;
        let fwd_ok = jump_right || lo_a / v <= slope_a + tol;
        if !(back_ok && fwd_ok) {
            return None;
        }
        let acc_before = lo_b.min(hi_b);
        let acc_after = if hi_a / v <= slope_a { hi_a } else { (slope_a * v).max(lo_a.min(hi_a)).min(hi_a) };
        Some(Switch { s, v, acc_before, acc_after })
    }

    /// All switching points of the path, sorted by `s` (§VI): (a) segment boundaries, where the
    /// acceleration limit curve is discontinuous (`f''` jumps); (b) points inside arcs where some
    /// `f'ᵢ = 0`, where it is not differentiable; (c) points inside arcs where the limit curve turns
    /// from not followable (`s̈_min/ṡ > dṡ_lim/ds`) to followable — the tangent points of both
    /// curves and the kinks of the velocity limit curve, found by sampling and bisection as the
    /// reference implementation does for the velocity curve.
    fn switching_points(&self) -> Vec<Switch> {
        let segs = &self.path.segments;
        let mut out = Vec::new();
        for (k, seg) in segs.iter().enumerate().skip(1) {
            let s = seg.s0;
            let (ml, mr) = (self.mvc(k - 1, s), self.mvc(k, s));
            let rel = 1e-9 * ml.min(mr);
            if let Some(sw) = self.switch_at(s, k - 1, k, ml > mr + rel, mr > ml + rel) {
                out.push(sw);
            }
        }
        for &s in &self.path.singular {
            let k = self.path.seg_at(s);
            let h = 1e-9 * self.seg(k).len;
            if let Some(mut sw) = self.switch_at(s, k, k, false, false) {
                // Evaluate the accelerations just off the singular point, where the bounds of
                // the joint with f'ᵢ = 0 are defined again.
                let (lo, hi) = self.acc_bounds(k, s - h, sw.v);
                sw.acc_before = lo.min(hi);
                let (lo, hi) = self.acc_bounds(k, s + h, sw.v);
                sw.acc_after = if sw.acc_after > hi { hi } else { sw.acc_after.max(lo.min(hi)) };
                out.push(sw);
            }
        }
        // The arcs are scanned in parallel, each with a plane of its own (the memo of the last
        // evaluated point is per plane), their points kept in segment order.
        let (path, vmax, amax, dt) = (self.path, self.vmax, self.amax, self.dt);
        let arcs: Vec<Vec<Switch>> = segs
            .par_iter()
            .enumerate()
            .map(|(k, seg)| {
                let mut found = Vec::new();
                let Shape::Arc { radius, .. } = seg.shape else { return found };
                let plane = Plane::new(path, vmax, amax, dt);
                let angle = seg.len / radius;
                let n = ((angle / 0.02).ceil() as usize).clamp(4, 256);
                let g = |s: f64| {
                    let v = plane.mvc(k, s);
                    let (lo, _) = plane.acc_bounds(k, s, v);
                    lo / v - plane.mvc_slope(k, s)
                };
                let at = |i: usize| seg.s0 + seg.len * (i as f64) / (n as f64);
                let mut prev = g(at(0));
                for i in 1..=n {
                    let cur = g(at(i));
                    if prev > 0.0 && cur <= 0.0 {
                        let (mut a, mut b) = (at(i - 1), at(i));
                        for _ in 0..60 {
                            if b - a <= 1e-12 * seg.len {
                                break;
                            }
                            let m = 0.5 * (a + b);
                            if g(m) > 0.0 {
                                a = m;
                            } else {
                                b = m;
                            }
                        }
                        if b > seg.s0 && b < seg.end() {
                            // A tangent point (or a kink) by construction: g changes sign across
                            // [a, b]. Backward with s̈_min, forward along the curve.
                            let v = plane.mvc(k, b);
                            let (lo, hi) = plane.acc_bounds(k, b, v);
                            let follow = (plane.mvc_slope(k, b) * v).max(lo.min(hi)).min(hi);
                            found.push(Switch { s: b, v, acc_before: lo.min(hi), acc_after: follow });
                        }
                    }
                    prev = cur;
                }
                found
            })
            .collect();
        out.extend(arcs.into_iter().flatten());
        out.retain(|p| p.s.is_finite() && p.v.is_finite() && p.acc_before.is_finite() && p.acc_after.is_finite());
        out.sort_by(|a, b| a.s.total_cmp(&b.s));
        out
    }

    /// The time-optimal profile from rest at `s = 0` to rest at `s = L` (§V): integrate forward
    /// with `s̈_max` until the limit curve is hit; from the next switching point integrate backward
    /// with `s̈_min` until that curve meets the profile; continue forward from the switching point;
    /// at the end integrate backward from `(L, 0)`.
    pub fn solve(mut self) -> Result<Profile, String> {
        self.integrate()
    }

    /// [`Plane::solve`] on a borrowed plane (the tests read its counts afterwards).
    fn integrate(&mut self) -> Result<Profile, String> {
        let switches = self.switching_points();
        let length = self.path.length;
        let last_seg = self.path.segments.len() - 1;
        let acc_end = self.acc_bounds(last_seg, length, 0.0).0;
        if !self.replay {
            return self.profile(&switches, acc_end, None);
        }
        let pairs = PairTrails::new((self.path, self.vmax, self.amax, self.dt), &switches, acc_end);
        let (profile, ()) = rayon::join(
            || {
                let profile = self.profile(&switches, acc_end, Some(&pairs));
                pairs.done.store(true, Ordering::Relaxed);
                profile
            },
            || pairs.run_ahead(),
        );
        profile
    }

    /// The forward and backward integration of [`Plane::solve`] between the switching points,
    /// with the pairs' curves from `pairs` (or integrated on the spot, without).
    fn profile(
        &mut self,
        switches: &[Switch],
        acc_end: f64,
        pairs: Option<&PairTrails<'_>>,
    ) -> Result<Profile, String> {
        let length = self.path.length;
        let mut prof = vec![Pt { s: 0.0, v: 0.0 }];
        let mut acc = self.acc_bounds(0, 0.0, 0.0).1;
        let mut run_start = 0.0;
        // The steps of the tested curve from switching point `i` (from the end: `switches.len()`).
        let trail_from = |i: usize| -> &[TrailStep] {
            match (pairs, i.checked_sub(1)) {
                (Some(p), Some(w)) => p.ready(w),
                _ => &[],
            }
        };
        loop {
            match self.forward(&mut prof, acc, run_start)? {
                Forward::End => break,
                Forward::Hit(s_hit) => {
                    let from = s_hit.max(run_start + 1e-12 * (1.0 + run_start));
                    let mut i = switches.partition_point(|p| p.s < from);
                    let Some(mut sw) = switches.get(i).copied() else { break };
                    // Skip the switching points whose backward curve is undercut by the next
                    // one's (or the end's): the algorithm would integrate it, continue forward,
                    // hit the curve again and integrate the lower curve back over it — on a
                    // dense path, where every blend has a switching point and long stretches
                    // decelerate below the limit curve, that retracing is quadratic. Transitive:
                    // a curve below the next one's is below everything the next one is.
                    let mut to_end = false;
                    loop {
                        let reached = match pairs {
                            Some(p) => match p.get(i) {
                                Ok((_, reached, steps)) => {
                                    self.steps += steps;
                                    *reached
                                }
                                Err(e) => return Err(e.clone()),
                            },
                            None => {
                                let (ns, nv, nacc) = pair_start(switches, i, length, acc_end);
                                self.reach_back(ns, nv, nacc, sw.s, &mut Vec::new())?
                            }
                        };
                        match reached {
                            Some(v) if v < sw.v => match switches.get(i + 1) {
                                Some(n) => {
                                    i += 1;
                                    sw = *n;
                                }
                                None => {
                                    to_end = true;
                                    break;
                                }
                            },
                            _ => break,
                        }
                    }
                    if to_end {
                        break;
                    }
                    while prof.len() > 1 && prof.last().is_some_and(|p| p.s > sw.s) {
                        prof.pop();
                    }
                    self.backward(&mut prof, sw.s, sw.v, sw.acc_before, trail_from(i))?;
                    acc = sw.acc_after;
                    run_start = sw.s;
                }
            }
        }
        while prof.len() > 1 && prof.last().is_some_and(|p| p.s > length) {
            prof.pop();
        }
        self.backward(&mut prof, length, 0.0, acc_end, trail_from(switches.len()))?;
        Ok(Profile { knots: prof, fallbacks: self.fallbacks })
    }

    /// Integrates forward from the last knot of `prof`, first step with path acceleration `acc`,
    /// then `s̈_max`, following the limit curve where the clamped step stays within the bounds.
    fn forward(&mut self, prof: &mut Vec<Pt>, acc: f64, run_start: f64) -> Result<Forward, String> {
        let n_seg = self.path.segments.len();
        let Pt { mut s, mut v } = *prof.last().expect("profile starts with a knot");
        let mut k = self.path.seg_at(s);
        let mut first = true;
        loop {
            self.count_step()?;
            while k < n_seg && s >= self.seg(k).end() {
                k += 1;
            }
            if k == n_seg {
                return Ok(Forward::End);
            }
            let end = self.seg(k).end();
            let (lo, hi) = self.acc_bounds(k, s, v);
            let mut a = if first { acc.max(lo.min(hi)).min(hi) } else { hi };
            let was_first = first;
            first = false;
            let dt = self.step(k, v, was_first);
            let take = |a: f64| {
                let mut v1 = v + dt * a;
                let mut ds = 0.5 * dt * (v + v1);
                let at_end = s + ds >= end;
                if at_end {
                    ds = end - s;
                    v1 = (v * v + 2.0 * a * ds).max(0.0).sqrt();
                }
                (v1, ds, at_end)
            };
            let (mut v1, mut ds, mut at_end) = take(a);
            if !was_first {
                // Corrector: the bound at the step's end, iterated to its fixed point (each pass
                // only lowers `a`), so the piece is feasible at both ends and the error left
                // inside the step is second order in the step, not first.
                for _ in 0..CORRECTOR_PASSES {
                    if v1.is_nan() || v1 <= 0.0 {
                        break;
                    }
                    let (_, hi1) = self.acc_bounds(k, if at_end { end } else { s + ds }, v1);
                    if hi1 < a && hi1 >= lo {
                        a = hi1;
                        (v1, ds, at_end) = take(a);
                    } else {
                        break;
                    }
                }
            }
            if v1.is_nan() || v1 <= 0.0 || ds.is_nan() || ds <= 0.0 {
                // Even s̈_max stops the motion: the state is at the limit curve.
                if s <= run_start + 1e-12 * (1.0 + run_start) {
                    self.fallbacks += 1;
                    return Ok(Forward::Hit(s + 1e-12 * (1.0 + s)));
                }
                return Ok(Forward::Hit(s));
            }
            let s1 = if at_end { end } else { s + ds };
            let m1 = self.mvc(k, s1);
            if v1 > m1 {
                let a_clamped = (m1 * m1 - v * v) / (2.0 * ds);
                let followable = a_clamped >= lo - 1e-9 * lo.abs().max(1.0) && m1 > 0.0;
                if followable {
                    v1 = m1;
                } else {
                    // Bisection for where ṡ² = v² + 2aσ meets the limit curve.
                    let (mut x0, mut x1) = (0.0, ds);
                    for _ in 0..60 {
                        if x1 - x0 <= 1e-13 * (1.0 + s) {
                            break;
                        }
                        let xm = 0.5 * (x0 + x1);
                        let vm2 = v * v + 2.0 * a * xm;
                        let mm = self.mvc(k, s + xm);
                        if vm2 > mm * mm {
                            x1 = xm;
                        } else {
                            x0 = xm;
                        }
                    }
                    let s_hit = s + x0;
                    if s_hit <= run_start + 1e-12 * (1.0 + run_start) {
                        // No progress since the last switching point: ride the curve.
                        self.fallbacks += 1;
                        v1 = m1;
                    } else {
                        if x0 > 0.0 {
                            prof.push(Pt { s: s_hit, v: (v * v + 2.0 * a * x0).max(0.0).sqrt() });
                        }
                        return Ok(Forward::Hit(s_hit));
                    }
                }
            }
            prof.push(Pt { s: s1, v: v1 });
            s = s1;
            v = v1;
            if at_end {
                k += 1;
                if k == n_seg {
                    return Ok(Forward::End);
                }
                let m = self.mvc(k, s);
                if v > m {
                    if v <= m * (1.0 + 1e-9) {
                        // The same curve on both sides (f' is continuous): rounding only.
                        v = m;
                        if let Some(p) = prof.last_mut() {
                            p.v = m;
                        }
                    } else {
                        // The limit curve jumps down at the boundary.
                        return Ok(Forward::Hit(s));
                    }
                }
            }
        }
    }

    /// Integrates backward from `(s_sw, v_sw)` with `s̈_min` (first step `acc`) until the curve
    /// meets `prof` (whose last knot is at or before `s_sw`), and splices it in.
    /// The steps of `trail` are taken while their inputs are the curve's ([`Trail`]).
    fn backward(
        &mut self,
        prof: &mut Vec<Pt>,
        s_sw: f64,
        v_sw: f64,
        acc: f64,
        trail: &[TrailStep],
    ) -> Result<(), String> {
        let mut bw = vec![Pt { s: s_sw, v: v_sw }];
        let mut k = self.path.seg_before(s_sw);
        let (mut s, mut v) = (s_sw, v_sw);
        let mut first = true;
        let mut j = prof.len() - 1; // prof[j].s <= current lower bound of the search
        let mut taken = trail.iter();
        loop {
            self.count_step()?;
            let seg_start = self.seg(k).s0;
            let acc_now = if first { Some(acc) } else { None };
            let st = match taken.next() {
                Some(t) if t.is(k, s, v, acc_now) => {
                    self.replayed += 1;
                    t.st
                }
                _ => self.back_step(k, s, v, acc_now, seg_start),
            };
            first = false;
            self.fallbacks += st.coasted as usize + st.clamped as usize;
            let (s0, mut v0, at_start) = (st.s0, st.v0, st.at_floor);
            if st.clamped {
                v0 = st.m0;
            }
            // Intersection with the profile on [s0, s], in (s, ṡ²) where both are linear.
            let (xa, xb) = (v0 * v0, v * v);
            let xb_at = |sig: f64| if s > s0 { xa + (xb - xa) * (sig - s0) / (s - s0) } else { xb };
            let last = prof[prof.len() - 1];
            let upper = s.min(last.s);
            if upper >= s0 {
                let xf = |i: usize, sig: f64| {
                    let (p, q) = (prof[i], prof[(i + 1).min(prof.len() - 1)]);
                    if q.s > p.s {
                        p.v * p.v + (q.v * q.v - p.v * p.v) * (sig - p.s) / (q.s - p.s)
                    } else {
                        p.v * p.v
                    }
                };
                while j > 0 && prof[j].s > upper {
                    j -= 1;
                }
                let mut hi_sig = upper;
                let mut d_hi = xb_at(hi_sig) - xf(j, hi_sig);
                if d_hi >= 0.0 {
                    // The backward curve passes at or above the profile's end (a tie after the
                    // bisection that ended the forward curve): join there.
                    if d_hi > 1e-6 * xb_at(hi_sig) {
                        self.fallbacks += 1;
                    }
                    splice(prof, prof.len() - 1, None, &bw);
                    return Ok(());
                }
                loop {
                    let lo_sig = prof[j].s.max(s0);
                    let d_lo = xb_at(lo_sig) - xf(j, lo_sig);
                    if d_lo >= 0.0 {
                        let sig =
                            if d_lo - d_hi > 0.0 { lo_sig + (hi_sig - lo_sig) * d_lo / (d_lo - d_hi) } else { lo_sig };
                        let x = xf(j, sig).max(0.0);
                        splice(prof, j, Some(Pt { s: sig, v: x.sqrt() }), &bw);
                        return Ok(());
                    }
                    if prof[j].s > s0 && j > 0 {
                        j -= 1;
                        hi_sig = lo_sig;
                        d_hi = d_lo;
                    } else {
                        break;
                    }
                }
            }
            bw.push(Pt { s: s0, v: v0 });
            s = s0;
            v = v0;
            if at_start {
                if k == 0 {
                    // Unreachable: the profile starts at (0, 0), below any backward curve.
                    self.fallbacks += 1;
                    prof.truncate(1);
                    bw.pop();
                    splice(prof, 0, None, &bw);
                    return Ok(());
                }
                k -= 1;
            }
        }
    }
}

/// One backward integration step (see [`Plane::back_step`]).
#[derive(Clone, Copy)]
struct BackStep {
    /// Where the step ends (`s0 < s`) and the speed there.
    s0: f64,
    v0: f64,
    /// The step was cut at its floor (the segment's start, or the point a caller asked for).
    at_floor: bool,
    /// `s̈_min > 0` would have stopped the curve within the step; it coasts back instead.
    coasted: bool,
    /// The step ends above the limit curve `m0` (more than rounding): the curve left the
    /// admissible region.
    clamped: bool,
    m0: f64,
}

impl Plane<'_> {
    /// One step of the backward integration from `(s, v)` on segment `k` with `s̈_min` (or the
    /// prescribed `acc` of a curve's first step), never past `floor` (≥ the segment's start).
    /// The constant-`s̈` piece ends at `ṡ₀ = ṡ − Δt s̈`, `Δs = Δt (ṡ + ṡ₀)/2`; cut at the floor,
    /// `ṡ₀ = √(ṡ² − 2 s̈ Δs)` (`ṡ²` is linear in `s` for constant `s̈`).
    fn back_step(&self, k: usize, s: f64, v: f64, acc: Option<f64>, floor: f64) -> BackStep {
        let seg_start = self.seg(k).s0;
        let (lo, hi) = self.acc_bounds(k, s, v);
        let mut a = acc.unwrap_or(lo.min(hi));
        let dt = self.step(k, v, acc.is_some());
        if acc.is_none() {
            // Corrector, as in forward integration: the bound at the step's start, iterated
            // (each pass only raises `a`).
            for _ in 0..CORRECTOR_PASSES {
                let v0 = v - dt * a;
                let s0 = (s - 0.5 * dt * (v + v0)).max(seg_start);
                if v0.is_nan() || v0 <= 0.0 {
                    break;
                }
                let (lo0, _) = self.acc_bounds(k, s0, v0);
                if lo0 > a && lo0 <= hi {
                    a = lo0;
                } else {
                    break;
                }
            }
        }
        let mut v0 = v - dt * a;
        let coasted = v0 < 0.5 * v;
        if coasted {
            // s̈_min > 0 would stop the backward curve: coast back instead.
            a = 0.5 * v / dt;
            v0 = 0.5 * v;
        }
        let mut ds = 0.5 * dt * (v + v0);
        let at_floor = s - ds <= floor;
        if at_floor {
            ds = s - floor;
            v0 = (v * v - 2.0 * a * ds).max(0.0).sqrt();
        }
        let s0 = if at_floor { floor } else { s - ds };
        let m0 = self.mvc(k, s0);
        BackStep { s0, v0, at_floor, coasted, clamped: v0 > m0 * (1.0 + 1e-9), m0 }
    }

    /// The speed at `s_to` (< `s_from`) of the backward curve from `(s_from, v_from)` (first
    /// step `acc`), or `None` when the curve leaves the admissible region (above the limit curve,
    /// or coasting) before it gets there. Used to skip switching points whose backward curve a
    /// later one's undercuts: two backward curves are solutions of the same ODE `dṡ/ds =
    /// s̈_min/ṡ` and never cross, so a curve below another at one `s` is below it at every
    /// smaller `s`, and the upper one can never be part of the profile (§V).
    ///
    /// Every step that [`Plane::backward`] would take the same goes to `trail`: all but a last
    /// one cut at `s_to` inside a segment (backward cuts at segment starts only).
    fn reach_back(
        &mut self,
        s_from: f64,
        v_from: f64,
        acc: f64,
        s_to: f64,
        trail: &mut Trail,
    ) -> Result<Option<f64>, String> {
        let mut k = self.path.seg_before(s_from);
        let (mut s, mut v) = (s_from, v_from);
        let mut first = true;
        while s > s_to {
            self.count_step()?;
            let seg_start = self.seg(k).s0;
            let floor = seg_start.max(s_to);
            let acc_now = if first { Some(acc) } else { None };
            let st = self.back_step(k, s, v, acc_now, floor);
            if floor == seg_start || !st.at_floor {
                trail.push(TrailStep { k, s: s.to_bits(), v: v.to_bits(), acc: acc_now.map(f64::to_bits), st });
            }
            first = false;
            if st.coasted || st.clamped {
                return Ok(None);
            }
            (s, v) = (st.s0, st.v0);
            if st.at_floor && s > s_to {
                if k == 0 {
                    return Ok(None);
                }
                k -= 1;
            }
        }
        Ok(Some(v))
    }
}

/// Keeps `prof[..=j]`, then the meeting point (if any, and after `prof[j]`), then the backward
/// knots `bw` (in decreasing `s`) that lie after it.
fn splice(prof: &mut Vec<Pt>, j: usize, meet: Option<Pt>, bw: &[Pt]) {
    prof.truncate(j + 1);
    if let Some(m) = meet {
        if m.s > prof[j].s {
            prof.push(m);
        }
    }
    let after = prof.last().map_or(f64::NEG_INFINITY, |p| p.s);
    for p in bw.iter().rev() {
        if p.s > after {
            prof.push(*p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timing::path::{corner, Corner};
    use proptest::prelude::*;

    /// The path through `points` (blended within `dev`), or `None` where a corner must stop.
    fn path_of(points: &[Q], dev: f64) -> Option<Path> {
        let corners: Vec<Corner> =
            (1..points.len() - 1).map(|i| corner(&points[i - 1], &points[i], &points[i + 1], dev)).collect();
        (!corners.iter().any(|c| matches!(c, Corner::Stop))).then(|| Path::new(points, &corners))
    }

    /// The profile's knots as bits, the fallbacks, and how many backward steps were replayed.
    fn solve(path: &Path, replay: bool) -> (Vec<(u64, u64)>, usize, usize) {
        let (vmax, amax) = ([2.0, 2.0, 2.0, 3.0, 3.0, 3.0], [4.0, 4.0, 4.0, 8.0, 8.0, 8.0]);
        let mut plane = Plane::new(path, vmax, amax, 1e-3);
        plane.replay = replay;
        let profile = plane.integrate().expect("solvable");
        (profile.knots.iter().map(|p| (p.s.to_bits(), p.v.to_bits())).collect(), profile.fallbacks, plane.replayed)
    }

    /// Where two profiles first differ, for a readable failure (they hold thousands of knots).
    fn first_difference(a: &[(u64, u64)], b: &[(u64, u64)]) -> Option<usize> {
        (a != b).then(|| a.iter().zip(b).position(|(x, y)| x != y).unwrap_or(a.len().min(b.len())))
    }

    /// A dense wavy path: every blend has switching points, most of them tested (and replayed).
    fn wavy(n: usize, f: f64) -> Vec<Q> {
        (0..n)
            .map(|i| {
                let u = i as f64 / (n - 1) as f64;
                [1.5 * u, 0.8 * (f * u).sin(), -0.6 * u * u, 0.4 * (5.0 * u).cos(), 0.3 * u, -0.2 * (7.0 * u).sin()]
            })
            .collect()
    }

    #[test]
    fn replayed_backward_curves_are_the_integrated_ones() {
        let path = path_of(&wavy(150, 9.0), 1e-4).expect("no stop");
        let (plain, plain_fallbacks, none) = solve(&path, false);
        let (replayed, fallbacks, taken) = solve(&path, true);
        assert_eq!(none, 0);
        assert!(taken > 100, "only {taken} backward steps replayed");
        assert_eq!(fallbacks, plain_fallbacks);
        assert_eq!(first_difference(&replayed, &plain), None, "the profile changed");
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let got = pool.install(|| solve(&path, true)).0;
            assert_eq!(first_difference(&got, &plain), None, "{threads} threads");
        }
    }

    /// Any f64, specials (zeros, infinities, NaN, subnormals) several times as often as chance.
    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            proptest::num::f64::ANY,
            Just(0.0),
            Just(-0.0),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(f64::NAN),
            Just(f64::MIN_POSITIVE / 3.0),
        ]
    }

    proptest! {
        #[test]
        fn div_pairs_is_scalar_division(a in proptest::array::uniform6(any_f64()), b in proptest::array::uniform6(any_f64())) {
            let (got, got4) = (div_pairs(&a, &b), div_pairs(&[a[0], a[1], a[2], a[3]], &[b[0], b[1], b[2], b[3]]));
            for j in 0..6 {
                let want = a[j] / b[j];
                // NaN payloads may differ; any NaN is the same answer.
                let same = |x: f64| x.to_bits() == want.to_bits() || (x.is_nan() && want.is_nan());
                prop_assert!(same(got[j]), "{j}");
                prop_assert!(j >= 4 || same(got4[j]), "{j} of 4");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn replay_changes_no_bit_of_any_profile(
            pts in proptest::collection::vec(proptest::array::uniform6(-1.5f64..1.5), 3..12),
            dev in prop_oneof![Just(1e-4), Just(1e-2), Just(0.2)],
        ) {
            if let Some(path) = path_of(&pts, dev) {
                let (plain, plain_fallbacks, _) = solve(&path, false);
                let (replayed, fallbacks, _) = solve(&path, true);
                prop_assert_eq!(fallbacks, plain_fallbacks);
                prop_assert_eq!(first_difference(&replayed, &plain), None);
            }
        }
    }
}
