//! FK, all-solutions IK and the Jacobian determinant per preset (ns/call), and the closed-form
//! IK on fresh random poses (what a Python `ik_batch` sees) beside the `atan2` it is bound by.
//!
//! `cargo bench -p rpp-core --bench kinematics`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpp_core::batch::{LimitedIk, MAX_BRANCHES};
use rpp_core::Robot;
use std::hint::black_box;

/// Poses per fresh batch: too many for the branch predictor to learn the closed form's branches
/// (which roots are real, which quadrant each `atan2` falls in), as it learns four cycled poses.
const FRESH: usize = 16_384;

/// `atan2` calls of `ik_raw` per pose on random in-limit poses of the paper arm (callgrind's call
/// count: 400,775 for 20,000 poses), so `ik_fresh/atan2_x20` times the same number of calls per element.
const ATAN2_PER_POSE: usize = 20;

fn kinematics(c: &mut Criterion) {
    for name in rpp_core::robot::presets::names() {
        let robot = Robot::preset(name).expect("preset");
        // A few generic configurations (8 IK solutions each for the presets), cycled so the branch
        // predictor does not learn one pose.
        let qs = [
            [0.3, 0.4, -1.0, 0.6, 0.9, -0.5],
            [-1.0, 0.9, 1.2, -0.4, -1.7, 2.0],
            [2.0, -0.5, 0.8, 1.5, 0.6, 0.3],
            [0.1, -0.2, 0.5, -2.0, 1.2, -1.0],
        ];
        let poses = qs.map(|q| robot.fk(&q));
        let mut i = 0usize;
        c.bench_function(&format!("fk/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) & 3;
                robot.fk(black_box(&qs[i]))
            })
        });
        c.bench_function(&format!("ik_raw/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) & 3;
                robot.ik_raw(black_box(&poses[i]))
            })
        });
        c.bench_function(&format!("frames/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) & 3;
                robot.frames(black_box(&qs[i]))
            })
        });
        c.bench_function(&format!("jacobian_det/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) & 3;
                robot.jacobian_det(black_box(&qs[i]))
            })
        });
    }
}

/// `LimitedIk::solve` (the kernel of Python's `ik_batch`) on fresh random poses, one thread, and
/// glibc's `atan2` on fresh arguments, 20 calls per element: the floor of the closed form while its
/// angles are `atan2`'s bits (a batch-IK aim of 3.5 M poses/s on 2 threads allows 571 ns a pose).
fn fresh_poses(c: &mut Criterion) {
    let mut g = c.benchmark_group("ik_fresh");
    g.throughput(Throughput::Elements(FRESH as u64));
    g.sample_size(20);
    for name in ["paper-6dof", "ur5"] {
        let robot = Robot::preset(name).expect("preset");
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let j = robot.joints();
        let poses: Vec<_> =
            (0..FRESH).map(|_| robot.fk(&std::array::from_fn(|i| rng.random_range(j[i].min..=j[i].max)))).collect();
        let solver = LimitedIk::new(&robot);
        g.bench_with_input(BenchmarkId::new("limited_solve", name), &poses, |b, poses| {
            let mut out = [[0.0; 6]; MAX_BRANCHES];
            b.iter(|| poses.iter().map(|p| solver.solve(black_box(p), &mut out)).sum::<usize>())
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let args: Vec<(f64, f64)> =
        (0..FRESH * ATAN2_PER_POSE).map(|_| (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))).collect();
    g.bench_with_input(BenchmarkId::new("atan2_x20", "glibc"), &args, |b, args| {
        b.iter(|| args.iter().map(|&(y, x)| black_box(y).atan2(black_box(x))).sum::<f64>())
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = kinematics, fresh_poses
}
criterion_main!(benches);
