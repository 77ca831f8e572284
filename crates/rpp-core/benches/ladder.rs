//! The ladder search of SPEC §8.1 on a synthetic graph: 8 layers × 2,000 random joint
//! configurations, cost = eq. 11 weighted joint distance (degrees), 30 % of the edges invalid
//! (a hash of the edge, so the check itself is nearly free: the times measure the search, and
//! `edges_checked`, printed once, is what a real motion check multiplies).
//!
//! `cargo bench -p rpp-core --bench ladder -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpp_core::ladder::{exhaustive_shortest_path, lazy_shortest_path, LadderGraph, LazyOptions};
use std::hint::black_box;

const WEIGHTS: [f64; 6] = [1.0, 1.0, 1.0, 0.5, 0.5, 0.5];

struct Synthetic {
    configs: Vec<Vec<[f64; 6]>>,
}

impl Synthetic {
    fn new(layers: usize, vertices: usize, seed: u64) -> Synthetic {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let configs = (0..layers)
            .map(|k| {
                let n = if k == 0 { 4 } else { vertices };
                (0..n).map(|_| std::array::from_fn(|_| rng.random_range(-180.0..180.0))).collect()
            })
            .collect();
        Synthetic { configs }
    }
}

impl LadderGraph for Synthetic {
    type Edge = ();
    type Reject = u8;
    fn layers(&self) -> usize {
        self.configs.len()
    }
    fn vertices(&self, layer: usize) -> usize {
        self.configs[layer].len()
    }
    fn cost(&self, layer: usize, from: usize, to: usize) -> Option<f64> {
        let (a, b) = (&self.configs[layer - 1][from], &self.configs[layer][to]);
        Some((0..6).map(|i| WEIGHTS[i] * (a[i] - b[i]).abs()).sum())
    }
    fn check(&self, layer: usize, from: usize, to: usize) -> Result<(), u8> {
        let mut h = (layer as u64) << 42 ^ (from as u64) << 21 ^ to as u64;
        h = h.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 29;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 32;
        if h % 100 < 30 {
            Err((h % 3) as u8)
        } else {
            Ok(())
        }
    }
}

fn bench(c: &mut Criterion) {
    let g = Synthetic::new(8, 2000, 7);
    let lazy = lazy_shortest_path(&g, &LazyOptions::default());
    let full = exhaustive_shortest_path(&g);
    let cost = |o: &Result<rpp_core::ladder::LadderPath<()>, _>| o.as_ref().map(|p| p.cost).ok();
    assert_eq!(cost(&lazy.result), cost(&full.result));
    eprintln!("lazy: {:?} cost {:?}", lazy.stats, cost(&lazy.result));
    eprintln!("exhaustive: {:?}", full.stats);
    let mut group = c.benchmark_group("ladder_8x2000");
    group.sample_size(10);
    group.bench_function("lazy", |b| b.iter(|| lazy_shortest_path(black_box(&g), &LazyOptions::default())));
    group.bench_function("lazy_batch1", |b| {
        b.iter(|| {
            lazy_shortest_path(
                black_box(&g),
                &LazyOptions { batch: 1, upper_bound: None, max_checks: None, max_costs: None },
            )
        })
    });
    group.bench_function("exhaustive", |b| b.iter(|| exhaustive_shortest_path(black_box(&g))));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
