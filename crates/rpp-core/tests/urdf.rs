//! URDF import: the loaded chains against an independent composition of the URDF's own joint
//! origins and axes (10,000 configurations each), the DH conversion (same joint values, base and
//! flange transforms), the new presets against the published tables and the URDFs, closed-form IK
//! round trips (property tests, 10,000 cases per robot), and every refusal with its message.

use nalgebra::{Isometry3, Matrix3, Matrix4, Translation3, UnitQuaternion, Vector3};
mod common;

use common::limits_strategy;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rpp_core::pose::wrap_angle;
use rpp_core::robot::arms;
use rpp_core::robot::kinematics::ik::IkFamily;
use rpp_core::robot::urdf::{load_chain, load_chain_str, robot_from_urdf, UrdfChain};
use rpp_core::{Robot, RppError};
use std::f64::consts::PI;
use std::path::PathBuf;

const N: usize = 10_000;

/// A file of the repository, from this crate's directory (no absolute paths in the sources).
fn repo_file(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}
fn ur5_urdf() -> PathBuf {
    repo_file("../../robots/ur5.urdf")
}
fn data(name: &str) -> PathBuf {
    repo_file(&format!("tests/data/{name}"))
}

// ---------------------------------------------------------------------------------------------
// The reference: the URDF's joints composed as 4x4 matrices, written out here from the URDF text
// (parsed by urdf-rs, walked and composed by this code, not by the loader).

/// `Rz(yaw) Ry(pitch) Rx(roll)` from cos/sin (the URDF convention), as a 4x4 with translation.
fn origin_matrix(xyz: [f64; 3], rpy: [f64; 3]) -> Matrix4<f64> {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
    let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
    let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(rz * ry * rx));
    m[(0, 3)] = xyz[0];
    m[(1, 3)] = xyz[1];
    m[(2, 3)] = xyz[2];
    m
}

/// Rodrigues: rotation by `q` about the unit vector `k`, as a 4x4.
fn axis_matrix(k: Vector3<f64>, q: f64) -> Matrix4<f64> {
    let k = k / k.norm();
    let kx = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    let r = Matrix3::identity() + kx * q.sin() + kx * kx * (1.0 - q.cos());
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    m
}

/// The joints from `base` to `tip`: origin and, for moving joints, axis (in order from the base).
struct Reference {
    steps: Vec<Step>,
}

/// One joint of the reference: origin xyz, origin rpy, axis (moving joints only).
type Step = ([f64; 3], [f64; 3], Option<[f64; 3]>);

impl Reference {
    fn new(path: &PathBuf, base: &str, tip: &str) -> Self {
        let robot = urdf_rs::read_file(path).expect("test URDF parses");
        let mut steps = Vec::new();
        let mut cur = tip.to_string();
        while cur != base {
            let j = robot.joints.iter().find(|j| j.child.link == cur).expect("parent joint");
            let moving = !matches!(j.joint_type, urdf_rs::JointType::Fixed);
            steps.push((j.origin.xyz.0, j.origin.rpy.0, moving.then_some(j.axis.xyz.0)));
            cur = j.parent.link.clone();
        }
        steps.reverse();
        assert_eq!(steps.iter().filter(|s| s.2.is_some()).count(), 6);
        Reference { steps }
    }

    fn fk(&self, q: &[f64; 6]) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        let mut i = 0;
        for (xyz, rpy, axis) in &self.steps {
            m *= origin_matrix(*xyz, *rpy);
            if let Some(a) = axis {
                m *= axis_matrix(Vector3::from(*a), q[i]);
                i += 1;
            }
        }
        m
    }
}

/// Position and rotation (Frobenius of the rotation difference ~ angle) error of a pose against a 4x4.
fn err_to_matrix(t: &Isometry3<f64>, m: &Matrix4<f64>) -> (f64, f64) {
    let h = t.to_homogeneous();
    let dp = (h.fixed_view::<3, 1>(0, 3) - m.fixed_view::<3, 1>(0, 3)).norm();
    let dr = (h.fixed_view::<3, 3>(0, 0) - m.fixed_view::<3, 3>(0, 0)).norm();
    (dp, dr)
}

fn pose_err(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    ((a.translation.vector - b.translation.vector).norm(), a.rotation.angle_to(&b.rotation))
}

fn random_q(rng: &mut impl Rng, lim: &[(f64, f64); 6]) -> [f64; 6] {
    std::array::from_fn(|i| rng.random_range(lim[i].0..=lim[i].1))
}

/// The chains under test: file, base link, tip link.
fn chains() -> Vec<(PathBuf, &'static str, &'static str)> {
    vec![
        (ur5_urdf(), "base_link", "tool0"),
        (data("kr6r900sixx.urdf"), "base_link", "tool0"),
        (data("twisted.urdf"), "base_link", "tcp"),
        (data("generic.urdf"), "base_link", "g6"),
        (data("ur5_rounded.urdf"), "base_link", "tool0"),
    ]
}

#[test]
fn loaded_chains_match_the_urdf_composed_directly() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for (path, base, tip) in chains() {
        let chain = load_chain(&path, base, tip).unwrap();
        let reference = Reference::new(&path, base, tip);
        let wide = [(-2.0 * PI, 2.0 * PI); 6];
        let mut worst = (0.0f64, 0.0f64);
        for _ in 0..N {
            let q = random_q(&mut rng, &wide);
            let (dp, dr) = err_to_matrix(&chain.fk(&q), &reference.fk(&q));
            worst = (worst.0.max(dp), worst.1.max(dr));
        }
        assert!(worst.0 < 1e-9 && worst.1 < 1e-9, "{}: chain FK off the URDF by {worst:?}", path.display());
    }
}

#[test]
fn dh_models_match_the_urdf_composed_directly() {
    // Exact URDFs: base · DH_FK(q) · flange equals the URDF to 1e-9 (the same q), and so does the
    // robot built from the table with the flange as its tool. The rounded UR5 (π as 3.141592654)
    // needs its twists snapped and agrees to 1e-8.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    for (path, base, tip) in chains() {
        if path.ends_with("generic.urdf") {
            continue;
        }
        let tol = if path.ends_with("ur5_rounded.urdf") { 1e-8 } else { 1e-9 };
        let chain = load_chain(&path, base, tip).unwrap();
        let (robot, dh) = robot_from_urdf(&chain, 0.05, [1.0; 6]).unwrap();
        let robot = robot.with_tool(dh.flange).unwrap();
        let reference = Reference::new(&path, base, tip);
        let lim = chain.limits();
        let mut worst = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for _ in 0..N {
            let q = random_q(&mut rng, &lim);
            let m = reference.fk(&q);
            let (dp, dr) = err_to_matrix(&dh.fk(&q), &m);
            let (rp, rr) = err_to_matrix(&(dh.base * robot.fk(&q)), &m);
            worst = (worst.0.max(dp), worst.1.max(dr), worst.2.max(rp), worst.3.max(rr));
        }
        assert!(
            worst.0 < tol && worst.1 < tol && worst.2 < tol && worst.3 < tol,
            "{}: DH model off the URDF by {worst:?}",
            path.display()
        );
        // Limits are the URDF's, joint for joint (same joint values, no sign flips).
        for (j, l) in robot.joints().iter().zip(lim) {
            assert_eq!((j.min, j.max), l);
        }
    }
}

#[test]
fn families_and_snapping() {
    let fam = |p: PathBuf, b: &str, t: &str| load_chain(p, b, t).unwrap().to_dh().unwrap();
    let ur5 = fam(ur5_urdf(), "base_link", "tool0");
    assert_eq!(ur5.family, IkFamily::ParallelAxes234);
    assert!(ur5.snapped.is_empty(), "{:?}", ur5.snapped);
    assert_eq!(fam(data("kr6r900sixx.urdf"), "base_link", "tool0").family, IkFamily::SphericalWrist);
    assert_eq!(fam(data("twisted.urdf"), "base_link", "tcp").family, IkFamily::ParallelAxes234);
    let rounded = fam(data("ur5_rounded.urdf"), "base_link", "tool0");
    assert_eq!(rounded.family, IkFamily::ParallelAxes234);
    assert!(rounded.snapped.iter().any(|s| s.contains("alpha of joint")), "{:?}", rounded.snapped);
    assert!(rounded.max_error_m > 1e-10 && rounded.max_error_m < 1e-8, "{}", rounded.max_error_m);
}

#[test]
fn ur5_urdf_converts_to_the_preset_table() {
    // base_link's z is axis 1 and tool0 sits on axis 6 with its z along it: base and flange are the
    // identity, and the table is the preset's but for the frame-0 turn: `ur5` has frame 0 in UR's
    // base frame (base_link turned 180° about z), so only offset 1 (π) and the a signs differ.
    let dh = load_chain(ur5_urdf(), "base_link", "tool0").unwrap().to_dh().unwrap();
    let (_, er) = pose_err(&dh.base, &Isometry3::identity());
    assert!(dh.base.translation.vector.norm() < 1e-15 && er < 1e-15, "{}", dh.base);
    let (ep, er) = pose_err(&dh.flange, &Isometry3::identity());
    assert!(ep < 1e-12 && er < 1e-12, "{}", dh.flange);
    let preset = arms::ur5();
    for (i, (j, p)) in dh.joints.iter().zip(preset.joints()).enumerate() {
        assert!((j.alpha.abs() - p.alpha.abs()).abs() < 1e-12, "alpha {}: {:?} vs {:?}", i + 1, dh.joints, p);
        assert!((j.d - p.d).abs() < 1e-12, "d {}: {} vs {}", i + 1, j.d, p.d);
        assert!((j.a.abs() - p.a.abs()).abs() < 1e-12, "a {}: {} vs {}", i + 1, j.a, p.a);
    }
}

#[test]
fn ur5_urdf_and_preset_give_the_same_tool_pose() {
    // URDF tool0 in base_link = (base_link -> UR base) · ur5().fk(q) · (frame 6 -> tool0).
    let chain = load_chain(ur5_urdf(), "base_link", "tool0").unwrap();
    let preset = arms::ur5();
    let (b, t) = (arms::ur5_base_in_base_link(), arms::ur5_tool0());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for _ in 0..N {
        let q = random_q(&mut rng, &chain.limits());
        // SPEC §8.4 asks for the URDF's rounding (1e-8); this URDF is written at full precision.
        let (ep, er) = pose_err(&chain.fk(&q), &(b * preset.fk(&q) * t));
        assert!(ep < 1e-12 && er < 1e-12, "q = {q:?}: {ep:e} m, {er:e} rad");
    }
    assert_eq!(chain.joint_names()[2], "elbow_joint");
    assert_eq!(chain.max_velocities(), [Some(3.15), Some(3.15), Some(3.15), Some(3.2), Some(3.2), Some(3.2)]);
    assert_eq!(chain.fixed_joints, ["wrist_3_link-tool0_fixed_joint"]);
}

#[test]
fn kr6_urdf_and_preset_give_the_same_tool_pose() {
    // Frame 0 of the preset is base_link; tool0 = frame 6 · kr6_r900_sixx_tool0().
    let chain = load_chain(data("kr6r900sixx.urdf"), "base_link", "tool0").unwrap();
    let preset = arms::kr6_r900_sixx();
    let t = arms::kr6_r900_sixx_tool0();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    for _ in 0..N {
        let q = random_q(&mut rng, &chain.limits());
        let (ep, er) = pose_err(&chain.fk(&q), &(preset.fk(&q) * t));
        assert!(ep < 1e-12 && er < 1e-12, "q = {q:?}: {ep:e} m, {er:e} rad");
    }
    for i in 0..6 {
        let (lo, hi) = chain.limits()[i];
        assert!((preset.joints()[i].min - lo).abs() < 1e-12 && (preset.joints()[i].max - hi).abs() < 1e-12);
    }
}

#[test]
fn irb120_preset_matches_the_ros_industrial_joint_origins() {
    // abb_irb120_support irb120_3_58_macro.xacro: joint origins (z 0.29, z 0.27, z 0.07, x 0.302,
    // x 0.072), axes z, y, y, x, y, x, all frames aligned with base_link at zero; tool0 = link_6 ·
    // RotY(90°). Composed here and compared with the preset (frame 6 = tool0).
    let steps: [([f64; 3], [f64; 3]); 6] = [
        ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 0.29], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, 0.27], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, 0.07], [1.0, 0.0, 0.0]),
        ([0.302, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.072, 0.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    let preset = arms::irb120();
    let t = arms::irb120_tool0();
    let lim: [(f64, f64); 6] = std::array::from_fn(|i| (preset.joints()[i].min, preset.joints()[i].max));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for _ in 0..N {
        let q = random_q(&mut rng, &lim);
        let mut m = Matrix4::identity();
        for (i, (xyz, axis)) in steps.iter().enumerate() {
            m = m * origin_matrix(*xyz, [0.0; 3]) * axis_matrix(Vector3::from(*axis), q[i]);
        }
        m *= origin_matrix([0.0; 3], [0.0, PI / 2.0, 0.0]);
        let (dp, dr) = err_to_matrix(&(preset.fk(&q) * t), &m);
        assert!(dp < 1e-12 && dr < 1e-12, "q = {q:?}: {dp:e}, {dr:e}");
    }
    let deg: Vec<(f64, f64)> =
        preset.joints().iter().map(|j| (j.min.to_degrees().round(), j.max.to_degrees().round())).collect();
    assert_eq!(
        deg,
        [(-165.0, 165.0), (-110.0, 110.0), (-110.0, 70.0), (-160.0, 160.0), (-120.0, 120.0), (-400.0, 400.0)]
    );
}

/// Standard DH `Π RotZ(θ) TransZ(d) TransX(a) RotX(α)`, written out independently of the crate.
fn std_dh_fk(table: &[(f64, f64, f64); 6], q: &[f64; 6]) -> Isometry3<f64> {
    let mut t = Isometry3::identity();
    for (i, &(d, a, alpha)) in table.iter().enumerate() {
        t =
            t * Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[i]),
            ) * Isometry3::translation(a, 0.0, d)
                * Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha),
                );
    }
    t
}

#[test]
fn ur5_preset_matches_the_standard_dh_table() {
    // UR5 standard DH (d, a, alpha): d1 .089159, a2 -.425, a3 -.39225, d4 .10915, d5 .09465, d6 .0823.
    let table = [
        (0.089159, 0.0, PI / 2.0),
        (0.0, -0.425, 0.0),
        (0.0, -0.39225, 0.0),
        (0.10915, 0.0, PI / 2.0),
        (0.09465, 0.0, -PI / 2.0),
        (0.0823, 0.0, 0.0),
    ];
    let r = arms::ur5();
    let d: Vec<f64> = r.joints().iter().map(|j| j.d).collect();
    assert_eq!(d, [0.089159, 0.13585, -0.1197, 0.093, 0.09465, 0.0823]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
    for _ in 0..N {
        let q = random_q(&mut rng, &[(-2.0 * PI, 2.0 * PI); 6]);
        let (ep, er) = pose_err(&r.fk(&q), &std_dh_fk(&table, &q));
        assert!(ep < 1e-12 && er < 1e-12, "q = {q:?}: {ep:e} {er:e}");
    }
}

// ---------------------------------------------------------------------------------------------
// IK round trips.

fn dist_mod_2pi(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    (0..6).map(|i| wrap_angle(a[i] - b[i]).abs()).fold(0.0, f64::max)
}

fn scale(r: &Robot) -> f64 {
    r.joints().iter().map(|j| j.a.abs() + j.d.abs()).sum()
}

/// As in tests/kinematics.rs: every raw solution reproduces the pose to 1e-9, the sampled q is among
/// them modulo 2π unless near-singular, and `ik` (limits applied) contains q itself.
fn round_trip(r: &Robot, q: &[f64; 6]) -> Result<(), TestCaseError> {
    let pose = r.fk(q);
    let sols = r.ik_raw(&pose);
    prop_assert!(!sols.is_empty(), "no solution for reachable q = {q:?}");
    let mut best = f64::INFINITY;
    for s in sols.iter() {
        let (ep, er) = pose_err(&r.fk(&s.q), &pose);
        prop_assert!(ep < 1e-9 && er < 1e-9, "branch {} misses the pose by {ep:e} m, {er:e} rad (q = {q:?})", s.branch);
        best = best.min(dist_mod_2pi(&s.q, q));
    }
    let near_singular = r.manipulability(q) / scale(r).powi(3) < 1e-7;
    if !near_singular {
        prop_assert!(best < 1e-6, "q = {q:?} not recovered (closest {best:e})");
        if r.within_limits(q) {
            let exact = r
                .ik(&pose)
                .iter()
                .map(|s| (0..6).map(|i| (s.q[i] - q[i]).abs()).fold(0.0, f64::max))
                .fold(f64::INFINITY, f64::min);
            prop_assert!(exact < 1e-6, "q = {q:?} inside the limits is not in ik() (closest {exact:e})");
        }
    }
    Ok(())
}

/// A TCP beyond the flange, so the tool path of the IK is exercised too.
fn tcp() -> Isometry3<f64> {
    Isometry3::new(Vector3::new(0.01, -0.02, 0.12), Vector3::new(0.2, -0.1, 0.3))
}

fn urdf_robot(path: PathBuf, base: &str, tip: &str) -> Robot {
    let chain = load_chain(path, base, tip).unwrap();
    let (r, dh) = robot_from_urdf(&chain, 0.05, [1.0, 1.2, 1.2, 0.6, 0.2, 0.1]).unwrap();
    r.with_tool(dh.flange * tcp()).unwrap()
}

thread_local! {
    static UR5_URDF: Robot = urdf_robot(ur5_urdf(), "base_link", "tool0");
    static KR6_URDF: Robot = urdf_robot(data("kr6r900sixx.urdf"), "base_link", "tool0");
    static TWISTED_URDF: Robot = urdf_robot(data("twisted.urdf"), "base_link", "tcp");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: N as u32, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn ik_round_trip_ur5(q in limits_strategy(&arms::ur5())) {
        round_trip(&arms::ur5(), &q)?;
    }

    #[test]
    fn ik_round_trip_kr6_r900_sixx(q in limits_strategy(&arms::kr6_r900_sixx())) {
        round_trip(&arms::kr6_r900_sixx().with_tool(tcp()).unwrap(), &q)?;
    }

    #[test]
    fn ik_round_trip_irb120(q in limits_strategy(&arms::irb120())) {
        round_trip(&arms::irb120().with_tool(tcp()).unwrap(), &q)?;
    }

    #[test]
    fn ik_round_trip_urdf_ur5(q in limits_strategy(&arms::ur5())) {
        UR5_URDF.with(|r| round_trip(r, &q))?;
    }

    #[test]
    fn ik_round_trip_urdf_kr6(q in limits_strategy(&arms::kr6_r900_sixx())) {
        KR6_URDF.with(|r| round_trip(r, &q))?;
    }

    #[test]
    fn ik_round_trip_urdf_twisted(q in prop::array::uniform6(-PI..PI)) {
        TWISTED_URDF.with(|r| round_trip(r, &q))?;
    }
}

#[test]
fn urdf_ik_poses_are_tip_link_poses() {
    // The URDF robot with the flange as its tool: IK of a tip_link pose (in DH frame 0 = base_link
    // here) gives joint values whose URDF FK is that pose.
    let chain = load_chain(ur5_urdf(), "base_link", "tool0").unwrap();
    let (r, dh) = robot_from_urdf(&chain, 0.05, [1.0; 6]).unwrap();
    let r = r.with_tool(dh.flange).unwrap();
    let q = [0.3, -1.2, 1.4, -0.4, 1.1, 2.0];
    let target = dh.base.inverse() * chain.fk(&q);
    let sols = r.ik(&target);
    assert!(sols.len() >= 8, "{}", sols.len());
    for s in &sols {
        let (ep, er) = pose_err(&chain.fk(&s.q), &chain.fk(&q));
        assert!(ep < 1e-9 && er < 1e-9);
    }
}

// ---------------------------------------------------------------------------------------------
// Refusals.

fn ur5_text() -> String {
    std::fs::read_to_string(ur5_urdf()).unwrap()
}

fn scene_message(e: RppError) -> String {
    match e {
        RppError::Scene { source_name, message, .. } => {
            assert_eq!(source_name, "ur5-variant");
            message
        }
        other => panic!("expected a scene error, got {other:?}"),
    }
}

fn refuse(text: &str, base: &str, tip: &str) -> String {
    scene_message(load_chain_str(text, "ur5-variant", base, tip).unwrap_err())
}

#[test]
fn prismatic_joint_is_refused_by_name() {
    let t = ur5_text().replace(r#"name="elbow_joint" type="revolute""#, r#"name="elbow_joint" type="prismatic""#);
    let m = refuse(&t, "base_link", "tool0");
    assert!(m.contains("joint `elbow_joint`") && m.contains("prismatic"), "{m}");
    let t = ur5_text().replace(r#"name="ee_fixed_joint" type="fixed""#, r#"name="ee_fixed_joint" type="floating""#);
    let m = refuse(&t, "base_link", "ee_link");
    assert!(m.contains("joint `ee_fixed_joint`") && m.contains("floating"), "{m}");
}

#[test]
fn five_or_seven_moving_joints_are_refused_with_the_count_and_names() {
    let m = refuse(&ur5_text(), "base_link", "wrist_2_link");
    assert!(m.contains("has 5 moving"), "{m}");
    assert!(
        m.contains("`shoulder_pan_joint`, `shoulder_lift_joint`, `elbow_joint`, `wrist_1_joint`, `wrist_2_joint`"),
        "{m}"
    );
    let extra = r#"<link name="gripper"/>
  <joint name="gripper_turn" type="continuous">
    <parent link="tool0"/>
    <child link="gripper"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
</robot>"#;
    let t = ur5_text().replace("</robot>", extra);
    let m = refuse(&t, "base_link", "gripper");
    assert!(m.contains("has 7 moving") && m.contains("`gripper_turn`"), "{m}");
    // Base = tip: no joint at all.
    let m = refuse(&ur5_text(), "tool0", "tool0");
    assert!(m.contains("has 0 moving") && m.contains("none"), "{m}");
}

#[test]
fn missing_links_are_refused_by_name() {
    let m = refuse(&ur5_text(), "base_link", "flange");
    assert!(m.contains("tip_link `flange`: no such link") && m.contains("`wrist_3_link`"), "{m}");
    let m = refuse(&ur5_text(), "world", "tool0");
    assert!(m.contains("base_link `world`: no such link"), "{m}");
}

#[test]
fn tip_not_below_base_is_refused() {
    let m = refuse(&ur5_text(), "tool0", "base_link");
    assert!(m.contains("tip_link `base_link` is not below base_link `tool0`"), "{m}");
    // Siblings: `base` hangs from base_link, not from the arm.
    let m = refuse(&ur5_text(), "wrist_1_link", "base");
    assert!(m.contains("`base` is not below base_link `wrist_1_link`") && m.contains("root link `base_link`"), "{m}");
}

#[test]
fn malformed_xml_and_unreadable_files_are_refused() {
    let t = ur5_text();
    let m = refuse(&t[..t.len() / 2], "base_link", "tool0");
    assert!(m.starts_with("malformed URDF"), "{m}");
    let e = load_chain_str(&t[..t.len() / 2], "ur5-variant", "base_link", "tool0").unwrap_err().to_string();
    assert!(e.starts_with("ur5-variant: malformed URDF"), "{e}");
    match load_chain(data("no-such-file.urdf"), "base_link", "tool0").unwrap_err() {
        RppError::Io { path, .. } => assert!(path.ends_with("no-such-file.urdf")),
        other => panic!("{other:?}"),
    }
    let t = ur5_text().replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#);
    let m = refuse(&t, "base_link", "tool0");
    assert!(m.contains("joint `shoulder_pan_joint`: axis") && m.contains("no direction"), "{m}");
}

fn unsupported(path: PathBuf, base: &str, tip: &str) -> String {
    match load_chain(path, base, tip).unwrap().to_dh().unwrap_err() {
        RppError::UnsupportedRobot(m) => m,
        other => panic!("expected UnsupportedRobot, got {other:?}"),
    }
}

#[test]
fn non_pieper_chains_are_refused_naming_the_axes() {
    let m = unsupported(data("generic.urdf"), "base_link", "g6");
    assert!(m.contains("generic.urdf") && m.contains("from `base_link` to `g6`"), "{m}");
    assert!(m.contains("axes 1-2 skew at") && m.contains("axes 5-6 skew at"), "{m}");
    assert!(m.contains("axes 4, 5, 6 do not meet in one point"), "{m}");
    assert!(m.contains("neither Pieper family"), "{m}");
}

#[test]
fn badly_rounded_axes_are_refused() {
    // π written as 3.1416 (7e-6 off): axes 2 and 3 are skew (1e-5 rad), not parallel; refused.
    let t = std::fs::read_to_string(data("ur5_rounded.urdf")).unwrap().replace("3.141592654", "3.1416");
    let dir = std::env::temp_dir().join(format!("rpp-urdf-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("ur5_3.1416.urdf");
    std::fs::write(&p, &t).unwrap();
    let m = unsupported(p.clone(), "base_link", "tool0");
    assert!(m.contains("axes 2-3 skew at 0.000595°"), "{m}");
    // 4.5e-7 off: close enough to be taken as parallel, too far to snap within 1e-8.
    std::fs::write(&p, t.replace("3.1416", "3.1415922")).unwrap();
    let m = unsupported(p.clone(), "base_link", "tool0");
    assert!(m.contains("misses the URDF by") && m.contains("axes 2-3 parallel"), "{m}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn continuous_joints_get_full_turn_limits() {
    let chain: UrdfChain = load_chain(data("twisted.urdf"), "base_link", "tcp").unwrap();
    assert_eq!(chain.limits()[5], (-2.0 * PI, 2.0 * PI));
    assert_eq!(chain.fixed_joints, ["fix1", "fix3", "to_flange", "to_tcp"]);
}
