//! TOTG time parameterisation (`rpp_core::timing`) of dense trajectories like a plan's: a smooth
//! joint-space curve sampled finely (nearly collinear corners, blended within 1e-3 rad).
//!
//! `cargo bench -p rpp-core --bench timing -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use rpp_core::timing::{time_parameterize, Limits, TimingOptions};
use std::hint::black_box;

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
}

criterion_group!(benches, timing);
criterion_main!(benches);
