//! The reverse path planner of §3.1 (SPEC §5): Phase 1 on the lattice, Phase 2 posture and joint
//! selection from the target towards the start (Algorithm 1, eq. 10–11), alternating (§3.1 steps
//! 3–4) until a plan is found or `max_alternations` runs out. FP mode (§4.3, SPEC §5.5) runs the same
//! machinery forwards.
//!
//! Determinism: every parallel map collects its results in input order and every choice is made
//! sequentially from that ordered list, so the plan does not depend on the number of threads.

use crate::collision::CollisionChecker;
use crate::error::{Result, RppError};
use crate::lattice::Lattice;
use crate::motion::{
    cartesian_motion_from_valid, check_configuration, joint_motion, Interpolation, MotionParams, Rejection,
};
use crate::plan::{
    clean, path_metrics, pose_error, rpy_deg_wrapped, BlockedNode, FailureKind, Metrics, Node, ObstacleInfo,
    Phase1Metrics, Plan, PlanFailure, PlanHeader, PlannerInfo, PoseError, RobotInfo, Sample, StartInfo, TargetInfo,
};
use crate::pose::pose_from_xyz_rpy;
use crate::posture::{candidates, increments, Candidate, CandidateGroups, CandidateOrder, Increment};
use crate::scene::{Mode, Scene, SearchKind, Selection};
use crate::search::dyna_q::{self, DynaQParams, EpisodeStats};
use crate::search::{astar, LatticePath, Phase1Error, Phase1Problem};
use nalgebra::{Isometry3, Point3, Translation3};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::OnceLock;
use std::time::Instant;

/// Progress of a plan, reported while Phase 1 trains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanProgress {
    /// Phase-1 run, 0 for the first (each alternation adds one).
    pub run: usize,
    /// Episodes done in this run.
    pub episode: usize,
    /// Episodes planned per run.
    pub episodes: usize,
    /// Moves of the current greedy roll-out, when it reaches the goal.
    pub greedy_steps: Option<u32>,
}

/// Options of one planner call that are not part of the scene.
#[derive(Default)]
pub struct PlanOptions<'a> {
    /// Rayon threads (None: Rayon's default). The plan does not depend on it.
    pub threads: Option<usize>,
    /// Called every few episodes of Phase 1.
    pub progress: Option<&'a mut (dyn FnMut(PlanProgress) + Send)>,
}

/// Plans a scene with default options. A planning failure is `RppError::Planning`, carrying the
/// failed plan document; any other error means the input was bad.
pub fn plan(scene: &Scene) -> Result<Plan> {
    plan_with(scene, PlanOptions::default())
}

/// Plans a scene.
pub fn plan_with(scene: &Scene, options: PlanOptions<'_>) -> Result<Plan> {
    scene.validate()?;
    let PlanOptions { threads, progress } = options;
    with_threads(threads, move || Planner::new(scene)?.run(progress))
}

fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    match threads {
        None => f(),
        Some(0) => Err(RppError::InvalidInput("threads must be at least 1".into())),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| RppError::InvalidInput(format!("cannot start {n} threads: {e}")))?
            .install(f),
    }
}

/// Count of each rejection reason key.
/// (Keyed by the rejection itself on the hot path; turned into the JSON's string keys only when a
/// node is reported.)
type Reasons = BTreeMap<Rejection, usize>;

fn add_reason(r: &mut Reasons, why: &Rejection) {
    *r.entry(*why).or_insert(0) += 1;
}

/// The JSON form: reason key (`collision:O2->M2`, ...) → count.
fn keyed(r: &Reasons) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    for (k, v) in r {
        *out.entry(k.key()).or_insert(0) += v;
    }
    out
}

/// One trajectory segment's joint samples.
type Samples = Vec<[f64; 6]>;

/// A placed node, in planning order.
#[derive(Clone, Debug)]
struct Placed {
    rpy: [f64; 3],
    q: [f64; 6],
}

/// Phase 2 succeeded from one first configuration.
#[derive(Clone, Debug)]
struct Phase2Ok {
    nodes: Vec<Placed>,
    /// `segments[t-1]`: samples from node t-1 to node t (planning order).
    segments: Vec<Vec<[f64; 6]>>,
    cost: f64,
}

/// Phase 2 failed: the node (planning-order index) where no candidate was feasible.
#[derive(Clone, Debug)]
struct Phase2Fail {
    depth: usize,
    reasons: Reasons,
}

/// Result of one candidate at one node.
enum Evaluated<'a> {
    Feasible {
        q: [f64; 6],
        samples: Vec<[f64; 6]>,
        cost: f64,
    },
    /// Rejected: the rejected IK solutions at the node (borrowed from the cache) and the rejected motions.
    Rejected {
        at_node: &'a [Rejection],
        motions: Vec<Rejection>,
    },
}

/// Everything fixed for one plan.
struct Planner<'s> {
    scene: &'s Scene,
    checker: CollisionChecker,
    lattice: Lattice,
    motion: MotionParams,
    n: usize,
    increments: Vec<Increment>,
    selection: Selection,
    header: PlanHeader,
    /// The first node's orientation: every accumulated RPY lies on its grid of `180°/n` steps.
    reference: [f64; 3],
    cache: StaticCache,
}

/// Static validity of one (lattice state, grid orientation): IK at the node, limits, singularity and
/// collision. It does not depend on the previous node, and every first configuration and every
/// alternation asks it again, so it is computed once.
#[derive(Clone, Debug)]
struct StaticCheck {
    any_valid: bool,
    rejections: Vec<Rejection>,
}

/// Lazily filled per state (only states on some Phase-1 path are ever touched), then per orientation.
struct StaticCache {
    per_state: Vec<OnceLock<Box<[OnceLock<StaticCheck>]>>>,
    cells: usize,
}

impl<'s> Planner<'s> {
    fn new(scene: &'s Scene) -> Result<Self> {
        let p = &scene.planner;
        let checker = scene.collision_checker()?;
        let lattice = scene.lattice()?;
        let n = p.posture_divisions();
        let (order, selection) = match scene.mode {
            Mode::Rpp => (CandidateOrder::Symmetric, p.selection),
            // SPEC §5.5: FP tries candidates in plain lexicographic order and takes the first feasible one.
            Mode::Fp => (CandidateOrder::Lexicographic, Selection::First),
        };
        let motion = MotionParams {
            interpolation: p.interpolation,
            step_m: p.motion_step_m,
            max_joint_step: p.max_joint_step_deg.to_radians(),
            singularity_eps: p.singularity_eps,
        };
        let header = header(scene, selection);
        let r = match scene.mode {
            Mode::Rpp => scene.target_rpy_deg,
            Mode::Fp => scene.start_rpy_deg,
        };
        let reference = [r[0].to_radians(), r[1].to_radians(), r[2].to_radians()];
        let cache =
            StaticCache { per_state: (0..lattice.len()).map(|_| OnceLock::new()).collect(), cells: (2 * n).pow(3) };
        Ok(Planner {
            scene,
            checker,
            lattice,
            motion,
            n,
            increments: increments(n, order),
            selection,
            header,
            reference,
            cache,
        })
    }

    fn robot(&self) -> &crate::robot::Robot {
        self.checker.robot()
    }

    /// Checks one IK solution: the 2π-equivalent nearest `reference` inside the limits, then
    /// singularity and collision.
    fn admit(&self, raw: &[f64; 6], reference: &[f64; 6]) -> std::result::Result<[f64; 6], Rejection> {
        let q =
            self.robot().nearest_equivalent(raw, reference).map_err(|j| Rejection::Limits { joint: j as u8 + 1 })?;
        check_configuration(&self.checker, &q, self.motion.singularity_eps)?;
        Ok(q)
    }

    /// Whether some IK solution of `pose` is valid; rejection reasons are added to `reasons` if given.
    fn pose_has_valid_config(&self, pose: &Isometry3<f64>, mut reasons: Option<&mut Reasons>) -> bool {
        let sols = self.robot().ik_raw(pose);
        if sols.is_empty() {
            if let Some(r) = reasons.as_deref_mut() {
                add_reason(r, &Rejection::NoIk);
            }
            return false;
        }
        let mut ok = false;
        for s in sols.iter() {
            match self.admit(&s.q, &s.q) {
                Ok(_) => {
                    ok = true;
                    if reasons.is_none() {
                        return true;
                    }
                }
                Err(why) => {
                    if let Some(r) = reasons.as_deref_mut() {
                        add_reason(r, &why);
                    }
                }
            }
        }
        ok
    }

    /// Valid configurations at a fixed pose: every in-limit IK solution (2π-equivalents listed) that
    /// is non-singular and collision-free, in IK order; and the reasons of the rejected ones.
    fn valid_configs(&self, pose: &Isometry3<f64>) -> (Vec<[f64; 6]>, Reasons) {
        let mut reasons = Reasons::new();
        self.pose_has_valid_config(pose, Some(&mut reasons));
        let eps = self.motion.singularity_eps;
        let configs = self
            .robot()
            .ik(pose)
            .into_iter()
            .map(|s| s.q)
            .filter(|q| check_configuration(&self.checker, q, eps).is_ok());
        (configs.collect(), reasons)
    }

    /// The orientations an accumulated RPY can take: `reference + (ix, iy, iz) · 180°/n`, aliases removed.
    fn orientation_grid(&self, reference: [f64; 3]) -> Vec<Candidate> {
        candidates(reference, &self.increments, self.n)
    }

    fn pose_at(&self, p: [f64; 3], c: &Candidate) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), c.rotation)
    }

    /// SPEC §5.1: whether some orientation of the grid has a valid configuration at `p`.
    fn position_reachable(&self, p: [f64; 3], grid: &[Candidate], reasons: Option<&mut Reasons>) -> bool {
        match reasons {
            None => grid.iter().any(|c| self.pose_has_valid_config(&self.pose_at(p, c), None)),
            Some(r) => {
                let mut any = false;
                for c in grid {
                    any |= self.pose_has_valid_config(&self.pose_at(p, c), Some(r));
                }
                any
            }
        }
    }

    /// Index of an accumulated RPY on the reference grid: `(rpy - reference) / (180°/n)` mod 2n per axis.
    fn grid_index(&self, rpy: [f64; 3]) -> usize {
        let two_n = 2 * self.n as i64;
        let step = std::f64::consts::PI / self.n as f64;
        let k = |a: usize| (((rpy[a] - self.reference[a]) / step).round() as i64).rem_euclid(two_n) as usize;
        (k(0) * two_n as usize + k(1)) * two_n as usize + k(2)
    }

    fn static_check(&self, state: usize, c: &Candidate) -> &StaticCheck {
        let cells =
            self.cache.per_state[state].get_or_init(|| (0..self.cache.cells).map(|_| OnceLock::new()).collect());
        cells[self.grid_index(c.rpy)].get_or_init(|| {
            let pose = self.pose_at(self.lattice.point(state), c);
            let sols = self.robot().ik_raw(&pose);
            if sols.is_empty() {
                return StaticCheck { any_valid: false, rejections: vec![Rejection::NoIk] };
            }
            let mut rejections = Vec::new();
            let mut any_valid = false;
            for s in sols.iter() {
                match self.admit(&s.q, &s.q) {
                    Ok(_) => any_valid = true,
                    Err(why) => rejections.push(why),
                }
            }
            StaticCheck { any_valid, rejections }
        })
    }

    /// Blocked states: obstacle centres / states inside obstacles, then (optionally) unreachable ones.
    fn blocked_mask(&self, keep: &[usize]) -> (Vec<bool>, usize, usize) {
        let world = self.checker.world();
        let mut blocked: Vec<bool> = (0..self.lattice.len())
            .map(|s| world.point_obstacle(&Point3::from(self.lattice.point(s))).is_some())
            .collect();
        let by_obstacles = blocked.iter().filter(|b| **b).count();
        let mut pruned = 0;
        if self.scene.planner.prune_unreachable {
            let grid = self.orientation_grid(self.reference);
            let unreachable: Vec<bool> = (0..self.lattice.len())
                .into_par_iter()
                .map(|s| {
                    !blocked[s] && !keep.contains(&s) && !self.position_reachable(self.lattice.point(s), &grid, None)
                })
                .collect();
            for (b, u) in blocked.iter_mut().zip(&unreachable) {
                if *u {
                    *b = true;
                    pruned += 1;
                }
            }
        }
        (blocked, by_obstacles, pruned)
    }

    /// One candidate at one node (eq. 11 constraints and the motion of SPEC §5.4).
    fn evaluate(&self, prev_pose: &Isometry3<f64>, prev_q: &[f64; 6], state: usize, c: &Candidate) -> Evaluated<'_> {
        let stat = self.static_check(state, c);
        let at_node = stat.rejections.as_slice();
        if !stat.any_valid {
            return Evaluated::Rejected { at_node, motions: Vec::new() };
        }
        let pose = self.pose_at(self.lattice.point(state), c);
        let robot = self.robot();
        match self.motion.interpolation {
            // The tracked branch fixes Θ(t) from Θ(t-1): one configuration per candidate.
            // Θ(t-1) is a placed node, so it passed `check_configuration` already.
            Interpolation::Cartesian => {
                match cartesian_motion_from_valid(&self.checker, &self.motion, prev_pose, prev_q, &pose) {
                    Ok(samples) => {
                        let q = *samples.last().expect("motion has samples");
                        Evaluated::Feasible { q, cost: robot.weighted_distance(&q, prev_q), samples }
                    }
                    Err(why) => Evaluated::Rejected { at_node, motions: vec![why] },
                }
            }
            Interpolation::Joint => {
                let mut best: Option<([f64; 6], Vec<[f64; 6]>, f64)> = None;
                let mut motions = Vec::new();
                for s in robot.ik_raw(&pose).iter() {
                    let Ok(q) = self.admit(&s.q, prev_q) else { continue };
                    match joint_motion(&self.checker, &self.motion, prev_q, &q) {
                        Ok(samples) => {
                            let cost = robot.weighted_distance(&q, prev_q);
                            if best.as_ref().is_none_or(|b| cost < b.2) {
                                best = Some((q, samples, cost));
                            }
                        }
                        Err(why) => motions.push(why),
                    }
                }
                match best {
                    Some((q, samples, cost)) => Evaluated::Feasible { q, samples, cost },
                    None => Evaluated::Rejected { at_node, motions },
                }
            }
        }
    }

    /// Algorithm 1 along `positions` (planning order) from the first node's orientation and configuration.
    fn phase2(
        &self,
        states: &[usize],
        positions: &[[f64; 3]],
        rpy0: [f64; 3],
        q0: [f64; 6],
    ) -> std::result::Result<Phase2Ok, Phase2Fail> {
        let mut nodes = vec![Placed { rpy: rpy0, q: q0 }];
        let mut segments = Vec::with_capacity(positions.len());
        let mut cost = 0.0;
        for t in 1..positions.len() {
            let prev = nodes[t - 1].clone();
            let prev_pose = pose_from_xyz_rpy(positions[t - 1], prev.rpy);
            let mut reasons = Reasons::new();
            let mut chosen: Option<(Candidate, [f64; 6], Samples, f64)> = None;
            for group in CandidateGroups::new(prev.rpy, &self.increments, self.n) {
                let results: Vec<Evaluated> =
                    group.par_iter().map(|c| self.evaluate(&prev_pose, &prev.q, states[t], c)).collect();
                for (c, r) in group.iter().zip(results) {
                    match r {
                        Evaluated::Feasible { q, samples, cost } => {
                            let better = match (&chosen, self.selection) {
                                (None, _) => true,
                                (Some(_), Selection::First) => false,
                                // Eq. 11; ties keep the earlier candidate.
                                (Some(b), Selection::Weighted) => cost < b.3 - COST_TIE,
                            };
                            if better {
                                chosen = Some((*c, q, samples, cost));
                            }
                        }
                        Evaluated::Rejected { at_node, motions } => {
                            for why in at_node.iter().chain(&motions) {
                                add_reason(&mut reasons, why);
                            }
                        }
                    }
                }
                if chosen.is_some() {
                    break;
                }
            }
            match chosen {
                Some((c, q, samples, step_cost)) => {
                    nodes.push(Placed { rpy: c.rpy, q });
                    segments.push(samples);
                    cost += step_cost;
                }
                None => return Err(Phase2Fail { depth: t, reasons }),
            }
        }
        Ok(Phase2Ok { nodes, segments, cost })
    }

    fn run(&self, mut progress: Option<&mut (dyn FnMut(PlanProgress) + Send)>) -> Result<Plan> {
        let t0 = Instant::now();
        let scene = self.scene;
        let p = &scene.planner;
        let start_idx = self.lattice.index_of(scene.start).expect("validated");
        let target_idx = self.lattice.index_of(scene.target).expect("validated");
        let deg3 = |v: [f64; 3]| [v[0].to_radians(), v[1].to_radians(), v[2].to_radians()];
        let target_rpy = deg3(scene.target_rpy_deg);
        let start_rpy = deg3(scene.start_rpy_deg);
        let mut phase1_time = 0.0;
        let mut metrics = empty_metrics(p.search);

        // Static checks of the two end points (SPEC §5.1: never pruned; infeasible ones fail at once).
        let t_static = Instant::now();
        let (fixed_pos, fixed_rpy, free_pos, fixed_kind, free_kind) = match scene.mode {
            Mode::Rpp => {
                (scene.target, target_rpy, scene.start, FailureKind::TargetInfeasible, FailureKind::StartInfeasible)
            }
            Mode::Fp => {
                (scene.start, start_rpy, scene.target, FailureKind::StartInfeasible, FailureKind::TargetInfeasible)
            }
        };
        let (mut first_configs, fixed_reasons) = self.valid_configs(&pose_from_xyz_rpy(fixed_pos, fixed_rpy));
        if first_configs.is_empty() {
            metrics.phase2_time_s = t_static.elapsed().as_secs_f64();
            metrics.total_time_s = t0.elapsed().as_secs_f64();
            return Err(self.failure(
                fixed_kind,
                format!(
                    "no valid configuration at the {} {:?} with rpy {:?}°: {}",
                    if scene.mode == Mode::Rpp { "target" } else { "start" },
                    fixed_pos,
                    if scene.mode == Mode::Rpp { scene.target_rpy_deg } else { scene.start_rpy_deg },
                    summarize(&fixed_reasons)
                ),
                vec![BlockedNode { position: fixed_pos, reasons: keyed(&fixed_reasons), failed_at: None }],
                metrics,
            ));
        }
        let grid = self.orientation_grid(self.reference);
        let mut free_reasons = Reasons::new();
        if !self.position_reachable(free_pos, &grid, Some(&mut free_reasons)) {
            metrics.phase2_time_s = t_static.elapsed().as_secs_f64();
            metrics.total_time_s = t0.elapsed().as_secs_f64();
            return Err(self.failure(
                free_kind,
                format!(
                    "no orientation of the posture grid has a valid configuration at the {} {:?}: {}",
                    if scene.mode == Mode::Rpp { "start" } else { "target" },
                    free_pos,
                    summarize(&free_reasons)
                ),
                vec![BlockedNode { position: free_pos, reasons: keyed(&free_reasons), failed_at: None }],
                metrics,
            ));
        }
        if scene.mode == Mode::Fp {
            // SPEC §5.5: start solutions by weighted distance to q = 0, ties by IK order (stable sort).
            let robot = self.robot();
            first_configs.sort_by(|a, b| {
                robot.weighted_distance(a, &[0.0; 6]).total_cmp(&robot.weighted_distance(b, &[0.0; 6]))
            });
        }

        let (mut blocked, _, _) = self.blocked_mask(&[start_idx, target_idx]);
        let mut phase2_time = t_static.elapsed().as_secs_f64();
        let (agent_start, goal) = match scene.mode {
            Mode::Rpp => (target_idx, start_idx),
            Mode::Fp => (start_idx, target_idx),
        };
        let mut blocked_nodes: Vec<BlockedNode> = Vec::new();

        for run in 0..=p.max_alternations {
            metrics.alternations = run;
            metrics.phase1.runs = run + 1;
            // Phase 1.
            let t1 = Instant::now();
            let problem = Phase1Problem { lattice: &self.lattice, blocked: &blocked, start: agent_start, goal };
            let outcome = self.phase1(&problem, run, &mut progress);
            phase1_time += t1.elapsed().as_secs_f64();
            metrics.phase1.time_s = phase1_time;
            metrics.phase1.optimal_length_m = astar::astar(&problem).ok().map(|p| p.length_m);
            metrics.phase1.min_steps = astar::min_steps(&problem);
            let (path, learning_curve) = match outcome {
                Ok((path, episodes, converged, curve)) => {
                    metrics.phase1.episodes = episodes;
                    metrics.phase1.converged_episode = converged;
                    (path, curve)
                }
                Err(e) => {
                    metrics.phase2_time_s = phase2_time;
                    metrics.total_time_s = t0.elapsed().as_secs_f64();
                    let kind = match e {
                        Phase1Error::NotConverged { .. } => FailureKind::Phase1NotConverged,
                        _ => FailureKind::Phase1NoPath,
                    };
                    let msg = if run == 0 {
                        format!("Phase 1: {e}")
                    } else {
                        format!("Phase 1 after {run} alternation(s): {e}")
                    };
                    return Err(self.failure(kind, msg, blocked_nodes, metrics));
                }
            };
            metrics.phase1.path_length_m = Some(path.length_m);
            let positions: Vec<[f64; 3]> = path.states.iter().map(|&s| self.lattice.point(s)).collect();

            // Phase 2 from every valid first configuration.
            let t2 = Instant::now();
            let rpy0 = if scene.mode == Mode::Rpp { target_rpy } else { start_rpy };
            let outcome = match scene.mode {
                Mode::Rpp => {
                    let results: Vec<_> =
                        first_configs.par_iter().map(|q0| self.phase2(&path.states, &positions, rpy0, *q0)).collect();
                    pick(self.robot(), results)
                }
                // SPEC §5.5: the first start configuration that yields a plan is kept.
                Mode::Fp => {
                    let mut fails = Vec::new();
                    let mut found = None;
                    for q0 in &first_configs {
                        match self.phase2(&path.states, &positions, rpy0, *q0) {
                            Ok(ok) => {
                                found = Some(ok);
                                break;
                            }
                            Err(f) => fails.push(f),
                        }
                    }
                    match found {
                        Some(ok) => Ok(ok),
                        None => Err(deepest(fails)),
                    }
                }
            };
            phase2_time += t2.elapsed().as_secs_f64();
            match outcome {
                Ok(ok) => {
                    metrics.phase2_time_s = phase2_time;
                    return Ok(self.build_plan(&positions, ok, metrics, learning_curve, t0));
                }
                Err(fail) => {
                    // SPEC §5.3: block the deepest failing node; the goal cannot be blocked, so its
                    // predecessor on the path is blocked instead.
                    let mut idx = fail.depth;
                    if idx == positions.len() - 1 {
                        idx -= 1;
                    }
                    let failed_at = (idx != fail.depth).then_some(positions[fail.depth]);
                    blocked_nodes.push(BlockedNode {
                        position: positions[idx],
                        reasons: keyed(&fail.reasons),
                        failed_at,
                    });
                    if idx == 0 {
                        metrics.phase2_time_s = phase2_time;
                        metrics.total_time_s = t0.elapsed().as_secs_f64();
                        return Err(self.failure(
                            FailureKind::MaxAlternations,
                            format!(
                                "the node next to the Phase-1 start fails and there is no node left to block between \
                                 {:?} and {:?}",
                                positions[0], positions[fail.depth]
                            ),
                            blocked_nodes,
                            metrics,
                        ));
                    }
                    blocked[path.states[idx]] = true;
                }
            }
        }
        metrics.phase2_time_s = phase2_time;
        metrics.total_time_s = t0.elapsed().as_secs_f64();
        Err(self.failure(
            FailureKind::MaxAlternations,
            format!(
                "Phase 2 found no feasible posture after {} alternation(s) (planner.max_alternations = {})",
                p.max_alternations, p.max_alternations
            ),
            blocked_nodes,
            metrics,
        ))
    }

    /// One Phase-1 run: the path, episodes, convergence episode and learning curve.
    #[allow(clippy::type_complexity)]
    fn phase1(
        &self,
        problem: &Phase1Problem<'_>,
        run: usize,
        progress: &mut Option<&mut (dyn FnMut(PlanProgress) + Send)>,
    ) -> std::result::Result<(LatticePath, usize, Option<usize>, Vec<EpisodeStats>), Phase1Error> {
        let p = &self.scene.planner;
        match p.search {
            SearchKind::Astar => astar::astar(problem).map(|path| (path, 0, None, Vec::new())),
            SearchKind::DynaQ | SearchKind::QLearning => {
                let params = DynaQParams {
                    episodes: p.episodes,
                    planning_steps: if p.search == SearchKind::QLearning { 0 } else { p.planning_steps },
                    alpha: p.alpha,
                    gamma: p.gamma(),
                    reward: p.reward,
                    episode_step_limit: p.episode_step_limit,
                    early_stop: p.early_stop,
                    // Each rerun draws a fresh stream, still fixed by the scene seed.
                    seed: self.scene.seed.wrapping_add(run as u64),
                };
                let out = match progress.as_deref_mut() {
                    Some(cb) => {
                        let mut forward = |pr: dyna_q::Progress| {
                            cb(PlanProgress {
                                run,
                                episode: pr.episode,
                                episodes: pr.episodes,
                                greedy_steps: pr.greedy_steps,
                            })
                        };
                        dyna_q::train(problem, &params, Some(&mut forward))?
                    }
                    None => dyna_q::train(problem, &params, None)?,
                };
                Ok((out.path, out.episodes_run, out.converged_episode, out.stats))
            }
        }
    }

    fn failure(&self, kind: FailureKind, message: String, blocked: Vec<BlockedNode>, metrics: Metrics) -> RppError {
        RppError::Planning(Box::new(PlanFailure { kind, message, blocked, header: self.header.clone(), metrics }))
    }

    fn build_plan(
        &self,
        positions: &[[f64; 3]],
        ok: Phase2Ok,
        mut metrics: Metrics,
        learning_curve: Vec<EpisodeStats>,
        t0: Instant,
    ) -> Plan {
        let scene = self.scene;
        // Execution order: start first. RPP planned from the target, so reverse it.
        let (pos, placed, segments): (Vec<[f64; 3]>, Vec<Placed>, Vec<Samples>) = match scene.mode {
            Mode::Rpp => (
                positions.iter().rev().cloned().collect(),
                ok.nodes.iter().rev().cloned().collect(),
                ok.segments.iter().rev().map(|s| s.iter().rev().cloned().collect()).collect(),
            ),
            Mode::Fp => (positions.to_vec(), ok.nodes.clone(), ok.segments.clone()),
        };
        let robot = self.robot();
        let nodes: Vec<Node> = pos
            .iter()
            .zip(&placed)
            .map(|(p, n)| Node { position: *p, rpy_deg: rpy_deg_wrapped(n.rpy), joints_deg: deg6(&n.q) })
            .collect();
        let trajectory: Vec<Sample> = segments
            .iter()
            .enumerate()
            .flat_map(|(k, seg)| seg.iter().map(move |q| Sample { segment: k, joints_deg: deg6(q) }))
            .collect();
        let all: Vec<[f64; 6]> = segments.iter().flatten().cloned().collect();
        let rpys: Vec<[f64; 3]> = placed.iter().map(|n| n.rpy).collect();
        let qs: Vec<[f64; 6]> = placed.iter().map(|n| n.q).collect();
        let (len, range, weighted, travel, posture) = path_metrics(robot, &pos, &rpys, &qs, &all);
        metrics.path_length_m = len;
        metrics.nodes = nodes.len();
        metrics.joint_range_deg = range.map(clean);
        metrics.mean_range_joints_1_3_deg = clean((range[0] + range[1] + range[2]) / 3.0);
        metrics.weighted_joint_motion_deg = clean(weighted);
        metrics.joint_travel_deg = travel.map(clean);
        metrics.posture_change_deg = posture;
        let tr = scene.target_rpy_deg;
        metrics.target_pose_error = pose_error(
            robot,
            qs.last().expect("plan has nodes"),
            scene.target,
            [tr[0].to_radians(), tr[1].to_radians(), tr[2].to_radians()],
        );
        metrics.total_time_s = t0.elapsed().as_secs_f64();
        Plan { header: self.header.clone(), nodes, trajectory, metrics, learning_curve }
    }
}

/// Costs closer than this (radians) are a tie: rounding must not decide between equal motions.
const COST_TIE: f64 = 1e-9;

/// Of the Phase-2 runs from each first configuration: the success with the least total eq. 11 motion,
/// ties (2π-equivalents of joint 6 move identically) to the first configuration nearer q = 0 by the
/// weights, then to the earlier one; else the deepest failure (ties: the earlier one).
fn pick(
    robot: &crate::robot::Robot,
    results: Vec<std::result::Result<Phase2Ok, Phase2Fail>>,
) -> std::result::Result<Phase2Ok, Phase2Fail> {
    let mut best: Option<Phase2Ok> = None;
    let mut fails = Vec::new();
    let home = |p: &Phase2Ok| robot.weighted_distance(&p.nodes[0].q, &[0.0; 6]);
    for r in results {
        match r {
            Ok(ok) => {
                let better = best.as_ref().is_none_or(|b| {
                    ok.cost < b.cost - COST_TIE || ((ok.cost - b.cost).abs() <= COST_TIE && home(&ok) < home(b))
                });
                if better {
                    best = Some(ok);
                }
            }
            Err(f) => fails.push(f),
        }
    }
    best.ok_or_else(|| deepest(fails))
}

fn deepest(fails: Vec<Phase2Fail>) -> Phase2Fail {
    let mut out: Option<Phase2Fail> = None;
    for f in fails {
        if out.as_ref().is_none_or(|o| f.depth > o.depth) {
            out = Some(f);
        }
    }
    out.expect("at least one first configuration was tried")
}

fn deg6(q: &[f64; 6]) -> [f64; 6] {
    q.map(|x| clean(x.to_degrees()))
}

fn summarize(r: &Reasons) -> String {
    if r.is_empty() {
        return "no candidate".into();
    }
    keyed(r).iter().map(|(k, v)| format!("{k} x{v}")).collect::<Vec<_>>().join(", ")
}

fn empty_metrics(search: SearchKind) -> Metrics {
    Metrics {
        path_length_m: 0.0,
        nodes: 0,
        alternations: 0,
        joint_range_deg: [0.0; 6],
        mean_range_joints_1_3_deg: 0.0,
        weighted_joint_motion_deg: 0.0,
        joint_travel_deg: [0.0; 6],
        posture_change_deg: Vec::new(),
        target_pose_error: PoseError::default(),
        phase1: Phase1Metrics {
            search,
            episodes: 0,
            converged_episode: None,
            optimal_length_m: None,
            min_steps: None,
            path_length_m: None,
            runs: 0,
            time_s: 0.0,
        },
        phase2_time_s: 0.0,
        total_time_s: 0.0,
    }
}

/// The plan's header; `selection` is the rule in force (FP always takes the first feasible).
fn header(scene: &Scene, selection: Selection) -> PlanHeader {
    let p = &scene.planner;
    PlanHeader {
        scene: scene.name.clone(),
        mode: scene.mode,
        start: StartInfo { position: scene.start, rpy_deg: (scene.mode == Mode::Fp).then_some(scene.start_rpy_deg) },
        target: TargetInfo { position: scene.target, rpy_deg: scene.target_rpy_deg },
        robot: RobotInfo::new(&scene.robot, p.collision_model, p.safety_factor, p.singularity_eps),
        planner: PlannerInfo {
            search: p.search,
            reward: p.reward,
            interpolation: p.interpolation,
            selection,
            motion_step_m: p.motion_step_m,
            max_joint_step_deg: p.max_joint_step_deg,
            seed: scene.seed,
            episodes: p.episodes,
            planning_steps: if p.search == SearchKind::QLearning { 0 } else { p.planning_steps },
            alpha: p.alpha,
            gamma: p.gamma(),
            posture_step_deg: p.posture_step_deg,
            lattice_step_m: scene.workspace.step,
            max_alternations: p.max_alternations,
        },
        obstacles: scene.obstacles.iter().map(ObstacleInfo::from).collect(),
    }
}

/// Reachability of one end point.
#[derive(Clone, Debug, PartialEq)]
pub struct Reachability {
    /// Position, metres.
    pub position: [f64; 3],
    /// Orientations tried (1 for the target in RPP; every posture candidate for the free start).
    pub orientations: usize,
    /// Orientations with at least one valid configuration.
    pub feasible_orientations: usize,
    /// IK solutions over all orientations tried.
    pub ik_solutions: usize,
    /// Of those, within the joint limits.
    pub within_limits: usize,
    /// Of those, also non-singular.
    pub non_singular: usize,
    /// Of those, also collision-free: the valid configurations.
    pub collision_free: usize,
}

/// What `rpp check` reports: the scene is valid, and how hard it looks.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneReport {
    /// Points per axis.
    pub lattice_dims: [usize; 3],
    /// States in all.
    pub lattice_states: usize,
    /// States blocked by obstacles.
    pub blocked_by_obstacles: usize,
    /// States blocked by `prune_unreachable` (0 when off).
    pub pruned_unreachable: usize,
    /// The start.
    pub start: Reachability,
    /// The target.
    pub target: Reachability,
}

/// Validates a scene and measures its reachability without planning.
pub fn check_scene(scene: &Scene) -> Result<SceneReport> {
    scene.validate()?;
    let planner = Planner::new(scene)?;
    let start_idx = planner.lattice.index_of(scene.start).expect("validated");
    let target_idx = planner.lattice.index_of(scene.target).expect("validated");
    let (_, by_obstacles, pruned) = planner.blocked_mask(&[start_idx, target_idx]);
    let grid = planner.orientation_grid(planner.reference);
    let deg3 = |v: [f64; 3]| [v[0].to_radians(), v[1].to_radians(), v[2].to_radians()];
    let fixed_start = [Candidate {
        increment: Increment([0, 0, 0]),
        rpy: deg3(scene.start_rpy_deg),
        rotation: nalgebra::UnitQuaternion::from_rotation_matrix(&crate::pose::rpy_to_rotation(deg3(
            scene.start_rpy_deg,
        ))),
    }];
    let fixed_target = [Candidate {
        increment: Increment([0, 0, 0]),
        rpy: deg3(scene.target_rpy_deg),
        rotation: nalgebra::UnitQuaternion::from_rotation_matrix(&crate::pose::rpy_to_rotation(deg3(
            scene.target_rpy_deg,
        ))),
    }];
    let (start_grid, target_grid): (&[Candidate], &[Candidate]) = match scene.mode {
        Mode::Rpp => (&grid, &fixed_target),
        Mode::Fp => (&fixed_start, &grid),
    };
    Ok(SceneReport {
        lattice_dims: planner.lattice.dims(),
        lattice_states: planner.lattice.len(),
        blocked_by_obstacles: by_obstacles,
        pruned_unreachable: pruned,
        start: planner.reachability(scene.start, start_grid),
        target: planner.reachability(scene.target, target_grid),
    })
}

impl Planner<'_> {
    fn reachability(&self, p: [f64; 3], grid: &[Candidate]) -> Reachability {
        let eps = self.motion.singularity_eps;
        let mut r = Reachability {
            position: p,
            orientations: grid.len(),
            feasible_orientations: 0,
            ik_solutions: 0,
            within_limits: 0,
            non_singular: 0,
            collision_free: 0,
        };
        for c in grid {
            let mut feasible = false;
            for s in self.robot().ik_raw(&self.pose_at(p, c)).iter() {
                r.ik_solutions += 1;
                let Ok(q) = self.robot().nearest_equivalent(&s.q, &s.q) else { continue };
                r.within_limits += 1;
                if self.robot().jacobian_det(&q).abs() <= eps {
                    continue;
                }
                r.non_singular += 1;
                if !self.checker.collides(&q) {
                    r.collision_free += 1;
                    feasible = true;
                }
            }
            r.feasible_orientations += usize::from(feasible);
        }
        r
    }
}
