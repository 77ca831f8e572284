//! SPEC §8.2: a 0.05 m lattice over a 2 m box (41³ = 68,921 states) planned end to end with A*
//! (lazy pruning, off-lattice start and target) on the UR5 table cell. Aim: ≤ 1 s on 2 cores.

use criterion::{criterion_group, criterion_main, Criterion};
use rpp_core::planner::plan;
use rpp_core::problem::Problem;
use rpp_core::scene::Scene;
use std::path::PathBuf;

fn fine_table() -> Problem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes/cells/table.toml");
    let mut s = Scene::from_toml_file(path).expect("the table cell loads");
    s.workspace.min = [-1.0, -1.0, -0.4];
    s.workspace.max = [1.0, 1.0, 1.6];
    s.workspace.step = 0.05;
    let p = Problem::new(s).expect("valid");
    assert_eq!(p.lattice().len(), 68_921);
    p
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("fine_lattice");
    g.sample_size(10);
    let p = fine_table();
    g.bench_function("ur5_table_0.05m_2m_box_astar", |b| {
        b.iter(|| plan(&p).expect("plans").into_result().expect("plans"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
