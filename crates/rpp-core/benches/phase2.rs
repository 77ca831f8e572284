//! Phase 2 of every paper scene (SPEC §8.1, issue 11): greedy (the paper's Algorithm 1) against
//! global, A* Phase 1 (about 1 ms, so the plan's time is Phase 2's), each scene's own motion check.
//! Global's aim was ≤ 3× greedy on each; the figures and why that is not met are in docs/METHOD.md.
//!
//! `cargo bench -p rpp-core --bench phase2 -- --warm-up-time 1 --measurement-time 5`

use criterion::{criterion_group, criterion_main, Criterion};
use rpp_core::config::{Phase2Kind, SearchKind};
use rpp_core::planner::plan;
use rpp_core::problem::Problem;
use rpp_core::scene::Scene;
use std::path::PathBuf;

fn scene(name: &str, phase2: Phase2Kind) -> Problem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenes/{name}.toml"));
    let mut s = Scene::from_toml_file(path).expect("bundled scene loads");
    s.planner.search = SearchKind::Astar;
    s.planner.phase2 = phase2;
    Problem::new(s).expect("bundled scene is valid")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("phase2");
    g.sample_size(10);
    for name in ["fp", "exp1", "exp2", "exp3"] {
        for (label, kind) in [("greedy", Phase2Kind::Greedy), ("global", Phase2Kind::Global)] {
            let p = scene(name, kind);
            g.bench_function(format!("{name}_{label}"), |b| b.iter(|| plan(&p).expect("valid options")));
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
