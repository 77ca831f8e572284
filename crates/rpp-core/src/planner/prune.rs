//! The blocked lattice states before Phase 1 (SPEC §5.1): states inside an obstacle, and, with
//! `prune_unreachable`, states where no orientation of the posture grid has a valid configuration.

use super::phase2::pose_at;
use super::progress::Reporter;
use super::validity::{Reasons, Validity};
use super::Stage;
use crate::posture::Candidate;
use crate::problem::Problem;
use nalgebra::Point3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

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
    let world = problem.world();
    let mut blocked: Vec<bool> =
        (0..lattice.len()).map(|s| world.point_obstacle(&Point3::from(lattice.point(s))).is_some()).collect();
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
