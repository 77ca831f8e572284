//! Phase 2, global (SPEC §8.1): every node of a Phase-1 path placed at once, as the least-cost path
//! through a layered ("ladder") graph, found exactly by the lazy search of [`crate::ladder`].
//!
//! - **Layers**: layer k is node k of the path in planning order (the fixed end first). Layer 0 holds
//!   the fixed end's orientation (the reference) with its valid configurations, in the order the
//!   direction tries them; layer k ≥ 1 holds every statically valid (orientation, Θ) of node k:
//!   the orientations of the posture grid reachable from the reference ([`candidates`], aliases
//!   removed, in the direction's candidate order), and for each every IK solution inside the limits
//!   (2π-equivalents included, [`Robot::ik`](crate::robot::Robot::ik) order) that passes
//!   [`check_configuration`]. Vertex index = position in that (orientation, IK) order.
//! - **Cost** of the edge u → v: eq. 11 `Σ ω_i |θ_i(v) - θ_i(u)|` plus `posture_weight_deg · M(u, v)`
//!   (in radians), M the posture-increment count of §5.3 between the two orientations: the least
//!   `|ix| + |iy| + |iz|` of an increment taking u's orientation to v's rotation, i.e. the M of the
//!   candidate greedy Phase 2 would list for it.
//! - **Validity** (checked lazily, only for edges of candidate least-cost paths): Cartesian
//!   interpolation tracks the branch from Θ(u) towards v's pose ([`cartesian_motion_from_valid`]);
//!   the edge is valid when that motion is valid *and* ends at Θ(v) (within [`SAME_CONFIG`]), so of
//!   the vertices sharing v's orientation at most one (up to duplicates) is reached. The motion is
//!   cached per (u, orientation of v), keyed by lattice states, orientations and Θ(u) — never by
//!   layer — so siblings, other first configurations and later alternations (whose paths share
//!   nodes) reuse it. Joint interpolation checks [`joint_motion`] from Θ(u) to Θ(v), cached per edge.
//! - **Ties** (the ladder's rule, independent of thread count): costs are compared exactly; among
//!   equal-cost paths the canonical one takes, layer by layer from the end, the lowest predecessor
//!   index, and ends at the lowest-index vertex of the last layer — so the earlier orientation in
//!   candidate order, then the earlier IK solution, and in layer 0 the earlier first configuration.
//! - **Failure**: a node with no statically valid vertex fails at once (no motion check); otherwise,
//!   when no valid path reaches the last layer, the node after the deepest layer reached fails, with
//!   the motion rejections into it as reasons. The caller blocks it by the §5.3 rules and reruns
//!   Phase 1; the caches above survive.
//! - **Budget**: a search that has made [`MAX_CHECKS`] checks or [`MAX_LABELLINGS`] labellings' worth
//!   of label repairs without an answer stops; that Phase-1
//!   path is then placed by greedy Phase 2 (its plan, or its failure depth for the alternation), and
//!   `metrics.phase2.greedy_fallbacks` counts it. Within the budget the result is exact.
//! - **No greedy bound**: [`LazyOptions::upper_bound`] is left unset. When greedy plans, its path is a
//!   path of this graph, so the optimum costs at most as much and the bound never stops the search
//!   before it has found the optimum; when greedy fails there is no bound. Running greedy first would
//!   only add its time.

use super::phase2::{pose_at, Phase2Fail, Phase2Ok, Placed};
use super::validity::{add_reasons, Reasons};
use super::Context;
use crate::config::Interpolation;
use crate::ladder::{lazy_shortest_path, LadderFailure, LadderGraph, LazyOptions};
use crate::motion::{cartesian_motion_from_valid, check_configuration, joint_motion, Rejection};
use crate::pose::{rpy_to_rotation, wrap_angle};
use crate::posture::{candidates, Candidate, Increment};
use nalgebra::{Isometry3, UnitQuaternion};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Largest joint difference (radians) at which a tracked motion's end counts as a vertex's Θ: the
/// tracker unwraps `prev + wrap(q - prev)` while IK lists `q + 2πk`, equal up to rounding (~1e-15).
pub(crate) const SAME_CONFIG: f64 = 1e-9;

/// Edge checks per lazy round ([`LazyOptions::batch`]). Fixed: it changes which edges are checked
/// (statistics), never the result, and never depends on the thread count.
pub(crate) const BATCH: usize = 4;

/// Edge checks one search may make ([`LazyOptions::max_checks`]) before Phase 2 gives up on the
/// exact answer for that Phase-1 path and runs greedy (Algorithm 1) on it instead. Finding a path
/// takes few checks (6 on exp1, about 1,100 on fp, whose first paths are blocked); proving that
/// none exists needs every motion out of every reachable vertex of the deepest layer (hundreds of
/// thousands on exp3), which is what this caps. Counted in checks, so deterministic.
pub(crate) const MAX_CHECKS: usize = 5_000;

/// The search's own work one search may do ([`LazyOptions::max_costs`]), in full labellings of its
/// graph (`Σ n_{k-1}·n_k` edge costs each), before Phase 2 falls back to greedy as for
/// [`MAX_CHECKS`]. The label repairs after failed checks are what a search that cannot succeed
/// spends its time on (exp3: about 25 labellings per failing search, 1–2 s each); the searches that
/// succeed on the bundled scenes need at most 9 (exp2: 8.3, exp3's last path 3.4, fp 3.6).
pub(crate) const MAX_LABELLINGS: u64 = 12;

/// Phase-1 paths of one plan on which greedy Phase 2 failed that still get a search (the first
/// ones); on later ones greedy's failure depth drives the alternation at once, as in the paper. Such
/// a path is usually infeasible, and proving it costs the whole budget; the search rescues the paths
/// where greedy's early commitment was the only obstacle (exp2: placed with 0 alternations, greedy
/// needs 2). A plan that alternates many times (up to `max_alternations`) would otherwise pay a
/// budget per alternation for rescues that hardly ever come after the first. Measured on 60
/// generated scenes in docs/METHOD.md.
pub(crate) const MAX_RESCUES: usize = 1;

/// The largest graph one search takes on, in edges (`Σ n_{k-1}·n_k`, the edge costs of one
/// labelling, about 0.05 s at this size on one core): beyond it the path is placed by greedy and
/// `metrics.phase2.greedy_fallbacks` counts it. The paper's scenes stay well inside (exp3: 3.5·10⁷);
/// a UR5, whose ±360° joints give every IK solution up to 64 2π-equivalents, has layers of ~50,000
/// vertices, so 2.5·10⁹ edges per pair of nodes.
pub(crate) const MAX_GRAPH_PAIRS: u64 = 50_000_000;

/// Vertices a layer is built to before the size limit is tested on what is known: two such
/// layers alone exceed [`MAX_GRAPH_PAIRS`] (8192² = 6.7·10⁷), and the paper's layers stay below
/// (exp3: 16,554 vertices over 7 nodes).
const LAYER_CAP: usize = 8192;

/// Orientations whose vertices are computed (in parallel) between two tests of [`LAYER_CAP`].
const LAYER_CHUNK: usize = 32;

/// [`LazyOptions`] of the planner's searches: the batch and the budgets (`None`: unbounded).
fn budgeted(pairs: u64, budget: Option<(usize, u64)>) -> LazyOptions {
    LazyOptions {
        batch: BATCH,
        upper_bound: None,
        max_checks: budget.map(|b| b.0),
        max_costs: budget.map(|b| b.1.saturating_mul(pairs.max(1))),
    }
}

/// The orientations of the posture grid reachable from the reference, and the M between any two.
pub(crate) struct Orientations {
    /// In the direction's candidate order from the reference; `list[0]` is the reference itself.
    pub list: Vec<Candidate>,
    /// `m[a * len + b]`: posture-increment count M from orientation `a` to orientation `b`.
    m: Vec<u16>,
}

impl Orientations {
    /// The grid of `reference + (ix, iy, iz) · 180°/n`, aliases removed, and its M table.
    pub(crate) fn new(reference: [f64; 3], increments: &[Increment], n: usize) -> Self {
        let list = candidates(reference, increments, n);
        let two_n = 2 * n as i32;
        let step = std::f64::consts::PI / n as f64;
        // Every grid triple (mod 2n per axis) → the orientation with its rotation.
        let cell = |k: [i32; 3]| ((k[0] * two_n + k[1]) * two_n + k[2]) as usize;
        let cells = (two_n * two_n * two_n) as usize;
        let mut class = vec![u16::MAX; cells];
        for i in 0..two_n {
            for j in 0..two_n {
                for k in 0..two_n {
                    let rpy = [0, 1, 2].map(|a| wrap_angle(reference[a] + [i, j, k][a] as f64 * step));
                    let q = UnitQuaternion::from_rotation_matrix(&rpy_to_rotation(rpy));
                    // The same alias test as the candidate list's.
                    let o = list
                        .iter()
                        .position(|c| c.rotation.coords.dot(&q.coords).abs() > 1.0 - 1e-12)
                        .expect("every grid triple is an orientation of the grid");
                    class[cell([i, j, k])] = o as u16;
                }
            }
        }
        let len = list.len();
        let mut m = vec![u16::MAX; len * len];
        // One step count per axis: the increment i ∈ -(n-1)..=n with i ≡ to - from (mod 2n).
        let steps = |from: i32, to: i32| {
            let r = (to - from).rem_euclid(two_n);
            if r <= two_n / 2 {
                r
            } else {
                two_n - r
            }
        };
        for (a, c) in list.iter().enumerate() {
            let ka = c.increment.0.map(|x| x.rem_euclid(two_n));
            for i in 0..two_n {
                for j in 0..two_n {
                    for k in 0..two_n {
                        let mm = (steps(ka[0], i) + steps(ka[1], j) + steps(ka[2], k)) as u16;
                        let b = class[cell([i, j, k])] as usize;
                        let e = &mut m[a * len + b];
                        *e = (*e).min(mm);
                    }
                }
            }
        }
        Orientations { list, m }
    }

    /// The orientation with the rotation of `rpy` (radians), if it is on the grid.
    pub(crate) fn index_of(&self, rpy: [f64; 3]) -> Option<usize> {
        let q = UnitQuaternion::from_rotation_matrix(&rpy_to_rotation(rpy));
        self.list.iter().position(|c| c.rotation.coords.dot(&q.coords).abs() > 1.0 - 1e-12)
    }

    /// M from orientation `a` to orientation `b`.
    #[inline]
    pub(crate) fn m(&self, a: usize, b: usize) -> u16 {
        self.m[a * self.list.len() + b]
    }
}

/// The vertices of one node: (orientation index, Θ), orientation-major.
#[derive(Debug)]
pub(crate) struct NodeLayer {
    orientation: Vec<u16>,
    q: Vec<[f64; 6]>,
    /// `cols[i][v]` = `q[v][i]`: the joints column by column, for the vectorised cost rows.
    cols: [Vec<f64>; 6],
    /// The runs of one orientation, `(orientation, start..end)`, in vertex order (orientation-major).
    groups: Vec<(u16, std::ops::Range<usize>)>,
    /// `group_of[v]`: the index in `groups` of `v`'s run.
    group_of: Vec<u32>,
}

impl NodeLayer {
    /// The layer of these vertices; `orientation` must be orientation-major (runs).
    fn new(orientation: Vec<u16>, q: Vec<[f64; 6]>) -> Self {
        let cols = std::array::from_fn(|i| q.iter().map(|x| x[i]).collect());
        let mut groups: Vec<(u16, std::ops::Range<usize>)> = Vec::new();
        let mut group_of = Vec::with_capacity(q.len());
        for (v, &o) in orientation.iter().enumerate() {
            match groups.last_mut() {
                Some((last, run)) if *last == o => run.end = v + 1,
                _ => groups.push((o, v..v + 1)),
            }
            group_of.push((groups.len() - 1) as u32);
        }
        NodeLayer { orientation, q, cols, groups, group_of }
    }
}

/// Θ's bits, for cache keys.
fn bits(q: &[f64; 6]) -> [u64; 6] {
    q.map(f64::to_bits)
}

/// A motion's cache key: from (state, orientation, Θ) towards (state, orientation[, Θ for joint
/// interpolation]). Layer-independent, so valid across first configurations and alternations.
type MotionKey = (usize, u16, [u64; 6], usize, u16, Option<[u64; 6]>);

/// A motion's result, shared by every edge that asks it.
type MotionResult = Arc<Result<Vec<[f64; 6]>, Rejection>>;

/// What global Phase 2 keeps for the whole plan (across first configurations and alternations).
pub(crate) struct GlobalCache {
    /// Vertices per lattice state (layers ≥ 1).
    layers: Mutex<HashMap<usize, Arc<NodeLayer>>>,
    motions: Mutex<HashMap<MotionKey, MotionResult>>,
    /// Σ over searches of edge checks, for `metrics.phase2.edges_checked`.
    edges_checked: Mutex<usize>,
    /// Searches that ran out of [`MAX_CHECKS`] and fell back to greedy.
    fallbacks: Mutex<usize>,
    /// Searches made on paths greedy could not place ([`MAX_RESCUES`]).
    rescues: Mutex<usize>,
    /// The last search: its vertices and, when it found a path, the path's cost.
    last: Mutex<Option<LastSearch>>,
}

/// The figures of one search, for the plan metrics.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LastSearch {
    /// Vertices of all layers.
    pub vertices: usize,
    /// Least cost (eq. 11 plus the posture term), radians; None when the search failed.
    pub cost: Option<f64>,
}

impl GlobalCache {
    pub(crate) fn new() -> Self {
        GlobalCache {
            layers: Mutex::default(),
            motions: Mutex::default(),
            edges_checked: Mutex::new(0),
            fallbacks: Mutex::new(0),
            rescues: Mutex::new(0),
            last: Mutex::new(None),
        }
    }

    /// Edge checks over every search of the plan.
    pub(crate) fn edges_checked(&self) -> usize {
        *self.edges_checked.lock().expect("counter")
    }

    /// Searches that fell back to greedy.
    pub(crate) fn fallbacks(&self) -> usize {
        *self.fallbacks.lock().expect("counter")
    }

    /// The last search's figures.
    pub(crate) fn last(&self) -> Option<LastSearch> {
        *self.last.lock().expect("last search")
    }

    /// Motions computed so far (distinct keys): deterministic, since the keys asked are.
    pub(crate) fn motions(&self) -> usize {
        self.motions.lock().expect("motion cache").len()
    }
}

/// Why an edge is invalid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum EdgeReject {
    /// The motion itself is invalid (§5.4).
    Motion(Rejection),
    /// The tracked motion is valid but ends on another configuration of v's orientation.
    OtherBranch,
}

/// The graph of one Phase-1 path.
struct PathGraph<'a, 'p> {
    ctx: &'a Context<'p>,
    orientations: &'a Orientations,
    /// Each layer's static-cache key (its lattice state, or an off-lattice end's key, SPEC §8.2).
    states: &'a [usize],
    /// Each layer's position.
    positions: &'a [[f64; 3]],
    /// `poses[k][o]` is computed on demand from the state's point and the orientation.
    layers: Vec<Arc<NodeLayer>>,
    /// `Σ n_{k-1}·n_k`: the edges, i.e. the edge costs of one labelling.
    pairs: u64,
    /// `posture_weight_deg` in radians of eq. 11 per increment.
    weight: f64,
}

impl PathGraph<'_, '_> {
    fn pose(&self, layer: usize, orientation: u16) -> Isometry3<f64> {
        pose_at(self.positions[layer], &self.orientations.list[orientation as usize])
    }

    fn motion(&self, key: MotionKey, compute: impl FnOnce() -> Result<Vec<[f64; 6]>, Rejection>) -> MotionResult {
        let cache = &self.ctx.global.motions;
        if let Some(r) = cache.lock().expect("motion cache").get(&key) {
            return r.clone();
        }
        // Computed outside the lock; a concurrent duplicate computes the same value, the first insert wins.
        let r = Arc::new(compute());
        cache.lock().expect("motion cache").entry(key).or_insert(r).clone()
    }
}

impl LadderGraph for PathGraph<'_, '_> {
    type Edge = MotionResult;
    type Reject = EdgeReject;

    fn layers(&self) -> usize {
        self.layers.len()
    }

    fn vertices(&self, layer: usize) -> usize {
        self.layers[layer].q.len()
    }

    #[inline]
    fn cost(&self, layer: usize, from: usize, to: usize) -> Option<f64> {
        let (a, b) = (&self.layers[layer - 1], &self.layers[layer]);
        // The argument order of greedy's `weighted_distance(&q, prev_q)`.
        let eq11 = self.ctx.validity.robot().weighted_distance(&b.q[to], &a.q[from]);
        let m = self.orientations.m(a.orientation[from] as usize, b.orientation[to] as usize);
        Some(eq11 + self.weight * m as f64)
    }

    /// [`LadderGraph::cost`] for every `from` at once: per orientation run of layer `layer - 1` the
    /// posture term is one constant, then eq. 11 down the joint columns plus that constant
    /// ([`cost_row`]). The same operations in the same order as `cost`, so the same bits.
    fn costs_into(&self, layer: usize, to: usize, out: &mut [f64]) {
        let (a, b) = (&self.layers[layer - 1], &self.layers[layer]);
        let ov = b.orientation[to] as usize;
        POSTURE_ROW.with_borrow_mut(|posture| {
            posture.clear();
            posture.extend(a.groups.iter().map(|(o, _)| self.weight * self.orientations.m(*o as usize, ov) as f64));
            cost_row(self.ctx.validity.robot().weights(), &b.q[to], &a.cols, &a.group_of, posture, out);
        });
    }

    /// With Cartesian interpolation the motion from `u` towards an orientation is one check (cached)
    /// that reaches at most one of its IK solutions: the run of `to`'s orientation.
    fn siblings(&self, layer: usize, to: usize) -> std::ops::Range<usize> {
        match self.ctx.motion.interpolation {
            Interpolation::Cartesian => {
                let l = &self.layers[layer];
                l.groups[l.group_of[to] as usize].1.clone()
            }
            Interpolation::Joint => to..to + 1,
        }
    }

    fn stop(&self) -> bool {
        self.ctx.cancelled()
    }

    fn check(&self, layer: usize, from: usize, to: usize) -> Result<MotionResult, EdgeReject> {
        let (a, b) = (&self.layers[layer - 1], &self.layers[layer]);
        let (ou, ov) = (a.orientation[from], b.orientation[to]);
        let (qu, qv) = (a.q[from], b.q[to]);
        let (su, sv) = (self.states[layer - 1], self.states[layer]);
        let ctx = self.ctx;
        if ctx.cancelled() {
            // A cancelled plan rejects every edge at once (not cached); `plan_with` discards the result.
            return Err(EdgeReject::OtherBranch);
        }
        ctx.reporter.advance(super::Stage::Phase2, 1);
        match ctx.motion.interpolation {
            Interpolation::Cartesian => {
                let r = self.motion((su, ou, bits(&qu), sv, ov, None), || {
                    let (from_pose, to_pose) = (self.pose(layer - 1, ou), self.pose(layer, ov));
                    // Θ(u) is a vertex: it passed `check_configuration` with the same ε.
                    cartesian_motion_from_valid(ctx.validity.checker(), &ctx.motion, &from_pose, &qu, &to_pose)
                });
                match &*r {
                    Err(why) => Err(EdgeReject::Motion(*why)),
                    Ok(samples) => {
                        let end = samples.last().expect("motion has samples");
                        let off = (0..6).map(|i| (end[i] - qv[i]).abs()).fold(0.0, f64::max);
                        if off <= SAME_CONFIG {
                            Ok(r.clone())
                        } else {
                            Err(EdgeReject::OtherBranch)
                        }
                    }
                }
            }
            Interpolation::Joint => {
                let r = self.motion((su, ou, bits(&qu), sv, ov, Some(bits(&qv))), || {
                    joint_motion(ctx.validity.checker(), &ctx.motion, &qu, &qv)
                });
                match &*r {
                    Err(why) => Err(EdgeReject::Motion(*why)),
                    Ok(_) => Ok(r.clone()),
                }
            }
        }
    }
}

thread_local! {
    /// The posture term per orientation run, for one cost row (reused: rows are many and short).
    static POSTURE_ROW: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// `out[u] = Σ_i w_i |qv_i - cols[i][u]| + posture[group_of[u]]`, the sum left to right:
/// `Robot::weighted_distance(qv, q_u) + posture` bit for bit. With AVX2 when the CPU has it (Rust
/// never contracts `a * b + c` into an FMA, so the wider lanes give the same bits).
fn cost_row(w: &[f64; 6], qv: &[f64; 6], cols: &[Vec<f64>; 6], group_of: &[u32], posture: &[f64], out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        unsafe { cost_row_avx2(w, qv, cols, group_of, posture, out) };
        return;
    }
    cost_row_portable(w, qv, cols, group_of, posture, out, 0)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn cost_row_avx2(
    w: &[f64; 6],
    qv: &[f64; 6],
    cols: &[Vec<f64>; 6],
    group_of: &[u32],
    posture: &[f64],
    out: &mut [f64],
) {
    use std::arch::x86_64::*;
    let n = out.len();
    let c: [&[f64]; 6] = std::array::from_fn(|i| &cols[i][..n]);
    let g = &group_of[..n];
    let full = n - n % 4;
    let sign = _mm256_set1_pd(-0.0);
    let wv: [__m256d; 6] = std::array::from_fn(|i| _mm256_set1_pd(w[i]));
    let qq: [__m256d; 6] = std::array::from_fn(|i| _mm256_set1_pd(qv[i]));
    for base in (0..full).step_by(4) {
        // w_i * |qv_i - q_i|, then the sum left to right, as `cost_row_portable` (and eq. 11) does.
        // SAFETY: base + 4 <= n = the length of every column slice and of `out`.
        let term = |i: usize| {
            let x = _mm256_loadu_pd(c[i].as_ptr().add(base));
            _mm256_mul_pd(wv[i], _mm256_andnot_pd(sign, _mm256_sub_pd(qq[i], x)))
        };
        let mut acc = term(0);
        for i in 1..6 {
            acc = _mm256_add_pd(acc, term(i));
        }
        let p = _mm256_set_pd(
            posture[g[base + 3] as usize],
            posture[g[base + 2] as usize],
            posture[g[base + 1] as usize],
            posture[g[base] as usize],
        );
        _mm256_storeu_pd(out.as_mut_ptr().add(base), _mm256_add_pd(acc, p));
    }
    cost_row_portable(w, qv, cols, group_of, posture, &mut out[full..], full)
}

/// [`cost_row`] for `out` = the entries from `offset` on.
#[inline(always)]
fn cost_row_portable(
    w: &[f64; 6],
    qv: &[f64; 6],
    cols: &[Vec<f64>; 6],
    group_of: &[u32],
    posture: &[f64],
    out: &mut [f64],
    offset: usize,
) {
    for (j, x) in out.iter_mut().enumerate() {
        let u = offset + j;
        let term = |i: usize| w[i] * (qv[i] - cols[i][u]).abs();
        let eq11 = term(0) + term(1) + term(2) + term(3) + term(4) + term(5);
        *x = eq11 + posture[group_of[u] as usize];
    }
}

impl<'p> Context<'p> {
    /// The vertices of the node keyed `state` at `point` (layers ≥ 1), computed once per plan.
    fn node_layer(&self, state: usize, point: [f64; 3]) -> Arc<NodeLayer> {
        match self.node_layer_capped(state, point, usize::MAX) {
            Ok(layer) => layer,
            Err(_) => unreachable!("no layer has more than usize::MAX vertices"),
        }
    }

    /// [`Context::node_layer`], or `Err(n)` as soon as more than `cap` vertices are found (`n >
    /// cap` of them so far: a lower bound on the layer's size, which is not cached). The
    /// orientations are taken a chunk at a time, in order, so where it stops does not depend on
    /// the threads.
    fn node_layer_capped(&self, state: usize, point: [f64; 3], cap: usize) -> Result<Arc<NodeLayer>, usize> {
        if let Some(l) = self.global.layers.lock().expect("layer cache").get(&state) {
            return Ok(l.clone());
        }
        let robot = self.validity.robot();
        let eps = self.problem.scene().planner.singularity_eps;
        let orientations = self.orientations.as_ref().expect("global Phase 2 has its orientations");
        let mut per: Vec<Vec<[f64; 6]>> = Vec::with_capacity(orientations.list.len());
        let mut found = 0usize;
        for chunk in orientations.list.chunks(LAYER_CHUNK) {
            let part: Vec<Vec<[f64; 6]>> = chunk
                .par_iter()
                .map(|c| {
                    robot
                        .ik(&pose_at(point, c))
                        .into_iter()
                        .map(|s| s.q)
                        .filter(|q| check_configuration(self.validity.checker(), q, eps).is_ok())
                        .collect()
                })
                .collect();
            found += part.iter().map(Vec::len).sum::<usize>();
            if found > cap {
                return Err(found);
            }
            per.extend(part);
        }
        let (mut orientation, mut q) = (Vec::new(), Vec::new());
        for (o, qs) in per.into_iter().enumerate() {
            for x in qs {
                orientation.push(o as u16);
                q.push(x);
            }
        }
        let layer = Arc::new(NodeLayer::new(orientation, q));
        Ok(self.global.layers.lock().expect("layer cache").entry(state).or_insert(layer).clone())
    }

    /// The static reasons of a node without vertices: every orientation's rejected IK solutions.
    fn empty_node_reasons(&self, point: [f64; 3]) -> Reasons {
        let mut reasons = Reasons::new();
        for c in &self.orientations.as_ref().expect("global Phase 2 has its orientations").list {
            self.validity.classify(&pose_at(point, c), &mut reasons);
        }
        reasons
    }

    /// The graph of one Phase-1 path, for [`Context::global`] and [`Context::search_only`].
    fn path_graph<'a>(
        &'a self,
        states: &'a [usize],
        positions: &'a [[f64; 3]],
        first_configs: &[[f64; 6]],
        max_pairs: Option<u64>,
    ) -> Option<PathGraph<'a, 'p>> {
        let orientations = self.orientations.as_ref().expect("global Phase 2 has its orientations");
        let first = Arc::new(NodeLayer::new(vec![0; first_configs.len()], first_configs.to_vec()));
        // Layers are built up to LAYER_CAP vertices first: the graph is too large as soon as the
        // edges between what is known of the layers exceed the limit (a UR5 trips on two partial
        // layers instead of two whole ones, ~50,000 vertices each). Only then are the layers
        // completed; the decision is the one the whole layers give, since the count only grows.
        let cap = if max_pairs.is_some() { LAYER_CAP } else { usize::MAX };
        let mut known: Vec<Result<Arc<NodeLayer>, usize>> = vec![Ok(first)];
        let size = |l: &Result<Arc<NodeLayer>, usize>| match l {
            Ok(layer) => layer.q.len(),
            Err(lower) => *lower,
        };
        let mut pairs = 0u64;
        for k in 1..states.len() {
            let layer = self.node_layer_capped(states[k], positions[k], cap);
            self.reporter.advance(super::Stage::Phase2, 1);
            pairs = pairs.saturating_add((size(&known[k - 1]) * size(&layer)) as u64);
            if max_pairs.is_some_and(|max| pairs > max) {
                return None;
            }
            known.push(layer);
        }
        let layers: Vec<Arc<NodeLayer>> = known
            .into_iter()
            .enumerate()
            .map(|(k, l)| l.unwrap_or_else(|_| self.node_layer(states[k], positions[k])))
            .collect();
        let pairs = layers.windows(2).map(|w| (w[0].q.len() * w[1].q.len()) as u64).fold(0u64, u64::saturating_add);
        if max_pairs.is_some_and(|max| pairs > max) {
            return None;
        }
        Some(PathGraph {
            ctx: self,
            pairs,
            orientations,
            states,
            positions,
            layers,
            weight: self.problem.scene().planner.posture_weight_deg.to_radians(),
        })
    }

    /// Lazy (within `max_checks`) or exhaustive search of one path's graph: the cost (radians) or
    /// the failing depth (None: out of budget), the vertices and the edge checks made.
    pub(crate) fn search_only(
        &self,
        states: &[usize],
        positions: &[[f64; 3]],
        first_configs: &[[f64; 6]],
        exhaustive: bool,
        max_checks: Option<usize>,
    ) -> (std::result::Result<f64, Option<usize>>, usize, usize) {
        let limit = max_checks.map(|_| MAX_GRAPH_PAIRS);
        let Some(graph) = self.path_graph(states, positions, first_configs, limit) else {
            return (Err(None), 0, 0);
        };
        let out = if exhaustive {
            crate::ladder::exhaustive_shortest_path(&graph)
        } else {
            lazy_shortest_path(&graph, &budgeted(graph.pairs, max_checks.map(|m| (m, MAX_LABELLINGS))))
        };
        let r = match out.result {
            Ok(p) => Ok(p.cost),
            Err(LadderFailure::EmptyLayer { layer }) => Err(Some(layer)),
            Err(LadderFailure::Stuck { deepest, .. }) => Err(Some(deepest + 1)),
            Err(_) => Err(None),
        };
        (r, out.stats.vertices, out.stats.edges_checked)
    }

    /// The cost a placement has in the global graph: Σ eq. 11 plus the posture term (radians).
    pub(crate) fn placement_cost(&self, nodes: &[Placed]) -> f64 {
        let orientations = self.orientations.as_ref().expect("global Phase 2 has its orientations");
        let w = self.problem.scene().planner.posture_weight_deg.to_radians();
        let robot = self.validity.robot();
        let idx: Vec<usize> =
            nodes.iter().map(|n| orientations.index_of(n.rpy).expect("placed orientations are on the grid")).collect();
        (1..nodes.len())
            .map(|t| {
                robot.weighted_distance(&nodes[t].q, &nodes[t - 1].q) + w * orientations.m(idx[t - 1], idx[t]) as f64
            })
            .sum()
    }

    /// Greedy's result standing for a path the search did not answer (`vertices` of its graph, 0
    /// when none was built): counted as a fallback, its placement cost reported as the last search's.
    fn fall_back(
        &self,
        greedy: std::result::Result<Phase2Ok, Phase2Fail>,
        vertices: usize,
    ) -> std::result::Result<Phase2Ok, Phase2Fail> {
        *self.global.fallbacks.lock().expect("counter") += 1;
        let cost = greedy.as_ref().ok().map(|g| self.placement_cost(&g.nodes));
        *self.global.last.lock().expect("last search") = Some(LastSearch { vertices, cost });
        greedy
    }

    /// Global Phase 2 along `states` (planning order) from the first configurations (ordered as the
    /// direction tries them).
    pub(crate) fn global(
        &self,
        states: &[usize],
        positions: &[[f64; 3]],
        first_configs: &[[f64; 6]],
    ) -> std::result::Result<Phase2Ok, Phase2Fail> {
        let orientations = self.orientations.as_ref().expect("global Phase 2 has its orientations");
        // Greedy first (milliseconds): its plan is what a search out of budget returns, and where it
        // fails only the first MAX_RESCUES paths are searched.
        let greedy = self.place_greedy(states, positions, first_configs);
        if greedy.is_err() && *self.global.rescues.lock().expect("counter") >= MAX_RESCUES {
            return greedy;
        }
        let Some(graph) = self.path_graph(states, positions, first_configs, Some(MAX_GRAPH_PAIRS)) else {
            // Too large to search within the budget (e.g. a UR5's ±360° joints: every IK solution
            // has up to 64 2π-equivalents): greedy's placement stands.
            return self.fall_back(greedy, 0);
        };
        if greedy.is_err() {
            *self.global.rescues.lock().expect("counter") += 1;
        }
        let out = lazy_shortest_path(&graph, &budgeted(graph.pairs, Some((MAX_CHECKS, MAX_LABELLINGS))));
        *self.global.edges_checked.lock().expect("counter") += out.stats.edges_checked;
        let cost = out.result.as_ref().ok().map(|p| p.cost);
        *self.global.last.lock().expect("last search") = Some(LastSearch { vertices: out.stats.vertices, cost });
        match out.result {
            Ok(path) => {
                let robot = self.validity.robot();
                let nodes: Vec<Placed> = path
                    .vertices
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| {
                        let l = &graph.layers[k];
                        Placed { rpy: orientations.list[l.orientation[v] as usize].rpy, q: l.q[v] }
                    })
                    .collect();
                // Σ eq. 11 alone (the plan's `weighted_joint_motion_deg` is computed from the nodes too).
                let cost = nodes.windows(2).map(|w| robot.weighted_distance(&w[1].q, &w[0].q)).sum();
                let segments = path.edges.iter().map(|e| e.as_ref().clone().expect("a valid edge")).collect();
                Ok(Phase2Ok { nodes, segments, cost })
            }
            Err(LadderFailure::EmptyLayer { layer }) => {
                Err(Phase2Fail { depth: layer, reasons: self.empty_node_reasons(positions[layer]) })
            }
            Err(LadderFailure::Stuck { deepest, rejections }) => {
                let mut reasons = Reasons::new();
                for (why, count) in rejections {
                    if let EdgeReject::Motion(r) = why {
                        add_reasons(&mut reasons, &r, count);
                    }
                }
                Err(Phase2Fail { depth: deepest + 1, reasons })
            }
            Err(LadderFailure::CheckBudget { .. }) => self.fall_back(greedy, out.stats.vertices),
            Err(LadderFailure::OverBound { .. }) => unreachable!("the search runs without a bound"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Layers built only up to LAYER_CAP vertices decide the size limit as the whole layers do,
    /// and a graph within it is the one the whole layers give: the UR5 cell (over the limit) and
    /// exp3 (within it), on four lattice nodes of their plans.
    #[test]
    fn capped_layers_decide_the_size_limit_as_whole_layers_do() {
        use crate::pose::pose_from_xyz_rpy;
        use crate::problem::Problem;
        use crate::scene::Scene;
        for (name, over) in [("ur5_pedestal", true), ("exp3", false)] {
            let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenes/{name}.toml"));
            let mut scene = Scene::from_toml_file(path).expect("scene loads");
            scene.planner.phase2 = crate::config::Phase2Kind::Global;
            let problem = Problem::new(scene).expect("scene is valid");
            let lattice = problem.lattice();
            // Four lattice nodes of the scene's own plan.
            let plan = crate::planner::plan(&problem).expect("plans").into_result().expect("plans");
            let mut states: Vec<usize> = plan.nodes.iter().filter_map(|n| lattice.index_of(n.position)).collect();
            states.truncate(4);
            let positions: Vec<[f64; 3]> = states.iter().map(|&s| lattice.point(s)).collect();
            let pairs_of = |limit: Option<u64>| {
                let ctx = Context::new(&problem, None);
                let d = &ctx.direction;
                let (first, _) = ctx.validity.valid_configs(&pose_from_xyz_rpy(d.fixed.position, d.reference));
                ctx.path_graph(&states, &positions, &first, limit)
                    .map(|g| (g.pairs, g.layers.iter().map(|l| l.q.clone()).collect::<Vec<_>>()))
            };
            let (whole, whole_layers) = pairs_of(None).expect("no limit, a graph");
            assert_eq!(whole > MAX_GRAPH_PAIRS, over, "{name}: {whole} pairs");
            match pairs_of(Some(MAX_GRAPH_PAIRS)) {
                None => assert!(over, "{name}"),
                Some((pairs, layers)) => {
                    assert!(!over, "{name}");
                    assert_eq!(pairs, whole);
                    assert!(layers == whole_layers, "{name}: the same vertices");
                }
            }
        }
    }

    /// The vector row, the scalar row and `Robot::weighted_distance` + posture agree bit for bit,
    /// on rows of every length around the lane width (the remainder path included).
    #[test]
    fn cost_rows_equal_the_scalar_sum_bit_for_bit() {
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 12.0 - 6.0
        };
        let w = [1.0, 1.2, 1.2, 0.6, 0.2, 0.1];
        for n in 0..23 {
            let q: Vec<[f64; 6]> = (0..n).map(|_| std::array::from_fn(|_| next())).collect();
            let orientation: Vec<u16> = (0..n).map(|v| (v / 3) as u16).collect();
            let layer = NodeLayer::new(orientation, q.clone());
            let posture: Vec<f64> = layer.groups.iter().map(|_| next().abs()).collect();
            let qv: [f64; 6] = std::array::from_fn(|_| next());
            let (mut fast, mut slow) = (vec![0.0; n], vec![0.0; n]);
            cost_row(&w, &qv, &layer.cols, &layer.group_of, &posture, &mut fast);
            cost_row_portable(&w, &qv, &layer.cols, &layer.group_of, &posture, &mut slow, 0);
            for u in 0..n {
                let reference: f64 =
                    (0..6).map(|i| w[i] * (qv[i] - q[u][i]).abs()).sum::<f64>() + posture[layer.group_of[u] as usize];
                assert_eq!(fast[u].to_bits(), reference.to_bits(), "n {n} u {u}");
                assert_eq!(slow[u].to_bits(), reference.to_bits(), "n {n} u {u}");
            }
        }
    }
}
