//! Exact least-cost paths through a layered ("ladder") graph with lazy edge checks (SPEC §8.1).
//!
//! The graph has layers `0..L`; a path takes one vertex per layer, starting anywhere in layer 0 and
//! ending anywhere in layer `L-1`. Every edge `(layer-1, from) -> (layer, to)` has a cheap cost known
//! up front (eq. 11 plus `posture_weight · M` in the planner) and an expensive validity check (the
//! motion check of §5.4). [`lazy_shortest_path`] returns exactly what [`exhaustive_shortest_path`]
//! (every edge checked) returns — same cost bit for bit, same vertices — while checking only edges
//! of candidate least-cost paths (LazySP with the forward edge selector).
//!
//! # The canonical path (tie-break rule)
//!
//! Both searches compute the same labels, over the edges that exist (`cost` is `Some`) and are valid
//! (the lazy one: not known to be invalid):
//! - `d(0, v) = start_cost(v)` (`+∞` without one);
//! - `d(k, v) = min over from of d(k-1, from) + cost(k, from, v)`, each sum one `f64` addition in
//!   exactly that order, compared exactly (no tolerance), so a path's cost is always accumulated
//!   from layer 0 in layer order and is bit-identical whatever the scan order;
//! - `pred(k, v)` = the **lowest** `from` attaining the minimum (`(sum, from)` is minimised
//!   lexicographically);
//! - the end vertex is the lowest-index vertex of the last layer with the least `d`; the path follows
//!   `pred` back to layer 0.
//!
//! Its cost is the least cost of any valid path (float addition is monotone, so a costlier prefix
//! never yields a cheaper path). Nothing depends on the number of Rayon threads: parallel work
//! is only ever a map whose results are consumed in index order.
//!
//! # Cost of the lazy search
//!
//! One pass over the edges' *costs* (`Σ n_{k-1}·n_k`, a row of [`LadderGraph::costs_into`] per
//! vertex, parallel over the vertices of a layer), then rounds: take the current least-cost path of
//! the optimistic graph (unchecked edges assumed valid), check its first [`LazyOptions::batch`]
//! unchecked edges (in parallel) and then their [`LadderGraph::siblings`], drop the invalid ones
//! and repair only the labels that depended on them (once per round). Successors are never
//! materialised: memory is `O(Σ n_k)` plus one entry per checked edge.
//!
//! # Notes for the integrator
//!
//! - Branch tracking (Cartesian interpolation, §5.3) fixes the end configuration: make the edge
//!   `u -> v` valid only when the motion tracked from `u`'s configuration towards `v`'s pose ends at
//!   `v`'s configuration; otherwise reject it. All vertices of one orientation share that motion, so a
//!   cache keyed by (`u`, orientation of `v`) inside [`LadderGraph::check`] answers the siblings.
//! - `check` takes `&self` and may consult such a cache (e.g. behind a `Mutex`, or precomputed across
//!   alternations, keyed by the caller's own layer-independent keys) as long as its answer for an
//!   edge does not depend on which edges were asked before or concurrently.
//! - Several fixed-end configurations (the target's IK solutions) are several layer-0 vertices;
//!   [`LadderGraph::start_cost`] can weight or exclude them.
//! - [`LadderFailure::Stuck`] names the deepest layer reached: block node `deepest + 1` (or, by the
//!   §5.3 goal rule, its predecessor); [`LadderFailure::EmptyLayer`] names a node with no statically
//!   valid vertex at all, found before any check.

use rayon::prelude::*;
use std::collections::{BTreeMap, HashMap, HashSet};

/// A layered graph: the input of [`lazy_shortest_path`] and [`exhaustive_shortest_path`].
///
/// Vertices are `0..vertices(layer)` in each layer; an edge joins `(layer-1, from)` to `(layer, to)`,
/// so edges are named by the layer they enter (`layer >= 1`). Every method must be deterministic.
pub trait LadderGraph: Sync {
    /// What a successful edge check yields (e.g. the motion's joint samples); returned for the path.
    type Edge: Send;
    /// Why an edge check failed (e.g. a motion [`Rejection`](crate::motion::Rejection)); counted by
    /// reason for the failure report.
    type Reject: Send + Clone + Ord;
    /// Number of layers `L` (planning order; layer 0 is the fixed end).
    fn layers(&self) -> usize;
    /// Number of vertices in `layer`.
    fn vertices(&self, layer: usize) -> usize;
    /// Cost of starting at `vertex` of layer 0 (finite), or `None` to exclude it. Default: `Some(0.0)`.
    fn start_cost(&self, vertex: usize) -> Option<f64> {
        let _ = vertex;
        Some(0.0)
    }
    /// Exact cost of the edge `(layer-1, from) -> (layer, to)`, known without the check (eq. 11
    /// weighted joint distance plus `posture_weight · M`), or `None` when the edge does not exist at
    /// all (a cheap structural filter: it is then never checked). Must be finite and `>= 0` (the
    /// searches panic otherwise): the lazy search stops scanning predecessors whose label already
    /// exceeds the best sum. Called up to `Σ n_{k-1}·n_k` times and again on repairs: keep it cheap.
    fn cost(&self, layer: usize, from: usize, to: usize) -> Option<f64>;
    /// The costs of every edge into `(layer, to)` at once: `out[from]` = [`LadderGraph::cost`]`(layer,
    /// from, to)`, or `f64::INFINITY` where that is `None`; `out.len() == vertices(layer - 1)`. The lazy
    /// search asks whole rows (the exhaustive reference asks `cost` edge by edge, so the tests that
    /// compare the two also compare this with `cost`): override it with a loop the compiler can
    /// vectorise, giving the same values bit for bit. Default: `cost` for each `from`.
    fn costs_into(&self, layer: usize, to: usize, out: &mut [f64]) {
        for (from, o) in out.iter_mut().enumerate() {
            *o = self.cost(layer, from, to).unwrap_or(f64::INFINITY);
        }
    }
    /// The vertices of `layer` whose edges from any one vertex are decided by the same check as the edge
    /// into `to` (`to` included): e.g. the IK solutions of one orientation, of which a tracked motion
    /// reaches at most one. After checking `from -> to` the lazy search also checks `from -> s` for
    /// every such `s`, and repairs its labels once for all of them. Only worth it when those checks are
    /// cheap after the first (cached). Default: `to..to + 1`.
    fn siblings(&self, layer: usize, to: usize) -> std::ops::Range<usize> {
        let _ = layer;
        to..to + 1
    }
    /// The expensive validity check of that edge (the motion check of §5.4). Called at most once per
    /// edge by either search, possibly from several threads at once.
    fn check(&self, layer: usize, from: usize, to: usize) -> Result<Self::Edge, Self::Reject>;
    /// Whether the caller wants the search stopped (a cancelled plan), polled once per round and
    /// per repaired layer of the lazy search, which then ends as [`LadderFailure::CheckBudget`].
    /// Default: never.
    fn stop(&self) -> bool {
        false
    }
}

/// Options of [`lazy_shortest_path`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LazyOptions {
    /// How many unchecked edges of the current candidate path are checked per round (in parallel),
    /// taken from layer 1 onwards; `0` counts as 1. A larger batch uses more threads but may check
    /// edges a smaller one would not have needed. The edges checked depend on this value, never on
    /// the thread count. Default 4.
    pub batch: usize,
    /// When set, the search gives up as soon as every path still possible costs more than this (e.g. the
    /// greedy solution's cost) and returns [`LadderFailure::OverBound`]. A path costing exactly the
    /// bound is still found. Default `None`.
    pub upper_bound: Option<f64>,
    /// When set, the search stops before a round once it has made this many checks and returns
    /// [`LadderFailure::CheckBudget`] (a cap on the cost of proving that no path exists, which needs
    /// every edge out of every reachable vertex of the deepest layer). Counted in checks of candidate
    /// paths' edges (the [`LadderGraph::siblings`] checked with them are not counted), not time, so
    /// where it stops depends on `batch` but never on the thread count. Default `None`.
    pub max_checks: Option<usize>,
    /// When set, the search stops before a round once it has evaluated more than this many edge costs
    /// ([`LadderStats::costs`]) and returns [`LadderFailure::CheckBudget`]: a cap on the search's own
    /// work (label repairs after failed checks), where `max_checks` caps the checks'. Deterministic
    /// like `max_checks`. Default `None`.
    pub max_costs: Option<u64>,
}

impl Default for LazyOptions {
    fn default() -> Self {
        LazyOptions { batch: 4, upper_bound: None, max_checks: None, max_costs: None }
    }
}

/// Work done by a search.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LadderStats {
    /// Vertices of all layers.
    pub vertices: usize,
    /// Calls to [`LadderGraph::check`].
    pub edges_checked: usize,
    /// Checks that succeeded.
    pub edges_valid: usize,
    /// Rounds of checks (lazy search; the exhaustive one reports one round per layer it checks).
    pub rounds: usize,
    /// Edge costs evaluated ([`LadderGraph::cost`] / [`LadderGraph::costs_into`] entries): the
    /// search's own work, which label repairs dominate when many candidate paths fail.
    pub costs: u64,
}

/// The least-cost valid path (the canonical one of the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct LadderPath<E> {
    /// The vertex chosen in each layer, `L` entries.
    pub vertices: Vec<usize>,
    /// `start_cost` plus the edge costs, summed from layer 0 in layer order.
    pub cost: f64,
    /// The check results of the path's edges: `edges[k - 1]` enters layer `k` (`L - 1` entries).
    pub edges: Vec<E>,
}

/// Why no path was returned.
#[derive(Clone, Debug, PartialEq)]
pub enum LadderFailure<R> {
    /// `layer` is the first layer without vertices (for layer 0: without a vertex that has a start
    /// cost; a graph without layers reports layer 0). Found before any check.
    EmptyLayer {
        /// The first empty layer.
        layer: usize,
    },
    /// No valid path reaches the last layer. `deepest` is the deepest layer some valid path reaches
    /// (so the planner blocks node `deepest + 1`, SPEC §5.3/§8.1); `rejections` counts, per reason,
    /// the failed checks of edges from layer `deepest` into layer `deepest + 1`. The lazy search has
    /// checked at least every existing edge leaving a vertex of layer `deepest` that a valid path
    /// reaches; the exhaustive one counts all edges of that layer pair, so only `deepest` is
    /// guaranteed to agree.
    Stuck {
        /// Deepest layer reached by a valid path.
        deepest: usize,
        /// Failed checks into layer `deepest + 1`, by reason.
        rejections: BTreeMap<R, usize>,
    },
    /// Only with [`LazyOptions::upper_bound`]: every valid path costs at least `lower_bound`, which
    /// is more than the bound (the least cost of the optimistic graph when the search stopped). It does
    /// not say whether a valid path exists. When no optimistic path is left at all the search reports
    /// [`LadderFailure::Stuck`] instead.
    OverBound {
        /// A proven lower bound on the cost of any valid path, greater than the upper bound.
        lower_bound: f64,
    },
    /// Only with [`LazyOptions::max_checks`] or [`LazyOptions::max_costs`]: the budget ran out before a valid path reached the last
    /// layer or none was proven to exist. `deepest` is the deepest layer reached by a path of edges
    /// checked valid so far (a lower bound on [`LadderFailure::Stuck`]'s); `rejections` counts the
    /// failed checks into layer `deepest + 1`, by reason.
    CheckBudget {
        /// Deepest layer reached by a checked-valid path.
        deepest: usize,
        /// Failed checks into layer `deepest + 1`, by reason.
        rejections: BTreeMap<R, usize>,
    },
}

/// Result and statistics of a search.
#[derive(Clone, Debug, PartialEq)]
pub struct LadderOutcome<E, R> {
    /// The canonical least-cost path, or why there is none.
    pub result: Result<LadderPath<E>, LadderFailure<R>>,
    /// Work done.
    pub stats: LadderStats,
}

/// An edge by (layer entered, from, to).
type Key = (u32, u32, u32);
/// `pred` of a vertex without one.
const NONE: u32 = u32::MAX;

fn key(layer: usize, from: usize, to: usize) -> Key {
    (layer as u32, from as u32, to as u32)
}

/// Layer sizes, and the first empty layer if any (layer 0 also when no vertex has a start cost).
fn layer_sizes<G: LadderGraph + ?Sized>(g: &G) -> (Vec<usize>, Option<usize>) {
    let sizes: Vec<usize> = (0..g.layers()).map(|k| g.vertices(k)).collect();
    assert!(sizes.iter().all(|&n| n < NONE as usize), "ladder: a layer has more than u32::MAX - 1 vertices");
    assert!(sizes.len() <= u32::MAX as usize, "ladder: too many layers");
    let empty = if sizes.is_empty() || (0..sizes[0]).all(|v| g.start_cost(v).is_none()) {
        Some(0)
    } else {
        sizes.iter().position(|&n| n == 0)
    };
    (sizes, empty)
}

fn start_labels<G: LadderGraph + ?Sized>(g: &G, n: usize) -> Vec<f64> {
    (0..n)
        .map(|v| match g.start_cost(v) {
            Some(c) => {
                assert!(c.is_finite(), "ladder: start cost of vertex {v} is not finite");
                c
            }
            None => f64::INFINITY,
        })
        .collect()
}

/// The cost of an edge, checked against the contract of [`LadderGraph::cost`].
#[inline]
fn edge_cost<G: LadderGraph + ?Sized>(g: &G, layer: usize, from: usize, to: usize) -> Option<f64> {
    let c = g.cost(layer, from, to)?;
    assert!((0.0..f64::INFINITY).contains(&c), "ladder: cost {c} of edge {layer}:{from}->{to} is not finite and >= 0");
    Some(c)
}

/// The canonical label of `(layer, to)`: the least `(prev[from] + cost, from)`, lexicographically,
/// over the reachable `from` of layer `layer - 1`, ignoring edges for which `excluded(from)` holds
/// (asked only of edges that would improve the label). One row of costs ([`LadderGraph::costs_into`],
/// into `row`), then one scan by ascending `from`: a strict `<` keeps the lowest `from` of a tie.
/// Unreachable `from` (`+∞`) and missing edges (`+∞`) never improve a label.
#[inline]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // `!(c >= 0.0)` is true for NaN too, on purpose
fn relax<G: LadderGraph + ?Sized>(
    g: &G,
    layer: usize,
    to: usize,
    prev: &[f64],
    row: &mut Vec<f64>,
    excluded: impl Fn(usize) -> bool,
) -> (f64, u32) {
    row.clear();
    row.resize(prev.len(), f64::INFINITY);
    g.costs_into(layer, to, row);
    // The least sum and its lowest index first, in lanes the compiler can vectorise: the answer unless
    // that edge is excluded (rare: only checked-invalid edges are).
    let (least, first, bad) = least_sum(prev, row);
    if bad {
        let (from, c) = row.iter().enumerate().find(|(_, c)| !(**c >= 0.0)).expect("a bad cost");
        panic!("ladder: cost {c} of edge {layer}:{from}->{to} is not finite and >= 0");
    }
    if least == f64::INFINITY {
        return (f64::INFINITY, NONE);
    }
    if !excluded(first) {
        return (least, first as u32);
    }
    let mut best = f64::INFINITY;
    let mut pred = NONE;
    for (from, (&du, &c)) in prev.iter().zip(row.iter()).enumerate() {
        let cand = du + c;
        if cand < best && !excluded(from) {
            best = cand;
            pred = from as u32;
        }
    }
    (best, pred)
}

/// The least `prev[u] + row[u]`, the lowest `u` attaining it, and whether some `row[u]` is negative
/// or NaN. With AVX2 when the CPU has it (the same bits: only additions and comparisons).
fn least_sum(prev: &[f64], row: &[f64]) -> (f64, usize, bool) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { least_sum_avx2(prev, row) };
    }
    least_sum_portable(prev, row)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn least_sum_avx2(prev: &[f64], row: &[f64]) -> (f64, usize, bool) {
    least_sum_portable(prev, row)
}

#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // `!(c >= 0.0)` is true for NaN too, on purpose
fn least_sum_portable(prev: &[f64], row: &[f64]) -> (f64, usize, bool) {
    const LANES: usize = 4;
    let n = prev.len().min(row.len());
    let (prev, row) = (&prev[..n], &row[..n]);
    let mut least = [f64::INFINITY; LANES];
    let mut at = [usize::MAX; LANES];
    let mut bad = [false; LANES];
    let full = n - n % LANES;
    for base in (0..full).step_by(LANES) {
        for i in 0..LANES {
            let (p, r) = (prev[base + i], row[base + i]);
            bad[i] |= !(r >= 0.0);
            let cand = p + r;
            // Strict `<`: a lane keeps its first (lowest) index of a tie.
            if cand < least[i] {
                least[i] = cand;
                at[i] = base + i;
            }
        }
    }
    for u in full..n {
        let i = u - full;
        bad[i] |= !(row[u] >= 0.0);
        let cand = prev[u] + row[u];
        if cand < least[i] {
            least[i] = cand;
            at[i] = u;
        }
    }
    let (mut best, mut first) = (f64::INFINITY, usize::MAX);
    for i in 0..LANES {
        if least[i] < best || (least[i] == best && at[i] < first) {
            best = least[i];
            first = at[i];
        }
    }
    (best, first, bad.iter().any(|&b| b))
}

/// The lowest-index vertex with the least finite label.
fn best_vertex(d: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (v, &x) in d.iter().enumerate() {
        if x.is_finite() && best.is_none_or(|b| x < d[b]) {
            best = Some(v);
        }
    }
    best
}

/// Labels of every vertex: `d[k][v]` and `pred[k][v]` as in the module doc.
struct Labels {
    d: Vec<Vec<f64>>,
    pred: Vec<Vec<u32>>,
}

impl Labels {
    /// Labels of the graph without the `invalid` edges, computed layer by layer.
    fn compute<G: LadderGraph + ?Sized>(g: &G, sizes: &[usize], invalid: &HashSet<Key>) -> Labels {
        let mut d = vec![start_labels(g, sizes[0])];
        let mut pred = vec![vec![NONE; sizes[0]]];
        for k in 1..sizes.len() {
            let prev = &d[k - 1];
            let (dk, pk): (Vec<f64>, Vec<u32>) = (0..sizes[k])
                .into_par_iter()
                .with_min_len(8)
                .map_init(Vec::new, |row, v| relax(g, k, v, prev, row, |u| invalid.contains(&key(k, u, v))))
                .unzip();
            d.push(dk);
            pred.push(pk);
        }
        Labels { d, pred }
    }

    /// Restores the labels after the edges `removed` joined `invalid`: recomputes the vertices whose
    /// `pred` edge was removed, then, layer by layer, the children (by `pred`) of every vertex whose
    /// `d` changed. Other labels cannot change: removing edges only raises labels, and a vertex whose
    /// `pred` keeps its label keeps its minimum and its lowest attaining index.
    /// Returns the edge costs it evaluated (rows × their length).
    fn repair<G: LadderGraph + ?Sized>(&mut self, g: &G, invalid: &HashSet<Key>, removed: &[Key]) -> u64 {
        let layers = self.d.len();
        let mut work = 0u64;
        let mut dirty: Vec<Vec<usize>> = vec![Vec::new(); layers];
        for &(k, u, v) in removed {
            let (k, v) = (k as usize, v as usize);
            if self.pred[k][v] == u {
                dirty[k].push(v);
            }
        }
        let mut changed_prev: Option<Vec<bool>> = None;
        for (k, mut list) in dirty.into_iter().enumerate().skip(1) {
            if g.stop() {
                return work;
            }
            if let Some(changed) = changed_prev.take() {
                let pk = &self.pred[k];
                list.extend((0..pk.len()).filter(|&w| pk[w] != NONE && changed[pk[w] as usize]));
            }
            if list.is_empty() {
                continue;
            }
            list.sort_unstable();
            list.dedup();
            let prev = &self.d[k - 1];
            work += (list.len() * prev.len()) as u64;
            let new: Vec<(f64, u32)> = list
                .par_iter()
                .with_min_len(8)
                .map_init(Vec::new, |row, &v| relax(g, k, v, prev, row, |u| invalid.contains(&key(k, u, v))))
                .collect();
            let mut changed = vec![false; self.d[k].len()];
            let mut any = false;
            for (&v, &(d, p)) in list.iter().zip(&new) {
                if d.to_bits() != self.d[k][v].to_bits() {
                    changed[v] = true;
                    any = true;
                }
                self.d[k][v] = d;
                self.pred[k][v] = p;
            }
            if any {
                changed_prev = Some(changed);
            }
        }
        work
    }

    /// The canonical path from layer 0 to `end` of layer `layer`.
    fn trace(&self, layer: usize, end: usize) -> Vec<usize> {
        let mut path = vec![end; layer + 1];
        for k in (1..=layer).rev() {
            path[k - 1] = self.pred[k][path[k]] as usize;
        }
        path
    }
}

/// The canonical least-cost valid path (module doc), checking only edges of candidate paths.
///
/// LazySP: repeatedly take the canonical least-cost path of the optimistic graph (unchecked edges
/// assumed valid), check its first `options.batch` unchecked edges in parallel, drop the invalid
/// ones; stop when the path has no unchecked edge. Every checked path costs at most the result's
/// cost (or, with a bound, at most the bound), so an edge through which even the all-valid graph
/// has no path that cheap is never checked; with every edge valid, exactly `L - 1` edges are
/// checked. The result equals [`exhaustive_shortest_path`]'s (cost bit for bit, vertices, and
/// `deepest` on failure); statistics and `rejections` depend on `options.batch` but not on the number
/// of threads.
///
/// When no valid path reaches the last layer, the search goes on towards the deepest layer still
/// reachable in the optimistic graph, until a valid path reaches it: that is
/// [`LadderFailure::Stuck`]'s `deepest`.
pub fn lazy_shortest_path<G: LadderGraph + ?Sized>(g: &G, options: &LazyOptions) -> LadderOutcome<G::Edge, G::Reject> {
    let (sizes, empty) = layer_sizes(g);
    let mut stats = LadderStats { vertices: sizes.iter().sum(), ..LadderStats::default() };
    if let Some(layer) = empty {
        return LadderOutcome { result: Err(LadderFailure::EmptyLayer { layer }), stats };
    }
    let last = sizes.len() - 1;
    let mut invalid: HashSet<Key> = HashSet::new();
    let mut valid: HashMap<Key, G::Edge> = HashMap::new();
    let mut failures: Vec<(usize, G::Reject)> = Vec::new();
    let mut labels = Labels::compute(g, &sizes, &invalid);
    stats.costs = all_pairs(&sizes);
    let mut target = last;
    // Checks of candidate paths' own edges (siblings not counted), for `max_checks`.
    let mut path_checks = 0;
    loop {
        // A stopped search ends here, before its labels are read (a repair it cut short left them stale).
        if g.stop() {
            let deepest = deepest_valid(g, &sizes, &valid);
            let rejections = count_rejections(&failures, deepest + 1);
            return LadderOutcome { result: Err(LadderFailure::CheckBudget { deepest, rejections }), stats };
        }
        let Some(end) = best_vertex(&labels.d[target]) else {
            // No optimistic path reaches `target` any more (labels only rise): aim lower.
            target = (0..target)
                .rev()
                .find(|&k| labels.d[k].iter().any(|x| x.is_finite()))
                .expect("layer 0 has a vertex with a start cost");
            continue;
        };
        let cost = labels.d[target][end];
        if target == last {
            if let Some(bound) = options.upper_bound {
                if cost > bound {
                    return LadderOutcome { result: Err(LadderFailure::OverBound { lower_bound: cost }), stats };
                }
            }
        }
        let path = labels.trace(target, end);
        let batch: Vec<Key> = (1..=target)
            .map(|k| key(k, path[k - 1], path[k]))
            .filter(|e| !valid.contains_key(e))
            .take(options.batch.max(1))
            .collect();
        if batch.is_empty() {
            let result = if target == last {
                let edges = (1..=last).map(|k| valid.remove(&key(k, path[k - 1], path[k])).unwrap()).collect();
                Ok(LadderPath { vertices: path, cost, edges })
            } else {
                Err(LadderFailure::Stuck { deepest: target, rejections: count_rejections(&failures, target + 1) })
            };
            return LadderOutcome { result, stats };
        }
        if options.max_checks.is_some_and(|max| path_checks >= max)
            || options.max_costs.is_some_and(|max| stats.costs > max)
        {
            let deepest = deepest_valid(g, &sizes, &valid);
            let rejections = count_rejections(&failures, deepest + 1);
            return LadderOutcome { result: Err(LadderFailure::CheckBudget { deepest, rejections }), stats };
        }
        stats.rounds += 1;
        path_checks += batch.len();
        let checked: Vec<_> = batch.par_iter().map(|&(k, u, v)| g.check(k as usize, u as usize, v as usize)).collect();
        // The siblings after the batch, so that they find the batch's checks done (cached).
        let mut siblings: Vec<Key> = Vec::new();
        for &(k, u, v) in &batch {
            for s in g.siblings(k as usize, v as usize) {
                let e = key(k as usize, u as usize, s);
                if s != v as usize
                    && g.cost(k as usize, u as usize, s).is_some()
                    && !valid.contains_key(&e)
                    && !invalid.contains(&e)
                    && !batch.contains(&e)
                    && !siblings.contains(&e)
                {
                    siblings.push(e);
                }
            }
        }
        let sibling_checks: Vec<_> =
            siblings.par_iter().map(|&(k, u, v)| g.check(k as usize, u as usize, v as usize)).collect();
        let mut removed = Vec::new();
        for (e, r) in batch.into_iter().zip(checked).chain(siblings.into_iter().zip(sibling_checks)) {
            stats.edges_checked += 1;
            match r {
                Ok(edge) => {
                    stats.edges_valid += 1;
                    valid.insert(e, edge);
                }
                Err(why) => {
                    invalid.insert(e);
                    failures.push((e.0 as usize, why));
                    removed.push(e);
                }
            }
        }
        if !removed.is_empty() {
            stats.costs += labels.repair(g, &invalid, &removed);
        }
    }
}

/// `Σ n_{k-1}·n_k`: the edge costs of one full labelling.
fn all_pairs(sizes: &[usize]) -> u64 {
    sizes.windows(2).map(|w| (w[0] * w[1]) as u64).sum()
}

/// The deepest layer a path of checked-valid edges reaches from a layer-0 vertex with a start cost.
fn deepest_valid<G: LadderGraph + ?Sized, E>(g: &G, sizes: &[usize], valid: &HashMap<Key, E>) -> usize {
    let mut by_layer: Vec<Vec<(u32, u32)>> = vec![Vec::new(); sizes.len()];
    for &(k, u, v) in valid.keys() {
        by_layer[k as usize].push((u, v));
    }
    let mut reach: Vec<bool> = (0..sizes[0]).map(|v| g.start_cost(v).is_some()).collect();
    for (k, edges) in by_layer.iter().enumerate().skip(1) {
        let mut next = vec![false; sizes[k]];
        for &(u, v) in edges {
            if reach[u as usize] {
                next[v as usize] = true;
            }
        }
        if !next.iter().any(|&r| r) {
            return k - 1;
        }
        reach = next;
    }
    sizes.len() - 1
}

fn count_rejections<R: Clone + Ord>(failures: &[(usize, R)], layer: usize) -> BTreeMap<R, usize> {
    let mut counts = BTreeMap::new();
    for (_, why) in failures.iter().filter(|(k, _)| *k == layer) {
        *counts.entry(why.clone()).or_insert(0) += 1;
    }
    counts
}

/// What the exhaustive search learns about one vertex: its label and the edges into it.
struct Into<E, R> {
    d: f64,
    pred: u32,
    edge: Option<E>,
    checked: usize,
    valid: usize,
    rejections: BTreeMap<R, usize>,
}

/// The reference, for tests and verification: checks **every** existing edge (also those leaving
/// unreachable vertices), then the dynamic programme over layers of the module doc. Same result as
/// [`lazy_shortest_path`] without a bound; `rejections` counts every failed edge of the layer pair.
/// Parallel over the vertices of a layer; deterministic.
pub fn exhaustive_shortest_path<G: LadderGraph + ?Sized>(g: &G) -> LadderOutcome<G::Edge, G::Reject> {
    let (sizes, empty) = layer_sizes(g);
    let mut stats = LadderStats { vertices: sizes.iter().sum(), ..LadderStats::default() };
    if let Some(layer) = empty {
        return LadderOutcome { result: Err(LadderFailure::EmptyLayer { layer }), stats };
    }
    stats.costs = all_pairs(&sizes);
    let mut d = vec![start_labels(g, sizes[0])];
    let mut pred = vec![vec![NONE; sizes[0]]];
    let mut edges: Vec<Vec<Option<G::Edge>>> = vec![Vec::new()];
    let mut rejections = vec![BTreeMap::new()];
    for k in 1..sizes.len() {
        let prev = &d[k - 1];
        let into: Vec<Into<G::Edge, G::Reject>> =
            (0..sizes[k]).into_par_iter().map(|v| exhaustive_into(g, k, v, prev)).collect();
        stats.rounds += 1;
        let mut counts = BTreeMap::new();
        let (mut dk, mut pk, mut ek) = (Vec::new(), Vec::new(), Vec::new());
        for i in into {
            stats.edges_checked += i.checked;
            stats.edges_valid += i.valid;
            for (why, n) in i.rejections {
                *counts.entry(why).or_insert(0) += n;
            }
            dk.push(i.d);
            pk.push(i.pred);
            ek.push(i.edge);
        }
        d.push(dk);
        pred.push(pk);
        edges.push(ek);
        rejections.push(counts);
    }
    let last = sizes.len() - 1;
    let target = (0..=last).rev().find(|&k| d[k].iter().any(|x| x.is_finite())).expect("layer 0 has a start");
    let end = best_vertex(&d[target]).expect("target layer is reachable");
    let mut path = vec![end; target + 1];
    for k in (1..=target).rev() {
        path[k - 1] = pred[k][path[k]] as usize;
    }
    let result = if target == last {
        let path_edges = (1..=last).map(|k| edges[k][path[k]].take().expect("pred edge was valid")).collect();
        Ok(LadderPath { cost: d[last][end], vertices: path, edges: path_edges })
    } else {
        Err(LadderFailure::Stuck { deepest: target, rejections: std::mem::take(&mut rejections[target + 1]) })
    };
    LadderOutcome { result, stats }
}

fn exhaustive_into<G: LadderGraph + ?Sized>(g: &G, layer: usize, to: usize, prev: &[f64]) -> Into<G::Edge, G::Reject> {
    let mut i = Into { d: f64::INFINITY, pred: NONE, edge: None, checked: 0, valid: 0, rejections: BTreeMap::new() };
    for (from, &du) in prev.iter().enumerate() {
        let Some(c) = edge_cost(g, layer, from, to) else { continue };
        i.checked += 1;
        match g.check(layer, from, to) {
            Ok(edge) => {
                i.valid += 1;
                // Same sum as `relax`; the scan by ascending `from` with `<` keeps the lowest `from`.
                if du != f64::INFINITY && du + c < i.d {
                    i.d = du + c;
                    i.pred = from as u32;
                    i.edge = Some(edge);
                }
            }
            Err(why) => *i.rejections.entry(why).or_insert(0) += 1,
        }
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Dense graph from explicit tables: `cost[k][from][to]`, `ok[k][from][to]`.
    struct Table {
        sizes: Vec<usize>,
        cost: Vec<Vec<Vec<Option<f64>>>>,
        ok: Vec<Vec<Vec<bool>>>,
        checks: AtomicUsize,
    }

    impl LadderGraph for Table {
        type Edge = (usize, usize, usize);
        type Reject = u8;
        fn layers(&self) -> usize {
            self.sizes.len()
        }
        fn vertices(&self, layer: usize) -> usize {
            self.sizes[layer]
        }
        fn cost(&self, layer: usize, from: usize, to: usize) -> Option<f64> {
            self.cost[layer][from][to]
        }
        fn check(&self, layer: usize, from: usize, to: usize) -> Result<Self::Edge, u8> {
            self.checks.fetch_add(1, Ordering::Relaxed);
            if self.ok[layer][from][to] {
                Ok((layer, from, to))
            } else {
                Err((from % 2) as u8)
            }
        }
    }

    fn table(sizes: &[usize], f: impl Fn(usize, usize, usize) -> (Option<f64>, bool)) -> Table {
        let mut cost = vec![Vec::new()];
        let mut ok = vec![Vec::new()];
        for k in 1..sizes.len() {
            let c = (0..sizes[k - 1]).map(|u| (0..sizes[k]).map(|v| f(k, u, v).0).collect()).collect();
            let o = (0..sizes[k - 1]).map(|u| (0..sizes[k]).map(|v| f(k, u, v).1).collect()).collect();
            cost.push(c);
            ok.push(o);
        }
        Table { sizes: sizes.to_vec(), cost, ok, checks: AtomicUsize::new(0) }
    }

    #[test]
    fn ties_take_the_lowest_indices() {
        // Every edge costs 1 and is valid: all paths tie; the canonical one is all zeros.
        let g = table(&[3, 3, 3], |_, _, _| (Some(1.0), true));
        let out = lazy_shortest_path(&g, &LazyOptions::default());
        let p = out.result.unwrap();
        assert_eq!(p.vertices, vec![0, 0, 0]);
        assert_eq!(p.cost, 2.0);
        assert_eq!(p.edges, vec![(1, 0, 0), (2, 0, 0)]);
        assert_eq!(out.stats.edges_checked, 2);
    }

    #[test]
    fn pred_is_the_lowest_index_even_when_a_higher_one_ends_lower() {
        // Into layer 2 vertex 0: from 0 costs 1 + 1, from 1 costs 0 + 2; equal; the lowest `from` wins.
        let g = table(&[1, 2, 1], |k, u, v| (Some(if k == 1 { v as f64 } else { 2.0 - u as f64 }), true));
        let p = lazy_shortest_path(&g, &LazyOptions::default()).result.unwrap();
        assert_eq!(p.vertices, vec![0, 0, 0]);
        let e = exhaustive_shortest_path(&g).result.unwrap();
        assert_eq!(e.vertices, p.vertices);
    }

    #[test]
    fn empty_layer_fails_without_checks() {
        let g = table(&[2, 3, 0, 2], |_, _, _| (Some(1.0), true));
        for out in [lazy_shortest_path(&g, &LazyOptions::default()), exhaustive_shortest_path(&g)] {
            assert_eq!(out.result, Err(LadderFailure::EmptyLayer { layer: 2 }));
            assert_eq!(out.stats.edges_checked, 0);
        }
        assert_eq!(g.checks.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn single_layer_is_the_cheapest_start() {
        struct Starts;
        impl LadderGraph for Starts {
            type Edge = ();
            type Reject = ();
            fn layers(&self) -> usize {
                1
            }
            fn vertices(&self, _: usize) -> usize {
                4
            }
            fn start_cost(&self, v: usize) -> Option<f64> {
                [Some(3.0), None, Some(2.0), Some(2.0)][v]
            }
            fn cost(&self, _: usize, _: usize, _: usize) -> Option<f64> {
                unreachable!()
            }
            fn check(&self, _: usize, _: usize, _: usize) -> Result<(), ()> {
                unreachable!()
            }
        }
        let p = lazy_shortest_path(&Starts, &LazyOptions::default()).result.unwrap();
        assert_eq!((p.vertices, p.cost, p.edges.len()), (vec![2], 2.0, 0));
    }

    #[test]
    fn repair_matches_a_full_recomputation() {
        // Pseudo-random dense graph; invalidate edges of the current tree one by one.
        let h = |k: usize, u: usize, v: usize| (k * 7919 + u * 104_729 + v * 1_299_709) % 97;
        let g = table(&[3, 6, 6, 6, 4], |k, u, v| (Some((h(k, u, v) % 5) as f64 * 0.1), true));
        let mut invalid = HashSet::new();
        let mut labels = Labels::compute(&g, &g.sizes, &invalid);
        for step in 0..40 {
            let k = 1 + step % 4;
            let v = step % g.sizes[k];
            let u = labels.pred[k][v];
            if u == NONE {
                continue;
            }
            let e = (k as u32, u, v as u32);
            invalid.insert(e);
            labels.repair(&g, &invalid, &[e]);
            let full = Labels::compute(&g, &g.sizes, &invalid);
            for k in 0..g.sizes.len() {
                let bits = |d: &[f64]| d.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&labels.d[k]), bits(&full.d[k]), "step {step} layer {k}");
                assert_eq!(labels.pred[k], full.pred[k], "step {step} layer {k}");
            }
        }
    }

    #[test]
    fn stuck_reports_the_deepest_reachable_layer() {
        // Layer 3 can be entered only from layer-2 vertex 1, which no valid edge reaches.
        let g = table(&[1, 2, 2, 2], |k, u, v| {
            let ok = match k {
                2 => v == 0,
                3 => u == 1,
                _ => true,
            };
            (Some(1.0), ok)
        });
        let lazy =
            lazy_shortest_path(&g, &LazyOptions { batch: 1, upper_bound: None, max_checks: None, max_costs: None });
        let full = exhaustive_shortest_path(&g);
        let Err(LadderFailure::Stuck { deepest, rejections }) = lazy.result else { panic!() };
        assert_eq!(deepest, 2);
        // Both edges leaving layer-2 vertex 0 (the only one reached) failed, reason `0 % 2`.
        assert_eq!(rejections, BTreeMap::from([(0u8, 2)]));
        assert!(matches!(full.result, Err(LadderFailure::Stuck { deepest: 2, .. })));
    }

    #[test]
    fn bound_stops_before_checking_dearer_paths() {
        let g = table(&[1, 2, 1], |k, u, v| (Some(if k == 1 { 1.0 + v as f64 } else { 1.0 + u as f64 }), k == 1));
        // Cheapest path 0-0-0 costs 2 but its second edge is invalid; the next costs 4 and fails likewise.
        let out = lazy_shortest_path(
            &g,
            &LazyOptions { batch: 1, upper_bound: Some(3.0), max_checks: None, max_costs: None },
        );
        assert_eq!(out.result, Err(LadderFailure::OverBound { lower_bound: 4.0 }));
        assert_eq!(out.stats.edges_checked, 2);
        let at = lazy_shortest_path(
            &g,
            &LazyOptions { batch: 1, upper_bound: Some(4.0), max_checks: None, max_costs: None },
        );
        assert!(matches!(at.result, Err(LadderFailure::Stuck { deepest: 1, .. })));
    }
}
