//! The blocked lattice states before Phase 1 (SPEC §5.1): states inside an obstacle, and, with
//! `prune_unreachable`, states where no orientation of the posture grid has a valid configuration.

use super::phase2::pose_at;
use super::progress::Reporter;
use super::validity::{Reasons, Validity};
use super::Stage;
use crate::posture::Candidate;
use crate::problem::Problem;
use crate::search::BlockedStates;
use nalgebra::Point3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// SPEC §5.1: whether some orientation of the grid has a valid configuration at `p`; with `reasons`,
/// every rejected solution of every orientation is counted. Once `cancel` is set the scan stops and
/// the answer is `true` (a cancelled plan discards it).
pub(crate) fn position_reachable(
    validity: &Validity<'_>,
    p: [f64; 3],
    grid: &[Candidate],
    reasons: Option<&mut Reasons>,
    cancel: Option<&AtomicBool>,
) -> bool {
    let stop = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    match reasons {
        None => grid.iter().any(|c| stop() || validity.any_valid(&pose_at(p, c))),
        Some(r) => {
            let mut any = false;
            for c in grid {
                if stop() {
                    return true;
                }
                any |= validity.classify(&pose_at(p, c), r);
            }
            any
        }
    }
}

/// The states inside or on an obstacle (SPEC §5.1, §8.3).
pub(crate) fn obstacle_mask(problem: &Problem) -> Vec<bool> {
    let lattice = problem.lattice();
    let world = problem.world();
    (0..lattice.len()).map(|s| world.point_obstacle(&Point3::from(lattice.point(s))).is_some()).collect()
}

/// The blocked states, and how many were blocked by obstacles and by pruning. `keep` (the start and
/// the target) are never pruned. With `reporter`, pruning reports its progress by state and stops
/// pruning (leaving the rest unpruned) once the plan is cancelled.
pub(crate) fn blocked_mask(
    problem: &Problem,
    validity: &Validity<'_>,
    grid: &[Candidate],
    keep: &[usize],
    reporter: Option<&Reporter<'_>>,
) -> (Vec<bool>, usize, usize) {
    let lattice = problem.lattice();
    let mut blocked = obstacle_mask(problem);
    let by_obstacles = blocked.iter().filter(|b| **b).count();
    let mut pruned = 0;
    if problem.scene().planner.prune_unreachable {
        if let Some(r) = reporter {
            r.start(Stage::Prune, lattice.len());
        }
        let unreachable: Vec<bool> = (0..lattice.len())
            .into_par_iter()
            .map(|s| {
                if reporter.is_some_and(|r| r.cancelled()) {
                    return false;
                }
                let cancel = reporter.and_then(|r| r.cancel_flag());
                let u = !blocked[s]
                    && !keep.contains(&s)
                    && !position_reachable(validity, lattice.point(s), grid, None, cancel);
                if let Some(r) = reporter {
                    r.advance(Stage::Prune, 1);
                }
                u
            })
            .collect();
        if let Some(r) = reporter {
            r.finish(Stage::Prune);
        }
        for (b, u) in blocked.iter_mut().zip(&unreachable) {
            if *u {
                *b = true;
                pruned += 1;
            }
        }
    }
    (blocked, by_obstacles, pruned)
}

/// Memo of `unreachable` (SPEC §5.1) per lattice state, filled the first time a search asks
/// (SPEC §8.2: a fine lattice is only pruned where Phase 1 looks). A state's answer does not depend
/// on when it is asked, so a lazy search gets exactly the eager mask's path.
pub(crate) struct LazyPrune<'a> {
    validity: &'a Validity<'a>,
    lattice: &'a crate::lattice::Lattice,
    grid: &'a [Candidate],
    /// 0: not asked yet, 1: reachable (or exempt), 2: unreachable.
    memo: Vec<AtomicU8>,
    enabled: bool,
}

impl<'a> LazyPrune<'a> {
    /// A memo over `problem`'s lattice; `keep` (on-lattice start and target) are never pruned, and
    /// nothing is with `prune_unreachable = false` or `lazy = false` (the caller pruned eagerly).
    pub(crate) fn new(
        problem: &'a Problem,
        validity: &'a Validity<'a>,
        grid: &'a [Candidate],
        keep: &[usize],
        lazy: bool,
    ) -> Self {
        let enabled = lazy && problem.scene().planner.prune_unreachable;
        let len = if enabled { problem.lattice().len() } else { 0 };
        let memo: Vec<AtomicU8> = (0..len).map(|_| AtomicU8::new(0)).collect();
        for &s in keep.iter().filter(|&&s| s < len) {
            memo[s].store(1, Ordering::Relaxed);
        }
        LazyPrune { validity, lattice: problem.lattice(), grid, memo, enabled }
    }

    fn evaluate(&self, s: usize) -> bool {
        let unreachable = !position_reachable(self.validity, self.lattice.point(s), self.grid, None, None);
        self.memo[s].store(if unreachable { 2 } else { 1 }, Ordering::Relaxed);
        unreachable
    }

    /// Whether state `s` is pruned, evaluating it on first ask.
    pub(crate) fn pruned(&self, s: usize) -> bool {
        if !self.enabled {
            return false;
        }
        match self.memo[s].load(Ordering::Relaxed) {
            0 => self.evaluate(s),
            v => v == 2,
        }
    }

    /// Evaluates the states of `states` not asked yet, in parallel.
    pub(crate) fn prefetch(&self, states: &[usize]) {
        if !self.enabled {
            return;
        }
        let todo: Vec<usize> = states.iter().copied().filter(|&s| self.memo[s].load(Ordering::Relaxed) == 0).collect();
        match todo.len() {
            0 => {}
            1 => {
                self.evaluate(todo[0]);
            }
            _ => todo.par_iter().for_each(|&s| {
                self.evaluate(s);
            }),
        }
    }
}

/// The blocking Phase 1 sees: `base` (obstacles, nodes blocked by alternations, and for Dyna-Q the
/// eager pruning) or pruned on demand.
pub(crate) struct LazyBlocked<'m> {
    pub base: &'m [bool],
    pub prune: &'m LazyPrune<'m>,
}

impl BlockedStates for LazyBlocked<'_> {
    fn is_blocked(&self, s: usize) -> bool {
        self.base[s] || self.prune.pruned(s)
    }
    fn prefetch(&self, states: &[usize]) {
        let open: Vec<usize> = states.iter().copied().filter(|&s| !self.base[s]).collect();
        self.prune.prefetch(&open);
    }
}
