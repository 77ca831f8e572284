//! The whole planner, end to end from a loaded problem to the timed plan: every paper scene with
//! A* (issue 17's aim: ≤ 5 ms each) and exp3 with the paper's Phase-1 settings (Dyna-Q, 10^4
//! episodes, N_d = 80; aim ≤ 0.25 s).
//!
//! `cargo bench -p rpp-core --bench planner`

use criterion::{criterion_group, criterion_main, Criterion};
use rpp_core::config::SearchKind;
use rpp_core::planner::plan;
use rpp_core::problem::Problem;
use rpp_core::scene::Scene;
use std::path::PathBuf;

fn scene(name: &str, search: SearchKind) -> Problem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenes/{name}.toml"));
    let mut s = Scene::from_toml_file(path).expect("scene loads");
    s.planner.search = search;
    Problem::new(s).expect("scene is valid")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("planner");
    g.sample_size(10);
    for name in ["fp", "exp1", "exp2", "exp3"] {
        let astar = scene(name, SearchKind::Astar);
        g.bench_function(format!("{name}_astar"), |b| {
            b.iter(|| plan(&astar).expect("plans").into_result().expect("plans"))
        });
    }
    let dq = scene("exp3", SearchKind::DynaQ);
    g.bench_function("exp3_dyna_q_paper_settings", |b| {
        b.iter(|| plan(&dq).expect("plans").into_result().expect("plans"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
