//! SPEC §8.2: start and target off the lattice, joined to anchors; the memory limit of a lattice.
//! Expected anchors are worked out here by hand from the rule, not read from the planner.

use rpp_core::lattice::Lattice;
use rpp_core::plan::{FailureKind, Outcome, Plan};
use rpp_core::planner::plan;
use rpp_core::problem::{Problem, MAX_LATTICE_BYTES};
use rpp_core::scene::Scene;

/// The paper's exp3 set-up (SPEC §6, motion checked at samples as in §5.4) with the given start, target, extra TOML and search.
fn toml(start: [f64; 3], target: [f64; 3], extra: &str) -> String {
    format!(
        r#"
name = "anchors"
seed = 1
[robot]
preset = "paper-6dof"
[workspace]
min = [-5.0, -5.0, -5.0]
max = [5.0, 5.0, 5.0]
[start]
position = {start:?}
[target]
position = {target:?}
rpy_deg = [43.0, 8.0, 21.0]
[[obstacles]]
kind = "spheres"
radius = 0.3
centers = [[0, 2, 0], [0, 2, 2], [0, 2, 1], [0, 1, -1], [0, 2, -1], [0, 1, 1], [0, 1, 2]]
{extra}
[planner]
search = "astar"
# exp3's scene plans under the paper's sampled check; the certified one needs global Phase 2 here.
motion_check = "sampled"
"#
    )
}

fn problem(start: [f64; 3], target: [f64; 3], extra: &str) -> Problem {
    from_text(&toml(start, target, extra))
}

/// The same with thin links (0.1 m), so that small obstacles near the target leave it feasible.
fn thin(start: [f64; 3], target: [f64; 3], extra: &str) -> Problem {
    from_text(
        &toml(start, target, extra).replace("preset = \"paper-6dof\"", "preset = \"paper-6dof\"\nlink_radius = 0.1"),
    )
}

fn from_text(text: &str) -> Problem {
    Problem::new(Scene::from_toml_str(text, "anchors.toml").expect("scene parses")).unwrap_or_else(|e| panic!("{e}"))
}

fn planned(p: &Problem) -> Plan {
    match plan(p).expect("plans") {
        Outcome::Planned(plan) => plan,
        Outcome::Failed(f) => panic!("{f}"),
    }
}

const START: [f64; 3] = [0.0, -2.0, 4.0];
const TARGET: [f64; 3] = [0.0, 3.0, -2.0];

fn unit_lattice() -> Lattice {
    Lattice::new([-5.0; 3], [5.0; 3], 1.0).unwrap()
}

/// Index of the integer point `p` of the [-5, 5]³ unit lattice: i + 11 j + 121 k.
fn idx(p: [i32; 3]) -> usize {
    let c = p.map(|v| (v + 5) as usize);
    c[0] + 11 * c[1] + 121 * c[2]
}

#[test]
fn a_lattice_point_is_its_own_anchor() {
    let l = unit_lattice();
    assert_eq!(l.cell_corners([2.0, -1.0, 3.0]), vec![idx([2, -1, 3])]);
    let p = problem(START, TARGET, "");
    assert_eq!(p.target_anchor_candidates(), &[idx([0, 3, -2])]);
    assert_eq!(p.target_state(), Some(idx([0, 3, -2])));
    // The plan of a scene on the lattice carries no anchor field (the JSON stays as before).
    let json = serde_json::from_str::<serde_json::Value>(&planned(&p).to_json()).unwrap();
    assert!(json["target"].get("anchor").is_none() && json["start"].get("anchor").is_none());
}

#[test]
fn corners_come_nearest_first() {
    let l = unit_lattice();
    // Offsets (0.3, 0.2, 0.4) in cell (0, 3, -3): squared distances 0.09/0.49, 0.04/0.64, 0.16/0.36
    // per axis (lower/upper corner); by hand, (up_x, up_y, up_z): 000 .29, 001 .49, 100 .69,
    // 010 and 101 tie at .89 (010 has the lower index), 011 1.09, 110 1.29, 111 1.49.
    let got = l.cell_corners([0.3, 3.2, -2.6]);
    let order = [[0, 0, 0], [0, 0, 1], [1, 0, 0], [0, 1, 0], [1, 0, 1], [0, 1, 1], [1, 1, 0], [1, 1, 1]];
    let want: Vec<usize> = order.iter().map(|u| idx([u[0], 3 + u[1], -3 + u[2]])).collect();
    assert_eq!(got, want);
}

#[test]
fn ties_go_to_the_lowest_state_index() {
    let l = unit_lattice();
    // The centre of a cell is equally far from all 8 corners: ascending index.
    let mut want: Vec<usize> = (0..8).map(|u| idx([1 + (u & 1), 2 + ((u >> 1) & 1), -1 + ((u >> 2) & 1)])).collect();
    want.sort();
    assert_eq!(l.cell_corners([1.5, 2.5, -0.5]), want);
    // On a face between two cells (x on the lattice), the 4 nearest corners tie: lowest index first.
    let got = l.cell_corners([1.0, 2.5, -0.5]);
    let mut near: Vec<usize> = [[1, 2, -1], [1, 3, -1], [1, 2, 0], [1, 3, 0]].iter().map(|&p| idx(p)).collect();
    near.sort();
    assert_eq!(&got[..4], &near[..]);
}

#[test]
fn corners_inside_an_obstacle_or_behind_one_are_skipped() {
    // Target (0.3, 3.2, -2.4): nearest corner (0, 3, -2), then (0, 3, -3) [0.09+0.04+0.36 = 0.49]
    // ... by hand: 000→(0,3,-3): .09+.04+.36=.49; 001→(0,3,-2): .09+.04+.16=.29; 011→(0,4,-2): .09+.64+.16=.89;
    // 101→(1,3,-2): .49+.04+.16=.69. So the order starts (0,3,-2), (0,3,-3), (1,3,-2), (0,4,-2).
    let t = [0.3, 3.2, -2.4];
    let free = problem(START, t, "");
    assert_eq!(&free.target_anchor_candidates()[..3], &[idx([0, 3, -2]), idx([0, 3, -3]), idx([1, 3, -2])]);
    // A sphere on the nearest corner removes it.
    let on = thin(START, t, "[[obstacles]]\nkind = \"sphere\"\ncenter = [0, 3, -2]\nradius = 0.1");
    assert_eq!(on.target_anchor_candidates()[0], idx([0, 3, -3]));
    assert!(!on.target_anchor_candidates().contains(&idx([0, 3, -2])));
    // A small sphere on the segment from the target to (0, 3, -2), clear of both ends, removes it too.
    let mid = [0.15, 3.1, -2.2];
    let behind = thin(START, t, &format!("[[obstacles]]\nkind = \"sphere\"\ncenter = {mid:?}\nradius = 0.05"));
    assert_eq!(behind.target_anchor_candidates()[0], idx([0, 3, -3]));
    // The plan then uses the next corner and ends exactly at the target.
    let p = planned(&on);
    let json = serde_json::from_str::<serde_json::Value>(&p.to_json()).unwrap();
    assert_eq!(json["target"]["anchor"], serde_json::json!([0.0, 3.0, -3.0]));
    let n = p.nodes.len();
    assert_eq!(p.nodes[n - 1].position, t);
    assert_eq!(p.nodes[n - 2].position, [0.0, 3.0, -3.0]);
}

#[test]
fn an_off_lattice_target_is_reached_exactly() {
    let t = [0.3, 3.2, -2.4];
    let p = planned(&problem(START, t, ""));
    let n = p.nodes.len();
    assert_eq!(p.nodes[n - 1].position, t, "the last node is the target itself");
    assert_eq!(p.nodes[n - 2].position, [0.0, 3.0, -2.0], "its anchor comes before it");
    assert_eq!(p.nodes[0].position, START);
    assert!(p.metrics.target_pose_error.position_m <= 1e-9, "{:?}", p.metrics.target_pose_error);
    assert!(p.metrics.target_pose_error.rotation_deg <= 1e-9, "{:?}", p.metrics.target_pose_error);
    // The last trajectory sample is the target configuration; FK of it is the target pose.
    let robot = rpp_core::robot::presets::paper_6dof();
    let q: [f64; 6] = p.trajectory.last().unwrap().joints_deg.map(f64::to_radians);
    let pose = robot.fk(&q);
    let err = ((pose.translation.vector.x - t[0]).powi(2)
        + (pose.translation.vector.y - t[1]).powi(2)
        + (pose.translation.vector.z - t[2]).powi(2))
    .sqrt();
    assert!(err <= 1e-9, "FK of the last sample is {err} m off the target");
    // SPEC §8.8: lattice path + connector.
    let connector = (0.09f64 + 0.04 + 0.16).sqrt();
    let lattice_len = p.metrics.phase1.path_length_m.unwrap() - connector;
    let optimal = p.metrics.phase1.optimal_length_m.unwrap() - connector;
    // The lattice part is a sum of 1, √2 and √3 steps.
    let ok = |l: f64| {
        (0..12).any(|a| {
            (0..12)
                .any(|b| (0..12).any(|c| (a as f64 + b as f64 * 2f64.sqrt() + c as f64 * 3f64.sqrt() - l).abs() < 1e-9))
        })
    };
    assert!(ok(lattice_len) && ok(optimal), "{lattice_len} {optimal}");
}

#[test]
fn an_off_lattice_start_begins_the_path() {
    let s = [0.4, -2.3, 3.8];
    let p = planned(&problem(s, TARGET, ""));
    assert_eq!(p.nodes[0].position, s);
    // Nearest corner of (0.4, -2.3, 3.8) in cell (0, -3, 3): offsets (.4, .7, .8) → (0, -2, 4).
    assert_eq!(p.nodes[1].position, [0.0, -2.0, 4.0]);
    let json = serde_json::from_str::<serde_json::Value>(&p.to_json()).unwrap();
    assert_eq!(json["start"]["anchor"], serde_json::json!([0.0, -2.0, 4.0]));
    assert!(json["target"].get("anchor").is_none());
}

#[test]
fn no_anchor_is_an_end_failure() {
    // The start (1.5, -2.5, 3.5) is the centre of a cell whose 8 corners all hold small spheres.
    let c = [1.5, -2.5, 3.5];
    let centers: Vec<[f64; 3]> = (0..8)
        .map(|u| [c[0] - 0.5 + (u & 1) as f64, c[1] - 0.5 + ((u >> 1) & 1) as f64, c[2] - 0.5 + ((u >> 2) & 1) as f64])
        .collect();
    let extra = format!("[[obstacles]]\nkind = \"spheres\"\nradius = 0.05\ncenters = {centers:?}");
    let p = problem(c, TARGET, &extra);
    assert!(p.start_anchor_candidates().is_empty());
    match plan(&p).unwrap() {
        Outcome::Failed(f) => {
            assert_eq!(f.kind, FailureKind::StartInfeasible, "{f}");
            let last = f.blocked.last().expect("the start is listed");
            assert_eq!(last.position, c);
            assert_eq!(last.reasons.get("no_anchor"), Some(&8), "{:?}", last.reasons);
            assert!(f.message.contains("no anchor"), "{}", f.message);
        }
        Outcome::Planned(_) => panic!("a start without anchor planned"),
    }
}

#[test]
fn pruned_corners_are_skipped_and_blocked_anchors_replaced() {
    // The base axis x = y = 0 is pruned for the paper arm (SPEC §5.1). A start at (0.1, 0.1, 3.1)
    // has nearest corner (0, 0, 3) on that axis, so its first anchor is the next corner: by hand,
    // offsets (.1, .1, .1) put (1, 0, 3), (0, 1, 3), (0, 0, 4) in a tie at .83, lowest index first.
    // Near the axis Phase 2 cannot reach the start from any anchor: each alternation blocks the
    // anchor in use (the start's predecessor), the next corner takes its place, and when none is
    // left the start fails with `no_anchor`.
    let s = [0.1, 0.1, 3.1];
    let p = problem(s, TARGET, "");
    assert_eq!(p.start_anchor_candidates()[0], idx([0, 0, 3]));
    match plan(&p).unwrap() {
        Outcome::Failed(f) => {
            assert_eq!(f.blocked[0].position, [1.0, 0.0, 3.0], "{f}");
            assert_eq!(f.blocked[0].failed_at, Some(s), "{f}");
            assert!(f.blocked.iter().all(|b| b.position != [0.0, 0.0, 3.0]), "the pruned corner was never used: {f}");
            assert_eq!(f.kind, FailureKind::StartInfeasible, "{f}");
            assert!(f.blocked.last().unwrap().reasons.contains_key("no_anchor"), "{f}");
        }
        Outcome::Planned(plan) => {
            // Should the arm reach it after all, the anchor must still not be the pruned corner.
            assert_eq!(plan.nodes[0].position, s);
            assert_ne!(plan.nodes[1].position, [0.0, 0.0, 3.0]);
        }
    }
}

#[test]
fn a_lattice_beyond_the_memory_limit_is_refused_naming_count_and_limit() {
    let text = toml(START, TARGET, "").replace("max = [5.0, 5.0, 5.0]", "max = [5.0, 5.0, 5.0]\nstep = 0.005");
    let err = Problem::new(Scene::from_toml_str(&text, "fine.toml").unwrap()).unwrap_err().to_string();
    // 2001³ states.
    assert!(err.contains("8012006001 states"), "{err}");
    assert!(err.contains(&format!("{} MiB", MAX_LATTICE_BYTES >> 20)), "{err}");
    assert!(err.contains("workspace.step"), "{err}");
}
