//! The lazy ladder search (SPEC §8.1) against the exhaustive reference and a brute-force
//! enumeration of every path, on seeded random graphs: exactness (bit-identical cost, same canonical
//! vertices, same deepest layer), laziness, the upper bound, and independence from the thread count.

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpp_core::ladder::{
    exhaustive_shortest_path, lazy_shortest_path, LadderFailure, LadderGraph, LadderOutcome, LazyOptions,
};
use std::collections::HashSet;
use std::sync::Mutex;

/// A random layered graph stored as dense tables. `check` panics on a second check of one edge, and
/// on any edge whose cheapest path (all edges assumed valid) costs more than `limit`.
struct Random {
    sizes: Vec<usize>,
    start: Vec<Option<f64>>,
    /// `cost[k][from * sizes[k] + to]`
    cost: Vec<Vec<Option<f64>>>,
    valid: Vec<Vec<bool>>,
    checked: Mutex<HashSet<(usize, usize, usize)>>,
    limit: Option<Limit>,
}

/// A cost limit, and the all-valid least costs to (forward) and from (backward) each vertex.
type Limit = (f64, Vec<Vec<f64>>, Vec<Vec<f64>>);

type Outcome = LadderOutcome<(usize, usize, usize), u8>;

impl LadderGraph for Random {
    type Edge = (usize, usize, usize);
    type Reject = u8;
    fn layers(&self) -> usize {
        self.sizes.len()
    }
    fn vertices(&self, layer: usize) -> usize {
        self.sizes[layer]
    }
    fn start_cost(&self, vertex: usize) -> Option<f64> {
        self.start[vertex]
    }
    fn cost(&self, layer: usize, from: usize, to: usize) -> Option<f64> {
        self.cost[layer][from * self.sizes[layer] + to]
    }
    fn check(&self, layer: usize, from: usize, to: usize) -> Result<Self::Edge, u8> {
        assert!(self.checked.lock().unwrap().insert((layer, from, to)), "edge {layer}:{from}->{to} checked twice");
        if let Some((limit, fwd, bwd)) = &self.limit {
            let through = fwd[layer - 1][from] + self.cost(layer, from, to).unwrap() + bwd[layer][to];
            assert!(through <= *limit, "edge {layer}:{from}->{to} is on no path costing <= {limit} (best {through})");
        }
        if self.valid[layer][from * self.sizes[layer] + to] {
            Ok((layer, from, to))
        } else {
            Err(((from + to) % 3) as u8)
        }
    }
}

/// Costs drawn mostly from a few values (exact ties, zeros, `0.1 + 0.2 != 0.3`), sometimes uniform;
/// `integer` restricts them to small integers (exact sums).
fn random_graph(seed: u64, integer: bool) -> Random {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let layers = rng.random_range(1..=7);
    let max_size = if rng.random_bool(0.4) { 6 } else { 30 };
    let sizes: Vec<usize> =
        (0..layers).map(|_| if rng.random_bool(0.04) { 0 } else { rng.random_range(1..max_size) }).collect();
    let p_valid = [0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9, 1.0][rng.random_range(0..8)];
    let p_none = [0.0, 0.1, 0.5][rng.random_range(0..3)];
    let draw = |rng: &mut ChaCha8Rng| -> f64 {
        if integer {
            return rng.random_range(0..4) as f64;
        }
        match rng.random_range(0..10) {
            0..=6 => [0.0, 0.1, 0.2, 0.3, 1.0, 1.0, 0.7][rng.random_range(0..7)],
            _ => rng.random_range(0.0..3.0),
        }
    };
    let start = match rng.random_range(0..3) {
        0 => vec![Some(0.0); sizes[0]],
        _ => (0..sizes[0]).map(|_| if rng.random_bool(0.2) { None } else { Some(draw(&mut rng)) }).collect(),
    };
    let (mut cost, mut valid) = (vec![Vec::new()], vec![Vec::new()]);
    for k in 1..layers {
        let n = sizes[k - 1] * sizes[k];
        cost.push((0..n).map(|_| if rng.random_bool(p_none) { None } else { Some(draw(&mut rng)) }).collect());
        valid.push((0..n).map(|_| rng.random_bool(p_valid)).collect());
    }
    Random { sizes, start, cost, valid, checked: Mutex::new(HashSet::new()), limit: None }
}

impl Random {
    fn reset(&self) {
        self.checked.lock().unwrap().clear();
    }

    /// Least costs to (forward) and from (backward) each vertex with every existing edge valid.
    fn all_valid_distances(&self) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let l = self.sizes.len();
        let mut fwd: Vec<Vec<f64>> = vec![self.start.iter().map(|s| s.unwrap_or(f64::INFINITY)).collect()];
        for k in 1..l {
            let row = (0..self.sizes[k])
                .map(|v| {
                    (0..self.sizes[k - 1])
                        .filter_map(|u| self.cost(k, u, v).map(|c| fwd[k - 1][u] + c))
                        .fold(f64::INFINITY, f64::min)
                })
                .collect();
            fwd.push(row);
        }
        let mut bwd = vec![Vec::new(); l];
        bwd[l - 1] = vec![0.0; self.sizes[l - 1]];
        for k in (0..l - 1).rev() {
            bwd[k] = (0..self.sizes[k])
                .map(|u| {
                    (0..self.sizes[k + 1])
                        .filter_map(|v| self.cost(k + 1, u, v).map(|c| c + bwd[k + 1][v]))
                        .fold(f64::INFINITY, f64::min)
                })
                .collect();
        }
        (fwd, bwd)
    }

    /// Brute force over every path: (least cost of a valid full path, deepest layer a valid path
    /// reaches, the vertices of that layer it reaches). Each path's cost is summed from layer 0, like
    /// the searches do.
    fn brute_force(&self) -> (Option<f64>, usize, HashSet<usize>) {
        let mut best: Option<f64> = None;
        let mut deepest = 0;
        let mut reached = HashSet::new();
        let mut stack: Vec<(usize, usize, f64)> =
            (0..self.sizes[0]).filter_map(|v| self.start[v].map(|s| (0, v, s))).collect();
        while let Some((k, v, c)) = stack.pop() {
            if k > deepest {
                (deepest, reached) = (k, HashSet::new());
            }
            if k == deepest {
                reached.insert(v);
            }
            if k + 1 == self.sizes.len() {
                best = Some(best.map_or(c, |b: f64| b.min(c)));
                continue;
            }
            for w in 0..self.sizes[k + 1] {
                if let Some(e) = self.cost(k + 1, v, w) {
                    if self.valid[k + 1][v * self.sizes[k + 1] + w] {
                        stack.push((k + 1, w, c + e));
                    }
                }
            }
        }
        (best, deepest, reached)
    }

    fn paths(&self) -> f64 {
        self.sizes.iter().map(|&n| n as f64).product()
    }
}

/// Lazy and exhaustive agree: same canonical path and bit-identical cost, or the same failure layer.
fn assert_same(seed: u64, lazy: &Outcome, full: &Outcome) {
    match (&lazy.result, &full.result) {
        (Ok(a), Ok(b)) => {
            assert_eq!(a.cost.to_bits(), b.cost.to_bits(), "seed {seed}: cost {} vs {}", a.cost, b.cost);
            assert_eq!(a.vertices, b.vertices, "seed {seed}");
            assert_eq!(a.edges, b.edges, "seed {seed}");
            let expect: Vec<_> = (1..a.vertices.len()).map(|k| (k, a.vertices[k - 1], a.vertices[k])).collect();
            assert_eq!(a.edges, expect, "seed {seed}: payloads are the path's edges");
        }
        (Err(LadderFailure::EmptyLayer { layer: a }), Err(LadderFailure::EmptyLayer { layer: b })) => {
            assert_eq!(a, b, "seed {seed}")
        }
        (
            Err(LadderFailure::Stuck { deepest: a, rejections: ra }),
            Err(LadderFailure::Stuck { deepest: b, rejections: rb }),
        ) => {
            assert_eq!(a, b, "seed {seed}");
            for (why, n) in ra {
                assert!(*n <= rb[why], "seed {seed}: lazy counts {n} rejections {why}, exhaustive {}", rb[why]);
            }
        }
        (a, b) => panic!("seed {seed}: lazy {a:?} vs exhaustive {b:?}"),
    }
    assert!(lazy.stats.edges_checked <= full.stats.edges_checked, "seed {seed}");
    assert_eq!(lazy.stats.vertices, full.stats.vertices);
}

#[test]
fn lazy_equals_exhaustive_and_brute_force_on_600_random_graphs() {
    let (mut found, mut stuck, mut empty, mut brute) = (0, 0, 0, 0);
    for seed in 0..600 {
        let g = random_graph(seed, false);
        let full = exhaustive_shortest_path(&g);
        let mut lazy_rejections = Vec::new();
        for batch in [1, 4, 64] {
            g.reset();
            let lazy =
                lazy_shortest_path(&g, &LazyOptions { batch, upper_bound: None, max_checks: None, max_costs: None });
            assert_same(seed, &lazy, &full);
            if let Err(LadderFailure::Stuck { rejections, .. }) = lazy.result {
                lazy_rejections.push(rejections.values().sum::<usize>());
            }
        }
        if g.paths() <= 20_000.0 && !matches!(full.result, Err(LadderFailure::EmptyLayer { .. })) {
            brute += 1;
            let (best, deepest, reached) = g.brute_force();
            match &full.result {
                Ok(p) => assert_eq!(Some(p.cost.to_bits()), best.map(f64::to_bits), "seed {seed}"),
                Err(LadderFailure::Stuck { deepest: d, .. }) => {
                    assert_eq!((best, *d), (None, deepest), "seed {seed}");
                    // Every existing edge leaving a reached vertex of the deepest layer failed a check.
                    let n = g.sizes[deepest + 1];
                    let leaving =
                        reached.iter().map(|&u| (0..n).filter(|&w| g.cost(deepest + 1, u, w).is_some()).count());
                    let leaving: usize = leaving.sum();
                    assert!(
                        lazy_rejections.iter().all(|&r| r >= leaving),
                        "seed {seed}: {lazy_rejections:?} < {leaving}"
                    );
                }
                other => panic!("seed {seed}: {other:?}"),
            }
        }
        match full.result {
            Ok(_) => found += 1,
            Err(LadderFailure::Stuck { .. }) => stuck += 1,
            Err(_) => empty += 1,
        }
    }
    // The generator covers every outcome.
    assert!(found >= 150 && stuck >= 100 && empty >= 20 && brute >= 100, "{found} {stuck} {empty} {brute}");
}

#[test]
fn all_valid_graphs_check_one_edge_per_layer() {
    for seed in 0..100 {
        let mut g = random_graph(1000 + seed, false);
        g.valid.iter_mut().for_each(|layer| layer.iter_mut().for_each(|ok| *ok = true));
        g.cost.iter_mut().for_each(|layer| layer.iter_mut().for_each(|c| *c = Some(c.unwrap_or(2.5))));
        g.start.iter_mut().for_each(|s| *s = Some(s.unwrap_or(0.5)));
        let full = exhaustive_shortest_path(&g);
        for batch in [1, 3, 100] {
            g.reset();
            let lazy =
                lazy_shortest_path(&g, &LazyOptions { batch, upper_bound: None, max_checks: None, max_costs: None });
            assert_same(seed, &lazy, &full);
            if lazy.result.is_ok() {
                assert_eq!(lazy.stats.edges_checked, g.sizes.len() - 1, "seed {seed}");
                assert_eq!(lazy.stats.rounds, (g.sizes.len() - 1).div_ceil(batch), "seed {seed}");
            }
        }
    }
}

#[test]
fn never_checks_an_edge_the_result_does_not_need() {
    // Integer costs make sums exact: an edge through which no path costs <= the optimum (or the
    // bound) must never be checked; `check` panics if it is.
    let mut found = 0;
    for seed in 0..400 {
        let mut g = random_graph(5000 + seed, true);
        let full = exhaustive_shortest_path(&g);
        let Ok(best) = &full.result else { continue };
        found += 1;
        let (fwd, bwd) = g.all_valid_distances();
        g.limit = Some((best.cost, fwd, bwd));
        for batch in [1, 4] {
            g.reset();
            assert_same(
                seed,
                &lazy_shortest_path(&g, &LazyOptions { batch, upper_bound: None, max_checks: None, max_costs: None }),
                &full,
            );
        }
        // With a bound below the optimum the search stops before checking anything dearer than it.
        let bound = best.cost - 1.0;
        g.limit.as_mut().unwrap().0 = bound;
        g.reset();
        let out = lazy_shortest_path(
            &g,
            &LazyOptions { batch: 1, upper_bound: Some(bound), max_checks: None, max_costs: None },
        );
        match out.result {
            Err(LadderFailure::OverBound { lower_bound }) => {
                assert!(lower_bound > bound && lower_bound <= best.cost, "seed {seed}")
            }
            other => panic!("seed {seed}: {other:?}"),
        }
    }
    assert!(found >= 100, "{found}");
}

#[test]
fn bound_at_the_optimum_still_finds_it() {
    for seed in 0..300 {
        let g = random_graph(9000 + seed, false);
        let full = exhaustive_shortest_path(&g);
        g.reset();
        let bound = match &full.result {
            Ok(p) => p.cost,
            _ => 1.0,
        };
        let out = lazy_shortest_path(
            &g,
            &LazyOptions { batch: 2, upper_bound: Some(bound), max_checks: None, max_costs: None },
        );
        match (&out.result, &full.result) {
            (Ok(_), Ok(_)) => assert_same(seed, &out, &full),
            // No valid path: either proven (same deepest layer) or cut short by the bound.
            (Err(LadderFailure::OverBound { lower_bound }), Err(LadderFailure::Stuck { .. })) => {
                assert!(*lower_bound > bound)
            }
            _ => assert_same(seed, &out, &full),
        }
    }
}

#[test]
fn identical_with_1_2_and_3_threads() {
    let run = |threads: usize, seed: u64| -> (Outcome, Outcome) {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let g = random_graph(seed, false);
            let lazy = lazy_shortest_path(&g, &LazyOptions::default());
            g.reset();
            let full = exhaustive_shortest_path(&g);
            (lazy, full)
        })
    };
    for seed in 20_000..20_150 {
        let one = run(1, seed);
        for threads in [2, 3] {
            let other = run(threads, seed);
            assert_eq!(one, other, "seed {seed}, {threads} threads");
            if let (Ok(a), Ok(b)) = (&one.0.result, &other.0.result) {
                assert_eq!(a.cost.to_bits(), b.cost.to_bits());
            }
        }
    }
}

/// A small graph from explicit choices: layer sizes, then per edge (cost index, valid).
fn small_graph(sizes: Vec<usize>, edges: Vec<(Option<u8>, bool)>) -> Random {
    const COSTS: [f64; 5] = [0.0, 0.1, 0.2, 0.3, 1.0];
    let mut it = edges.into_iter().cycle();
    let (mut cost, mut valid) = (vec![Vec::new()], vec![Vec::new()]);
    for k in 1..sizes.len() {
        let (c, v): (Vec<_>, Vec<_>) = (0..sizes[k - 1] * sizes[k])
            .map(|_| {
                let (c, ok) = it.next().unwrap();
                (c.map(|i| COSTS[i as usize % 5]), ok)
            })
            .unzip();
        cost.push(c);
        valid.push(v);
    }
    let start = vec![Some(0.0); sizes[0]];
    Random { sizes, start, cost, valid, checked: Mutex::new(HashSet::new()), limit: None }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn small_graphs_agree(
        sizes in prop::collection::vec(0usize..5, 1..6),
        edges in prop::collection::vec((prop::option::weighted(0.9, 0u8..5), prop::bool::weighted(0.6)), 1..40),
        batch in 1usize..4,
    ) {
        let g = small_graph(sizes, edges);
        let full = exhaustive_shortest_path(&g);
        g.reset();
        let lazy = lazy_shortest_path(&g, &LazyOptions { batch, upper_bound: None, max_checks: None, max_costs: None });
        assert_same(0, &lazy, &full);
    }
}

/// [`Random`] whose vertices come in runs of `run` siblings ([`LadderGraph::siblings`]).
struct Grouped<'a> {
    g: &'a Random,
    run: usize,
}

impl LadderGraph for Grouped<'_> {
    type Edge = (usize, usize, usize);
    type Reject = u8;
    fn layers(&self) -> usize {
        self.g.layers()
    }
    fn vertices(&self, layer: usize) -> usize {
        self.g.vertices(layer)
    }
    fn start_cost(&self, vertex: usize) -> Option<f64> {
        self.g.start_cost(vertex)
    }
    fn cost(&self, layer: usize, from: usize, to: usize) -> Option<f64> {
        self.g.cost(layer, from, to)
    }
    fn siblings(&self, layer: usize, to: usize) -> std::ops::Range<usize> {
        let start = to - to % self.run;
        start..(start + self.run).min(self.g.sizes[layer])
    }
    fn check(&self, layer: usize, from: usize, to: usize) -> Result<Self::Edge, u8> {
        self.g.check(layer, from, to)
    }
}

#[test]
fn siblings_checked_together_change_nothing_but_the_statistics() {
    let mut with_siblings = 0;
    for seed in 0..400 {
        let g = random_graph(seed, seed % 2 == 0);
        let full = exhaustive_shortest_path(&g);
        for (run, batch) in [(2, 1), (3, 4), (7, 2)] {
            g.reset();
            let grouped = Grouped { g: &g, run };
            // Each edge is still checked at most once (`Random::check` asserts it) and only if it exists.
            let lazy = lazy_shortest_path(&grouped, &LazyOptions { batch, ..LazyOptions::default() });
            assert_same(seed, &lazy, &full);
            g.reset();
            let single = lazy_shortest_path(&g, &LazyOptions { batch, ..LazyOptions::default() });
            if lazy.stats.edges_checked > single.stats.edges_checked {
                with_siblings += 1;
            }
        }
    }
    // The siblings were really checked (more checks than without) on many graphs.
    assert!(with_siblings > 100, "{with_siblings}");
}

#[test]
fn the_cost_budget_stops_a_search_that_repairs_too_much_and_only_that() {
    let mut stopped = 0;
    for seed in 0..300 {
        let g = random_graph(seed, false);
        let free = lazy_shortest_path(&g, &LazyOptions::default());
        let initial: u64 = g.sizes.windows(2).map(|w| (w[0] * w[1]) as u64).sum();
        if matches!(free.result, Err(LadderFailure::EmptyLayer { .. })) || free.stats.costs <= initial {
            continue;
        }
        // Budget = what the search needed: the same outcome and work.
        g.reset();
        let enough =
            lazy_shortest_path(&g, &LazyOptions { max_costs: Some(free.stats.costs), ..LazyOptions::default() });
        assert_eq!(enough, free, "seed {seed}");
        g.reset();
        let tight = lazy_shortest_path(&g, &LazyOptions { max_costs: Some(initial), ..LazyOptions::default() });
        // Budget = the first labelling only: the search stops before the first round after a repair,
        // unless it has nothing left to check by then (then it ends as the free one does).
        assert!(tight.stats.costs <= free.stats.costs && tight.stats.edges_checked <= free.stats.edges_checked);
        if matches!(tight.result, Err(LadderFailure::CheckBudget { .. })) {
            stopped += 1;
        } else {
            assert_eq!(tight.result, free.result, "seed {seed}");
        }
    }
    assert!(stopped > 20, "{stopped}");
}
