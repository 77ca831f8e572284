//! The work budget of one plan (issue 19, item 10): an estimate, made before planning, of the work
//! the posture grid and the motion sampling ask for, with a soft bound (the plan runs, with a
//! warning for the caller to show) and a hard bound (the plan is refused, naming the key).
//!
//! The estimate counts *work units*, one per configuration test of the posture grid (IK at one
//! pose, limits, `|det J|`, collision) and [`UNITS_PER_MOTION_SAMPLE`] per motion sample (IK on the
//! tracked branch, checks, and the certificate). It is the worst case of two terms, which are the
//! ones that grow without limit as the settings get finer:
//!
//! - **pruning** (SPEC §5.1, when `prune_unreachable`): every lattice state against every
//!   orientation of the posture grid, `states · (2n)³` (an unreachable state tries them all);
//! - **Phase 2**, one pass over the nodes of a shortest lattice path: at each node every grid
//!   orientation with its motion, `nodes · (2n)³ · samples`, `samples` the motion samples of one
//!   lattice move (`max(⌈√3·step / motion_step_m⌉, ⌈180° / max_joint_step_deg⌉)`, at most the
//!   motion's own cap of 100,000).
//!
//! Measured on a 2-core machine (exp3, A*), a unit costs 1.5–5 µs: the paper's settings are 0.9 M
//! units (0.5 s), `posture_step_deg = 10` 78 M (2 min), `motion_step_m = 1e-3` 19 M (30 s).

use crate::error::{Result, RppError};
use crate::problem::{num, Problem};

/// Above this estimate a plan runs but the caller is warned (about half a minute or more).
pub const SOFT_WORK_UNITS: f64 = 1e7;
/// Above this estimate a plan is refused (about half an hour or more), naming the key that asks
/// for most of the work.
pub const HARD_WORK_UNITS: f64 = 2e9;
/// Work units of one motion sample, against 1 for one configuration test of the posture grid.
pub const UNITS_PER_MOTION_SAMPLE: f64 = 3.0;
/// Intervals of one motion at most (`motion`'s own cap).
const MAX_MOTION_SAMPLES: f64 = crate::motion::MAX_INTERVALS as f64;

/// The estimate of [`estimate_work`].
#[derive(Clone, Debug, PartialEq)]
pub struct WorkEstimate {
    /// Orientations of the posture grid, `(2n)³` for `posture_step_deg = 180°/n`.
    pub orientations: usize,
    /// Lattice states (`workspace`).
    pub lattice_states: usize,
    /// Nodes of a shortest lattice path from start to target (26-connected moves).
    pub nodes: usize,
    /// Motion samples of one diagonal lattice move.
    pub motion_samples: usize,
    /// Work units of pruning (0 with `prune_unreachable = false`).
    pub pruning_units: f64,
    /// Work units of one Phase-2 pass.
    pub phase2_units: f64,
    /// The scene key that asks for most of the work: `planner.posture_step_deg`,
    /// `planner.motion_step_m` or `planner.max_joint_step_deg`.
    pub key: &'static str,
}

impl WorkEstimate {
    /// Pruning and one Phase-2 pass, work units.
    pub fn total(&self) -> f64 {
        self.pruning_units + self.phase2_units
    }

    fn describe(&self, problem: &Problem) -> String {
        let p = &problem.scene().planner;
        format!(
            "posture_step_deg = {} gives {} orientations, over {} lattice states and {} path nodes with {} motion \
             samples per move (motion_step_m = {}, max_joint_step_deg = {}): an estimated {} work units",
            num(p.posture_step_deg),
            self.orientations,
            self.lattice_states,
            self.nodes,
            self.motion_samples,
            num(p.motion_step_m),
            num(p.max_joint_step_deg),
            sci(self.total())
        )
    }
}

/// A plan that will take long: the key to change and a sentence for the user.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkWarning {
    /// The scene key that asks for most of the work.
    pub key: &'static str,
    /// What the estimate is, the soft budget, and what to change.
    pub message: String,
}

fn sci(v: f64) -> String {
    format!("{v:.1e}")
}

/// The work a plan of `problem` is estimated to take (see the module docs).
pub fn estimate_work(problem: &Problem) -> WorkEstimate {
    let scene = problem.scene();
    let p = &scene.planner;
    let n = p.posture_divisions().max(1);
    let orientations = (2 * n).pow(3);
    let lattice = problem.lattice();
    let step = lattice.step();
    let moves = (0..3).map(|a| ((scene.target[a] - scene.start[a]) / step).abs().round() as usize).max().unwrap_or(0);
    let nodes = moves + 1;
    let by_length = (3f64.sqrt() * step / p.motion_step_m).ceil().clamp(1.0, MAX_MOTION_SAMPLES);
    let by_joint = (180.0 / p.max_joint_step_deg).ceil().clamp(1.0, MAX_MOTION_SAMPLES);
    let samples = by_length.max(by_joint);
    let pruning_units = if p.prune_unreachable { lattice.len() as f64 * orientations as f64 } else { 0.0 };
    let phase2_units = nodes as f64 * orientations as f64 * samples * UNITS_PER_MOTION_SAMPLE;
    // The key whose factor grew most beyond its value at the defaults (512 orientations, 18 samples).
    let grid_factor = orientations as f64 / 512.0;
    let key = if pruning_units >= phase2_units || grid_factor >= samples / 18.0 {
        "planner.posture_step_deg"
    } else if by_length >= by_joint {
        "planner.motion_step_m"
    } else {
        "planner.max_joint_step_deg"
    };
    WorkEstimate {
        orientations,
        lattice_states: lattice.len(),
        nodes,
        motion_samples: samples as usize,
        pruning_units,
        phase2_units,
        key,
    }
}

/// Checks the estimate against the budgets: `Err` (a scene error naming the key, the estimate and
/// the bound) above [`HARD_WORK_UNITS`]; above [`SOFT_WORK_UNITS`] one warning for the caller to
/// show (the CLI on stderr, Python with `warnings.warn`). [`super::plan_with`] and
/// [`super::plan_many`] refuse the same way before planning.
pub fn work_budget(problem: &Problem) -> Result<Vec<WorkWarning>> {
    let e = estimate_work(problem);
    let total = e.total();
    let src = problem.scene().source.as_str();
    if total > HARD_WORK_UNITS {
        return Err(RppError::scene(
            src,
            e.key,
            format!(
                "{}, above the hard budget of {} (about half an hour); coarsen {} (README, \"Work budget\")",
                e.describe(problem),
                sci(HARD_WORK_UNITS),
                e.key
            ),
        ));
    }
    if total > SOFT_WORK_UNITS {
        return Ok(vec![WorkWarning {
            key: e.key,
            message: format!(
                "{src}: `{}`: {}, above the soft budget of {} (about half a minute): this plan may take \
                 minutes; coarsen it to plan faster",
                e.key,
                e.describe(problem),
                sci(SOFT_WORK_UNITS)
            ),
        }]);
    }
    Ok(Vec::new())
}
