//! Corner blends of the tool path (SPEC §8.6, `blend_radius_m > 0`), after Phase 2 and the
//! shortcuts, before the plan is assembled and timed.
//!
//! **What is built.** At an interior node P (execution order) between the segments from the
//! previous node and to the next one, let `d = min(R, |P − P_prev| / 2, |P_next − P| / 2)`, A the
//! point `d` before P on the incoming segment and B the point `d` after P on the outgoing one
//! (halves at most, so neighbouring blends never overlap). The tool leaves the segment at A and
//! follows the quadratic Bézier curve with control points A, P, B to B, the parabolic zone of
//! industrial controllers: it is tangent to both segments at A and B, and every point of it is a
//! convex combination of A, P and B, all within `d ≤ R` of P, so the tool never leaves the ball of
//! radius R about the corner (and so stays within R of the polyline). The orientation follows the
//! same construction on rotations (de Casteljau with the geodesic interpolation of SPEC §5.4:
//! `slerp(slerp(R_A, R_P, u), slerp(R_P, R_B, u), u)`), starting and ending with the orientation the
//! sharp path has at A and B. A circular arc would also stay within R; the Bézier was chosen
//! because its orientation counterpart is defined by the same two interpolations and needs no
//! extra rule, and its length is at most 2d, which bounds the sampling.
//!
//! **Why not a B-spline through the nodes.** It would pass through the nodes and overshoot the
//! polyline between them; bounding that overshoot by R needs extra knots or a check and refit. A
//! blend per corner is local: each corner is validated, and kept sharp, on its own.
//!
//! **Validation.** Corners are decided in execution order, greedily. For a corner, the tool path
//! from where the current segment starts (its node, or the end B of the previous blend) to A, the
//! blend A → B, and the rest of the outgoing segment B → next node are tracked as motions with
//! the plan's own checks (SPEC §5.4 samples: limits, singularity, collision, jumps on the tracked IK
//! branch; with `motion_check = "certified"` also the det-J sign and the clearance certificate of
//! §8.5, self-collision included when on) and the last must arrive at the next node's Θ (within
//! [`super::smooth::ARRIVAL_TOLERANCE`], then set to it bit for bit, as the shortcuts do). If any
//! check fails the corner stays sharp: the segment keeps the samples it had (or the validated
//! B → node motion, after a blend), so a kept-sharp corner never costs validity. Nodes, their poses
//! and configurations never change; only the samples near blended corners do.
//!
//! Only Cartesian interpolation has a polyline tool path to round; `problem.rs` refuses a positive
//! radius with `interpolation = "joint"`.

use super::phase2::Placed;
use super::smooth::ARRIVAL_TOLERANCE;
use super::Context;
use crate::motion::{cartesian_motion_from_valid, curve_motion_from_valid, interpolate_pose};
use crate::plan::BlendMetrics;
use crate::pose::pose_from_xyz_rpy;
use nalgebra::Isometry3;

/// A corner whose blend would be shorter than this (metres of `d`) stays sharp: a segment of no
/// length (a pure rotation) has no tangent to leave along.
pub(crate) const MIN_BLEND_M: f64 = 1e-9;

/// Largest turn of the tool's direction of travel (radians) between two samples of a blend. The
/// blend's samples are what the timing (TOTG, `timing/`) follows, within 1e-4 rad: each sample is
/// a small corner of the joint path that TOTG can only take at a speed of about
/// `√(8 q̈max δ) / angle`, so a blend sampled only every `motion_step_m` (a 90° corner of 0.3 m
/// in 6 steps) timed *slower* than the sharp corners it replaces (exp1 with A*, R = 0.3: 7.0 s
/// against 6.3 s). At most 2° per sample (45 samples for 90°) makes those corners small enough
/// not to bind: 5.7 s.
pub(crate) const BLEND_TURN_PER_SAMPLE: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// Chords used to measure the length of one blend curve (for `metrics.path_length_m`); the chord
/// sum of a parabola with 256 chords is within about 1e-6 of its length relative to the radius.
const LENGTH_CHORDS: usize = 256;

/// The trajectory after blending, execution order: samples per segment (`flags[k][i]`: sample i of
/// segment k lies on a blend), the tool path length and what was blended.
pub(crate) struct Blended {
    pub segments: Vec<Vec<[f64; 6]>>,
    pub flags: Vec<Vec<bool>>,
    pub path_length_m: f64,
    pub metrics: BlendMetrics,
}

/// The pose on the blend with control poses `a`, `p`, `b` at `u` in [0, 1]: de Casteljau's
/// construction of the quadratic Bézier curve, positions and rotations alike (see the module docs).
pub(crate) fn blend_pose(a: &Isometry3<f64>, p: &Isometry3<f64>, b: &Isometry3<f64>, u: f64) -> Isometry3<f64> {
    interpolate_pose(&interpolate_pose(a, p, u), &interpolate_pose(p, b, u), u)
}

/// Where the current segment starts after a blend: the blend's end pose and configuration, and the
/// validated motion from there to the segment's end node (the fallback if the next corner stays
/// sharp).
struct After {
    pose: Isometry3<f64>,
    q: [f64; 6],
    rest: Vec<[f64; 6]>,
    /// The blend's distance `d` from its corner along this segment, metres.
    d: f64,
}

/// What an accepted blend adds: the straight part up to A, the blend (without its first sample,
/// the last of the straight part) and the state after it.
struct Accepted {
    straight: Vec<[f64; 6]>,
    curve: Vec<[f64; 6]>,
    after: After,
    length_m: f64,
}

/// Blends the corners of the plan (execution order: node positions, placed nodes, the samples of
/// each segment) within `radius` metres, as the module docs describe.
pub(crate) fn blend_corners(
    ctx: &Context<'_>,
    pos: &[[f64; 3]],
    placed: &[Placed],
    segments: Vec<Vec<[f64; 6]>>,
    radius: f64,
) -> Blended {
    let n = pos.len();
    let dist =
        |a: &[f64; 3], b: &[f64; 3]| ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
    let lens: Vec<f64> = pos.windows(2).map(|w| dist(&w[0], &w[1])).collect();
    let poses: Vec<Isometry3<f64>> = pos.iter().zip(placed).map(|(p, n)| pose_from_xyz_rpy(*p, n.rpy)).collect();
    let mut out = Vec::with_capacity(segments.len());
    let mut flags = Vec::with_capacity(segments.len());
    let mut after: Option<After> = None;
    let mut length = 0.0;
    let (mut blended, mut sharp) = (0, 0);
    for (k, original) in segments.into_iter().enumerate() {
        // Segment k runs from node k to node k + 1; its end corner is node k + 1 when interior.
        let accepted = if k + 2 < n {
            let got = try_corner(ctx, &poses, placed, &lens, k, radius, after.as_ref());
            if got.is_some() {
                blended += 1;
            } else {
                sharp += 1;
            }
            got
        } else {
            None
        };
        let start_len = after.as_ref().map_or(0.0, |a| a.d);
        match accepted {
            Some(acc) => {
                // After a blend the straight part repeats the blend's end as its first sample.
                let skip = usize::from(after.is_some());
                let mut samples: Vec<[f64; 6]> = acc.straight[skip..].to_vec();
                let mut f = vec![false; samples.len()];
                samples.extend_from_slice(&acc.curve);
                f.resize(samples.len(), true);
                length += (lens[k] - start_len - acc.after.d).max(0.0) + acc.length_m;
                out.push(samples);
                flags.push(f);
                after = Some(acc.after);
            }
            None => {
                let samples = match after.take() {
                    None => original,
                    Some(a) => a.rest[1..].to_vec(),
                };
                length += (lens[k] - start_len).max(0.0);
                flags.push(vec![false; samples.len()]);
                out.push(samples);
            }
        }
    }
    Blended {
        segments: out,
        flags,
        path_length_m: length,
        metrics: BlendMetrics { radius_m: radius, corners: n.saturating_sub(2), blended, sharp },
    }
}

/// The blend at the end corner (node k + 1) of segment k, validated, or `None` when it stays sharp.
fn try_corner(
    ctx: &Context<'_>,
    poses: &[Isometry3<f64>],
    placed: &[Placed],
    lens: &[f64],
    k: usize,
    radius: f64,
    after: Option<&After>,
) -> Option<Accepted> {
    let d = radius.min(0.5 * lens[k]).min(0.5 * lens[k + 1]);
    if d.is_nan() || d < MIN_BLEND_M {
        return None;
    }
    let checker = ctx.validity.checker();
    let params = &ctx.motion;
    let (p, next) = (&poses[k + 1], &poses[k + 2]);
    let a = interpolate_pose(&poses[k], p, 1.0 - d / lens[k]);
    let b = interpolate_pose(p, next, d / lens[k + 1]);
    // From the segment's start (its node, placed and checked; or the last blend's end, the last
    // sample of a validated motion) to A.
    let (from_pose, from_q) = match after {
        Some(s) => (s.pose, s.q),
        None => (poses[k], placed[k].q),
    };
    let straight = cartesian_motion_from_valid(checker, params, &from_pose, &from_q, &a).ok()?;
    let q_a = *straight.last()?;
    // Sampling: the curve is at most 2d long and its tool moves at most 2d per unit of u, so
    // ceil(2d / step) steps keep every sample within step_m of the next; its rotation is at most
    // the two halves' angles, bounded per step by max_joint_step as a straight segment's is; and
    // the direction of travel turns by at most BLEND_TURN_PER_SAMPLE per step (for the timing).
    let turn = a.rotation.angle_to(&p.rotation) + p.rotation.angle_to(&b.rotation);
    // The direction of travel turns by the corner's angle from A to B.
    let (u_in, u_out) = (p.translation.vector - a.translation.vector, b.translation.vector - p.translation.vector);
    let corner = u_in.angle(&u_out);
    let steps = (2.0 * d / params.step_m).max(turn / params.max_joint_step).max(corner / BLEND_TURN_PER_SAMPLE).ceil();
    let steps = if steps.is_finite() && steps >= 1.0 { steps.min(1e5) as usize } else { 1 };
    let curve = curve_motion_from_valid(checker, params, &|u| blend_pose(&a, p, &b, u), steps, &q_a).ok()?;
    let q_b = *curve.last()?;
    let mut rest = cartesian_motion_from_valid(checker, params, &b, &q_b, next).ok()?;
    let end = rest.last_mut()?;
    let target = placed[k + 2].q;
    if (0..6).any(|j| (end[j] - target[j]).abs() > ARRIVAL_TOLERANCE) {
        return None;
    }
    // Bit for bit the node's configuration, so nodes and samples agree exactly.
    *end = target;
    let length_m = curve_length(&a, p, &b);
    Some(Accepted { straight, curve: curve[1..].to_vec(), after: After { pose: b, q: q_b, rest, d }, length_m })
}

/// Length of the blend's tool path, metres (chord sum, [`LENGTH_CHORDS`] chords).
fn curve_length(a: &Isometry3<f64>, p: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let (a, p, b) = (a.translation.vector, p.translation.vector, b.translation.vector);
    let at = |u: f64| a * ((1.0 - u) * (1.0 - u)) + p * (2.0 * u * (1.0 - u)) + b * (u * u);
    (0..LENGTH_CHORDS)
        .map(|i| (at((i + 1) as f64 / LENGTH_CHORDS as f64) - at(i as f64 / LENGTH_CHORDS as f64)).norm())
        .sum()
}

#[cfg(test)]
mod tests {
    //! The blend of one hand-made corner: within the radius, on the lines elsewhere, exact at the
    //! nodes; and kept sharp (samples untouched) when an obstacle sits on the blend but clear of
    //! the sharp path.
    use super::*;
    use crate::motion::{cartesian_motion, check_configuration};
    use crate::problem::Problem;
    use crate::scene::Scene;

    /// The paper arm with thin links (so an obstacle can sit inside the corner, clear of the sharp
    /// path's envelope), tool pointing down (rpy 180, 0, 0: the last link is vertical above the TCP).
    fn problem(obstacle: Option<[f64; 3]>) -> Problem {
        let ob = obstacle.map_or(String::new(), |c| {
            format!("[[obstacles]]\nkind = \"sphere\"\ncenter = [{}, {}, {}]\nradius = 0.02\n", c[0], c[1], c[2])
        });
        let toml = format!(
            "name = \"blend-corner\"\nmode = \"rpp\"\nseed = 1\n\n[robot]\npreset = \"paper-6dof\"\nlink_radius = 0.01\n\n\
             [workspace]\nstep = 1.0\nmin = [-5.0, -5.0, -5.0]\nmax = [5.0, 5.0, 5.0]\n\n[start]\nposition = [2.0, -1.0, 2.0]\n\n\
             [target]\nposition = [3.0, 0.0, 2.0]\nrpy_deg = [180.0, 0.0, 0.0]\n\n[planner]\nsearch = \"astar\"\n\
             blend_radius_m = 0.4\n\n{ob}"
        );
        Problem::new(Scene::from_toml_str(&toml, "blend-corner.toml").expect("scene")).expect("problem")
    }

    const POS: [[f64; 3]; 3] = [[2.0, -1.0, 2.0], [2.0, 0.0, 2.0], [3.0, 0.0, 2.0]];
    const RPY: [f64; 3] = [std::f64::consts::PI, 0.0, 0.0];

    /// Nodes and sharp segments (execution order) from the first IK solution of the first pose
    /// whose two straight motions are valid.
    fn sharp_path(ctx: &Context<'_>) -> (Vec<Placed>, Vec<Vec<[f64; 6]>>) {
        let checker = ctx.validity.checker();
        let poses: Vec<_> = POS.iter().map(|p| pose_from_xyz_rpy(*p, RPY)).collect();
        for sol in checker.robot().ik(&poses[0]) {
            let Ok(s1) = cartesian_motion(checker, &ctx.motion, &poses[0], &sol.q, &poses[1]) else { continue };
            let q1 = *s1.last().unwrap();
            let Ok(s2) = cartesian_motion(checker, &ctx.motion, &poses[1], &q1, &poses[2]) else { continue };
            let q2 = *s2.last().unwrap();
            let placed = [sol.q, q1, q2].map(|q| Placed { rpy: RPY, q }).to_vec();
            return (placed, vec![s1, s2]);
        }
        panic!("no valid sharp corner for the test");
    }

    fn dist3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    /// Distance from `p` to the segment `a`–`b`.
    fn to_segment(p: &[f64; 3], a: &[f64; 3], b: &[f64; 3]) -> f64 {
        let d: [f64; 3] = std::array::from_fn(|j| b[j] - a[j]);
        let l2: f64 = d.iter().map(|x| x * x).sum();
        let t = ((0..3).map(|j| (p[j] - a[j]) * d[j]).sum::<f64>() / l2).clamp(0.0, 1.0);
        dist3(p, &std::array::from_fn(|j| a[j] + t * d[j]))
    }

    fn tcp(ctx: &Context<'_>, q: &[f64; 6]) -> [f64; 3] {
        let v = ctx.problem.robot().fk(q).translation.vector;
        [v.x, v.y, v.z]
    }

    #[test]
    fn a_valid_corner_is_blended_within_the_radius() {
        let problem = problem(None);
        let ctx = Context::new(&problem, None);
        let (placed, segments) = sharp_path(&ctx);
        let radius = 0.4;
        let b = blend_corners(&ctx, &POS, &placed, segments.clone(), radius);
        assert_eq!((b.metrics.corners, b.metrics.blended, b.metrics.sharp), (1, 1, 0));
        // The nodes' configurations are where the trajectory starts and ends, bit for bit.
        assert_eq!(b.segments[0][0], placed[0].q);
        assert_eq!(*b.segments[1].last().unwrap(), placed[2].q);
        let mut on_blend = 0;
        let mut farthest: f64 = 0.0;
        for (k, (seg, flags)) in b.segments.iter().zip(&b.flags).enumerate() {
            assert_eq!(seg.len(), flags.len());
            for (q, &f) in seg.iter().zip(flags) {
                let checker = ctx.validity.checker();
                assert!(check_configuration(checker, q, ctx.motion.singularity_eps).is_ok());
                let p = tcp(&ctx, q);
                if f {
                    on_blend += 1;
                    // Within the radius of the corner (node 1), and off the polyline (it is cut).
                    assert!(dist3(&p, &POS[1]) <= radius + 1e-9, "{p:?}");
                    let off = to_segment(&p, &POS[0], &POS[1]).min(to_segment(&p, &POS[1], &POS[2]));
                    farthest = farthest.max(off);
                } else {
                    assert!(to_segment(&p, &POS[k], &POS[k + 1]) < 1e-9, "segment {k}: {p:?} off its line");
                }
            }
        }
        assert!(on_blend >= 4, "{on_blend} blend samples");
        // A 90° corner with d = 0.4: the curve's midpoint is d·√2/4 from the corner, d·√2/8... from
        // the lines; some sample must be visibly off the polyline.
        assert!(farthest > 0.05, "the blend does not cut the corner: {farthest}");
        // Shorter than the polyline by the corner's cut: 2d − (length of the parabola).
        assert!(b.path_length_m < 2.0 - 0.1 && b.path_length_m > 2.0 - 0.8, "{}", b.path_length_m);
        // Consecutive tool positions never farther apart than motion_step_m.
        let all: Vec<[f64; 3]> = b.segments.iter().flatten().map(|q| tcp(&ctx, q)).collect();
        for w in all.windows(2) {
            assert!(dist3(&w[0], &w[1]) <= ctx.motion.step_m + 1e-9);
        }
    }

    #[test]
    fn a_blend_that_touches_an_obstacle_stays_sharp() {
        let free = problem(None);
        let ctx = Context::new(&free, None);
        let (placed, _) = sharp_path(&ctx);
        let poses: Vec<_> = POS.iter().map(|p| pose_from_xyz_rpy(*p, RPY)).collect();
        let d = 0.4;
        let a = interpolate_pose(&poses[0], &poses[1], 1.0 - d);
        let b = interpolate_pose(&poses[1], &poses[2], d);
        let mid = blend_pose(&a, &poses[1], &b, 0.5).translation.vector;
        // A small ball where the blended tool passes, ~0.14 m inside the corner.
        let blocked = problem(Some([mid.x, mid.y, mid.z]));
        let ctx = Context::new(&blocked, None);
        // The sharp corner is still valid with it (the precondition of the test) ...
        let checker = ctx.validity.checker();
        let s1 = cartesian_motion(checker, &ctx.motion, &poses[0], &placed[0].q, &poses[1]).expect("sharp 1 valid");
        let s2 = cartesian_motion(checker, &ctx.motion, &poses[1], &placed[1].q, &poses[2]).expect("sharp 2 valid");
        let segments = vec![s1, s2];
        // ... the blend is not, so the corner stays sharp with its samples untouched.
        let got = blend_corners(&ctx, &POS, &placed, segments.clone(), d);
        assert_eq!((got.metrics.blended, got.metrics.sharp), (0, 1));
        assert_eq!(got.segments, segments);
        assert!(got.flags.iter().flatten().all(|f| !f));
        assert!((got.path_length_m - 2.0).abs() < 1e-12);
    }
}
