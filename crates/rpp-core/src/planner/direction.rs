//! Everything reverse planning (RPP, SPEC §5) and the forward baseline (FP, §5.5) differ in, decided
//! once from the scene's mode: the rest of the planner asks the [`Direction`] and never the mode.

use crate::config::{Mode, Selection};
use crate::plan::FailureKind;
use crate::pose::deg3_to_rad;
use crate::posture::CandidateOrder;
use crate::problem::Problem;
use crate::robot::Robot;

/// One end of the path as the planner sees it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct End {
    /// Position, metres.
    pub position: [f64; 3],
    /// Lattice state, when the position is a lattice point (else it is joined to an anchor, SPEC §8.2).
    pub state: Option<usize>,
    /// Whether this end is the scene's start (else its target).
    pub is_start: bool,
    /// Its orientation as the scene gives it, degrees (the start's is used in FP only).
    pub rpy_deg: [f64; 3],
    /// The failure when no configuration there is valid.
    pub infeasible: FailureKind,
    /// `"start"` or `"target"`, for messages.
    pub name: &'static str,
}

/// How the first node's configurations are tried in Phase 2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FirstConfigs {
    /// RPP (SPEC §5.3): every valid target solution, keep the plan of least eq. 11 motion.
    BestOfAll,
    /// FP (SPEC §5.5): by weighted distance to q = 0 (ties by IK order), keep the first that plans.
    FirstThatPlans,
}

/// The planning direction.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Direction {
    /// Where Phase 1's agent starts and Phase 2 begins: the end whose orientation is fixed
    /// (the target in RPP, the start in FP).
    pub fixed: End,
    /// The Phase-1 goal, whose orientation is free (the start in RPP, the target in FP).
    pub free: End,
    /// The fixed end's orientation, radians: the reference of the posture grid.
    pub reference: [f64; 3],
    /// Candidate order of §5.3 (RPP) or plain lexicographic (FP).
    pub order: CandidateOrder,
    /// The selection rule in force (FP always takes the first feasible candidate).
    pub selection: Selection,
    /// How the first configurations are tried.
    pub first_configs: FirstConfigs,
    /// Whether planning order runs against execution order (RPP plans from the target).
    pub reversed: bool,
}

impl End {
    /// Its anchor candidates in order (SPEC §8.2; itself alone when on the lattice).
    pub(crate) fn anchor_candidates<'a>(&self, problem: &'a Problem) -> &'a [usize] {
        if self.is_start {
            problem.start_anchor_candidates()
        } else {
            problem.target_anchor_candidates()
        }
    }
}

impl Direction {
    pub(crate) fn new(problem: &Problem) -> Self {
        let s = problem.scene();
        let start = End {
            position: s.start,
            state: problem.start_state(),
            is_start: true,
            rpy_deg: s.start_rpy_deg,
            infeasible: FailureKind::StartInfeasible,
            name: "start",
        };
        let target = End {
            position: s.target,
            state: problem.target_state(),
            is_start: false,
            rpy_deg: s.target_rpy_deg,
            infeasible: FailureKind::TargetInfeasible,
            name: "target",
        };
        match s.mode {
            Mode::Rpp => Direction {
                fixed: target,
                free: start,
                reference: deg3_to_rad(target.rpy_deg),
                order: CandidateOrder::Symmetric,
                selection: s.planner.selection,
                first_configs: FirstConfigs::BestOfAll,
                reversed: true,
            },
            Mode::Fp => Direction {
                fixed: start,
                free: target,
                reference: deg3_to_rad(start.rpy_deg),
                order: CandidateOrder::Lexicographic,
                selection: Selection::First,
                first_configs: FirstConfigs::FirstThatPlans,
                reversed: false,
            },
        }
    }

    /// The first node's configurations in the order they are tried.
    pub(crate) fn order_first_configs(&self, robot: &Robot, configs: &mut [[f64; 6]]) {
        if self.first_configs == FirstConfigs::FirstThatPlans {
            // Stable sort: ties keep IK order.
            configs.sort_by(|a, b| {
                robot.weighted_distance(a, &[0.0; 6]).total_cmp(&robot.weighted_distance(b, &[0.0; 6]))
            });
        }
    }

    /// A planning-order sequence in execution order (start first).
    pub(crate) fn execution_order<T: Clone>(&self, planning: &[T]) -> Vec<T> {
        if self.reversed {
            planning.iter().rev().cloned().collect()
        } else {
            planning.to_vec()
        }
    }
}
