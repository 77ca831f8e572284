//! Phase 1 on the exp3 lattice (box [-5,5]^3, step 1, 1331 states, obstacle set 2, reverse mode):
//! Dyna-Q with the paper's settings (10^4 episodes, N_d = 80), Q-learning, A* and BFS.
//!
//! `cargo bench -p rpp-core --bench phase1`
//!
//! On a shared machine criterion's wall-clock figures for Dyna-Q swing by a third; with
//! `PHASE1_RAW=N` in the environment the bench instead runs Dyna-Q `N` times and prints the
//! quantiles of the wall time and of the thread's time on a CPU (Linux `schedstat`: time spent
//! waiting for a core left out), which is what to compare between two builds, alternated:
//! `PHASE1_RAW=10 target/release/deps/phase1-<hash> --bench`.

use criterion::{criterion_group, criterion_main, Criterion};
use rpp_core::lattice::Lattice;
use rpp_core::search::astar::{astar, min_steps};
use rpp_core::search::dyna_q::{train, DynaQParams};
use rpp_core::search::Phase1Problem;
use std::hint::black_box;

const SET2: &[[f64; 3]] =
    &[[0., 2., 0.], [0., 2., 2.], [0., 2., 1.], [0., 1., -1.], [0., 2., -1.], [0., 1., 1.], [0., 1., 2.]];

fn bench(c: &mut Criterion) {
    let lattice = Lattice::new([-5.0; 3], [5.0; 3], 1.0).unwrap();
    let blocked = lattice.mask_of_points(SET2);
    let p = Phase1Problem {
        lattice: &lattice,
        blocked: &blocked,
        start: lattice.index_of([0., 3., -2.]).unwrap(),
        goal: lattice.index_of([0., -2., 4.]).unwrap(),
    };
    if let Ok(reps) = std::env::var("PHASE1_RAW") {
        raw_dyna_q(&p, reps.parse().expect("PHASE1_RAW: a number of runs"));
        std::process::exit(0);
    }
    let mut g = c.benchmark_group("phase1_exp3");
    g.sample_size(10);
    g.bench_function("dyna_q_1e4_episodes_nd80", |b| {
        b.iter(|| train(black_box(&p), &DynaQParams::default(), None).unwrap())
    });
    g.bench_function("q_learning_1e4_episodes", |b| {
        b.iter(|| train(black_box(&p), &DynaQParams { planning_steps: 0, ..DynaQParams::default() }, None).unwrap())
    });
    g.finish();
    c.bench_function("phase1_exp3/astar", |b| b.iter(|| astar(black_box(&p)).unwrap()));
    c.bench_function("phase1_exp3/min_steps", |b| b.iter(|| min_steps(black_box(&p)).unwrap()));
}

/// `runs` Dyna-Q runs with the paper's settings: quantiles of wall and on-CPU milliseconds.
fn raw_dyna_q(p: &Phase1Problem<'_>, runs: usize) {
    // Milliseconds this thread has spent on a CPU; NaN where the kernel does not say.
    let on_cpu_ms = || -> f64 {
        std::fs::read_to_string("/proc/thread-self/schedstat")
            .ok()
            .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
            .map_or(f64::NAN, |ns| ns / 1e6)
    };
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for _ in 0..runs.max(1) {
        let c0 = on_cpu_ms();
        let t0 = std::time::Instant::now();
        black_box(train(black_box(p), &DynaQParams::default(), None).unwrap());
        wall.push(t0.elapsed().as_secs_f64() * 1e3);
        cpu.push(on_cpu_ms() - c0);
    }
    let q = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        format!("min {:.2} p25 {:.2} med {:.2} max {:.2}", v[0], v[n / 4], v[n / 2], v[n - 1])
    };
    println!("dyna_q_1e4_episodes_nd80 ms, {} runs: wall {} | on-CPU {}", wall.len(), q(&mut wall), q(&mut cpu));
}

criterion_group!(benches, bench);
criterion_main!(benches);
