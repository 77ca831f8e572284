//! Base and tool frames (SPEC §8.4): FK, frames, IK and the Jacobian of a mounted arm against the
//! unmounted arm composed by hand; a shifted scene plans the same joints; URDF refusals through a
//! scene name the link or joint.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rpp_core::error::RppError;
use rpp_core::plan::Outcome;
use rpp_core::planner::plan;
use rpp_core::problem::Problem;
use rpp_core::robot::Robot;
use rpp_core::scene::Scene;
use std::path::PathBuf;

fn iso(t: [f64; 3], r: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_scaled_axis(Vector3::from(r)))
}

fn close(a: &Isometry3<f64>, b: &Isometry3<f64>, tol: f64) -> bool {
    (a.translation.vector - b.translation.vector).norm() < tol && a.rotation.angle_to(&b.rotation) < tol
}

fn ur5_urdf() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/ur5.urdf")
}

/// The URDF-loaded UR5 with the flange conversion in the tool (as the scene builds it).
fn urdf_ur5() -> Robot {
    let (robot, dh, _) =
        rpp_core::robot::urdf::robot_from_urdf_file(ur5_urdf(), "base_link", "tool0", 0.06, [1.0; 6]).unwrap();
    assert_eq!(dh.base, Isometry3::identity());
    robot.with_tool(dh.flange).unwrap()
}

fn arb_q() -> impl Strategy<Value = [f64; 6]> {
    proptest::array::uniform6(-3.1f64..3.1)
}

fn arb_frame() -> impl Strategy<Value = Isometry3<f64>> {
    (proptest::array::uniform3(-2.0f64..2.0), proptest::array::uniform3(-3.0f64..3.0)).prop_map(|(t, r)| iso(t, r))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// FK, frames and the Jacobian with base B and tool T equal B·FK·T, B·frames, and J of the TCP.
    #[test]
    fn mounted_fk_is_base_fk_tool(q in arb_q(), b in arb_frame(), t in arb_frame(), which in 0usize..4) {
        let bare = match which {
            0 => Robot::preset("paper-6dof").unwrap(),
            1 => Robot::preset("ur5").unwrap(),
            2 => Robot::preset("puma560").unwrap(),
            _ => urdf_ur5(),
        };
        let flange = *bare.tool();
        let mounted = bare.clone().with_base(b).unwrap().with_tool(flange * t).unwrap();
        let by_hand = b * bare.fk(&q) * t;
        prop_assert!(close(&mounted.fk(&q), &by_hand, 1e-12), "{} vs {}", mounted.fk(&q), by_hand);
        let (fm, fb) = (mounted.frames(&q), bare.frames(&q));
        for i in 0..7 {
            prop_assert!(close(&fm[i], &(b * fb[i]), 1e-12), "frame {i}");
        }
        // det J is invariant under a rigid change of world and reference point (jacobian.rs docs).
        let (dm, db) = (mounted.jacobian_det(&q), bare.jacobian_det(&q));
        prop_assert!((dm - db).abs() <= 1e-9 * db.abs().max(1e-12), "{dm} vs {db}");
        let lu = mounted.jacobian(&q).determinant();
        prop_assert!((lu - dm).abs() <= 1e-8 * dm.abs().max(1e-9), "{lu} vs {dm}");
    }

    /// IK of the mounted arm: every solution reproduces the world TCP pose to 1e-9 and the sampled q
    /// is among them; the solutions are those of the bare arm at B⁻¹·pose·T⁻¹.
    #[test]
    fn mounted_ik_round_trips(q in arb_q(), b in arb_frame(), t in arb_frame(), urdf in any::<bool>()) {
        let bare = if urdf { urdf_ur5() } else { Robot::preset("ur5").unwrap() };
        let flange = *bare.tool();
        let mounted = bare.clone().with_base(b).unwrap().with_tool(flange * t).unwrap();
        let pose = mounted.fk(&q);
        let sols = mounted.ik_raw(&pose);
        prop_assume!(bare.jacobian_det(&q).abs() > 1e-6);
        prop_assert!(!sols.is_empty());
        for s in sols.iter() {
            prop_assert!(close(&mounted.fk(&s.q), &pose, 1e-9), "{:?}", s.q);
        }
        let wrap = |x: f64| (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        let found = sols.iter().any(|s| (0..6).all(|i| wrap(s.q[i] - q[i]).abs() < 1e-7));
        prop_assert!(found, "q {:?} not among {:?}", q, sols.iter().map(|s| s.q).collect::<Vec<_>>());
        let bare_sols = bare.ik_raw(&(b.inverse() * pose * t.inverse()));
        prop_assert_eq!(bare_sols.len(), sols.len());
    }
}

/// A ur5 cell: the robot at `base`, everything else shifted by `shift` (metres).
fn cell(shift: [f64; 3]) -> String {
    let s = |p: [f64; 3]| format!("[{}, {}, {}]", p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]);
    format!(
        r#"
name = "cell"
[robot]
preset = "ur5"
link_radius = 0.05
base = {{ position = {base} }}
tool = {{ position = [0.0, 0.0, 0.1] }}
tool_radius = 0.02
[workspace]
step = 0.1
min = {min}
max = {max}
[start]
position = {start}
[target]
position = {target}
rpy_deg = [180.0, 0.0, 0.0]
[[obstacles]]
kind = "sphere"
center = {ball}
radius = 0.08
[[obstacles]]
kind = "box"
center = {boxc}
half_extents = [0.05, 0.05, 0.05]
[planner]
search = "astar"
posture_step_deg = 45.0
"#,
        base = s([0.0; 3]),
        min = s([-0.8, -0.8, -0.4]),
        max = s([0.8, 0.8, 0.8]),
        start = s([0.4, -0.3, 0.2]),
        target = s([-0.3, 0.4, 0.1]),
        ball = s([0.1, 0.5, 0.1]),
        boxc = s([0.3, 0.3, 0.4]),
    )
}

#[test]
fn shifted_cell_plans_the_same_joints() {
    let planned = |shift| {
        let scene = Scene::from_toml_str(&cell(shift), "<cell>").unwrap();
        match plan(&Problem::new(scene).unwrap()).unwrap() {
            Outcome::Planned(p) => p,
            Outcome::Failed(f) => panic!("{f}"),
        }
    };
    let a = planned([0.0; 3]);
    let b = planned([0.3, -0.2, 0.5]);
    assert!(a.nodes.len() >= 5, "{} nodes: the cell should need a path", a.nodes.len());
    assert_eq!(a.nodes.len(), b.nodes.len());
    for (na, nb) in a.nodes.iter().zip(&b.nodes) {
        for i in 0..6 {
            assert!((na.joints_deg[i] - nb.joints_deg[i]).abs() < 1e-9, "{:?} vs {:?}", na.joints_deg, nb.joints_deg);
        }
        for i in 0..3 {
            assert!((na.position[i] + [0.3, -0.2, 0.5][i] - nb.position[i]).abs() < 1e-9);
        }
    }
    // Not trivially equal: the unmounted robot at the shifted positions would not reach them the same.
    let c = Scene::from_toml_str(&cell([0.3, -0.2, 0.5]).replace("base = { position = [0.3, -0.2, 0.5] }", ""), "<c>");
    let c = c.unwrap();
    let nb0 = &b.nodes[0];
    let q0 = nb0.joints_deg.map(f64::to_radians);
    assert!((c.robot.fk(&q0).translation.vector - Vector3::from(nb0.position)).norm() > 0.1);
}

#[test]
fn base_and_tool_keys_reach_the_robot() {
    let scene = Scene::from_toml_str(&cell([0.3, -0.2, 0.5]), "<cell>").unwrap();
    let r = &scene.robot;
    assert!((r.base().translation.vector - Vector3::new(0.3, -0.2, 0.5)).norm() < 1e-15);
    assert!((r.tool().translation.vector - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-15);
    assert_eq!(r.tool_radius(), 0.02);
    // SPEC §8.4: the default singularity_eps scales with L³; the paper arm keeps 1e-3.
    let paper = Robot::preset("paper-6dof").unwrap();
    assert_eq!(paper.default_singularity_eps(), 1e-3);
    let l = r.chain_length();
    assert!((l - (0.089159 + 0.13585 + 0.425 + 0.1197 + 0.39225 + 0.093 + 0.09465 + 0.0823)).abs() < 1e-12, "{l}");
    let want = 1e-3 * (l / paper.chain_length()).powi(3);
    assert!((scene.planner.singularity_eps - want).abs() < 1e-18);
    let set = Scene::from_toml_str(&format!("{}singularity_eps = 0.002\n", cell([0.0; 3])), "<c>").unwrap();
    assert_eq!(set.planner.singularity_eps, 0.002);
}

fn scene_error(robot_table: &str) -> (Option<String>, String) {
    let dir = std::env::temp_dir().join(format!("rpp-mounting-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(ur5_urdf()).unwrap();
    let variant = text.replace(r#"name="elbow_joint" type="revolute""#, r#"name="elbow_joint" type="prismatic""#);
    std::fs::write(dir.join("ur5.urdf"), &text).unwrap();
    std::fs::write(dir.join("prismatic.urdf"), variant).unwrap();
    let path = dir.join("scene.toml");
    let scene = cell([0.0; 3]).replace("preset = \"ur5\"", robot_table);
    std::fs::write(&path, scene).unwrap();
    match Scene::from_toml_file(&path) {
        Err(RppError::Scene { key, message, .. }) => (key, message),
        Err(e) => panic!("expected a scene error, got {e}"),
        Ok(_) => panic!("expected a scene error for {robot_table}"),
    }
}

#[test]
fn refused_urdf_chains_name_the_key_and_the_link_or_joint() {
    let (k, m) = scene_error("urdf = \"prismatic.urdf\"\nbase_link = \"base_link\"\ntip_link = \"tool0\"");
    assert_eq!(k.as_deref(), Some("robot.urdf"));
    assert!(m.contains("joint `elbow_joint`") && m.contains("prismatic"), "{m}");
    let (k, m) = scene_error("urdf = \"ur5.urdf\"\nbase_link = \"base_link\"\ntip_link = \"flange\"");
    assert_eq!(k.as_deref(), Some("robot.urdf"));
    assert!(m.contains("tip_link `flange`: no such link"), "{m}");
    let (_, m) = scene_error("urdf = \"ur5.urdf\"\nbase_link = \"base_link\"\ntip_link = \"wrist_2_link\"");
    assert!(m.contains("has 5 moving"), "{m}");
    let (_, m) = scene_error("urdf = \"ur5.urdf\"\nbase_link = \"tool0\"\ntip_link = \"base_link\"");
    assert!(m.contains("tip_link `base_link` is not below base_link `tool0`"), "{m}");
    let (k, _) = scene_error("urdf = \"ur5.urdf\"\nbase_link = \"base_link\"");
    assert_eq!(k.as_deref(), Some("robot.tip_link"));
    let (k, _) = scene_error("urdf = \"missing.urdf\"\nbase_link = \"base_link\"\ntip_link = \"tool0\"");
    assert_eq!(k.as_deref(), Some("robot.urdf"));
    let (k, _) = scene_error("preset = \"ur5\"\nbase_link = \"base_link\"");
    assert_eq!(k.as_deref(), Some("robot.base_link"));
    let (k, m) = scene_error("preset = \"ur5\"\nmin_deg = [10, 0, 0, 0, 0, 0]\nmax_deg = [0, 0, 0, 0, 0, 0]");
    assert_eq!(k.as_deref(), Some("robot.min_deg"), "{m}");
    let (k, _) = scene_error("preset = \"ur5\"\ntool_capsules = [{ a = [0, 0, 0], b = [0, 0, 0.1], radius = -1 }]");
    assert_eq!(k.as_deref(), Some("robot.tool_capsules"));
}

#[test]
fn a_urdf_scene_loads_the_chain_with_its_velocity_limits() {
    let dir = std::env::temp_dir().join(format!("rpp-mounting-ok-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(ur5_urdf(), dir.join("ur5.urdf")).unwrap();
    let robot = "urdf = \"ur5.urdf\"\nbase_link = \"base_link\"\ntip_link = \"tool0\"\nmin_deg = [-180, -180, -180, -180, -180, -180]";
    std::fs::write(dir.join("s.toml"), cell([0.0; 3]).replace("preset = \"ur5\"", robot)).unwrap();
    let scene = Scene::from_toml_file(dir.join("s.toml")).unwrap();
    let preset = Robot::preset("ur5").unwrap().with_tool(Isometry3::translation(0.0, 0.0, 0.1)).unwrap();
    let q = [0.3, -1.2, 0.9, 0.4, -0.7, 1.1];
    // The URDF's base_link is UR's base frame turned 180° about z (arms.rs).
    let base = rpp_core::robot::arms::ur5_base_in_base_link();
    assert!(close(&scene.robot.fk(&q), &(base * preset.fk(&q)), 1e-8), "{} vs {}", scene.robot.fk(&q), preset.fk(&q));
    assert!(scene.robot.joints().iter().all(|j| (j.min + std::f64::consts::PI).abs() < 1e-12));
    // The URDF's `<limit velocity>` (ur5.urdf: 3.15 rad/s on joints 1-3, 3.2 on 4-6) replaces the default.
    let v = scene.robot.max_velocity();
    assert_eq!(v, [3.15, 3.15, 3.15, 3.2, 3.2, 3.2], "{v:?}");
    assert!(scene.robot.urdf_source().is_some());
}
