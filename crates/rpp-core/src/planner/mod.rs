//! The reverse path planner of §3.1 (SPEC §5): Phase 1 on the lattice, Phase 2 posture and joint
//! selection from the fixed end, alternating (§3.1 steps 3–4) until a plan is found or
//! `max_alternations` runs out. FP mode (§4.3, SPEC §5.5) runs the same loop forwards; what differs
//! is decided once, in [`direction`].
//!
//! The rooms: [`validity`] (is a pose feasible, and why not), [`prune`] (§5.1), [`phase1`] (§5.2),
//! [`phase2`] (§5.3, Algorithm 1), [`global`] (§8.1, the least-cost placement of the whole path),
//! [`smooth`] (SPEC §8.6 shortcuts, after Phase 2), [`blend`] (SPEC §8.6 corner blends, after
//! the shortcuts), [`assemble`] (the plan document, with the
//! trajectory's timing), [`check`] (`rpp check`).
//!
//! Determinism: every parallel map collects its results in input order and every choice is made
//! sequentially from that ordered list, so the plan does not depend on the number of threads.

mod assemble;
mod blend;
mod budget;
mod check;
mod direction;
mod global;
mod phase1;
mod phase2;
mod progress;
mod prune;
mod smooth;
mod validity;

pub use assemble::{TIMING_MAX_DEVIATION, TIMING_STEP};
pub use budget::{estimate_work, work_budget, WorkEstimate, WorkWarning, HARD_WORK_UNITS, SOFT_WORK_UNITS};
pub use check::{check, reachability_of_end_points, Reachability, SceneReport};

use crate::config::{Phase2Kind, SearchKind, Smoothing};
use crate::error::{Result, RppError};
use crate::motion::MotionParams;
use crate::plan::{clean, BlockedNode, FailureKind, Metrics, Outcome, Phase2Metrics, PlanFailure};
use crate::pose::pose_from_xyz_rpy;
use crate::posture::{candidates, increments, Candidate, GroupCache, Increment};
use crate::problem::Problem;
use crate::search::dyna_q::EpisodeStats;
use crate::search::{astar, BlockedStates, LatticePath, Mask, Phase1Error, Phase1Problem};
use direction::{Direction, FirstConfigs};
use global::{GlobalCache, Orientations};
use phase2::{deepest, pick, Phase2Ok, StaticCache};
use progress::Reporter;
use prune::{blocked_mask, obstacle_mask, position_reachable, LazyBlocked, LazyPrune};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use validity::{keyed, summarize, Reasons, Validity};

/// Progress of a plan: Phase 1 every few Dyna-Q episodes (A* reports no episodes: it takes
/// milliseconds), pruning by lattice state and Phase 2 by node, whatever the search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanProgress {
    /// Phase-1 run, 0 for the first (each alternation adds one).
    pub run: usize,
    /// Episodes done in this run (0 before Phase 1 and with A*).
    pub episode: usize,
    /// Episodes planned per run (`planner.episodes`).
    pub episodes: usize,
    /// Moves of the current greedy roll-out, when it reaches the goal (Phase 1 only).
    pub greedy_steps: Option<u32>,
    /// What is reporting; `done` of `total` counts its units.
    pub stage: Stage,
    /// Units of the stage done: episodes (Phase 1), lattice states (pruning), nodes (Phase 2).
    pub done: usize,
    /// Units of the stage in all. Greedy Phase 2 counts every node once per first configuration
    /// it starts from; global Phase 2 counts each node's layer and then each motion check, up to
    /// its budget of 5000. A stage that ends early reports `total` of `total`.
    pub total: usize,
}

/// The part of the plan a [`PlanProgress`] reports on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Phase 1 (SPEC §5.2): episodes of Dyna-Q or Q-learning.
    Phase1,
    /// Pruning before Phase 1 (SPEC §5.1): lattice states.
    Prune,
    /// Phase 2 (SPEC §5.3, §8.1): nodes of the Phase-1 path.
    Phase2,
}

impl Stage {
    /// `"phase1"`, `"prune"` or `"phase2"` (Python's `progress` dicts).
    pub fn as_str(&self) -> &'static str {
        match self {
            Stage::Phase1 => "phase1",
            Stage::Prune => "prune",
            Stage::Phase2 => "phase2",
        }
    }
}

/// Options of one planner call that are not part of the scene.
#[derive(Default)]
pub struct PlanOptions<'a> {
    /// Rayon threads, 1..=[`MAX_THREADS`] (None: one per core). The plan does not depend on it.
    pub threads: Option<usize>,
    /// Called every few episodes of Phase 1, and as pruning and Phase 2 advance ([`PlanProgress`]).
    pub progress: Option<&'a mut (dyn FnMut(PlanProgress) + Send)>,
    /// Set by another thread to stop the plan: polled once per Dyna-Q episode, per pruned lattice
    /// state, per Phase-2 candidate group (greedy) and per motion check (global), so planning returns [`RppError::Cancelled`] within about one of those (Python's
    /// Ctrl-C, a progress callback that raised).
    pub cancel: Option<&'a AtomicBool>,
}

/// Most worker threads a call may ask for (`threads`, `--threads`): more than any machine rpp
/// runs on has cores, few enough that starting them cannot exhaust the process.
pub const MAX_THREADS: usize = 1024;

/// Plans a problem with default options. The outcome is a plan or a planning failure with its data;
/// an `Err` means an option was bad.
pub fn plan(problem: &Problem) -> Result<Outcome> {
    plan_with(problem, PlanOptions::default())
}

/// Plans a problem. A problem whose estimated work exceeds [`HARD_WORK_UNITS`] is refused
/// ([`work_budget`]).
pub fn plan_with(problem: &Problem, options: PlanOptions<'_>) -> Result<Outcome> {
    let PlanOptions { threads, progress, cancel } = options;
    work_budget(problem)?;
    with_threads(threads, move || {
        let ctx = Context::new(problem, cancel);
        let outcome = ctx.run(progress.map(|f| f as &mut (dyn FnMut(PlanProgress) + Send)));
        // A cancelled run bails out with whatever failure was at hand; that is not the answer.
        if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(RppError::Cancelled);
        }
        Ok(outcome)
    })
}

/// Plans many problems at once (SPEC §8.7) on one pool of `threads` Rayon threads: the outcomes in
/// input order, each the same as [`plan`] of that problem alone (a plan does not depend on the
/// thread count). `done` is called with the number of problems finished so far, from the worker
/// that finished one.
pub fn plan_many(
    problems: &[Problem],
    threads: Option<usize>,
    done: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<Vec<Outcome>> {
    plan_many_with(problems, threads, done, None)
}

/// [`plan_many`] that another thread can stop by setting `cancel` (Python's Ctrl-C): the plans
/// under way stop as [`PlanOptions::cancel`] says, those not started yet are not started, and the
/// call returns [`RppError::Cancelled`].
pub fn plan_many_with(
    problems: &[Problem],
    threads: Option<usize>,
    done: Option<&(dyn Fn(usize) + Sync)>,
    cancel: Option<&AtomicBool>,
) -> Result<Vec<Outcome>> {
    let finished = std::sync::atomic::AtomicUsize::new(0);
    for p in problems {
        work_budget(p)?;
    }
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let outcomes: Vec<Option<Outcome>> = with_threads(threads, || {
        Ok(problems
            .par_iter()
            .map(|p| {
                if cancelled() {
                    return None;
                }
                let outcome = Context::new(p, cancel).run(None);
                let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(cb) = done {
                    cb(n);
                }
                Some(outcome)
            })
            .collect())
    })?;
    // A cancelled plan bails out with whatever failure was at hand: none of them is an answer.
    if cancelled() {
        return Err(RppError::Cancelled);
    }
    Ok(outcomes.into_iter().map(|o| o.expect("every problem was planned")).collect())
}

/// Phase 2 of one Phase-1 path by each method (SPEC §8.1), for tests, benchmarks and `rpp paper`.
/// Costs are radians of eq. 11 plus `posture_weight_deg · M` (in radians) per node.
#[derive(Clone, Debug, PartialEq)]
pub struct Phase2Comparison {
    /// Nodes of the Phase-1 path.
    pub nodes: usize,
    /// Greedy's placement (Algorithm 1): its cost in the global graph, or its failing node.
    pub greedy: std::result::Result<f64, usize>,
    /// Greedy's Σ eq. 11 alone, radians (as in its plan).
    pub greedy_eq11: Option<f64>,
    /// The lazy global search: its cost, or the failing node (`usize::MAX`: it ran out of the
    /// planner's check budget, which only applies when `exhaustive` is false; the planner then uses
    /// greedy's placement).
    pub lazy: std::result::Result<f64, usize>,
    /// The exhaustive dynamic programme over the same graph (every edge checked), when asked for.
    pub exhaustive: Option<std::result::Result<f64, usize>>,
    /// Vertices of the graph.
    pub vertices: usize,
    /// Edge checks of the lazy search.
    pub lazy_checks: usize,
    /// Edge checks of the exhaustive search (0 when not run).
    pub exhaustive_checks: usize,
}

/// Runs the scene's Phase 1 once (the end-point checks and pruning first; `None` when those or
/// Phase 1 fail), then on its path greedy Phase 2, the lazy global search and, with `exhaustive`,
/// the exhaustive search of the same graph. Whatever `planner.phase2` says.
pub fn compare_phase2(problem: &Problem, exhaustive: bool) -> Option<Phase2Comparison> {
    let mut ctx = Context::new(problem, None);
    if ctx.orientations.is_none() {
        ctx.orientations = Some(Orientations::new(ctx.direction.reference, &ctx.increments, ctx.n));
    }
    ctx.compare(exhaustive)
}

/// Runs `f` on a pool of `threads` Rayon threads, 1..=[`MAX_THREADS`] (None: this process's
/// default pool, one thread per core).
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    match threads {
        None => process_pool()?.install(f),
        Some(n) if !(1..=MAX_THREADS).contains(&n) => {
            Err(RppError::InvalidInput(format!("threads must be in 1..={MAX_THREADS}, got {n}")))
        }
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| RppError::InvalidInput(format!("cannot start {n} threads: {e}")))?
            .install(f),
    }
}

/// The default pool of the current process, built on first use and again in a forked child.
///
/// Why not Rayon's global pool: `fork` copies only the calling thread, so a child of a process
/// that had used the global pool inherits a pool whose workers do not exist, and the first
/// parallel call waits for them forever (Python's `multiprocessing` forks by default on Linux).
/// Keying the pool by process id gives the child a pool of its own.
fn process_pool() -> Result<Arc<rayon::ThreadPool>> {
    static POOL: Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> = Mutex::new(None);
    let pid = std::process::id();
    let mut slot = POOL.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((owner, pool)) = slot.as_ref() {
        if *owner == pid {
            return Ok(pool.clone());
        }
    }
    let pool = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .build()
            .map_err(|e| RppError::InvalidInput(format!("cannot start the worker threads: {e}")))?,
    );
    // The parent's pool is leaked, not dropped, in a child: dropping it would signal workers that
    // were never copied.
    if let Some(stale) = slot.replace((pid, pool.clone())) {
        std::mem::forget(stale);
    }
    Ok(pool)
}

/// Everything fixed for one plan.
pub(crate) struct Context<'p> {
    problem: &'p Problem,
    validity: Validity<'p>,
    motion: MotionParams,
    /// n of the posture step 180°/n.
    n: usize,
    increments: Vec<Increment>,
    /// Greedy Phase 2's candidate groups per predecessor orientation, generated once.
    groups: GroupCache,
    /// Greedy Phase 2's decisions per first configuration on the last path, for the next one.
    greedy_memo: phase2::GreedyMemo,
    direction: Direction,
    cache: StaticCache,
    /// Global Phase 2 only (None with greedy): the posture grid from the reference and its M table.
    orientations: Option<Orientations>,
    /// Global Phase 2's vertices and motions, kept across first configurations and alternations.
    global: GlobalCache,
    /// [`PlanOptions::cancel`].
    cancel: Option<&'p AtomicBool>,
    /// [`PlanOptions::progress`] (set by `run`) and the counts of the stage it reports.
    reporter: Reporter<'p>,
}

/// A failure before it becomes the document: its kind, message and the nodes blocked so far.
struct Failure {
    kind: FailureKind,
    message: String,
    blocked: Vec<BlockedNode>,
}

/// What Phase 1 and Phase 2 found: the node positions (planning order), the placement, and the
/// learning curve of the last Phase-1 run.
type Found = (Vec<[f64; 3]>, Phase2Ok, Vec<EpisodeStats>);

/// The anchors (SPEC §8.2) of the last Phase-1 run, for ends off the lattice only.
#[derive(Default)]
struct Anchors {
    fixed: Option<[f64; 3]>,
    free: Option<[f64; 3]>,
}

/// Seconds spent so far in each phase (pruning and the end-point checks count as Phase 2).
#[derive(Default)]
struct Clock {
    phase1: f64,
    phase2: f64,
}

impl<'p> Context<'p> {
    fn new(problem: &'p Problem, cancel: Option<&'p AtomicBool>) -> Self {
        let p = &problem.scene().planner;
        let direction = Direction::new(problem);
        let n = p.posture_divisions();
        Context {
            problem,
            validity: Validity::new(problem.checker(), p.singularity_eps),
            motion: MotionParams::from_config(p),
            n,
            increments: increments(n, direction.order),
            groups: GroupCache::new(increments(n, direction.order), n),
            greedy_memo: phase2::GreedyMemo::default(),
            cache: StaticCache::new(problem.lattice().len() + 2, n, direction.reference),
            orientations: (p.phase2 == Phase2Kind::Global)
                .then(|| Orientations::new(direction.reference, &increments(n, direction.order), n)),
            global: GlobalCache::new(),
            direction,
            cancel,
            reporter: Reporter::new(None, cancel, p.episodes),
        }
    }

    /// Whether the caller asked the plan to stop.
    fn cancelled(&self) -> bool {
        self.reporter.cancelled()
    }

    /// The orientations an accumulated RPY can take: `reference + (ix, iy, iz) · 180°/n`, aliases removed.
    fn orientation_grid(&self) -> Vec<Candidate> {
        candidates(self.direction.reference, &self.increments, self.n)
    }

    fn run(mut self, progress: Option<&'p mut (dyn FnMut(PlanProgress) + Send)>) -> Outcome {
        self.reporter = Reporter::new(progress, self.cancel, self.problem.scene().planner.episodes);
        let t0 = Instant::now();
        let mut clock = Clock::default();
        let mut metrics = assemble::empty_metrics(self.problem.scene().planner.search);
        let mut anchors = Anchors::default();
        let found = self.alternate(&mut metrics, &mut clock, &mut anchors);
        metrics.phase2_time_s = clock.phase2;
        if self.orientations.is_some() {
            let last = self.global.last();
            metrics.phase2 = Some(Phase2Metrics {
                vertices: last.map_or(0, |l| l.vertices),
                edges_checked: self.global.edges_checked(),
                motions: self.global.motions(),
                greedy_fallbacks: self.global.fallbacks(),
                cost: if found.is_ok() { last.and_then(|l| l.cost).map(|c| clean(c.to_degrees())) } else { None },
            });
        }
        let mut header = assemble::header(self.problem, &self.direction);
        let (start_anchor, target_anchor) =
            if self.direction.reversed { (anchors.free, anchors.fixed) } else { (anchors.fixed, anchors.free) };
        header.start.anchor = start_anchor;
        header.target.anchor = target_anchor;
        match found {
            Ok((positions, ok, curve)) => {
                let (positions, ok, smoothing) = match self.problem.scene().planner.smoothing {
                    Smoothing::None => (positions, ok, None),
                    Smoothing::Shortcut => {
                        let (p, o, before) = smooth::shortcut(&self, &self.direction, &positions, ok);
                        (p, o, Some(before))
                    }
                };
                let radius = self.problem.scene().planner.blend_radius_m;
                let blend = |pos: &[[f64; 3]], placed: &[phase2::Placed], segments: &[Vec<[f64; 6]>]| {
                    (radius > 0.0).then(|| blend::blend_corners(&self, pos, placed, segments.to_vec(), radius))
                };
                let mut plan =
                    assemble::build_plan(self.problem, &self.direction, header, &positions, ok, metrics, curve, blend);
                plan.metrics.smoothing = smoothing;
                plan.metrics.total_time_s = t0.elapsed().as_secs_f64();
                Outcome::Planned(plan)
            }
            Err(Failure { kind, message, blocked }) => {
                metrics.total_time_s = t0.elapsed().as_secs_f64();
                Outcome::Failed(Box::new(PlanFailure { kind, message, blocked, header, metrics }))
            }
        }
    }

    /// §3.1: the end-point checks, pruning, then Phase 1 and Phase 2 until Phase 2 places every node.
    fn alternate(
        &self,
        metrics: &mut Metrics,
        clock: &mut Clock,
        anchors: &mut Anchors,
    ) -> std::result::Result<Found, Failure> {
        let problem = self.problem;
        let scene = problem.scene();
        let p = &scene.planner;
        let d = &self.direction;

        // The two end points (SPEC §5.1: never pruned; infeasible ones fail at once).
        let t_static = Instant::now();
        let (mut first_configs, fixed_reasons) =
            self.validity.valid_configs(&pose_from_xyz_rpy(d.fixed.position, d.reference));
        if first_configs.is_empty() {
            clock.phase2 += t_static.elapsed().as_secs_f64();
            return Err(end_failure(
                d.fixed.infeasible,
                format!(
                    "no valid configuration at the {} {:?} with rpy {:?}°: {}",
                    d.fixed.name,
                    d.fixed.position,
                    d.fixed.rpy_deg,
                    summarize(&fixed_reasons)
                ),
                d.fixed.position,
                &fixed_reasons,
            ));
        }
        let grid = self.orientation_grid();
        let mut free_reasons = Reasons::new();
        if !position_reachable(&self.validity, d.free.position, &grid, Some(&mut free_reasons), self.cancel) {
            clock.phase2 += t_static.elapsed().as_secs_f64();
            return Err(end_failure(
                d.free.infeasible,
                format!(
                    "no orientation of the posture grid has a valid configuration at the {} {:?}: {}",
                    d.free.name,
                    d.free.position,
                    summarize(&free_reasons)
                ),
                d.free.position,
                &free_reasons,
            ));
        }
        d.order_first_configs(problem.robot(), &mut first_configs);
        let lattice = problem.lattice();
        let keep: Vec<usize> = [d.fixed.state, d.free.state].into_iter().flatten().collect();
        // SPEC §8.2: A* asks only the states next to those it expands, so it prunes lazily (same
        // path as the eager mask); Dyna-Q wanders everywhere and gets the eager mask of §5.1.
        let lazy = p.search == SearchKind::Astar;
        let mut blocked = if lazy {
            obstacle_mask(problem)
        } else {
            blocked_mask(problem, &self.validity, &grid, &keep, Some(&self.reporter)).0
        };
        let prune = LazyPrune::new(problem, &self.validity, &grid, &keep, lazy);
        clock.phase2 += t_static.elapsed().as_secs_f64();

        let mut blocked_nodes: Vec<BlockedNode> = Vec::new();
        for run in 0..=p.max_alternations {
            metrics.alternations = run;
            metrics.phase1.runs = run + 1;
            let t1 = Instant::now();
            let view = LazyBlocked { base: &blocked, prune: &prune };
            let mut ends = [0usize; 2];
            for (slot, end) in ends.iter_mut().zip([&d.fixed, &d.free]) {
                match first_anchor(&view, end.anchor_candidates(problem)) {
                    Some(a) => *slot = a,
                    None => {
                        clock.phase1 += t1.elapsed().as_secs_f64();
                        return Err(no_anchor(problem, end, blocked_nodes));
                    }
                }
            }
            let [a_fixed, a_free] = ends;
            anchors.fixed = (d.fixed.state.is_none()).then(|| lattice.point(a_fixed));
            anchors.free = (d.free.state.is_none()).then(|| lattice.point(a_free));
            let lattice_problem = Phase1Problem { lattice, blocked: &blocked, start: a_fixed, goal: a_free };
            let outcome = if a_fixed == a_free {
                // Both ends share one anchor: the lattice path is that one state.
                Ok(phase1::Phase1Run {
                    path: LatticePath { states: vec![a_fixed], length_m: 0.0 },
                    episodes: 0,
                    converged: None,
                    curve: Vec::new(),
                })
            } else {
                if self.cancelled() {
                    // `plan_with` discards this failure.
                    return Err(Failure {
                        kind: FailureKind::MaxAlternations,
                        message: "cancelled".into(),
                        blocked: blocked_nodes,
                    });
                }
                self.reporter.phase1(run, |progress| {
                    phase1::run(p, scene.seed, &lattice_problem, &view, run, progress, self.cancel)
                })
            };
            let connectors = connector_length(d.fixed.position, d.fixed.state, lattice.point(a_fixed))
                + connector_length(d.free.position, d.free.state, lattice.point(a_free));
            let optimal = match (&outcome, lazy) {
                (Ok(found), true) => Some(found.path.length_m),
                _ => astar::astar_on(lattice, &view, a_fixed, a_free).ok().map(|p| p.length_m),
            };
            metrics.phase1.optimal_length_m = optimal.map(|l| l + connectors);
            metrics.phase1.min_steps = astar::min_steps_on(lattice, &view, a_fixed, a_free);
            clock.phase1 += t1.elapsed().as_secs_f64();
            metrics.phase1.time_s = clock.phase1;
            let found = match outcome {
                Ok(found) => found,
                Err(e) => {
                    let kind = match e {
                        Phase1Error::NotConverged { .. } => FailureKind::Phase1NotConverged,
                        _ => FailureKind::Phase1NoPath,
                    };
                    let message = if run == 0 {
                        format!("Phase 1: {e}")
                    } else {
                        format!("Phase 1 after {run} alternation(s): {e}")
                    };
                    return Err(Failure { kind, message, blocked: blocked_nodes });
                }
            };
            metrics.phase1.episodes = found.episodes;
            metrics.phase1.converged_episode = found.converged;
            metrics.phase1.path_length_m = Some(found.path.length_m + connectors);
            let (keys, positions) = self.node_keys(&found.path.states);

            let t2 = Instant::now();
            let placed = self.place(&keys, &positions, &first_configs);
            clock.phase2 += t2.elapsed().as_secs_f64();
            let fail = match placed {
                Ok(ok) => return Ok((positions, ok, found.curve)),
                Err(fail) => fail,
            };
            // SPEC §5.3: block the deepest failing node; the goal cannot be blocked, so its
            // predecessor on the path is blocked instead. An off-lattice free end's predecessor is
            // its anchor, so the next corner takes its place (SPEC §8.2).
            let mut idx = fail.depth;
            if idx == positions.len() - 1 {
                idx -= 1;
            }
            let failed_at = (idx != fail.depth).then_some(positions[fail.depth]);
            blocked_nodes.push(BlockedNode { position: positions[idx], reasons: keyed(&fail.reasons), failed_at });
            if idx == 0 || keys[idx] >= lattice.len() {
                return Err(Failure {
                    kind: FailureKind::MaxAlternations,
                    message: format!(
                        "the node next to the Phase-1 start fails and there is no node left to block between {:?} \
                         and {:?}",
                        positions[0], positions[fail.depth]
                    ),
                    blocked: blocked_nodes,
                });
            }
            blocked[keys[idx]] = true;
        }
        Err(Failure {
            kind: FailureKind::MaxAlternations,
            message: format!(
                "Phase 2 found no feasible posture after {} alternation(s) (planner.max_alternations = {})",
                p.max_alternations, p.max_alternations
            ),
            blocked: blocked_nodes,
        })
    }

    /// The node path of SPEC §8.2 in planning order from a lattice path between the anchors: an
    /// off-lattice fixed end before it, an off-lattice free end after it. Returns each node's
    /// static-cache key (its lattice state; `len` for an off-lattice fixed end, `len + 1` for an
    /// off-lattice free end) and its position.
    fn node_keys(&self, states: &[usize]) -> (Vec<usize>, Vec<[f64; 3]>) {
        let lattice = self.problem.lattice();
        let d = &self.direction;
        let mut keys = Vec::with_capacity(states.len() + 2);
        let mut positions = Vec::with_capacity(states.len() + 2);
        if d.fixed.state.is_none() {
            keys.push(lattice.len());
            positions.push(d.fixed.position);
        }
        for &s in states {
            keys.push(s);
            positions.push(lattice.point(s));
        }
        if d.free.state.is_none() {
            keys.push(lattice.len() + 1);
            positions.push(d.free.position);
        }
        (keys, positions)
    }

    /// See [`compare_phase2`].
    fn compare(&self, exhaustive: bool) -> Option<Phase2Comparison> {
        let problem = self.problem;
        let p = &problem.scene().planner;
        let d = &self.direction;
        let (mut first_configs, _) = self.validity.valid_configs(&pose_from_xyz_rpy(d.fixed.position, d.reference));
        let grid = self.orientation_grid();
        if first_configs.is_empty() || !position_reachable(&self.validity, d.free.position, &grid, None, None) {
            return None;
        }
        d.order_first_configs(problem.robot(), &mut first_configs);
        // The exactness comparison is defined on lattice scenes (both ends on the lattice).
        let (Some(start), Some(goal)) = (d.fixed.state, d.free.state) else { return None };
        let keep = [start, goal];
        let (blocked, _, _) = blocked_mask(problem, &self.validity, &grid, &keep, None);
        let lattice_problem = Phase1Problem { lattice: problem.lattice(), blocked: &blocked, start, goal };
        let found = phase1::run(p, problem.scene().seed, &lattice_problem, &Mask(&blocked), 0, &mut None, None).ok()?;
        let states = &found.path.states;
        let positions: Vec<[f64; 3]> = states.iter().map(|&s| problem.lattice().point(s)).collect();
        let greedy = self.place_greedy(states, &positions, &first_configs);
        // The planner's budget, except beside the exhaustive search (which is the exactness test).
        let budget = (!exhaustive).then_some(global::MAX_CHECKS);
        let (lazy, vertices, lazy_checks) = self.search_only(states, &positions, &first_configs, false, budget);
        let (exhaustive, exhaustive_checks) = if exhaustive {
            let (r, _, c) = self.search_only(states, &positions, &first_configs, true, None);
            (Some(r.map_err(|d| d.expect("no budget"))), c)
        } else {
            (None, 0)
        };
        Some(Phase2Comparison {
            nodes: states.len(),
            greedy_eq11: greedy.as_ref().ok().map(|g| g.cost),
            greedy: greedy.map(|g| self.placement_cost(&g.nodes)).map_err(|f| f.depth),
            lazy: lazy.map_err(|d| d.unwrap_or(usize::MAX)),
            exhaustive,
            vertices,
            lazy_checks,
            exhaustive_checks,
        })
    }

    /// Phase 2 along one Phase-1 path from the first configurations, as the direction tries them.
    fn place(
        &self,
        keys: &[usize],
        positions: &[[f64; 3]],
        first_configs: &[[f64; 6]],
    ) -> std::result::Result<Phase2Ok, phase2::Phase2Fail> {
        let placed = if self.orientations.is_some() {
            // The layers of the graph, then the search's motion checks (at most its budget).
            self.reporter.start(Stage::Phase2, keys.len() - 1 + global::MAX_CHECKS);
            self.global(keys, positions, first_configs)
        } else {
            self.reporter.start(Stage::Phase2, first_configs.len() * (keys.len() - 1));
            self.place_greedy(keys, positions, first_configs)
        };
        self.reporter.finish(Stage::Phase2);
        placed
    }

    /// Greedy Phase 2 (Algorithm 1) from the first configurations, as the direction tries them.
    /// `keys` name the nodes' static-cache entries (see [`Context::node_keys`]).
    fn place_greedy(
        &self,
        keys: &[usize],
        positions: &[[f64; 3]],
        first_configs: &[[f64; 6]],
    ) -> std::result::Result<Phase2Ok, phase2::Phase2Fail> {
        match self.direction.first_configs {
            FirstConfigs::BestOfAll => {
                let results: Vec<_> = first_configs.par_iter().map(|q0| self.greedy(keys, positions, *q0)).collect();
                pick(self.problem.robot(), results)
            }
            FirstConfigs::FirstThatPlans => {
                let mut fails = Vec::new();
                for q0 in first_configs {
                    match self.greedy(keys, positions, *q0) {
                        Ok(ok) => return Ok(ok),
                        Err(f) => fails.push(f),
                    }
                }
                Err(deepest(fails))
            }
        }
    }
}

/// A failure at an end point: the point itself is the one blocked node.
fn end_failure(kind: FailureKind, message: String, position: [f64; 3], reasons: &Reasons) -> Failure {
    Failure { kind, message, blocked: vec![BlockedNode { position, reasons: keyed(reasons), failed_at: None }] }
}

/// The first anchor candidate that Phase 1 may use (not blocked by pruning or an alternation).
fn first_anchor(blocked: &LazyBlocked<'_>, candidates: &[usize]) -> Option<usize> {
    blocked.prefetch(candidates);
    candidates.iter().copied().find(|&s| !blocked.is_blocked(s))
}

/// Length of the connector from an end to its anchor (0 for an end on the lattice), metres.
fn connector_length(end: [f64; 3], state: Option<usize>, anchor: [f64; 3]) -> f64 {
    match state {
        Some(_) => 0.0,
        None => (0..3).map(|a| (end[a] - anchor[a]).powi(2)).sum::<f64>().sqrt(),
    }
}

/// SPEC §8.2: no corner of the end's cell can be its anchor.
fn no_anchor(problem: &Problem, end: &direction::End, mut blocked: Vec<BlockedNode>) -> Failure {
    let corners = problem.lattice().cell_corners(end.position).len();
    let usable = end.anchor_candidates(problem).len();
    let mut reasons = std::collections::BTreeMap::new();
    reasons.insert("no_anchor".to_string(), corners);
    blocked.push(BlockedNode { position: end.position, reasons, failed_at: None });
    Failure {
        kind: end.infeasible,
        message: format!(
            "no anchor for the {} {:?} (SPEC §8.2): of the {corners} corner(s) of its lattice cell, {} lie in or on \
             an obstacle or cannot be reached in a straight line without touching one, and the other {usable} are \
             pruned or blocked",
            end.name,
            end.position,
            corners - usable
        ),
        blocked,
    }
}
