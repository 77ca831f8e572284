//! TOTG time parameterisation (`rpp_core::timing`): limits, path following, optimality, corner
//! cases, errors. Every check is independent of the implementation: finite differences of
//! `Timed::sample`'s positions, distances to the input polyline, closed-form profiles.
//!
//! `cargo test --release -p rpp-core --test timing`

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpp_core::timing::{time_parameterize, Limits, Timed, TimingOptions};
use rpp_core::RppError;

type Q = [f64; 6];

fn limits(v: Q, a: Q) -> Limits {
    Limits { max_velocity: v, max_acceleration: a }
}

fn opts(max_deviation: f64) -> TimingOptions {
    TimingOptions { max_deviation, ..TimingOptions::default() }
}

fn dist(a: &Q, b: &Q) -> f64 {
    (0..6).map(|j| (a[j] - b[j]).powi(2)).sum::<f64>().sqrt()
}

/// Distance from `q` to the segment `a`–`b`.
fn dist_to_segment(q: &Q, a: &Q, b: &Q) -> f64 {
    let d: Q = std::array::from_fn(|j| b[j] - a[j]);
    let l2: f64 = d.iter().map(|x| x * x).sum();
    let t = if l2 > 0.0 { ((0..6).map(|j| (q[j] - a[j]) * d[j]).sum::<f64>() / l2).clamp(0.0, 1.0) } else { 0.0 };
    let p: Q = std::array::from_fn(|j| a[j] + t * d[j]);
    dist(q, &p)
}

/// Time of a rest-to-rest straight motion of length `l` with path speed/acceleration bounds.
fn trapezoid(l: f64, v: f64, a: f64) -> f64 {
    if l >= v * v / a {
        l / v + v / a
    } else {
        2.0 * (l / a).sqrt()
    }
}

/// Closed-form rest-to-rest time of the straight joint-space segment `p → q`.
fn segment_time(p: &Q, q: &Q, lim: &Limits) -> f64 {
    let l = dist(p, q);
    if l == 0.0 {
        return 0.0;
    }
    let (mut v, mut a) = (f64::INFINITY, f64::INFINITY);
    for j in 0..6 {
        let d = ((q[j] - p[j]) / l).abs();
        if d > 0.0 {
            v = v.min(lim.max_velocity[j] / d);
            a = a.min(lim.max_acceleration[j] / d);
        }
    }
    trapezoid(l, v, a)
}

/// What an independent check of a timed trajectory finds.
#[derive(Debug, Default)]
struct Report {
    /// max |q̇_j|/vmax_j from `sample` and from central differences of positions.
    vel_ratio: f64,
    vel_ratio_fd: f64,
    /// max |q̈_j|/amax_j from `sample` and from second differences of positions.
    acc_ratio: f64,
    acc_ratio_fd: f64,
    /// Largest distance of a sample from the input polyline.
    deviation: f64,
    /// Fraction of samples where some joint is at ≥ 0.99 of a limit.
    saturated: f64,
}

/// Samples `timed` densely (`n` times) and measures it against `lim` and the polyline `wps`.
fn check(timed: &Timed, wps: &[Q], lim: &Limits, n: usize) -> Report {
    let t_end = timed.duration();
    let wt = timed.waypoint_times();
    assert_eq!(wt.len(), wps.len());
    assert!(t_end.is_finite() && t_end >= 0.0, "duration {t_end}");
    assert_eq!(wt[0], 0.0);
    assert_eq!(*wt.last().unwrap(), t_end);
    assert!(wt.windows(2).all(|w| w[0] <= w[1]), "waypoint times not monotone: {wt:?}");
    let mut r = Report::default();
    if t_end == 0.0 {
        return r;
    }
    // Second differences average q̈ over [t-h, t+h] (triangular weights), first differences q̇, so
    // both are bounded by the true maxima; h small enough for rounding (~1e-16/h²) not to matter.
    let h = (t_end * 1e-5).max(1e-7);
    let mut saturated = 0usize;
    let mut seg = 0usize; // polyline segment index near the current time
    for i in 0..=n {
        let t = t_end * i as f64 / n as f64;
        let (q, qd, qdd) = timed.sample(t);
        assert!(q.iter().chain(&qd).chain(&qdd).all(|x| x.is_finite()), "NaN at t = {t}");
        let mut sat = false;
        for j in 0..6 {
            let vr = qd[j].abs() / lim.max_velocity[j];
            let ar = qdd[j].abs() / lim.max_acceleration[j];
            r.vel_ratio = r.vel_ratio.max(vr);
            r.acc_ratio = r.acc_ratio.max(ar);
            sat |= vr >= 0.99 || ar >= 0.99;
        }
        saturated += sat as usize;
        if t > h && t < t_end - h {
            let (qm, _, _) = timed.sample(t - h);
            let (qp, _, _) = timed.sample(t + h);
            for j in 0..6 {
                r.vel_ratio_fd = r.vel_ratio_fd.max(((qp[j] - qm[j]) / (2.0 * h)).abs() / lim.max_velocity[j]);
                r.acc_ratio_fd =
                    r.acc_ratio_fd.max(((qp[j] - 2.0 * q[j] + qm[j]) / (h * h)).abs() / lim.max_acceleration[j]);
            }
        }
        while seg + 1 < wt.len() - 1 && wt[seg + 1] <= t {
            seg += 1;
        }
        let lo = seg.saturating_sub(1);
        let hi = (seg + 1).min(wps.len() - 2);
        let d = (lo..=hi).map(|k| dist_to_segment(&q, &wps[k], &wps[k + 1])).fold(f64::INFINITY, f64::min);
        r.deviation = r.deviation.max(if wps.len() == 1 { dist(&q, &wps[0]) } else { d });
    }
    r.saturated = saturated as f64 / (n + 1) as f64;
    // At rest at both ends.
    let (q0, qd0, _) = timed.sample(0.0);
    let (q1, qd1, _) = timed.sample(t_end);
    assert!(dist(&q0, &wps[0]) < 1e-12 && dist(&q1, wps.last().unwrap()) < 1e-12);
    assert!(qd0.iter().chain(&qd1).all(|x| *x == 0.0));
    // From rest with bounded acceleration: |q̇_j(τ)| ≤ amax_j τ at τ from either end.
    let tau = 1e-6f64.min(0.5 * t_end);
    let (_, qd_end, _) = timed.sample(t_end - tau);
    let (_, qd_start, _) = timed.sample(tau);
    for j in 0..6 {
        let eps = lim.max_acceleration[j] * tau * (1.0 + ACC_TOL) + 1e-12;
        assert!(qd_end[j].abs() < eps && qd_start[j].abs() < eps, "not at rest at an end: {qd_start:?} {qd_end:?}");
    }
    r
}

/// Velocity tolerance of the checks (the brief's 1e-3). The module measures its ratios at five
/// points per integration step and stretches the timing so they are ≤ 1; between those points a
/// blend can exceed by a second-order amount (turn per quarter step ≤ 2.5e-4 rad, squared), and
/// the dense sampling here also sees rounding. Acceleration gets the same tolerance: on straight
/// segments it is exact, on blends it is bounded as above.
const VEL_TOL: f64 = 1e-3;
const ACC_TOL: f64 = 1e-3;

#[test]
fn straight_segment_matches_closed_form() {
    let lim = limits([1.0, 2.0, 1.5, 3.0, 3.0, 3.0], [2.0, 4.0, 1.0, 6.0, 6.0, 6.0]);
    // Trapezoid (long), triangle (short), and a single-joint move.
    let cases: [(Q, Q); 3] = [
        ([0.0; 6], [2.0, -1.5, 1.0, 0.5, 0.0, -0.3]),
        ([0.1, 0.2, 0.3, 0.0, 0.0, 0.0], [0.15, 0.25, 0.28, 0.01, 0.0, 0.0]),
        ([0.0; 6], [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]),
    ];
    for (p, q) in cases {
        let timed = time_parameterize(&[p, q], &lim, &TimingOptions::default()).unwrap();
        let expected = segment_time(&p, &q, &lim);
        let rel = (timed.duration() - expected).abs() / expected;
        assert!(rel < 1e-3, "duration {} vs closed form {expected} (rel {rel:e})", timed.duration());
        assert!(timed.time_stretch() < 1.0 + 1e-9, "a straight segment needs no stretch: {}", timed.time_stretch());
        let r = check(&timed, &[p, q], &lim, 4000);
        assert!(r.vel_ratio <= 1.0 + 1e-9 && r.acc_ratio <= 1.0 + 1e-9, "{r:?}");
        assert!(r.deviation < 1e-12, "{r:?}");
        // Bang-coast-bang: some limit is active almost everywhere.
        assert!(r.saturated > 0.99, "{r:?}");
    }
}

/// A seeded random path: either a random walk of small, nearly collinear steps (like the
/// planner's dense samples) or big random jumps, with occasional duplicates.
fn random_case(rng: &mut ChaCha8Rng) -> (Vec<Q>, Limits, TimingOptions) {
    let n = rng.random_range(2..=50);
    let dense = rng.random_bool(0.5);
    let mut wps: Vec<Q> = Vec::with_capacity(n);
    let mut q: Q = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
    let mut dir: Q = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
    for _ in 0..n {
        wps.push(q);
        if rng.random_bool(0.05) {
            wps.push(q); // duplicate
        }
        if dense {
            for d in dir.iter_mut() {
                *d += rng.random_range(-0.1..0.1);
            }
            let step = rng.random_range(0.01..0.1);
            for j in 0..6 {
                q[j] += step * dir[j];
            }
        } else {
            for x in q.iter_mut() {
                *x += rng.random_range(-1.0..1.0);
            }
        }
    }
    let lim = limits(
        std::array::from_fn(|_| rng.random_range(0.3..3.0)),
        std::array::from_fn(|_| rng.random_range(0.5..10.0)),
    );
    let max_deviation = [0.0, 1e-3, 1e-2, 0.1][rng.random_range(0..4)];
    (wps, lim, TimingOptions { max_deviation, ..TimingOptions::default() })
}

#[test]
fn random_paths_respect_limits_and_follow_the_path() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let mut worst = Report::default();
    let mut worst_stretch = 1.0f64;
    for case in 0..200 {
        let (wps, lim, opt) = random_case(&mut rng);
        let timed = time_parameterize(&wps, &lim, &opt).unwrap();
        let r = check(&timed, &wps, &lim, 3000);
        let ctx = format!(
            "case {case}: {} waypoints, δ = {}, {r:?}, stretch {}",
            wps.len(),
            opt.max_deviation,
            timed.time_stretch()
        );
        assert!(r.vel_ratio <= 1.0 + VEL_TOL && r.vel_ratio_fd <= 1.0 + VEL_TOL, "{ctx}");
        assert!(r.acc_ratio <= 1.0 + ACC_TOL && r.acc_ratio_fd <= 1.0 + ACC_TOL, "{ctx}");
        assert!(r.deviation <= opt.max_deviation + 1e-9, "{ctx}");
        assert!(timed.max_velocity_ratio() <= 1.0 + 1e-9 && timed.max_acceleration_ratio() <= 1.0 + 1e-9, "{ctx}");
        // Waypoints are hit (within the deviation) at their times.
        for (q, &t) in wps.iter().zip(timed.waypoint_times()) {
            let (p, _, _) = timed.sample(t);
            assert!(dist(&p, q) <= opt.max_deviation + 1e-9, "{ctx}: waypoint missed by {}", dist(&p, q));
        }
        // Never slower than the baseline that stops at every waypoint (plus the integration error).
        let baseline: f64 = wps.windows(2).map(|w| segment_time(&w[0], &w[1], &lim)).sum();
        assert!(
            timed.duration() <= baseline * (1.0 + 2e-3) + 1e-3,
            "{ctx}: {} > baseline {baseline}",
            timed.duration()
        );
        worst_stretch = worst_stretch.max(timed.time_stretch());
        worst.vel_ratio_fd = worst.vel_ratio_fd.max(r.vel_ratio_fd);
        worst.acc_ratio_fd = worst.acc_ratio_fd.max(r.acc_ratio_fd);
        worst.acc_ratio = worst.acc_ratio.max(r.acc_ratio);
    }
    eprintln!("worst over 200 random paths: {worst:?}, stretch {worst_stretch}");
    // The stretch only mops up the integration error on blends; a large one would mean a bug.
    assert!(worst_stretch < 1.02, "stretch {worst_stretch}");
}

#[test]
fn scaling_limits_scales_time() {
    let wps: Vec<Q> = vec![
        [0.0; 6],
        [1.0, 0.5, 0.0, 0.2, 0.0, 0.0],
        [1.5, 1.5, -0.5, 0.2, 0.3, 0.0],
        [0.5, 2.0, -0.5, -0.4, 0.3, 0.1],
    ];
    let lim = limits([1.0, 0.8, 1.2, 2.0, 2.0, 2.5], [2.0, 1.5, 3.0, 4.0, 4.0, 5.0]);
    let base = time_parameterize(&wps, &lim, &opts(0.05)).unwrap();
    for c in [0.5, 2.0, 3.0] {
        let scaled = limits(lim.max_velocity.map(|v| v * c), lim.max_acceleration.map(|a| a * c * c));
        let timed = time_parameterize(&wps, &scaled, &opts(0.05)).unwrap();
        let rel = (timed.duration() * c - base.duration()).abs() / base.duration();
        assert!(rel < 3e-3, "c = {c}: {} · c vs {} (rel {rel:e})", timed.duration(), base.duration());
    }
}

#[test]
fn corner_of_90_degrees_is_blended_and_bang_bang() {
    let wps: Vec<Q> = vec![[0.0; 6], [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0, 0.0, 0.0]];
    let lim = limits([1.0; 6], [2.0; 6]);
    for dev in [0.0, 1e-3, 0.1] {
        let timed = time_parameterize(&wps, &lim, &opts(dev)).unwrap();
        let r = check(&timed, &wps, &lim, 20_000);
        assert!(r.vel_ratio <= 1.0 + VEL_TOL && r.acc_ratio <= 1.0 + ACC_TOL, "{r:?}");
        assert!(r.vel_ratio_fd <= 1.0 + VEL_TOL && r.acc_ratio_fd <= 1.0 + ACC_TOL, "{r:?}");
        assert!(r.deviation <= dev + 1e-9, "{r:?}");
        assert!(r.saturated > 0.97, "δ = {dev}: not bang-bang: {r:?}");
        let stop = 2.0 * trapezoid(1.0, 1.0, 2.0);
        if dev == 0.0 {
            // Exactly on the polyline: must stop at the corner.
            assert!((timed.duration() - stop).abs() < 2e-3, "{}", timed.duration());
            let (q, qd, _) = timed.sample(timed.waypoint_times()[1]);
            assert!(dist(&q, &wps[1]) < 1e-9 && qd.iter().all(|x| x.abs() < 1e-9));
        } else {
            // Through the blend without stopping: faster than stopping, and the corner's
            // closest point is reached at the middle time.
            assert!(timed.duration() < stop - 0.01, "{} vs {stop}", timed.duration());
            let (q, qd, _) = timed.sample(timed.waypoint_times()[1]);
            assert!(qd.iter().any(|x| x.abs() > 1e-3));
            let expected_dev = dev.min(0.5 * (1.0 - std::f64::consts::FRAC_1_SQRT_2) / std::f64::consts::FRAC_1_SQRT_2);
            assert!((dist(&q, &wps[1]) - expected_dev).abs() < 1e-6, "{} vs {expected_dev}", dist(&q, &wps[1]));
            // Symmetric path and limits: the corner is passed at half time.
            assert!((timed.waypoint_times()[1] - 0.5 * timed.duration()).abs() < 2e-3);
        }
    }
    // A bigger deviation cuts more of the corner: never slower.
    let d1 = time_parameterize(&wps, &lim, &opts(1e-3)).unwrap().duration();
    let d2 = time_parameterize(&wps, &lim, &opts(0.1)).unwrap().duration();
    assert!(d2 < d1, "{d2} vs {d1}");
}

#[test]
fn reversal_stops_at_the_turn() {
    let wps: Vec<Q> = vec![[0.0; 6], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.2, 0.0, 0.0, 0.0, 0.0]];
    let lim = limits([1.0; 6], [2.0; 6]);
    let timed = time_parameterize(&wps, &lim, &TimingOptions::default()).unwrap();
    let r = check(&timed, &wps, &lim, 20_000);
    assert!(r.vel_ratio <= 1.0 + 1e-9 && r.acc_ratio <= 1.0 + 1e-9, "{r:?}");
    assert!(r.acc_ratio_fd <= 1.0 + ACC_TOL, "{r:?}");
    assert!(r.deviation < 1e-12, "{r:?}");
    let t1 = timed.waypoint_times()[1];
    let (q, qd, _) = timed.sample(t1);
    assert!(dist(&q, &wps[1]) < 1e-12 && qd.iter().all(|x| *x == 0.0), "{q:?} {qd:?}");
    let expected = trapezoid(1.0, 1.0, 2.0) + trapezoid(0.8, 1.0, 2.0);
    assert!((timed.duration() - expected).abs() / expected < 1e-3, "{} vs {expected}", timed.duration());
    // Joint 2 never goes past the turn.
    for i in 0..=1000 {
        let (q, _, _) = timed.sample(timed.duration() * i as f64 / 1000.0);
        assert!(q[1] <= 1.0 + 1e-12 && q[1] >= -1e-12);
    }
}

#[test]
fn dense_smooth_path_is_fast_and_within_limits() {
    // 200 samples of a smooth curve, as a plan's trajectory: nearly collinear corners.
    let wps: Vec<Q> = (0..200)
        .map(|i| {
            let u = i as f64 / 199.0;
            [1.5 * u, 0.8 * (3.0 * u).sin(), -0.6 * u * u, 0.4 * (5.0 * u).cos(), 0.3 * u, -0.2 * (2.0 * u).sin()]
        })
        .collect();
    let lim = limits([2.0, 2.0, 2.0, 3.0, 3.0, 3.0], [4.0, 4.0, 4.0, 8.0, 8.0, 8.0]);
    let timed = time_parameterize(&wps, &lim, &TimingOptions::default()).unwrap();
    let r = check(&timed, &wps, &lim, 20_000);
    assert!(r.vel_ratio <= 1.0 + VEL_TOL && r.acc_ratio <= 1.0 + ACC_TOL, "{r:?}");
    assert!(r.vel_ratio_fd <= 1.0 + VEL_TOL && r.acc_ratio_fd <= 1.0 + ACC_TOL, "{r:?}");
    assert!(r.deviation <= 1e-3 + 1e-9, "{r:?}");
    assert!(timed.time_stretch() < 1.01, "stretch {}", timed.time_stretch());
    let baseline: f64 = wps.windows(2).map(|w| segment_time(&w[0], &w[1], &lim)).sum();
    assert!(timed.duration() < 0.5 * baseline, "{} vs stop-at-every-sample {baseline}", timed.duration());
    eprintln!("dense: duration {} s, stretch {}, {r:?}", timed.duration(), timed.time_stretch());
}

#[test]
fn duplicates_and_single_waypoints() {
    let lim = limits([1.0; 6], [2.0; 6]);
    let p: Q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    let q: Q = [1.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    for wps in [vec![p], vec![p, p, p]] {
        let timed = time_parameterize(&wps, &lim, &TimingOptions::default()).unwrap();
        assert_eq!(timed.duration(), 0.0);
        assert_eq!(timed.waypoint_times(), vec![0.0; wps.len()].as_slice());
        assert_eq!(timed.sample(0.5), (p, [0.0; 6], [0.0; 6]));
        assert_eq!(timed.max_velocity_ratio(), 0.0);
    }
    // Duplicates are merged: the same timing as without them, shared waypoint times.
    let plain = time_parameterize(&[p, q], &lim, &TimingOptions::default()).unwrap();
    let dup = time_parameterize(&[p, p, q, q, q], &lim, &TimingOptions::default()).unwrap();
    assert_eq!(plain.duration(), dup.duration());
    let d = dup.duration();
    assert_eq!(dup.waypoint_times(), &[0.0, 0.0, d, d, d]);
    // A duplicated interior waypoint equals the undoubled path.
    let r: Q = [1.1, 1.2, 0.3, 0.4, 0.5, 0.6];
    let a = time_parameterize(&[p, q, r], &lim, &TimingOptions::default()).unwrap();
    let b = time_parameterize(&[p, q, q, r], &lim, &TimingOptions::default()).unwrap();
    assert_eq!(a.duration(), b.duration());
    assert_eq!(b.waypoint_times()[1], b.waypoint_times()[2]);
    // Out-of-range times are at rest at the ends; NaN is the start.
    assert_eq!(a.sample(-1.0).0, p);
    assert_eq!(a.sample(f64::NAN).0, p);
    assert_eq!(a.sample(1e9), (r, [0.0; 6], [0.0; 6]));
}

#[test]
fn deterministic() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (wps, lim, opt) = random_case(&mut rng);
    let a = time_parameterize(&wps, &lim, &opt).unwrap();
    let b = time_parameterize(&wps, &lim, &opt).unwrap();
    assert_eq!(a.duration().to_bits(), b.duration().to_bits());
    assert_eq!(a.waypoint_times(), b.waypoint_times());
}

#[test]
fn bad_inputs_are_errors() {
    let lim = limits([1.0; 6], [2.0; 6]);
    let wps: Vec<Q> = vec![[0.0; 6], [1.0; 6]];
    let is_invalid = |r: rpp_core::Result<Timed>| matches!(r, Err(RppError::InvalidInput(_)));
    assert!(is_invalid(time_parameterize(&[], &lim, &TimingOptions::default())));
    let mut nan = wps.clone();
    nan[1][3] = f64::NAN;
    assert!(is_invalid(time_parameterize(&nan, &lim, &TimingOptions::default())));
    let mut inf = wps.clone();
    inf[0][0] = f64::INFINITY;
    assert!(is_invalid(time_parameterize(&inf, &lim, &TimingOptions::default())));
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut l = lim.clone();
        l.max_velocity[2] = bad;
        assert!(is_invalid(time_parameterize(&wps, &l, &TimingOptions::default())), "vmax {bad}");
        let mut l = lim.clone();
        l.max_acceleration[5] = bad;
        assert!(is_invalid(time_parameterize(&wps, &l, &TimingOptions::default())), "amax {bad}");
        assert!(is_invalid(time_parameterize(&wps, &lim, &TimingOptions { time_step: bad, ..Default::default() })));
    }
    for bad in [-1e-3, f64::NAN, f64::INFINITY] {
        assert!(is_invalid(time_parameterize(&wps, &lim, &opts(bad))));
    }
    let msg = time_parameterize(
        &wps,
        &Limits { max_velocity: [1.0, 1.0, -2.0, 1.0, 1.0, 1.0], ..lim },
        &TimingOptions::default(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(msg.contains("joint 3") && msg.contains("max_velocity"), "{msg}");
}
