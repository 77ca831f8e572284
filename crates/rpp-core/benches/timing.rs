//! TOTG time parameterisation (`rpp_core::timing`) of dense trajectories like a plan's: a smooth
//! joint-space curve sampled finely (nearly collinear corners, blended within 1e-3 rad).
//!
//! `cargo bench -p rpp-core --bench timing -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use rpp_core::config::SearchKind;
use rpp_core::planner::plan;
use rpp_core::problem::Problem;
use rpp_core::scene::Scene;
use rpp_core::timing::{time_parameterize, Limits, TimingOptions};
use std::hint::black_box;
use std::path::PathBuf;

/// A bundled scene's planned trajectory (A*), in radians, and its arm's limits: what the planner
/// hands to TOTG, with the planner's deviation and step.
fn planned(scene: &str) -> (Vec<[f64; 6]>, Limits) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenes/{scene}.toml"));
    let mut s = Scene::from_toml_file(path).expect("scene loads");
    s.planner.search = SearchKind::Astar;
    let problem = Problem::new(s).expect("scene is valid");
    let plan = plan(&problem).expect("plans").into_result().expect("plans");
    let samples = plan.trajectory.iter().map(|t| t.joints_deg.map(f64::to_radians)).collect();
    let robot = problem.robot();
    (samples, Limits { max_velocity: robot.max_velocity(), max_acceleration: robot.max_acceleration() })
}

/// `n` samples of a smooth curve spanning about 1.5 rad per joint.
fn dense_path(n: usize) -> Vec<[f64; 6]> {
    (0..n)
        .map(|i| {
            let u = i as f64 / (n - 1) as f64;
            [1.5 * u, 0.8 * (3.0 * u).sin(), -0.6 * u * u, 0.4 * (5.0 * u).cos(), 0.3 * u, -0.2 * (2.0 * u).sin()]
        })
        .collect()
}

fn timing(c: &mut Criterion) {
    let limits =
        Limits { max_velocity: [2.0, 2.0, 2.0, 3.0, 3.0, 3.0], max_acceleration: [4.0, 4.0, 4.0, 8.0, 8.0, 8.0] };
    let options = TimingOptions::default();
    for n in [200, 1000] {
        let path = dense_path(n);
        c.bench_function(&format!("time_parameterize/dense_{n}"), |b| {
            b.iter(|| time_parameterize(black_box(&path), &limits, &options).expect("timed"))
        });
    }
    let options = TimingOptions {
        max_deviation: rpp_core::planner::TIMING_MAX_DEVIATION,
        time_step: rpp_core::planner::TIMING_STEP,
    };
    for scene in ["exp1", "exp3"] {
        let (path, limits) = planned(scene);
        c.bench_function(&format!("time_parameterize/plan_{scene}"), |b| {
            b.iter(|| time_parameterize(black_box(&path), &limits, &options).expect("timed"))
        });
    }
}

criterion_group!(benches, timing);
criterion_main!(benches);
