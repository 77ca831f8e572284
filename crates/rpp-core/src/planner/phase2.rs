//! Phase 2, greedy (SPEC §5.3, the paper's Algorithm 1, eq. 10–11): node by node from the fixed
//! end, the feasible (candidate, Θ) of the lowest posture-increment count M with the least eq. 11
//! motion (or the first feasible one), committed and never revisited.

use super::validity::{Reasons, Tally, Validity};
use super::{Context, Stage};
use crate::config::{Interpolation, Selection};
use crate::motion::{cartesian_motion_from_valid, joint_motion, Rejection};
use crate::pose::pose_from_xyz_rpy;
use crate::posture::Candidate;
use crate::robot::Robot;
use crate::rounding::round_to_i64;
use nalgebra::{Isometry3, Translation3};
use rayon::prelude::*;
use std::sync::OnceLock;

/// Costs closer than this (radians) are a tie: rounding must not decide between equal motions.
pub(crate) const COST_TIE: f64 = 1e-9;

/// A placed node, in planning order.
#[derive(Clone, Debug)]
pub(crate) struct Placed {
    /// Accumulated RPY, radians.
    pub rpy: [f64; 3],
    /// Joint configuration, radians.
    pub q: [f64; 6],
}

/// Phase 2 succeeded from one first configuration.
#[derive(Clone, Debug)]
pub(crate) struct Phase2Ok {
    /// Planning order.
    pub nodes: Vec<Placed>,
    /// `segments[t-1]`: joint samples from node t-1 to node t (planning order).
    pub segments: Vec<Vec<[f64; 6]>>,
    /// Σ eq. 11 over the nodes, radians.
    pub cost: f64,
}

/// Phase 2 failed: the node (planning-order index) where no candidate was feasible.
#[derive(Clone, Debug)]
pub(crate) struct Phase2Fail {
    pub depth: usize,
    pub reasons: Reasons,
}

/// The best (candidate, Θ(t), samples of the motion, eq. 11 cost) at a node so far.
type Chosen = (Candidate, [f64; 6], Vec<[f64; 6]>, f64);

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

/// Static validity of one (lattice state, grid orientation): IK at the node, limits, singularity and
/// collision. It does not depend on the previous node, and every first configuration and every
/// alternation asks it again, so it is computed once.
#[derive(Clone, Debug)]
struct StaticCheck {
    any_valid: bool,
    rejections: Vec<Rejection>,
}

/// [`StaticCheck`]s, filled lazily per node key (only states on some Phase-1 path are ever
/// touched), then per orientation of the reference grid. Keys are lattice states, plus two for
/// the off-lattice start and target (SPEC §8.2), whose positions never change within a plan.
pub(crate) struct StaticCache {
    per_state: Vec<OnceLock<Box<[OnceLock<StaticCheck>]>>>,
    /// `(2n)^3`: orientations of the grid of `180°/n` steps.
    cells: usize,
    n: usize,
    reference: [f64; 3],
}

impl StaticCache {
    pub(crate) fn new(states: usize, n: usize, reference: [f64; 3]) -> Self {
        StaticCache { per_state: (0..states).map(|_| OnceLock::new()).collect(), cells: (2 * n).pow(3), n, reference }
    }

    /// Index of an accumulated RPY on the reference grid: `(rpy - reference) / (180°/n)` mod 2n per axis.
    fn grid_index(&self, rpy: [f64; 3]) -> usize {
        let two_n = 2 * self.n as i64;
        let step = std::f64::consts::PI / self.n as f64;
        let k = |a: usize| round_to_i64((rpy[a] - self.reference[a]) / step).rem_euclid(two_n) as usize;
        (k(0) * two_n as usize + k(1)) * two_n as usize + k(2)
    }

    fn get(&self, validity: &Validity<'_>, state: usize, pose: &Isometry3<f64>, c: &Candidate) -> &StaticCheck {
        let cells = self.per_state[state].get_or_init(|| (0..self.cells).map(|_| OnceLock::new()).collect());
        cells[self.grid_index(c.rpy)].get_or_init(|| {
            let mut rejections = Vec::new();
            let mut any_valid = false;
            for v in validity.verdicts(pose) {
                match v {
                    Ok(_) => any_valid = true,
                    Err(why) => rejections.push(why),
                }
            }
            StaticCheck { any_valid, rejections }
        })
    }
}

/// The pose of a candidate orientation at a position.
pub(crate) fn pose_at(p: [f64; 3], c: &Candidate) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), c.rotation)
}

impl Context<'_> {
    /// One candidate at one node (eq. 11 constraints and the motion of SPEC §5.4).
    /// `key` names the node in the static cache (its lattice state, or a connector key of
    /// [`Context::node_keys`]); the pose is built from `position`.
    fn evaluate(
        &self,
        prev_pose: &Isometry3<f64>,
        prev_q: &[f64; 6],
        key: usize,
        position: [f64; 3],
        c: &Candidate,
    ) -> Evaluated<'_> {
        let pose = pose_at(position, c);
        let stat = self.cache.get(&self.validity, key, &pose, c);
        let at_node = stat.rejections.as_slice();
        if !stat.any_valid {
            return Evaluated::Rejected { at_node, motions: Vec::new() };
        }
        let robot = self.validity.robot();
        let checker = self.validity.checker();
        match self.motion.interpolation {
            // The tracked branch fixes Θ(t) from Θ(t-1): one configuration per candidate.
            // Θ(t-1) is a placed node, so it passed `check_configuration` already.
            Interpolation::Cartesian => {
                match cartesian_motion_from_valid(checker, &self.motion, prev_pose, prev_q, &pose) {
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
                    let Ok(q) = self.validity.admit(&s.q, prev_q) else { continue };
                    match joint_motion(checker, &self.motion, prev_q, &q) {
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

    /// Algorithm 1 along `positions` (planning order) from the first node's orientation and
    /// configuration; `keys[t]` is node t's static-cache key (its lattice state, or the key of an
    /// off-lattice end, SPEC §8.2).
    pub(crate) fn greedy(
        &self,
        keys: &[usize],
        positions: &[[f64; 3]],
        q0: [f64; 6],
    ) -> std::result::Result<Phase2Ok, Phase2Fail> {
        let rpy0 = self.direction.reference;
        let mut nodes = vec![Placed { rpy: rpy0, q: q0 }];
        let mut segments = Vec::with_capacity(positions.len());
        let mut cost = 0.0;
        // What this first configuration did on an earlier path with the same first nodes.
        let mut memo = self.greedy_memo.take(&q0, keys, positions);
        for t in 1..positions.len() {
            if let Some(step) = memo.reuse(t, keys, positions) {
                match step {
                    Ok((placed, samples, step_cost)) => {
                        nodes.push(placed.clone());
                        segments.push(samples.clone());
                        cost += step_cost;
                        self.reporter.advance(Stage::Phase2, 1);
                        continue;
                    }
                    Err(reasons) => {
                        let reasons = reasons.clone();
                        self.reporter.advance(Stage::Phase2, positions.len() - t);
                        self.greedy_memo.put(q0, memo, keys, positions);
                        return Err(Phase2Fail { depth: t, reasons });
                    }
                }
            }
            let prev = nodes[t - 1].clone();
            let prev_pose = pose_from_xyz_rpy(positions[t - 1], prev.rpy);
            let mut reasons = Tally::default();
            let mut chosen: Option<Chosen> = None;
            for group in self.groups.groups(prev.rpy) {
                // A cancelled plan fails here; `plan_with` discards the failure.
                if self.cancelled() {
                    return Err(Phase2Fail { depth: t, reasons: reasons.into_reasons() });
                }
                let results: Vec<Evaluated> = group
                    .par_iter()
                    .map(|c| {
                        if self.cancelled() {
                            return Evaluated::Rejected { at_node: &[], motions: Vec::new() };
                        }
                        self.evaluate(&prev_pose, &prev.q, keys[t], positions[t], c)
                    })
                    .collect();
                for (c, r) in group.iter().zip(results) {
                    match r {
                        Evaluated::Feasible { q, samples, cost } => {
                            let better = match (&chosen, self.direction.selection) {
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
                                reasons.add(why);
                            }
                        }
                    }
                }
                if chosen.is_some() {
                    break;
                }
            }
            // A cancelled evaluation is incomplete: it is not remembered.
            let cancelled = self.cancelled();
            match chosen {
                Some((c, q, samples, step_cost)) => {
                    let placed = Placed { rpy: c.rpy, q };
                    if !cancelled {
                        memo.record(t, Ok((placed.clone(), samples.clone(), step_cost)));
                    }
                    nodes.push(placed);
                    segments.push(samples);
                    cost += step_cost;
                }
                None => {
                    let reasons = reasons.into_reasons();
                    if !cancelled {
                        memo.record(t, Err(reasons.clone()));
                        self.greedy_memo.put(q0, memo, keys, positions);
                    }
                    // The nodes this first configuration will not reach count as done.
                    self.reporter.advance(Stage::Phase2, positions.len() - t);
                    return Err(Phase2Fail { depth: t, reasons });
                }
            }
            self.reporter.advance(Stage::Phase2, 1);
        }
        self.greedy_memo.put(q0, memo, keys, positions);
        Ok(Phase2Ok { nodes, segments, cost })
    }
}

/// What greedy Phase 2 placed at one node (or why nothing could be placed there).
type MemoStep = std::result::Result<(Placed, Vec<[f64; 6]>, f64), Reasons>;

/// One first configuration's greedy run on the last path it was run on: the path's node keys
/// and positions (bits), and what was decided at each node reached.
#[derive(Default)]
pub(crate) struct GreedyRun {
    keys: Vec<usize>,
    positions: Vec<[u64; 3]>,
    /// `steps[t - 1]`: node t.
    steps: Vec<MemoStep>,
    /// The new path has matched the remembered one so far.
    live: bool,
}

impl GreedyRun {
    /// The decision at node `t` (asked for t = 1, 2, … in turn) if the path's nodes `0..=t` are
    /// those of the remembered run: node t's placement is a function of node t-1's placement
    /// and the two nodes alone, so by induction it is the same. The first different node ends
    /// the reuse, and what the old run decided from there on is forgotten.
    fn reuse(&mut self, t: usize, keys: &[usize], positions: &[[f64; 3]]) -> Option<&MemoStep> {
        if self.live
            && (self.keys.get(t) != Some(&keys[t])
                || self.positions.get(t) != Some(&positions[t].map(f64::to_bits))
                || self.steps.len() < t)
        {
            self.live = false;
            self.steps.truncate(t - 1);
        }
        if self.live {
            self.steps.get(t - 1)
        } else {
            None
        }
    }

    /// Remembers the decision at node `t`, reached along the new path.
    fn record(&mut self, t: usize, step: MemoStep) {
        debug_assert!(!self.live && self.steps.len() == t - 1);
        self.steps.push(step);
    }
}

/// [`GreedyRun`]s per first configuration (its exact bits), kept across alternations: the next
/// Phase-1 path usually starts with the same nodes (only a node near the failing one is blocked),
/// and greedy placed those already.
#[derive(Default)]
pub(crate) struct GreedyMemo {
    runs: std::sync::Mutex<std::collections::HashMap<[u64; 6], GreedyRun>>,
}

impl GreedyMemo {
    /// The run of `q0` (taken out: a concurrent run of an equal configuration starts afresh),
    /// ready to be compared with a path whose first node is `keys[0]` at `positions[0]`.
    fn take(&self, q0: &[f64; 6], keys: &[usize], positions: &[[f64; 3]]) -> GreedyRun {
        let mut run =
            self.runs.lock().unwrap_or_else(|e| e.into_inner()).remove(&q0.map(f64::to_bits)).unwrap_or_default();
        run.live = run.keys.first() == Some(&keys[0]) && run.positions.first() == Some(&positions[0].map(f64::to_bits));
        if !run.live {
            run.steps.clear();
        }
        run
    }

    /// Puts back the run of `q0`, now on the path `keys`, `positions`.
    fn put(&self, q0: [f64; 6], mut run: GreedyRun, keys: &[usize], positions: &[[f64; 3]]) {
        run.keys = keys.to_vec();
        run.positions = positions.iter().map(|p| p.map(f64::to_bits)).collect();
        self.runs.lock().unwrap_or_else(|e| e.into_inner()).insert(q0.map(f64::to_bits), run);
    }
}

/// Of the Phase-2 runs from each first configuration: the success with the least total eq. 11 motion,
/// ties (2π-equivalents of joint 6 move identically) to the first configuration nearer q = 0 by the
/// weights, then to the earlier one; else the deepest failure (ties: the earlier one).
pub(crate) fn pick(
    robot: &Robot,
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

/// The failure that got furthest (ties: the earlier one).
pub(crate) fn deepest(fails: Vec<Phase2Fail>) -> Phase2Fail {
    let mut out: Option<Phase2Fail> = None;
    for f in fails {
        if out.as_ref().is_none_or(|o| f.depth > o.depth) {
            out = Some(f);
        }
    }
    out.expect("at least one first configuration was tried")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Problem;
    use crate::scene::Scene;

    /// Greedy on a path after other paths (the memo of earlier decisions in use) decides exactly
    /// what a fresh planner decides on it alone: exp3's paths of its three A* alternations, which
    /// share their first five and two nodes, each path again, and one sharing nothing.
    #[test]
    fn greedy_after_earlier_paths_equals_greedy_alone() {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes/exp3.toml");
        let problem = Problem::new(Scene::from_toml_file(path).expect("exp3 loads")).expect("exp3 is valid");
        let lattice = problem.lattice();
        let paths: [&[usize]; 5] = [
            &[456, 577, 686, 796, 906, 1016, 1127],
            &[456, 577, 686, 796, 906, 1017, 1127],
            &[456, 577, 688, 798, 908, 1018, 1127],
            &[456, 577, 686, 796, 906, 1016, 1127],
            &[455, 565, 675, 785, 896, 1006, 1127],
        ];
        let run = |ctx: &Context<'_>, states: &[usize]| {
            let d = &ctx.direction;
            let (mut first, _) = ctx.validity.valid_configs(&pose_from_xyz_rpy(d.fixed.position, d.reference));
            d.order_first_configs(problem.robot(), &mut first);
            let positions: Vec<[f64; 3]> = states.iter().map(|&s| lattice.point(s)).collect();
            format!("{:?}", ctx.place_greedy(states, &positions, &first).map(|ok| (ok.nodes, ok.segments, ok.cost)))
        };
        let shared = Context::new(&problem, None);
        let mut outcomes = Vec::new();
        for states in paths {
            let alone = run(&Context::new(&problem, None), states);
            assert_eq!(run(&shared, states), alone, "path {states:?}");
            outcomes.push(alone);
        }
        // The paths are not all alike: the memo had successes and failures to reuse.
        assert!(outcomes.iter().any(|o| o.starts_with("Ok")) && outcomes.iter().any(|o| o.starts_with("Err")));
    }
}
