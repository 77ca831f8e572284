//! Configuration checks against the paper's obstacle set 1 (14 spheres, R = 0.3 m, r = 0.5 m), against
//! the same 14 places holding rotated boxes or cylinders instead (SPEC §8.3), `clearance_min`, and the
//! validation of a 1 m Cartesian motion.
//!
//! `cargo bench -p rpp-core --bench collision`. The per-configuration groups run over 1000 random
//! in-limit configurations per iteration (throughput in elements), so time / 1000 is one check.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpp_core::collision::{CollisionChecker, CollisionModel, CollisionWorld, Obstacle};
use rpp_core::motion::{cartesian_motion, check_configuration, joint_motion, MotionParams};
use rpp_core::robot::presets::paper_6dof;
use std::hint::black_box;

fn obstacle_set_1() -> Vec<Obstacle> {
    let mut out = Vec::new();
    for z in -5..=3 {
        out.push(Obstacle::sphere(Point3::new(0.0, 2.0, z as f64), 0.3));
    }
    for z in -5..=-1 {
        out.push(Obstacle::sphere(Point3::new(0.0, 3.0, z as f64), 0.3));
    }
    out
}

fn checker(model: CollisionModel) -> CollisionChecker {
    CollisionChecker::new(paper_6dof(), CollisionWorld::new(obstacle_set_1()).unwrap(), model, 1.0).unwrap()
}

/// Set 1's 14 places, each holding a box (half extents 0.3, 0.2, 0.25 m) or a cylinder (radius 0.3 m,
/// length 0.6 m) at a seeded random orientation.
fn shapes_at_set_1(kind: &str) -> Vec<Obstacle> {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    obstacle_set_1()
        .iter()
        .map(|o| {
            let (c, _) = o.shape.bounding_sphere();
            let r = UnitQuaternion::from_euler_angles(
                rng.random_range(-3.1..3.1),
                rng.random_range(-1.5..1.5),
                rng.random_range(-3.1..3.1),
            );
            match kind {
                "rotated_boxes" => Obstacle::oriented_box(c, Vector3::new(0.3, 0.2, 0.25), r),
                _ => Obstacle::cylinder(c, 0.3, 0.6, r),
            }
        })
        .collect()
}

fn shape_checks(c: &mut Criterion) {
    let qs = random_qs(1000, 1);
    let mut g = c.benchmark_group("collision/shapes");
    g.throughput(Throughput::Elements(qs.len() as u64));
    let worlds = [
        ("spheres", obstacle_set_1()),
        ("rotated_boxes", shapes_at_set_1("rotated_boxes")),
        ("cylinders", shapes_at_set_1("cylinders")),
    ];
    for (name, obstacles) in worlds {
        let chk =
            CollisionChecker::new(paper_6dof(), CollisionWorld::new(obstacles).unwrap(), CollisionModel::Full, 1.0)
                .unwrap();
        let free = qs.iter().filter(|q| !chk.collides(q)).count();
        eprintln!("{name}: {free} of {} random configurations are collision-free", qs.len());
        g.bench_with_input(BenchmarkId::new("collides", name), &qs, |b, qs| {
            b.iter(|| qs.iter().filter(|q| chk.collides(black_box(q))).count())
        });
        g.bench_with_input(BenchmarkId::new("clearance_min", name), &qs, |b, qs| {
            b.iter(|| qs.iter().map(|q| chk.clearance_min(black_box(q), f64::NEG_INFINITY)).sum::<f64>())
        });
    }
    g.finish();
}

fn random_qs(n: usize, seed: u64) -> Vec<[f64; 6]> {
    let robot = paper_6dof();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| std::array::from_fn(|i| rng.random_range(robot.joints()[i].min..=robot.joints()[i].max))).collect()
}

fn configuration_checks(c: &mut Criterion) {
    let qs = random_qs(1000, 1);
    let mut g = c.benchmark_group("collision/set1");
    g.throughput(Throughput::Elements(qs.len() as u64));
    for (name, model) in [("full", CollisionModel::Full), ("paper", CollisionModel::Paper)] {
        let chk = checker(model);
        let free = qs.iter().filter(|q| !chk.collides(q)).count();
        eprintln!("{name}: {free} of {} random configurations are collision-free", qs.len());
        g.bench_with_input(BenchmarkId::new("with_fk", name), &qs, |b, qs| {
            b.iter(|| qs.iter().filter(|q| chk.collides(black_box(q))).count())
        });
        // Four configurations per register (the batch path of Python's `Scene.collides`).
        let mut hits = vec![false; qs.len()];
        g.bench_with_input(BenchmarkId::new("with_fk_batch", name), &qs, |b, qs| {
            b.iter(|| {
                chk.collides_many(black_box(qs), &mut hits);
                hits.iter().filter(|&&h| h).count()
            })
        });
        let envs: Vec<_> = qs.iter().map(|q| chk.envelope(q)).collect();
        g.bench_with_input(BenchmarkId::new("without_fk", name), &envs, |b, envs| {
            b.iter(|| envs.iter().filter(|e| chk.first_contact_in(black_box(e)).is_some()).count())
        });
        g.bench_with_input(BenchmarkId::new("fk_only", name), &qs, |b, qs| {
            b.iter(|| qs.iter().map(|q| chk.envelope(black_box(q)).len()).sum::<usize>())
        });
        // Worst case: collision-free configurations only (every capsule against every sphere block).
        let free_qs: Vec<_> = qs.iter().copied().filter(|q| !chk.collides(q)).collect();
        g.throughput(Throughput::Elements(free_qs.len() as u64));
        g.bench_with_input(BenchmarkId::new("with_fk_free_only", name), &free_qs, |b, qs| {
            b.iter(|| qs.iter().filter(|q| chk.collides(black_box(q))).count())
        });
        g.throughput(Throughput::Elements(qs.len() as u64));
    }
    // The whole of check_configuration (limits, |det J|, collision).
    let chk = checker(CollisionModel::Full);
    g.bench_with_input(BenchmarkId::new("check_configuration", "full"), &qs, |b, qs| {
        b.iter(|| qs.iter().filter(|q| check_configuration(&chk, black_box(q), 1e-3).is_ok()).count())
    });
    g.finish();

    // The same checks on 65,536 configurations: too many for the branch predictor to learn the
    // outcomes of a repeated batch, as it partly learns those of the 1,000 above (each
    // configuration is new to it, as in a Python batch of fresh samples).
    let fresh = random_qs(65_536, 3);
    let chk = checker(CollisionModel::Full);
    let mut g = c.benchmark_group("collision/set1_fresh");
    g.throughput(Throughput::Elements(fresh.len() as u64));
    g.sample_size(20);
    g.bench_with_input(BenchmarkId::new("with_fk", "full"), &fresh, |b, qs| {
        b.iter(|| qs.iter().filter(|q| chk.collides(black_box(q))).count())
    });
    let mut hits = vec![false; fresh.len()];
    g.bench_with_input(BenchmarkId::new("with_fk_batch", "full"), &fresh, |b, qs| {
        b.iter(|| {
            chk.collides_many(black_box(qs), &mut hits);
            hits.iter().filter(|&&h| h).count()
        })
    });
    g.finish();
}

/// A configuration whose 1 m straight move along +x (orientation kept) is valid against set 1.
fn valid_one_metre_move(chk: &CollisionChecker, params: &MotionParams) -> ([f64; 6], nalgebra::Isometry3<f64>) {
    for q in random_qs(10_000, 2) {
        let from = chk.robot().fk(&q);
        let to = Translation3::from(Vector3::new(1.0, 0.0, 0.0)) * from;
        if cartesian_motion(chk, params, &from, &q, &to).is_ok() {
            return (q, to);
        }
    }
    panic!("no valid 1 m move among 10 000 random configurations");
}

fn motions(c: &mut Criterion) {
    let chk = checker(CollisionModel::Full);
    let params = MotionParams::default();
    let (q, to) = valid_one_metre_move(&chk, &params);
    let from = chk.robot().fk(&q);
    let samples = cartesian_motion(&chk, &params, &from, &q, &to).unwrap();
    eprintln!("1 m cartesian motion: {} samples", samples.len());
    let q_to = *samples.last().unwrap();
    let mut g = c.benchmark_group("motion/set1");
    g.bench_function("cartesian_1m", |b| {
        b.iter(|| cartesian_motion(&chk, &params, black_box(&from), black_box(&q), black_box(&to)).unwrap().len())
    });
    g.bench_function("joint_1m", |b| {
        b.iter(|| joint_motion(&chk, &params, black_box(&q), black_box(&q_to)).map(|s| s.len()).unwrap_or(0))
    });
    g.finish();
}

criterion_group!(benches, configuration_checks, shape_checks, motions);
criterion_main!(benches);
