//! End-to-end checks of the planner on the paper's scenes: each plan is checked against the SPEC
//! with code independent of the planner's own checks (plain FK, segment–point distances).

use rpp_core::config::{MotionCheck, SearchKind};
use rpp_core::nalgebra::{UnitQuaternion, Vector3};
use rpp_core::plan::{FailureKind, Outcome, Plan, PlanFailure};
use rpp_core::planner::{check, plan, plan_with, PlanOptions};
use rpp_core::pose::{pose_from_array_deg, rpy_to_rotation};
use rpp_core::problem::Problem;
use rpp_core::scene::Scene;
use std::path::PathBuf;
use std::time::Instant;

fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(format!("{name}.toml"))
}

fn load(name: &str, search: SearchKind) -> Scene {
    let mut s = Scene::from_toml_file(scene_path(name)).expect("bundled scene loads");
    s.planner.search = search;
    // These tests check the paper's algorithm and results: §5.4's sampled motion check (SPEC §8.5
    // certifies by default, under which greedy Phase 2 cannot place exp3; see tests/certify.rs).
    s.planner.motion_check = MotionCheck::Sampled;
    s
}

/// A bundled scene with `search`, validated as a whole.
fn problem(name: &str, search: SearchKind) -> Problem {
    Problem::new(load(name, search)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The plan of a problem that must plan.
fn planned(problem: &Problem) -> Plan {
    match plan(problem) {
        Ok(Outcome::Planned(p)) => p,
        Ok(Outcome::Failed(f)) => panic!("{}: {f}", problem.scene().name),
        Err(e) => panic!("{}: {e}", problem.scene().name),
    }
}

/// Distance from point p to segment ab.
fn seg_dist(a: Vector3<f64>, b: Vector3<f64>, p: Vector3<f64>) -> f64 {
    let ab = b - a;
    let t = if ab.norm_squared() > 0.0 { ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * t - p).norm()
}

/// SPEC §4 model `full`, k = 1, written from the DH frames: O1→O2, O2→M2, M2→O3, O3→M3, M3→O4, O4→O5, O5→O6.
fn collides_independent(scene: &Scene, q: &[f64; 6]) -> bool {
    let f = scene.robot.frames(q);
    let o = |i: usize| f[i].translation.vector;
    let x = |i: usize| f[i].rotation * Vector3::x();
    let a = |i: usize| scene.robot.joints()[i].a; // a[i] of row i+1 moves along x_i
    let m = |i: usize| o(i) + x(i) * a(i);
    let segs = [(o(1), o(2)), (o(2), m(2)), (m(2), o(3)), (o(3), m(3)), (m(3), o(4)), (o(4), o(5)), (o(5), o(6))];
    let r = scene.robot.link_radii()[0];
    scene.obstacles.iter().any(|ob| match ob.shape {
        rpp_core::collision::Shape::Sphere { center, radius } => {
            segs.iter().any(|(s, e)| seg_dist(*s, *e, center.coords) <= r + radius + 1e-12)
        }
        _ => panic!("paper scenes have only spheres"),
    })
}

fn check_plan(scene: &Scene, plan: &Plan, rpp_mode: bool) {
    let robot = &scene.robot;
    assert!(plan.nodes.len() >= 2);
    assert_eq!(plan.nodes.first().unwrap().position, scene.start);
    assert_eq!(plan.nodes.last().unwrap().position, scene.target);
    // Nodes are lattice neighbours and FK of each node's joints reproduces its pose.
    for w in plan.nodes.windows(2) {
        let d: Vec<f64> = (0..3).map(|k| (w[1].position[k] - w[0].position[k]).abs()).collect();
        assert!(d.iter().all(|x| *x == 0.0 || (*x - 1.0).abs() < 1e-12) && d.iter().any(|x| *x > 0.0), "{d:?}");
    }
    for n in &plan.nodes {
        let q = n.joints_deg.map(f64::to_radians);
        let want = pose_from_array_deg([
            n.position[0],
            n.position[1],
            n.position[2],
            n.rpy_deg[0],
            n.rpy_deg[1],
            n.rpy_deg[2],
        ]);
        let got = robot.fk(&q);
        assert!((got.translation.vector - want.translation.vector).norm() < 1e-6, "node {n:?}");
        assert!(got.rotation.angle_to(&want.rotation) < 1e-6, "node {n:?}");
        assert!(robot.within_limits(&q));
    }
    if rpp_mode {
        let last = plan.nodes.last().unwrap();
        let t = scene.target_rpy_deg.map(f64::to_radians);
        let want = UnitQuaternion::from_rotation_matrix(&rpy_to_rotation(t));
        let got = robot.fk(&last.joints_deg.map(f64::to_radians)).rotation;
        assert!(got.angle_to(&want) < 1e-6, "target orientation met exactly");
        assert!(plan.metrics.target_pose_error.rotation_deg < 1e-4);
    }
    // Segments begin and end with their nodes' configurations; samples valid and continuous.
    let segs = plan.nodes.len() - 1;
    for k in 0..segs {
        let s: Vec<_> = plan.trajectory.iter().filter(|s| s.segment == k).collect();
        assert!(s.len() >= 2);
        assert_eq!(s.first().unwrap().joints_deg, plan.nodes[k].joints_deg);
        assert_eq!(s.last().unwrap().joints_deg, plan.nodes[k + 1].joints_deg);
    }
    let max_step = scene.planner.max_joint_step_deg;
    for w in plan.trajectory.windows(2) {
        if w[0].segment == w[1].segment {
            for j in 0..6 {
                assert!((w[1].joints_deg[j] - w[0].joints_deg[j]).abs() <= max_step + 1e-9);
            }
        }
    }
    for s in &plan.trajectory {
        let q = s.joints_deg.map(f64::to_radians);
        assert!(robot.within_limits(&q), "{s:?}");
        assert!(!collides_independent(scene, &q), "sample in collision: {s:?}");
        assert!(robot.jacobian_det(&q).abs() > scene.planner.singularity_eps);
    }
    // Metrics agree with the trajectory.
    let m = &plan.metrics;
    let len: f64 = plan
        .nodes
        .windows(2)
        .map(|w| (0..3).map(|k| (w[1].position[k] - w[0].position[k]).powi(2)).sum::<f64>().sqrt())
        .sum();
    assert!((m.path_length_m - len).abs() < 1e-9);
    assert_eq!(m.nodes, plan.nodes.len());
    for j in 0..6 {
        let (lo, hi) = plan
            .trajectory
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), s| (l.min(s.joints_deg[j]), h.max(s.joints_deg[j])));
        assert!((m.joint_range_deg[j] - (hi - lo)).abs() < 1e-6);
    }
    let mean = (m.joint_range_deg[0] + m.joint_range_deg[1] + m.joint_range_deg[2]) / 3.0;
    assert!((m.mean_range_joints_1_3_deg - mean).abs() < 1e-6);
    let w = robot.weights();
    let weighted: f64 = plan
        .nodes
        .windows(2)
        .map(|p| (0..6).map(|j| w[j] * (p[1].joints_deg[j] - p[0].joints_deg[j]).abs()).sum::<f64>())
        .sum();
    assert!((m.weighted_joint_motion_deg - weighted).abs() < 1e-6);
    assert_eq!(m.posture_change_deg.len(), plan.nodes.len() - 1);
    // The JSON is valid and says ok.
    let v: serde_json::Value = serde_json::from_str(&plan.to_json()).unwrap();
    assert_eq!(v["format"], "rpp-plan/1");
    assert_eq!(v["status"], "ok");
    assert_eq!(v["nodes"].as_array().unwrap().len(), plan.nodes.len());
}

#[test]
fn paper_scenes_plan_with_astar_and_satisfy_the_spec() {
    for name in ["exp1", "exp2", "exp3", "fp"] {
        let problem = problem(name, SearchKind::Astar);
        let p = planned(&problem);
        check_plan(problem.scene(), &p, name != "fp");
    }
}

#[test]
fn exp3_plans_with_dyna_q() {
    let problem = problem("exp3", SearchKind::DynaQ);
    let p = planned(&problem);
    check_plan(problem.scene(), &p, true);
    assert!(p.metrics.phase1.episodes > 0);
    assert!(!p.learning_curve.is_empty());
}

#[test]
fn rpp_moves_heavy_joints_less_than_fp() {
    let rpp = planned(&problem("exp1", SearchKind::Astar));
    let fp = planned(&problem("fp", SearchKind::Astar));
    assert!(
        rpp.metrics.mean_range_joints_1_3_deg < fp.metrics.mean_range_joints_1_3_deg,
        "rpp {} vs fp {}",
        rpp.metrics.mean_range_joints_1_3_deg,
        fp.metrics.mean_range_joints_1_3_deg
    );
}

fn strip_times(json: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    let m = v["metrics"].as_object_mut().unwrap();
    m.remove("phase2_time_s");
    m.remove("total_time_s");
    m["phase1"].as_object_mut().unwrap().remove("time_s");
    v
}

#[test]
fn same_plan_on_any_number_of_threads() {
    let problem = problem("exp3", SearchKind::DynaQ);
    let on = |threads| plan_with(&problem, PlanOptions { threads: Some(threads), ..PlanOptions::default() }).unwrap();
    let one = on(1).into_result().unwrap();
    let two = on(2).into_result().unwrap();
    let three = on(3).into_result().unwrap();
    assert_eq!(strip_times(&one.to_json()), strip_times(&two.to_json()));
    assert_eq!(strip_times(&one.to_json()), strip_times(&three.to_json()));
}

/// Validates `scene` and plans it; the scene must be valid and planning must fail.
fn failure_of(scene: Scene) -> Box<PlanFailure> {
    match Problem::new(scene).and_then(|problem| plan(&problem)) {
        Ok(Outcome::Failed(f)) => f,
        Err(e) => panic!("expected a planning failure, got {e}"),
        Ok(Outcome::Planned(_)) => panic!("expected a planning failure, got a plan"),
    }
}

#[test]
fn target_out_of_reach_fails_fast() {
    let mut scene = load("exp3", SearchKind::DynaQ);
    scene.workspace.min = [-12.0; 3];
    scene.workspace.max = [12.0; 3];
    scene.target = [11.0, 11.0, 11.0];
    let t = Instant::now();
    let f = failure_of(scene);
    assert_eq!(f.kind, FailureKind::TargetInfeasible);
    assert!(f.blocked[0].reasons.contains_key("no_ik"));
    assert!(t.elapsed().as_secs_f64() < 5.0);
    let v: serde_json::Value = serde_json::from_str(&f.to_json()).unwrap();
    assert_eq!(v["status"], "failed");
    assert_eq!(v["error"]["kind"], "target_infeasible");
}

#[test]
fn target_in_collision_in_every_solution_fails() {
    let mut scene = load("exp3", SearchKind::Astar);
    // A large ball around the target's approach but not containing the target point itself.
    scene.obstacles.push(rpp_core::collision::Obstacle::sphere(rpp_core::nalgebra::Point3::new(0.0, 3.0, -0.5), 1.2));
    let f = failure_of(scene);
    assert_eq!(f.kind, FailureKind::TargetInfeasible, "{f}");
    assert!(f.blocked[0].reasons.keys().any(|k| k.starts_with("collision:")), "{f}");
}

#[test]
fn enclosed_start_has_no_path() {
    let mut scene = load("exp3", SearchKind::DynaQ);
    let s = scene.start;
    for dx in -1..=1 {
        for dy in -1..=1 {
            for dz in -1..=1 {
                if (dx, dy, dz) == (0, 0, 0) {
                    continue;
                }
                let c = [s[0] + dx as f64, s[1] + dy as f64, s[2] + dz as f64];
                if c.iter().all(|v| v.abs() <= 5.0) {
                    scene
                        .obstacles
                        .push(rpp_core::collision::Obstacle::sphere(rpp_core::nalgebra::Point3::from(c), 0.05));
                }
            }
        }
    }
    let t = Instant::now();
    let f = failure_of(scene);
    assert_eq!(f.kind, FailureKind::Phase1NoPath, "{f}");
    assert!(t.elapsed().as_secs_f64() < 5.0);
}

#[test]
fn check_scene_reports_reachability() {
    let r = check(&problem("exp3", SearchKind::Astar));
    assert_eq!(r.lattice_states, 11 * 11 * 11);
    assert_eq!(r.blocked_by_obstacles, 7);
    // SPEC §5.1: at least the base axis x = y = 0 is pruned (11 states, minus blocked ones there: none).
    assert!(r.pruned_unreachable >= 11, "{}", r.pruned_unreachable);
    assert_eq!(r.target.orientations, 1);
    assert!(r.target.collision_free >= 1);
    assert!(r.start.feasible_orientations >= 1);
}

#[test]
fn equal_motion_ties_go_to_the_target_solution_nearer_home() {
    // The 2π-equivalents of joint 6 (range ±360°) move identically; the plan keeps the one nearer q = 0.
    for name in ["exp1", "exp3"] {
        let p = planned(&problem(name, SearchKind::Astar));
        let j6 = p.nodes.last().unwrap().joints_deg[5];
        assert!(j6.abs() <= 180.0 + 1e-9, "{name}: target joint 6 = {j6}");
    }
}

/// SPEC §5.3 selection, re-derived from the public pieces: at every node (planning order, from the
/// target), no candidate of a lower M than the chosen one has a valid motion from the previous node,
/// and no feasible candidate of the same M moves the joints less by eq. 11.
#[test]
fn every_node_takes_the_lowest_feasible_m_and_the_least_weighted_motion() {
    use rpp_core::motion::{cartesian_motion, MotionParams};
    use rpp_core::nalgebra::{Isometry3, Translation3};
    use rpp_core::posture::{candidates, increments, CandidateOrder};
    for name in ["exp1", "exp3"] {
        let problem = problem(name, SearchKind::Astar);
        let p = planned(&problem);
        let (scene, checker) = (problem.scene(), problem.checker());
        let params = MotionParams::default();
        let inc = increments(4, CandidateOrder::Symmetric);
        let rad3 = |v: [f64; 3]| v.map(f64::to_radians);
        let nodes: Vec<_> = p.nodes.iter().rev().collect(); // planning order
        for t in 1..nodes.len() {
            let (prev, node) = (nodes[t - 1], nodes[t]);
            let q_prev = prev.joints_deg.map(f64::to_radians);
            let prev_pose = pose_from_array_deg([
                prev.position[0],
                prev.position[1],
                prev.position[2],
                prev.rpy_deg[0],
                prev.rpy_deg[1],
                prev.rpy_deg[2],
            ]);
            let cands = candidates(rad3(prev.rpy_deg), &inc, 4);
            let want = UnitQuaternion::from_rotation_matrix(&rpy_to_rotation(rad3(node.rpy_deg)));
            let chosen = cands.iter().find(|c| c.rotation.angle_to(&want) < 1e-9).expect("node rpy is a candidate");
            let m = chosen.increment.m();
            let chosen_cost = scene.robot.weighted_distance(&node.joints_deg.map(f64::to_radians), &q_prev);
            for c in cands.iter().filter(|c| c.increment.m() <= m) {
                let p3 = node.position;
                let pose = Isometry3::from_parts(Translation3::new(p3[0], p3[1], p3[2]), c.rotation);
                let motion = cartesian_motion(checker, &params, &prev_pose, &q_prev, &pose);
                if c.increment.m() < m {
                    assert!(motion.is_err(), "{name} node {t}: lower M candidate {:?} is feasible", c.increment);
                } else if let Ok(samples) = motion {
                    let cost = scene.robot.weighted_distance(samples.last().unwrap(), &q_prev);
                    assert!(
                        cost >= chosen_cost - 1e-6,
                        "{name} node {t}: {:?} costs {cost} < chosen {chosen_cost}",
                        c.increment
                    );
                }
            }
        }
    }
}
