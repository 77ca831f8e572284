//! The plan document from what the planner found: header, nodes and samples in execution order,
//! metrics (SPEC §7).

use super::blend::Blended;
use super::direction::Direction;
use super::phase2::{Phase2Ok, Placed};
use crate::config::{Mode, Phase2Kind, SearchKind};
use crate::plan::{
    clean, path_metrics, pose_error, rpy_deg_wrapped, Metrics, Node, ObstacleInfo, Phase1Metrics, Plan, PlanHeader,
    PlannerInfo, PoseError, RobotInfo, Sample, StartInfo, TargetInfo,
};
use crate::pose::{deg3_to_rad, joints_to_deg};
use crate::problem::Problem;
use crate::search::dyna_q::EpisodeStats;
use crate::timing::{time_parameterize, Limits, Timed, TimingOptions};

/// The plan's header; the selection is the rule in force (FP always takes the first feasible).
pub(crate) fn header(problem: &Problem, direction: &Direction) -> PlanHeader {
    let scene = problem.scene();
    let p = &scene.planner;
    PlanHeader {
        scene: scene.name.clone(),
        mode: scene.mode,
        start: StartInfo {
            position: scene.start,
            rpy_deg: (scene.mode == Mode::Fp).then_some(scene.start_rpy_deg),
            anchor: None,
        },
        target: TargetInfo { position: scene.target, rpy_deg: scene.target_rpy_deg, anchor: None },
        robot: RobotInfo {
            self_collision_exempt: problem.checker().self_collision().then(|| {
                problem.checker().self_collision_exempt().iter().map(|(a, b)| [a.to_string(), b.to_string()]).collect()
            }),
            ..RobotInfo::new(&scene.robot, p.collision_model, p.safety_factor, p.singularity_eps)
        },
        planner: PlannerInfo {
            search: p.search,
            reward: p.reward,
            interpolation: p.interpolation,
            selection: direction.selection,
            motion_step_m: p.motion_step_m,
            max_joint_step_deg: p.max_joint_step_deg,
            smoothing: p.smoothing,
            blend_radius_m: p.blend_radius_m,
            seed: scene.seed,
            episodes: p.episodes,
            planning_steps: p.effective_planning_steps(),
            alpha: p.alpha,
            gamma: p.gamma(),
            posture_step_deg: p.posture_step_deg,
            lattice_step_m: scene.workspace.step,
            max_alternations: p.max_alternations,
            motion_check: p.motion_check,
            certify_depth: p.certify_depth,
            self_collision: problem.checker().self_collision(),

            phase2: (p.phase2 == Phase2Kind::Global).then_some(p.phase2),
            posture_weight_deg: (p.phase2 == Phase2Kind::Global).then_some(p.posture_weight_deg),
        },
        obstacles: scene.obstacles.iter().map(ObstacleInfo::from).collect(),
    }
}

/// Metrics before anything is measured.
pub(crate) fn empty_metrics(search: SearchKind) -> Metrics {
    Metrics {
        path_length_m: 0.0,
        nodes: 0,
        alternations: 0,
        joint_range_deg: [0.0; 6],
        mean_range_joints_1_3_deg: 0.0,
        weighted_joint_motion_deg: 0.0,
        joint_travel_deg: [0.0; 6],
        posture_change_deg: Vec::new(),
        target_pose_error: PoseError::default(),
        phase1: Phase1Metrics {
            search,
            episodes: 0,
            converged_episode: None,
            optimal_length_m: None,
            min_steps: None,
            path_length_m: None,
            runs: 0,
            time_s: 0.0,
        },
        phase2_time_s: 0.0,
        phase2: None,
        total_time_s: 0.0,
        duration_s: None,
        max_velocity_ratio: None,
        max_acceleration_ratio: None,
        smoothing: None,
        blends: None,
    }
}

/// Phase 2's result along `positions` (planning order) in execution order: positions, placed
/// nodes, and the segments reversed in order and in their samples when planning ran backwards.
pub(crate) fn execution_order(
    direction: &Direction,
    positions: &[[f64; 3]],
    ok: Phase2Ok,
) -> (Vec<[f64; 3]>, Vec<Placed>, Vec<Vec<[f64; 6]>>) {
    let pos = direction.execution_order(positions);
    let placed: Vec<Placed> = direction.execution_order(&ok.nodes);
    let segments: Vec<Vec<[f64; 6]>> = if direction.reversed {
        ok.segments.iter().rev().map(|s| s.iter().rev().cloned().collect()).collect()
    } else {
        ok.segments
    };
    (pos, placed, segments)
}

/// The plan from Phase 2's result along `positions` (planning order). Timings are the caller's.
/// `blend` rounds the corners (SPEC §8.6) of the execution-order path, or returns `None` to keep
/// the segments as they are.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_plan(
    problem: &Problem,
    direction: &Direction,
    header: PlanHeader,
    positions: &[[f64; 3]],
    ok: Phase2Ok,
    mut metrics: Metrics,
    learning_curve: Vec<EpisodeStats>,
    blend: impl FnOnce(&[[f64; 3]], &[Placed], &[Vec<[f64; 6]>]) -> Option<Blended>,
) -> Plan {
    let (pos, placed, segments) = execution_order(direction, positions, ok);
    // The blended samples are moved out; only their length and counts are read afterwards.
    let (segments, flags, blended) = match blend(&pos, &placed, &segments) {
        Some(b) => (b.segments, b.flags, Some((b.path_length_m, b.metrics))),
        None => {
            let flags = segments.iter().map(|s| vec![false; s.len()]).collect();
            (segments, flags, None)
        }
    };
    let nodes: Vec<Node> = pos
        .iter()
        .zip(&placed)
        .map(|(p, n)| Node { position: *p, rpy_deg: rpy_deg_wrapped(n.rpy), joints_deg: joints_to_deg(&n.q) })
        .collect();
    let all: Vec<[f64; 6]> = segments.iter().flatten().cloned().collect();
    let robot = problem.robot();
    let timed = time_trajectory(robot, &all);
    let times = timed.as_ref().map(|t| t.waypoint_times());
    let trajectory: Vec<Sample> = segments
        .iter()
        .enumerate()
        .zip(&flags)
        .flat_map(|((k, seg), f)| seg.iter().zip(f).map(move |(q, &on_blend)| (k, q, on_blend)))
        .enumerate()
        .map(|(i, (k, q, on_blend))| {
            let t_s = times.map(|t| t[i]);
            let (qd, qdd) = match (&timed, t_s) {
                (Some(timed), Some(t)) => {
                    let (_, qd, qdd) = timed.sample(t);
                    (Some(qd.map(|x| clean(x.to_degrees()))), Some(qdd.map(|x| clean(x.to_degrees()))))
                }
                _ => (None, None),
            };
            Sample {
                segment: k,
                joints_deg: joints_to_deg(q),
                t_s,
                velocity_deg_s: qd,
                acceleration_deg_s2: qdd,
                blend: on_blend,
            }
        })
        .collect();
    if let Some(t) = &timed {
        metrics.duration_s = Some(t.duration());
        metrics.max_velocity_ratio = Some(t.max_velocity_ratio());
        metrics.max_acceleration_ratio = Some(t.max_acceleration_ratio());
    }
    let rpys: Vec<[f64; 3]> = placed.iter().map(|n| n.rpy).collect();
    let qs: Vec<[f64; 6]> = placed.iter().map(|n| n.q).collect();
    let (len, range, weighted, travel, posture) = path_metrics(robot, &pos, &rpys, &qs, &all);
    // With blends the tool leaves the polyline near blended corners: the length is the straight
    // parts plus the blend curves.
    metrics.path_length_m = blended.map_or(len, |b| b.0);
    metrics.blends = blended.map(|b| b.1);
    metrics.nodes = nodes.len();
    metrics.joint_range_deg = range.map(clean);
    metrics.mean_range_joints_1_3_deg = clean((range[0] + range[1] + range[2]) / 3.0);
    metrics.weighted_joint_motion_deg = clean(weighted);
    metrics.joint_travel_deg = travel.map(clean);
    metrics.posture_change_deg = posture;
    let scene = problem.scene();
    metrics.target_pose_error =
        pose_error(robot, qs.last().expect("plan has nodes"), scene.target, deg3_to_rad(scene.target_rpy_deg));
    Plan { header, nodes, trajectory, metrics, learning_curve }
}

/// Largest joint-space distance (Euclidean, radians) between a trajectory sample and the timed
/// path that rounds its corner (TOTG's δ, SPEC §8.6). The samples of a plan are dense, so nearly
/// every one is a corner; 1e-4 rad keeps the tool within about 0.1 mm per metre of reach of the
/// sampled path, while a δ of 0 would stop the arm at every sample.
pub const TIMING_MAX_DEVIATION: f64 = 1e-4;

/// Integration step of the phase plane, seconds (TOTG's Δt).
pub const TIMING_STEP: f64 = 1e-3;

/// The samples (radians, execution order) timed time-optimally within `robot`'s speed limits, at
/// rest at both ends (SPEC §8.6). `None` only if the integration's runaway guard trips: the plan
/// is then returned untimed rather than failed, since its geometry is valid.
fn time_trajectory(robot: &crate::robot::Robot, samples: &[[f64; 6]]) -> Option<Timed> {
    let limits = Limits { max_velocity: robot.max_velocity(), max_acceleration: robot.max_acceleration() };
    let options = TimingOptions { max_deviation: TIMING_MAX_DEVIATION, time_step: TIMING_STEP };
    time_parameterize(samples, &limits, &options).ok()
}
