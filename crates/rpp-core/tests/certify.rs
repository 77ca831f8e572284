//! SPEC §8.5: the motion bound behind the clearance certificate, the certificate itself, and
//! self-collision.

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpp_core::collision::{CollisionChecker, CollisionModel, CollisionWorld, Obstacle};
use rpp_core::config::MotionCheck;
use rpp_core::motion::{certify_samples, check_configuration, joint_motion, MotionParams, Rejection};
use rpp_core::robot::Robot;

fn checker(name: &str) -> CollisionChecker {
    CollisionChecker::new(Robot::preset(name).unwrap(), CollisionWorld::default(), CollisionModel::Full, 1.0).unwrap()
}

fn random_q(rng: &mut ChaCha8Rng, robot: &Robot) -> [f64; 6] {
    let j = robot.joints();
    std::array::from_fn(|i| rng.random_range(j[i].min.max(-7.0)..=j[i].max.min(7.0)))
}

/// Points along every centre segment (5 per capsule, ends included), chain order.
fn dense_points(c: &CollisionChecker, q: &[f64; 6]) -> Vec<Vec<Point3<f64>>> {
    c.capsules(q).iter().map(|s| (0..=4).map(|i| s.a + (s.b - s.a) * (i as f64 / 4.0)).collect()).collect()
}

/// Largest ratio of measured displacement to the bound over `cases` random (q, Δq), joint-linear
/// motion, measured at s = 1/4, 1/2, 3/4, 1 against `s · δ` (global ρ_j) and `s · δ_k` (capsule k's own
/// reach). Bounds are scaled by `scale` (< 1 must make the ratio exceed 1: the test can fail).
fn worst_ratio(name: &str, cases: usize, scale: f64) -> (f64, f64) {
    let c = checker(name);
    let robot = c.robot().clone();
    let rho = c.reach();
    let mut rng = ChaCha8Rng::seed_from_u64(0x5afe);
    let (mut worst_global, mut worst_capsule) = (0.0f64, 0.0f64);
    for case in 0..cases {
        let qa = random_q(&mut rng, &robot);
        // Steps of every size up to 0.5 rad per joint, some with a single joint moving.
        let size = [0.01, 0.1, 0.5][case % 3];
        let single = (case % 7 == 0).then(|| rng.random_range(0..6));
        let dq: [f64; 6] = std::array::from_fn(|j| match single {
            Some(k) if k != j => 0.0,
            _ => rng.random_range(-size..=size),
        });
        let pa = dense_points(&c, &qa);
        let delta: f64 = (0..6).map(|j| dq[j].abs() * rho[j]).sum::<f64>() * scale;
        for s in [0.25, 0.5, 0.75, 1.0] {
            let q: [f64; 6] = std::array::from_fn(|j| qa[j] + s * dq[j]);
            let ps = dense_points(&c, &q);
            for (k, (a, b)) in pa.iter().zip(&ps).enumerate() {
                let reach = c.capsule_reach(k).unwrap();
                let delta_k: f64 = (0..6).map(|j| dq[j].abs() * reach[j]).sum::<f64>() * scale;
                let moved = a.iter().zip(b).map(|(x, y)| (y - x).norm()).fold(0.0, f64::max);
                // 1e-12 m of rounding: a step of 0 moves nothing but FK rounds.
                worst_global = worst_global.max((moved - 1e-12) / (s * delta).max(1e-300));
                worst_capsule = worst_capsule.max((moved - 1e-12) / (s * delta_k).max(1e-300));
            }
        }
    }
    (worst_global, worst_capsule)
}

#[test]
fn no_point_of_any_capsule_moves_farther_than_delta() {
    for name in ["paper-6dof", "ur5e", "puma560", "ur5"] {
        let (g, k) = worst_ratio(name, 100_000, 1.0);
        assert!(g <= 1.0 && k <= 1.0, "{name}: displacement / bound = {g} (global rho), {k} (per capsule)");
        // The bound is not vacuous: it is within a factor 4 of what some case attains...
        assert!(k > 0.25, "{name}: per-capsule bound is loose by more than 4x ({k})");
    }
}

#[test]
fn a_halved_reach_is_exceeded() {
    // ...and halving it is wrong somewhere, so the test above can fail.
    for name in ["paper-6dof", "ur5e", "puma560", "ur5"] {
        let (_, k) = worst_ratio(name, 20_000, 0.5);
        assert!(k > 1.0, "{name}: half the reach still bounds every displacement ({k})");
    }
}

#[test]
fn reach_follows_the_dh_table() {
    // Paper arm (SPEC §3): the chain beyond joint 1 is O2..O6; |O6 - O1| <= 1.14 + 3 + 1.14 + 3 + 1.06
    // + 1.14 + 1 along the path, and every capsule end lies on that path.
    let rho = checker("paper-6dof").reach();
    let rows = Robot::preset("paper-6dof").unwrap().joints().map(|r| r.a.abs() + r.d.abs());
    for j in 0..6 {
        let path: f64 = rows[j + 1..].iter().sum();
        assert!(rho[j] <= path + 1e-12, "rho_{} = {} exceeds the DH path {}", j + 1, rho[j], path);
    }
    // Joint 6 moves only O5->O6's far end, which lies on axis 6: nothing to bound.
    assert!(rho[5].abs() < 1e-12, "{rho:?}");
    assert!(rho[0] > 9.0, "{rho:?}");
}

#[test]
fn exempt_pairs_are_adjacent_or_fixed() {
    // Paper arm: each capsule is exempt with its neighbours in the chain (a shared joint axis).
    let c = checker("paper-6dof");
    let exempt = c.self_collision_exempt();
    for pair in [("O1->O2", "O2->M2"), ("O2->M2", "M2->O3"), ("O4->O5", "O5->O6")] {
        assert!(exempt.contains(&pair), "{pair:?} not exempt: {exempt:?}");
    }
    // Upper arm and the wrist are not adjacent: they are tested.
    assert!(c.self_collision_pairs().contains(&("O2->M2", "O4->O5")), "{:?}", c.self_collision_pairs());
    // PUMA 560: only the upper arm against the forearm is tested (everything else shares an axis).
    assert_eq!(checker("puma560").self_collision_pairs(), vec![("O2->M2", "M3->O4")]);
}

/// Whether two capsules of `c` at `q` touch, computed here from the capsules (dense points on both
/// axes, 2,001 each: an upper bound of the distance, good to 1e-3 of the lengths).
fn dense_touch(c: &CollisionChecker, q: &[f64; 6], a: &str, b: &str) -> bool {
    let caps = c.capsules(q);
    let (ca, cb) = (caps.iter().find(|x| x.label == a).unwrap(), caps.iter().find(|x| x.label == b).unwrap());
    let pts = |s: &rpp_core::collision::Capsule| -> Vec<Point3<f64>> {
        (0..=2000).map(|i| s.a + (s.b - s.a) * (i as f64 / 2000.0)).collect()
    };
    let (pa, pb) = (pts(ca), pts(cb));
    let d = pa.iter().flat_map(|x| pb.iter().map(move |y| (x - y).norm())).fold(f64::INFINITY, f64::min);
    d <= ca.radius + cb.radius
}

#[test]
fn folded_ur5_is_rejected_naming_both_segments() {
    // UR5: the elbow folded back (theta3 = 165°, 155°) brings the forearm and the wrist onto the
    // shoulder. (PUMA 560: see the next test.)
    for (name, q, a, b) in FOLDS {
        let c = checker(name).with_self_collision(true);
        let why = check_configuration(&c, q, 1e-9);
        assert_eq!(why, Err(Rejection::SelfCollision { a, b }), "{name} at {q:?}");
        assert_eq!(why.unwrap_err().key(), format!("self:{a}-{b}"));
        assert!(dense_touch(&c, q, a, b), "{name}: {a} and {b} do not touch at {q:?}");
        // The same configuration with self-collision off passes (no obstacles).
        assert_eq!(check_configuration(&checker(name), q, 1e-9), Ok(()), "{name}");
    }
}

/// Folded configurations (hand-made): arm, q (radians), the two segments that touch.
const FOLDS: [(&str, &[f64; 6], &str, &str); 2] = [
    // Elbow folded back: the forearm lies over the shoulder's offset.
    ("ur5", &[0.0, -std::f64::consts::FRAC_PI_2, 2.88, 0.0, 0.7, 0.0], "O1->O2", "O3->M3"),
    // Less folded: the wrist reaches the shoulder.
    ("ur5", &[0.0, -std::f64::consts::FRAC_PI_2, 2.7, 0.0, 0.7, 0.0], "O1->O2", "O4->O5"),
];

#[test]
fn puma560_cannot_fold_onto_itself_with_its_capsules() {
    // The one tested pair (upper arm O2->M2, forearm M3->O4) lies in planes d3 = 0.15005 m apart
    // (the forearm's lateral offset): with 0.06 m capsules they never touch, at any configuration.
    let c = checker("puma560").with_self_collision(true);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let robot = c.robot().clone();
    let mut least = f64::INFINITY;
    for _ in 0..20_000 {
        let q = random_q(&mut rng, &robot);
        assert_eq!(c.first_self_contact(&q), None, "{q:?}");
        let caps = c.capsules(&q);
        let (a, b) =
            (caps.iter().find(|x| x.label == "O2->M2").unwrap(), caps.iter().find(|x| x.label == "M3->O4").unwrap());
        let pts = |s: &rpp_core::collision::Capsule| -> Vec<Point3<f64>> {
            (0..=50).map(|i| s.a + (s.b - s.a) * (i as f64 / 50.0)).collect()
        };
        let (pa, pb) = (pts(a), pts(b));
        let d = pa.iter().flat_map(|x| pb.iter().map(move |y| (x - y).norm())).fold(f64::INFINITY, f64::min);
        least = least.min(d);
    }
    assert!(least >= 0.15005 - 1e-9, "{least}");
    // With capsules wider than that offset they always touch, and the rejection names the pair.
    let fat = CollisionChecker::new(
        robot.with_link_radius(0.08).unwrap(),
        CollisionWorld::default(),
        CollisionModel::Full,
        1.0,
    )
    .unwrap()
    .with_self_collision(true);
    let folded = [0.0, 0.3, -2.3, 0.0, 0.7, 0.0];
    assert_eq!(check_configuration(&fat, &folded, 1e-12), Err(Rejection::SelfCollision { a: "O2->M2", b: "M3->O4" }));
}

#[test]
fn certificate_rejects_a_sweep_through_a_sphere_between_samples() {
    // Joint 1 sweeps the arm through a small sphere between two samples that are both clear of it.
    let robot = Robot::preset("ur5").unwrap();
    let qa = [-0.3, -1.2, 1.0, -1.0, 1.2, 0.0];
    let qb = [0.3, -1.2, 1.0, -1.0, 1.2, 0.0];
    let mid: [f64; 6] = std::array::from_fn(|j| 0.5 * (qa[j] + qb[j]));
    let tip = robot.fk(&mid).translation.vector;
    let world =
        CollisionWorld::new(vec![Obstacle::sphere(Point3::from(tip + Vector3::new(0.0, 0.0, 0.0)), 0.01)]).unwrap();
    let c = CollisionChecker::new(robot, world, CollisionModel::Full, 1.0).unwrap();
    assert!(!c.collides(&qa) && !c.collides(&qb) && c.collides(&mid));
    let params = MotionParams { max_joint_step: 1.0, step_m: 10.0, ..MotionParams::default() };
    assert_eq!(certify_samples(&c, &params, &[qa, qb]), Err(Rejection::Clearance));
    // Sampled: the two samples are free and the motion passes (SPEC §5.4's letter).
    let sampled = MotionParams { motion_check: MotionCheck::Sampled, ..params };
    assert!(joint_motion(&c, &sampled, &qa, &qb).is_ok());
    assert_eq!(joint_motion(&c, &params, &qa, &qb), Err(Rejection::Clearance));
}

/// A UR5 with one sphere at `center` under every envelope: full, the paper's five blocks, and with a
/// tool capsule (the last two leave capsule slots unused, which must never read as contact).
fn ur5_envelopes(center: Point3<f64>) -> Vec<CollisionChecker> {
    let tooled = Robot::preset("ur5").unwrap().with_tool_geometry(0.02, Vec::new()).unwrap();
    [
        (Robot::preset("ur5").unwrap(), CollisionModel::Full),
        (Robot::preset("ur5").unwrap(), CollisionModel::Paper),
        (tooled, CollisionModel::Full),
    ]
    .into_iter()
    .map(|(robot, model)| {
        let world = CollisionWorld::new(vec![Obstacle::sphere(center, 0.1)]).unwrap();
        CollisionChecker::new(robot, world, model, 1.0).unwrap()
    })
    .collect()
}

#[test]
fn certificate_accepts_a_motion_far_from_everything() {
    for c in ur5_envelopes(Point3::new(3.0, 3.0, 3.0)) {
        let model = c.model();
        let qa = [-0.3, -1.2, 1.0, -1.0, 1.2, 0.0];
        let qb = [0.3, -1.0, 1.1, -1.2, 1.0, 0.5];
        let params = MotionParams::default();
        assert!(joint_motion(&c, &params, &qa, &qb).is_ok(), "{model:?}, {} capsules", c.capsules(&qa).len());
    }
}

#[test]
fn halving_certifies_a_long_free_motion_with_every_envelope() {
    // One long interval (δ of several metres) near a sphere 2.6 m from the base, which no point of a
    // UR5 (reach under 1 m) comes near: not certified at once, so the halving decides, and the
    // midpoints' profiles must not read unused capsule slots as contact.
    for c in ur5_envelopes(Point3::new(1.5, 1.5, 1.5)) {
        let model = c.model();
        let qa = [-1.0, -1.2, 1.0, -1.0, 1.2, 0.0];
        let qb = [1.0, 0.3, -0.5, 0.0, 0.2, 1.0];
        let params = MotionParams { certify_depth: 12, ..MotionParams::default() };
        assert_eq!(certify_samples(&c, &params, &[qa, qb]), Ok(()), "{model:?}");
    }
}

/// Benchmark (run by hand: `cargo test --release -p rpp-core --test certify -- --ignored --nocapture`):
/// Phase-2 time and certificate counts, certified against sampled, each with greedy and global Phase
/// 2: the bundled scenes (their own Phase 1), exp3 with A* (Cartesian and joint interpolation), and
/// the first generated scenes (`rpp generate --seed 7`) of the paper arm and the UR5 that plan.
#[test]
#[ignore]
fn bench_certified_against_sampled() {
    use rpp_core::motion::take_certify_stats;
    use rpp_core::planner::plan;
    use rpp_core::scene::Overrides;
    use rpp_core::Problem;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let mut scenes: Vec<(String, Problem)> = ["exp1", "exp2", "exp3", "fp"]
        .iter()
        .map(|s| (s.to_string(), Problem::from_toml_file(root.join(format!("{s}.toml"))).unwrap()))
        .collect();
    let astar = Overrides::parse_assignment("planner.search=\"astar\"").unwrap();
    let exp3 = scenes[2].1.with_overrides(&astar).unwrap();
    scenes.push(("exp3-astar".into(), exp3.clone()));
    let joint = Overrides::parse_assignment("planner.interpolation=\"joint\"").unwrap();
    scenes.push(("exp3-astar-joint".into(), exp3.with_overrides(&joint).unwrap()));
    for robot in ["paper-6dof", "ur5"] {
        let generated = rpp_core::generate::generate(robot, 6, 7, None).unwrap();
        for g in generated.into_iter().take(3) {
            scenes.push((g.name.clone(), g.problem));
        }
    }
    for (name, p) in &scenes {
        for phase2 in ["greedy", "global"] {
            for mode in ["sampled", "certified"] {
                let mut o = Overrides::parse_assignment(&format!("planner.motion_check=\"{mode}\"")).unwrap();
                o.add_assignment(&format!("planner.phase2=\"{phase2}\"")).unwrap();
                let q = p.with_overrides(&o).unwrap();
                take_certify_stats();
                let out = plan(&q).unwrap();
                let stats = take_certify_stats();
                let (status, m) = match &out.plan() {
                    Some(pl) => ("ok", pl.metrics.clone()),
                    None => ("failed", out.failure().unwrap().metrics.clone()),
                };
                println!(
                    "{name:18} {phase2:6} {mode:9} {status:6} nodes {:3} alternations {:2} phase2 {:.3} s  intervals at once {} after halving {} rejected {}",
                    m.nodes, m.alternations, m.phase2_time_s, stats.at_once, stats.after_halving, stats.rejected
                );
            }
        }
    }
}
