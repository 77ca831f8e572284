//! Phase 1 on the exp3 lattice (box [-5,5]^3, step 1, 1331 states, obstacle set 2, reverse mode):
//! Dyna-Q with the paper's settings (10^4 episodes, N_d = 80), Q-learning, A* and BFS.
//!
//! `cargo bench -p rpp-core --bench phase1`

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

criterion_group!(benches, bench);
criterion_main!(benches);
