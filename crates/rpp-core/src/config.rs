//! The planner's settings (SPEC §6 `[planner]`, §5): every configuration enum and the
//! `[planner]` table with its defaults, in one place. It imports nothing from the crate, so any
//! module can name a setting without importing the module that implements it.

use serde::{Deserialize, Serialize};

/// Planning direction (SPEC §5, §5.5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Reverse path planning: Phase 1 from the target back to the start.
    #[default]
    Rpp,
    /// The forward planning baseline of §4.3 (SPEC §5.5).
    Fp,
}

/// The Phase-1 search.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SearchKind {
    /// Dyna-Q with `planning_steps` simulated updates per real step.
    #[default]
    DynaQ,
    /// Plain Q-learning (Dyna-Q with no simulated updates).
    QLearning,
    /// Exact A* on the lattice.
    Astar,
}

impl SearchKind {
    /// The name used in files and on the command line.
    pub fn as_str(&self) -> &'static str {
        match self {
            SearchKind::DynaQ => "dyna-q",
            SearchKind::QLearning => "q-learning",
            SearchKind::Astar => "astar",
        }
    }
}

/// How Phase 2 picks a candidate (SPEC §5.3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Selection {
    /// Least eq. 11 motion within the lowest feasible M.
    #[default]
    Weighted,
    /// First feasible candidate in order.
    First,
}

/// The finest `posture_step_deg` global Phase 2 accepts (n = 180°/step <= 6: its M table has
/// (2n)³ grid triples per orientation). An unset `phase2` with a finer step means greedy.
pub const GLOBAL_MIN_POSTURE_STEP_DEG: f64 = 30.0;

/// Which Phase 2 places the nodes of a Phase-1 path (SPEC §8.1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase2Kind {
    /// The least-cost placement of the whole path over the layered graph of SPEC §8.1 (eq. 11 plus
    /// `posture_weight_deg · M` per node), found exactly with lazy motion checks within a budget
    /// (greedy's result beyond it). The default (SPEC §8.1).
    #[default]
    Global,
    /// The paper's Algorithm 1 (SPEC §5.3): node by node, lowest M first, never revisited.
    Greedy,
}

impl Phase2Kind {
    /// The name used in scene files and the plan JSON.
    pub fn as_str(&self) -> &'static str {
        match self {
            Phase2Kind::Global => "global",
            Phase2Kind::Greedy => "greedy",
        }
    }
}

/// Default of [`PlannerConfig::posture_weight_deg`]: one posture increment (of `M`, SPEC §5.3) costs
/// as much as 5° of eq. 11 weighted joint motion. Big enough that between placements whose joint
/// motion differs by less than a few degrees the one with fewer posture changes wins (the paper's
/// preference for small posture changes, which greedy enforces absolutely by trying M = 0 first);
/// small enough that the search never buys a posture it would otherwise keep with tens of degrees of
/// extra joint motion, which is what eq. 11 is meant to minimise.
pub const DEFAULT_POSTURE_WEIGHT_DEG: f64 = 5.0;

/// The `[planner]` table, defaults as SPEC §6.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerConfig {
    /// Phase-1 search.
    pub search: SearchKind,
    /// Phase-1 reward.
    pub reward: Reward,
    /// Dyna-Q episodes `N_Q`.
    pub episodes: usize,
    /// Dyna-Q simulated updates per step `N_d`.
    pub planning_steps: usize,
    /// Learning rate α.
    pub alpha: f64,
    /// Discount γ; `None`: 0.9 with reward `paper`, 1.0 with `length`.
    pub gamma: Option<f64>,
    /// Posture increment 180°/n, degrees.
    pub posture_step_deg: f64,
    /// Singular when `|det J| <= singularity_eps`.
    pub singularity_eps: f64,
    /// Which centre segments envelop the arm (SPEC §4).
    pub collision_model: CollisionModel,
    /// Safety factor k >= 1.
    pub safety_factor: f64,
    /// How the end-effector moves between nodes (SPEC §5.4).
    pub interpolation: Interpolation,
    /// Phase-2 selection.
    pub selection: Selection,
    /// Motion sample spacing, metres.
    pub motion_step_m: f64,
    /// Largest joint change between samples, degrees.
    pub max_joint_step_deg: f64,
    /// Block lattice states no candidate orientation can occupy, before Phase 1.
    pub prune_unreachable: bool,
    /// Cap on the steps of one episode.
    pub episode_step_limit: usize,
    /// Stop Dyna-Q once converged.
    pub early_stop: bool,
    /// Limit on Phase-1 reruns.
    pub max_alternations: usize,
    /// Post-processing of the placed path (SPEC §8.6).
    pub smoothing: Smoothing,
    /// Radius of the corner blends of the tool path, metres (SPEC §8.6); 0: sharp corners.
    pub blend_radius_m: f64,

    /// How a motion between samples is judged (SPEC §8.5; default certified).
    pub motion_check: MotionCheck,
    /// Halvings of one interval before the clearance certificate rejects it (SPEC §8.5; default 8).
    pub certify_depth: u32,
    /// Whether non-adjacent capsules of the arm must not touch (SPEC §8.5). `None`: the robot's
    /// default, [`PlannerConfig::self_collision_for`].
    pub self_collision: Option<bool>,

    /// Phase 2: `global` (SPEC §8.1, default) or `greedy` (§5.3, the paper's Algorithm 1).
    pub phase2: Phase2Kind,
    /// Global Phase 2 only: cost of one posture increment (one step of 180°/n about one axis, the
    /// unit of `M`, SPEC §5.3) in degrees of eq. 11 weighted joint motion; `>= 0`. See
    /// [`DEFAULT_POSTURE_WEIGHT_DEG`] for the default's reason.
    pub posture_weight_deg: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            search: SearchKind::DynaQ,
            reward: Reward::Paper,
            episodes: 10_000,
            planning_steps: 80,
            alpha: 0.05,
            gamma: None,
            posture_step_deg: 45.0,
            singularity_eps: 1e-3,
            collision_model: CollisionModel::Full,
            safety_factor: 1.0,
            interpolation: Interpolation::Cartesian,
            selection: Selection::Weighted,
            motion_step_m: 0.1,
            max_joint_step_deg: 10.0,
            prune_unreachable: true,
            episode_step_limit: 1000,
            early_stop: false,
            max_alternations: 20,
            smoothing: Smoothing::None,
            blend_radius_m: 0.0,

            motion_check: MotionCheck::Certified,
            certify_depth: 8,
            self_collision: None,

            phase2: Phase2Kind::Global,
            posture_weight_deg: DEFAULT_POSTURE_WEIGHT_DEG,
        }
    }
}

impl PlannerConfig {
    /// γ in force: the explicit one, else 0.9 for reward `paper` and 1.0 for `length`.
    pub fn gamma(&self) -> f64 {
        self.gamma.unwrap_or(match self.reward {
            Reward::Paper => 0.9,
            Reward::Length => 1.0,
        })
    }
    /// Simulated updates per real step in force: `planning_steps`, 0 for plain Q-learning.
    pub fn effective_planning_steps(&self) -> usize {
        if self.search == SearchKind::QLearning {
            0
        } else {
            self.planning_steps
        }
    }
    /// Self-collision in force for a robot given by `preset` (SPEC §8.5): the explicit setting, else
    /// true for every robot except the `paper-6dof` preset (whose 0.5 m capsules model the paper,
    /// which has no such test).
    pub fn self_collision_for(&self, preset: Option<&str>) -> bool {
        self.self_collision.unwrap_or(preset != Some("paper-6dof"))
    }
    /// n of `posture_step_deg = 180°/n`.
    pub fn posture_divisions(&self) -> usize {
        (180.0 / self.posture_step_deg).round() as usize
    }
}

/// The reward of SPEC §5.2.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reward {
    /// Eq. 7: +200 goal, -100 blocked, -5 out of box, +1 closer, -1 otherwise.
    #[default]
    Paper,
    /// Each step charged its length in steps (`-|s'-s|/step`), the goal move `+200 - |s'-s|/step`.
    Length,
}

/// How the end-effector moves between nodes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// Straight segment, orientation by slerp, IK on the continuing branch.
    #[default]
    Cartesian,
    /// Linear in joint space.
    Joint,
}

/// Which centre segments envelop the arm.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CollisionModel {
    /// Every offset of the chain: `O1→O2, O2→M2, M2→O3, O3→M3, M3→O4, O4→O5, O5→O6`.
    #[default]
    Full,
    /// The paper's five blocks: `O1→O2, O2→M2, O3→M3, O4→O5, O5→O6`.
    Paper,
}

/// Post-processing of the placed path after Phase 2 (SPEC §8.6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Smoothing {
    /// The lattice path of the paper, node by node.
    #[default]
    None,
    /// Greedy shortcuts: from each kept node, a direct motion to the farthest later node it reaches
    /// on the same branch (SPEC §8.6); the kept nodes keep their configurations.
    Shortcut,
}

impl Smoothing {
    /// The name used in files and the plan JSON.
    pub fn as_str(&self) -> &'static str {
        match self {
            Smoothing::None => "none",
            Smoothing::Shortcut => "shortcut",
        }
    }
}

/// How the motion between two consecutive samples is judged (SPEC §8.5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotionCheck {
    /// Clearance certificate: the joint-linear motion between samples is proven free.
    #[default]
    Certified,
    /// Every sample free (SPEC §5.4's letter).
    Sampled,
}
