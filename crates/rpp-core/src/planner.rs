//! The reverse path planner of §3.1 (SPEC §5): Phase 1 on the lattice, Phase 2 posture and joint
//! selection from the target towards the start, alternating until a plan is found.
//! STUB: signatures are the contract; bodies are being written.

use crate::error::Result;
use crate::plan::Plan;
use crate::scene::Scene;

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
pub fn plan_with(_scene: &Scene, _options: PlanOptions<'_>) -> Result<Plan> {
    todo!("plan_with")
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
pub fn check_scene(_scene: &Scene) -> Result<SceneReport> {
    todo!("check_scene")
}
