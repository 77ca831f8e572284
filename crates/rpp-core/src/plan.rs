//! The plan (SPEC §7): what the planner returns, its metrics, and its JSON document `rpp-plan/1`.

use crate::collision::{Obstacle, Shape};
use crate::config::{
    CollisionModel, Interpolation, Mode, MotionCheck, Phase2Kind, Reward, SearchKind, Selection, Smoothing,
};
pub use crate::pose::clean;
use crate::pose::{pose_from_xyz_rpy, rpy_to_rotation, wrap_deg};
use crate::robot::{DhRowDeg, Robot, ToolCapsule};
use crate::search::dyna_q::EpisodeStats;
use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// The format tag of the plan JSON.
pub const FORMAT: &str = "rpp-plan/1";

/// The robot block: enough to check a plan on its own.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotInfo {
    /// Preset or scene name of the arm.
    pub name: String,
    /// Modified DH table.
    pub dh: Vec<DhRowDeg>,
    /// Capsule radius (of link 1; see `link_radii` for all).
    pub link_radius: f64,
    /// Capsule radius of each link 1..6.
    pub link_radii: [f64; 6],
    /// Eq. 11 weights.
    pub weights: [f64; 6],
    /// Which centre segments envelop the arm (SPEC §4: `full` or the paper's five blocks).
    pub collision_model: CollisionModel,
    /// Safety factor k.
    pub safety_factor: f64,
    /// Singular when `|det J| <= singularity_eps`, m³ (SPEC §8.4: the value used, scaled default
    /// or the scene's).
    pub singularity_eps: f64,
    /// World pose of DH frame 0 (SPEC §8.4; for a URDF arm the scene's `base` times the
    /// conversion's `urdf.dh_base`); absent when it is the identity.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base: Option<FrameInfo>,
    /// DH frame 6 -> TCP (for a URDF arm `urdf.dh_flange` times the scene's `tool`); absent when
    /// the identity.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tool: Option<FrameInfo>,
    /// Radius of the capsule O6 -> TCP, metres; absent when none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tool_radius: Option<f64>,
    /// Tool capsules in the tool frame; absent when none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tool_capsules: Option<Vec<ToolCapsule>>,
    /// The URDF the arm came from; absent for a preset or DH table.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub urdf: Option<UrdfInfo>,
    /// Per-joint speed limits the trajectory was timed with, deg/s (SPEC §8.6).
    pub max_velocity_deg_s: [f64; 6],
    /// Per-joint acceleration limits the trajectory was timed with, deg/s² (SPEC §8.6).
    pub max_acceleration_deg_s2: [f64; 6],

    /// With self-collision on (SPEC §8.5): the capsule pairs never tested against each other
    /// (adjacent, or at a distance fixed by the arm's design), as segment labels. Absent when off.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub self_collision_exempt: Option<Vec<[String; 2]>>,
}

/// A rigid transform as files give it: position (m) and SPEC §2 RPY (degrees).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameInfo {
    /// Metres.
    pub position: [f64; 3],
    /// Degrees, SPEC §2.
    pub rpy_deg: [f64; 3],
}

impl FrameInfo {
    /// The transform's position and RPY.
    pub fn new(t: &nalgebra::Isometry3<f64>) -> Self {
        let a = crate::pose::pose_to_array_deg(t);
        FrameInfo { position: [a[0], a[1], a[2]], rpy_deg: [clean(a[3]), clean(a[4]), clean(a[5])] }
    }
}

/// One moving joint of a URDF chain, fixed joints folded in (`robot::urdf::UrdfJoint`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UrdfJointInfo {
    /// URDF joint name.
    pub name: String,
    /// Joint frame in the previous moving joint's child link (in `base_link` for the first).
    pub origin: FrameInfo,
    /// Unit axis in the joint frame.
    pub axis: [f64; 3],
}

/// The URDF block of the robot (SPEC §8.4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UrdfInfo {
    /// The file as the scene names it.
    pub file: String,
    /// First link of the chain.
    pub base_link: String,
    /// Last link of the chain.
    pub tip_link: String,
    /// DH frame 0 in `base_link`.
    pub dh_base: FrameInfo,
    /// `tip_link` in DH frame 6.
    pub dh_flange: FrameInfo,
    /// The six moving joints from the base out.
    pub chain: Vec<UrdfJointInfo>,
    /// `tip_link` in the child link of the sixth joint.
    pub tip: FrameInfo,
}

impl RobotInfo {
    /// The block for an arm and its collision settings.
    pub fn new(robot: &Robot, collision_model: CollisionModel, safety_factor: f64, singularity_eps: f64) -> Self {
        RobotInfo {
            name: robot.name().to_string(),
            dh: robot.dh_deg().to_vec(),
            link_radius: robot.link_radii()[0],
            link_radii: *robot.link_radii(),
            weights: *robot.weights(),
            collision_model,
            safety_factor,
            singularity_eps,
            base: (!robot.base_is_identity()).then(|| FrameInfo::new(robot.base())),
            tool: (*robot.tool() != nalgebra::Isometry3::identity()).then(|| FrameInfo::new(robot.tool())),
            tool_radius: (robot.tool_radius() > 0.0).then_some(robot.tool_radius()),
            tool_capsules: (!robot.tool_capsules().is_empty()).then(|| robot.tool_capsules().to_vec()),
            urdf: robot.urdf_source().map(|u| UrdfInfo {
                file: u.file.clone(),
                base_link: u.base_link.clone(),
                tip_link: u.tip_link.clone(),
                dh_base: FrameInfo::new(&u.dh_base),
                dh_flange: FrameInfo::new(&u.dh_flange),
                chain: u
                    .chain
                    .joints
                    .iter()
                    .map(|j| UrdfJointInfo {
                        name: j.name.clone(),
                        origin: FrameInfo::new(&j.origin),
                        axis: [j.axis.x, j.axis.y, j.axis.z],
                    })
                    .collect(),
                tip: FrameInfo::new(&u.chain.tip),
            }),
            max_velocity_deg_s: robot.max_velocity().map(|v| clean(v.to_degrees())),
            max_acceleration_deg_s2: robot.max_acceleration().map(|a| clean(a.to_degrees())),

            self_collision_exempt: None,
        }
    }
}

/// The planner block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerInfo {
    /// Phase-1 search.
    pub search: SearchKind,
    /// Phase-1 reward.
    pub reward: Reward,
    /// Motion interpolation between nodes.
    pub interpolation: Interpolation,
    /// Phase-2 selection rule.
    pub selection: Selection,
    /// Sample spacing of motions, metres.
    pub motion_step_m: f64,
    /// Largest joint change between samples, degrees.
    pub max_joint_step_deg: f64,
    /// Post-processing after Phase 2 (SPEC §8.6); omitted when `none`.
    #[serde(skip_serializing_if = "is_no_smoothing", default)]
    pub smoothing: Smoothing,
    /// Corner blend radius, metres (SPEC §8.6); omitted when 0.
    #[serde(skip_serializing_if = "is_zero", default)]
    pub blend_radius_m: f64,
    /// RNG seed.
    pub seed: u64,
    /// Dyna-Q episodes.
    pub episodes: usize,
    /// Dyna-Q simulated updates per real step.
    pub planning_steps: usize,
    /// Dyna-Q learning rate α of eq. 2.
    pub alpha: f64,
    /// Discount γ of eq. 2 in force (0.9 with the paper reward, 1.0 with `length`, unless set).
    pub gamma: f64,
    /// Posture increment, degrees.
    pub posture_step_deg: f64,
    /// Lattice spacing, metres.
    pub lattice_step_m: f64,
    /// Limit on Phase-1 reruns.
    pub max_alternations: usize,
    /// How motions between samples were judged (SPEC §8.5: `certified` or `sampled`).
    pub motion_check: MotionCheck,
    /// Halvings of one interval before the clearance certificate gives up (SPEC §8.5).
    pub certify_depth: u32,
    /// Whether the arm's non-adjacent capsules were kept apart (SPEC §8.5).
    pub self_collision: bool,

    /// Phase 2 used (SPEC §8.1); written only for `global`, so a greedy plan (the paper's Algorithm
    /// 1) is the §7 document unchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase2: Option<Phase2Kind>,
    /// Global Phase 2: cost of one posture increment in degrees of eq. 11 motion; absent with greedy.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub posture_weight_deg: Option<f64>,
}

/// An obstacle as the plan JSON writes it (SPEC §7, §8.8): one primitive, world frame, metres. `name`
/// only when the scene gave one; `quat_xyzw` (ROS order) only for an oriented box (never for an
/// axis-aligned one, so such scenes write exactly what they always did) and always for a cylinder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum ObstacleInfo {
    /// A ball.
    Sphere {
        /// The obstacle's name.
        #[serde(skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Centre.
        center: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// A box.
    Box {
        /// The obstacle's name.
        #[serde(skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Centre.
        center: [f64; 3],
        /// Half edge lengths along the box's local axes.
        half_extents: [f64; 3],
        /// Orientation of the local axes, `[x, y, z, w]`; absent: axis-aligned.
        #[serde(skip_serializing_if = "Option::is_none")]
        quat_xyzw: Option<[f64; 4]>,
    },
    /// A cylinder about its local z.
    Cylinder {
        /// The obstacle's name.
        #[serde(skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Centre (midpoint of the axis).
        center: [f64; 3],
        /// Radius.
        radius: f64,
        /// Full length along the axis.
        length: f64,
        /// Orientation of the local axes, `[x, y, z, w]` (the axis is the rotated z).
        quat_xyzw: [f64; 4],
    },
    /// A capsule around segment `a`–`b`.
    Capsule {
        /// The obstacle's name.
        #[serde(skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// One end of the centre segment.
        a: [f64; 3],
        /// The other end.
        b: [f64; 3],
        /// Radius.
        radius: f64,
    },
}

impl From<&Obstacle> for ObstacleInfo {
    fn from(o: &Obstacle) -> Self {
        let name = o.name.clone();
        let quat = |r: &nalgebra::UnitQuaternion<f64>| [r.coords.x, r.coords.y, r.coords.z, r.coords.w];
        match &o.shape {
            Shape::Sphere { center, radius } => {
                ObstacleInfo::Sphere { name, center: (*center).into(), radius: *radius }
            }
            s @ Shape::Box { center, half_extents, rotation } => ObstacleInfo::Box {
                name,
                center: (*center).into(),
                half_extents: (*half_extents).into(),
                quat_xyzw: (!s.is_axis_aligned_box()).then(|| quat(rotation)),
            },
            Shape::Cylinder { center, radius, length, rotation } => ObstacleInfo::Cylinder {
                name,
                center: (*center).into(),
                radius: *radius,
                length: *length,
                quat_xyzw: quat(rotation),
            },
            Shape::Capsule { a, b, radius } => {
                ObstacleInfo::Capsule { name, a: (*a).into(), b: (*b).into(), radius: *radius }
            }
        }
    }
}

/// The start block: a position, and in FP mode the given orientation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartInfo {
    /// Position, metres.
    pub position: [f64; 3],
    /// Orientation (FP mode only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rpy_deg: Option<[f64; 3]>,
    /// The lattice point the start is joined to (SPEC §8.2), present when the start is off the
    /// lattice (of the last Phase-1 run, on failure).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anchor: Option<[f64; 3]>,
}

/// The target block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetInfo {
    /// Position, metres.
    pub position: [f64; 3],
    /// Orientation, degrees.
    pub rpy_deg: [f64; 3],
    /// The lattice point the target is joined to (SPEC §8.2), present when the target is off the
    /// lattice.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anchor: Option<[f64; 3]>,
}

/// What every plan document carries, success or failure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanHeader {
    /// The scene's `name` (the file stem when it has none).
    pub scene: String,
    /// `rpp` or `fp`.
    pub mode: Mode,
    /// The start: its position, and its orientation in FP mode (free in RPP).
    pub start: StartInfo,
    /// The target pose as the scene gives it.
    pub target: TargetInfo,
    /// The arm and collision settings.
    pub robot: RobotInfo,
    /// The planner settings in force (after overrides and FP's fixed rules).
    pub planner: PlannerInfo,
    /// The obstacles, expanded into primitives (a `spheres` entry is one sphere per centre).
    pub obstacles: Vec<ObstacleInfo>,
}

/// One node of the path, in execution order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Lattice position, metres.
    pub position: [f64; 3],
    /// Accumulated RPY (each angle wrapped to (-180, 180]), degrees; the orientation is `Rz Ry Rx` of it.
    pub rpy_deg: [f64; 3],
    /// Joint configuration, degrees.
    pub joints_deg: [f64; 6],
}

/// One trajectory sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Segment k runs from node k to node k+1.
    pub segment: usize,
    /// Joint configuration, degrees.
    pub joints_deg: [f64; 6],
    /// Time of the sample from the start, seconds, on the time-optimal parameterisation within the
    /// robot's speed limits (SPEC §8.6): 0 at the first sample, non-decreasing, the duration at
    /// the last. `None` (omitted) only if the timing failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t_s: Option<f64>,
    /// Joint velocities at `t_s`, deg/s, from the same timing (`q̇ = f'(s) ṡ`, exact on the timed
    /// path, not a finite difference). `None` (omitted) when `t_s` is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_deg_s: Option<[f64; 6]>,
    /// Joint accelerations at `t_s`, deg/s² (`q̈ = f'(s) s̈ + f''(s) ṡ²`; `s̈` is piecewise constant
    /// and this is the value of the piece that starts at or before `t_s`). `None` when `t_s` is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration_deg_s2: Option<[f64; 6]>,
    /// The sample lies on the corner blend (SPEC §8.6, `blend_radius_m > 0`) that rounds the corner
    /// at node `segment + 1`, not on the straight segment; omitted (false) everywhere else, so a
    /// plan without blends is unchanged. The samples of a segment that starts after a blend begin
    /// at the blend's end, not at the node.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub blend: bool,
}

/// How far the reached pose is from the target.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseError {
    /// Position error, metres.
    pub position_m: f64,
    /// Rotation error, degrees.
    pub rotation_deg: f64,
}

/// Phase-1 figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Phase1Metrics {
    /// The search used.
    pub search: SearchKind,
    /// Episodes run (of the last Phase-1 run; 0 for A*).
    pub episodes: usize,
    /// Convergence episode of the last run (`null` when it never converged or for A*).
    pub converged_episode: Option<usize>,
    /// A* optimum length on the final lattice, metres.
    pub optimal_length_m: Option<f64>,
    /// Fewest moves on the final lattice.
    pub min_steps: Option<usize>,
    /// Length of the Phase-1 path that was used, metres.
    pub path_length_m: Option<f64>,
    /// Phase-1 runs (1 + alternations).
    pub runs: usize,
    /// Time in Phase 1 over all runs, seconds.
    pub time_s: f64,
}

/// Global Phase 2's figures (SPEC §8.1, §8.8).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Phase2Metrics {
    /// Vertices, (orientation, Θ) pairs, of the graph of the last Phase-1 path (all layers); 0 when
    /// that graph was too large to search (more than `MAX_GRAPH_PAIRS` edges) and greedy placed it.
    pub vertices: usize,
    /// Edge checks the lazy searches asked for, summed over alternations (an edge answered from
    /// the motion cache counts too).
    pub edges_checked: usize,
    /// Distinct motions (§5.4) computed over the whole plan: the expensive part of the checks.
    pub motions: usize,
    /// Phase-1 paths placed by greedy Phase 2 instead: the search exceeded its budget, or the graph
    /// its size limit.
    pub greedy_fallbacks: usize,
    /// Cost of the placement of the last path (the search's, or greedy's after a fallback): Σ eq. 11
    /// plus `posture_weight_deg · M` per node, degrees; `null` when the plan failed.
    pub cost: Option<f64>,
}

/// Plan metrics (SPEC §7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Cartesian length of the node path, metres.
    pub path_length_m: f64,
    /// Number of nodes.
    pub nodes: usize,
    /// Phase-1 reruns caused by Phase-2 failures.
    pub alternations: usize,
    /// max - min of each joint over the trajectory, degrees.
    pub joint_range_deg: [f64; 6],
    /// Mean of the first three ranges.
    pub mean_range_joints_1_3_deg: f64,
    /// Eq. 11 objective summed over consecutive nodes, degrees.
    pub weighted_joint_motion_deg: f64,
    /// Summed absolute change of each joint along the trajectory, degrees.
    pub joint_travel_deg: [f64; 6],
    /// Rotation angle between consecutive node orientations, degrees.
    pub posture_change_deg: Vec<f64>,
    /// Reached pose vs the target.
    pub target_pose_error: PoseError,
    /// Phase-1 figures.
    pub phase1: Phase1Metrics,
    /// Time in Phase 2 (and pruning), seconds.
    pub phase2_time_s: f64,
    /// Global Phase 2's work and cost (SPEC §8.1); absent with greedy, whose work is one motion per
    /// candidate tried and whose cost is `weighted_joint_motion_deg`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase2: Option<Phase2Metrics>,
    /// Wall time of the whole plan, seconds.
    pub total_time_s: f64,
    /// Duration of the timed trajectory, seconds, from rest to rest (SPEC §8.6); `None` (omitted)
    /// on a failure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Largest `|q̇_j| / max_velocity_j` over the timed trajectory (≤ 1 up to rounding).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_velocity_ratio: Option<f64>,
    /// Largest `|q̈_j| / max_acceleration_j` over the timed trajectory (≤ 1 up to rounding).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_acceleration_ratio: Option<f64>,
    /// The path before smoothing, when `planner.smoothing` is not `none` (SPEC §8.6).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smoothing: Option<SmoothingMetrics>,
    /// What the corner blends did, when `planner.blend_radius_m > 0` (SPEC §8.6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blends: Option<BlendMetrics>,
}

/// Corner blends of the tool path (SPEC §8.6): of the plan's interior nodes, how many corners were
/// rounded and how many stayed sharp (the blend failed a check of SPEC §5.4/§8.5, or a neighbouring
/// segment has no length to blend along).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlendMetrics {
    /// `planner.blend_radius_m`, metres: no blended sample is farther than this from its corner node.
    pub radius_m: f64,
    /// Interior nodes (corners) of the plan.
    pub corners: usize,
    /// Corners rounded by a blend.
    pub blended: usize,
    /// Corners kept sharp.
    pub sharp: usize,
}

/// What smoothing changed: the placed path's figures before it (the plan's own metrics are after).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmoothingMetrics {
    /// Nodes before smoothing.
    pub nodes_before: usize,
    /// `path_length_m` before smoothing, metres.
    pub path_length_m_before: f64,
    /// `weighted_joint_motion_deg` before smoothing, degrees.
    pub weighted_joint_motion_deg_before: f64,
}

/// A successful plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Scene, robot, planner and obstacle blocks.
    pub header: PlanHeader,
    /// Nodes, start first.
    pub nodes: Vec<Node>,
    /// Samples, start first.
    pub trajectory: Vec<Sample>,
    /// Length, ranges, eq. 11 motion, pose error and timings (SPEC §7).
    pub metrics: Metrics,
    /// Per-episode statistics of the last Dyna-Q run (empty for A*): the paper's Fig. 6.
    pub learning_curve: Vec<EpisodeStats>,
}

/// The `kind` of a failed plan (SPEC §7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// No valid configuration at the target (out of reach, limits, singular, collision).
    TargetInfeasible,
    /// No valid configuration at the start.
    StartInfeasible,
    /// Phase 1 found no lattice path (start or goal walled off).
    Phase1NoPath,
    /// The greedy roll-out after training does not reach the goal.
    Phase1NotConverged,
    /// Phase 2 kept failing until `max_alternations` ran out.
    MaxAlternations,
}

impl FailureKind {
    /// The snake_case name of the JSON.
    pub fn as_str(&self) -> &'static str {
        match self {
            FailureKind::TargetInfeasible => "target_infeasible",
            FailureKind::StartInfeasible => "start_infeasible",
            FailureKind::Phase1NoPath => "phase1_no_path",
            FailureKind::Phase1NotConverged => "phase1_not_converged",
            FailureKind::MaxAlternations => "max_alternations",
        }
    }
}

/// A node Phase 2 could not place, with the count of each rejection reason.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlockedNode {
    /// Lattice position, metres.
    pub position: [f64; 3],
    /// Reason key (`no_ik`, `limits:j4`, `singular`, `collision:O2->M2`, `jump`) → count, over the
    /// candidates tried at the failing node (one count per rejected IK solution or motion).
    pub reasons: BTreeMap<String, usize>,
    /// Where Phase 2 failed, when that node (the Phase-1 goal) could not be blocked and its
    /// predecessor `position` was blocked instead.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed_at: Option<[f64; 3]>,
}

/// A planning failure: its kind, a message, the blocked nodes and the partial plan document.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanFailure {
    /// Which of the SPEC §7 failure kinds.
    pub kind: FailureKind,
    /// One sentence saying what failed and where (positions in metres).
    pub message: String,
    /// Nodes blocked along the way, in the order they were blocked.
    pub blocked: Vec<BlockedNode>,
    /// Header and whatever metrics were measured.
    pub header: PlanHeader,
    /// Metrics so far (path empty).
    pub metrics: Metrics,
}

impl fmt::Display for PlanFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "planning failed ({}): {}", self.kind.as_str(), self.message)?;
        if !self.blocked.is_empty() {
            write!(f, "\nblocked nodes:")?;
            for b in &self.blocked {
                let reasons: Vec<String> = b.reasons.iter().map(|(k, v)| format!("{k} x{v}")).collect();
                write!(
                    f,
                    "\n  [{}, {}, {}]: {}",
                    fmt_num(b.position[0]),
                    fmt_num(b.position[1]),
                    fmt_num(b.position[2]),
                    if reasons.is_empty() { "no candidate".to_string() } else { reasons.join(", ") }
                )?;
            }
        }
        Ok(())
    }
}

impl std::error::Error for PlanFailure {}

#[derive(Serialize)]
struct ErrorDoc<'a> {
    kind: FailureKind,
    message: &'a str,
    blocked: &'a [BlockedNode],
}

#[derive(Serialize)]
struct PlanDoc<'a> {
    format: &'static str,
    status: &'static str,
    error: Option<ErrorDoc<'a>>,
    #[serde(flatten)]
    header: &'a PlanHeader,
    nodes: &'a [Node],
    trajectory: &'a [Sample],
    metrics: &'a Metrics,
}

/// What [`Plan::from_json`] reads: the document of [`Plan::to_json`] (`error` and any other field
/// the header does not name are ignored).
#[derive(Deserialize)]
struct OwnedPlanDoc {
    format: String,
    status: String,
    #[serde(flatten)]
    header: PlanHeader,
    nodes: Vec<Node>,
    trajectory: Vec<Sample>,
    metrics: Metrics,
}

impl Plan {
    /// The plan of a document written by [`Plan::to_json`] (`format` [`FORMAT`], `status: "ok"`):
    /// `from_json(p.to_json())?.to_json() == p.to_json()`. The learning curve is not in the
    /// document; it comes back empty (Python's pickle carries it beside the JSON).
    pub fn from_json(text: &str) -> crate::error::Result<Plan> {
        let bad = |m: String| crate::error::RppError::InvalidInput(format!("not a plan document: {m}"));
        let doc: OwnedPlanDoc = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        if doc.format != FORMAT {
            return Err(bad(format!("`format` is {:?}, expected {FORMAT:?}", doc.format)));
        }
        if doc.status != "ok" {
            return Err(bad(format!("`status` is {:?}, expected \"ok\"", doc.status)));
        }
        Ok(Plan {
            header: doc.header,
            nodes: doc.nodes,
            trajectory: doc.trajectory,
            metrics: doc.metrics,
            learning_curve: Vec::new(),
        })
    }

    /// The tool point (world frame, metres) at every trajectory sample, by `robot`'s FK.
    pub fn tool_path(&self, robot: &Robot) -> Vec<[f64; 3]> {
        self.trajectory
            .iter()
            .map(|s| {
                let p = robot.fk(&s.joints_deg.map(f64::to_radians)).translation.vector;
                [p.x, p.y, p.z]
            })
            .collect()
    }

    /// The plan JSON of SPEC §7, pretty-printed.
    pub fn to_json(&self) -> String {
        let doc = PlanDoc {
            format: FORMAT,
            status: "ok",
            error: None,
            header: &self.header,
            nodes: &self.nodes,
            trajectory: &self.trajectory,
            metrics: &self.metrics,
        };
        serde_json::to_string_pretty(&doc).expect("plan serialises")
    }
}

/// What a planner call ends with (SPEC §7 `status`): a plan, or a failure that carries its kind,
/// the blocked nodes and the metrics measured on the way. Bad input is an error before planning,
/// never an outcome.
#[derive(Clone, Debug, PartialEq)]
// One per planner call, moved a few times: the size of a plan inline costs nothing measurable.
#[allow(clippy::large_enum_variant)]
pub enum Outcome {
    /// `status: "ok"`.
    Planned(Plan),
    /// `status: "failed"`.
    Failed(Box<PlanFailure>),
}

impl Outcome {
    /// The plan, or the failure as an error value.
    pub fn into_result(self) -> Result<Plan, Box<PlanFailure>> {
        match self {
            Outcome::Planned(p) => Ok(p),
            Outcome::Failed(f) => Err(f),
        }
    }
    /// The plan, if one was found.
    pub fn plan(&self) -> Option<&Plan> {
        match self {
            Outcome::Planned(p) => Some(p),
            Outcome::Failed(_) => None,
        }
    }
    /// The failure, if planning failed.
    pub fn failure(&self) -> Option<&PlanFailure> {
        match self {
            Outcome::Planned(_) => None,
            Outcome::Failed(f) => Some(f),
        }
    }
    /// Scene, robot, planner and obstacle blocks.
    pub fn header(&self) -> &PlanHeader {
        match self {
            Outcome::Planned(p) => &p.header,
            Outcome::Failed(f) => &f.header,
        }
    }
    /// The metrics (of the plan, or measured before the failure).
    pub fn metrics(&self) -> &Metrics {
        match self {
            Outcome::Planned(p) => &p.metrics,
            Outcome::Failed(f) => &f.metrics,
        }
    }
    /// The plan JSON of SPEC §7 for either status.
    pub fn to_json(&self) -> String {
        match self {
            Outcome::Planned(p) => p.to_json(),
            Outcome::Failed(f) => f.to_json(),
        }
    }
}

impl PlanFailure {
    /// The failed-plan JSON of SPEC §7 (`status: "failed"`, empty nodes and trajectory).
    pub fn to_json(&self) -> String {
        let doc = PlanDoc {
            format: FORMAT,
            status: "failed",
            error: Some(ErrorDoc { kind: self.kind, message: &self.message, blocked: &self.blocked }),
            header: &self.header,
            nodes: &[],
            trajectory: &[],
            metrics: &self.metrics,
        };
        serde_json::to_string_pretty(&doc).expect("plan serialises")
    }
}

fn fmt_num(x: f64) -> String {
    if x == x.round() {
        format!("{x:.0}")
    } else {
        format!("{x}")
    }
}

/// The path figures of SPEC §7 from nodes and trajectory (radians in, degrees out).
///
/// `node_q` and `node_rpy` are per node (execution order); `samples` is the whole trajectory.
pub fn path_metrics(
    robot: &Robot,
    positions: &[[f64; 3]],
    node_rpy: &[[f64; 3]],
    node_q: &[[f64; 6]],
    samples: &[[f64; 6]],
) -> (f64, [f64; 6], f64, [f64; 6], Vec<f64>) {
    let path_length_m = positions
        .windows(2)
        .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2) + (w[1][2] - w[0][2]).powi(2)).sqrt())
        .sum();
    let mut range = [0.0; 6];
    let mut travel = [0.0; 6];
    for j in 0..6 {
        let (lo, hi) =
            samples.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| (lo.min(q[j]), hi.max(q[j])));
        range[j] = if samples.is_empty() { 0.0 } else { (hi - lo).to_degrees() };
        travel[j] = samples.windows(2).map(|w| (w[1][j] - w[0][j]).abs()).sum::<f64>().to_degrees();
    }
    let weighted = node_q.windows(2).map(|w| robot.weighted_distance(&w[1], &w[0])).sum::<f64>().to_degrees();
    let posture = node_rpy
        .windows(2)
        .map(|w| {
            let a = UnitQuaternion::from_rotation_matrix(&rpy_to_rotation(w[0]));
            let b = UnitQuaternion::from_rotation_matrix(&rpy_to_rotation(w[1]));
            clean(a.angle_to(&b).to_degrees())
        })
        .collect();
    (path_length_m, range, weighted, travel, posture)
}

/// Position and rotation error of `q` against a target pose.
pub fn pose_error(robot: &Robot, q: &[f64; 6], target_xyz: [f64; 3], target_rpy: [f64; 3]) -> PoseError {
    let want = pose_from_xyz_rpy(target_xyz, target_rpy);
    let got = robot.fk(q);
    PoseError {
        position_m: (got.translation.vector - want.translation.vector).norm(),
        rotation_deg: got.rotation.angle_to(&want.rotation).to_degrees(),
    }
}

/// Degrees of an accumulated RPY triple, each wrapped to (-180, 180].
pub fn rpy_deg_wrapped(rpy: [f64; 3]) -> [f64; 3] {
    [clean(wrap_deg(rpy[0].to_degrees())), clean(wrap_deg(rpy[1].to_degrees())), clean(wrap_deg(rpy[2].to_degrees()))]
}

/// One row of a batch summary (SPEC §8.7: `summary.csv`, `summary.json`): a scene's status, error
/// kind and headline metrics. `status` is `ok`, `failed` (planned, no plan) or `invalid` (the scene
/// did not load; `message` says why and `scene` is empty).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// The scene file as given.
    pub file: String,
    /// The scene's name (empty when it did not load).
    pub scene: String,
    /// `ok`, `failed` or `invalid`.
    pub status: &'static str,
    /// The failure kind of SPEC §7, or `invalid_scene`.
    pub error_kind: Option<String>,
    /// The failure's or the load error's message.
    pub message: Option<String>,
    /// Tool path length, metres (0 without a plan).
    pub path_length_m: f64,
    /// Mean motion range of joints 1–3, degrees.
    pub mean_range_joints_1_3_deg: f64,
    /// Eq. 11 summed over the nodes, degrees.
    pub weighted_joint_motion_deg: f64,
    /// Phase-1 reruns.
    pub alternations: usize,
    /// Phase-1 time, seconds.
    pub phase1_time_s: f64,
    /// Phase-2 time, seconds.
    pub phase2_time_s: f64,
    /// Wall time of the plan, seconds.
    pub total_time_s: f64,
}

impl Summary {
    /// The columns of [`Summary::csv_row`].
    pub const CSV_HEADER: &'static str = "file,scene,status,error_kind,path_length_m,mean_range_joints_1_3_deg,\
weighted_joint_motion_deg,alternations,phase1_time_s,phase2_time_s,total_time_s";

    /// The row of a planned scene.
    pub fn of_outcome(file: &str, outcome: &Outcome) -> Self {
        let m = outcome.metrics();
        let (status, error_kind, message) = match outcome.failure() {
            None => ("ok", None, None),
            Some(f) => ("failed", Some(f.kind.as_str().to_string()), Some(f.message.clone())),
        };
        Summary {
            file: file.to_string(),
            scene: outcome.header().scene.clone(),
            status,
            error_kind,
            message,
            path_length_m: m.path_length_m,
            mean_range_joints_1_3_deg: m.mean_range_joints_1_3_deg,
            weighted_joint_motion_deg: m.weighted_joint_motion_deg,
            alternations: m.alternations,
            phase1_time_s: m.phase1.time_s,
            phase2_time_s: m.phase2_time_s,
            total_time_s: m.total_time_s,
        }
    }

    /// The row of a scene that did not load.
    pub fn invalid(file: &str, error: &crate::error::RppError) -> Self {
        Summary {
            file: file.to_string(),
            scene: String::new(),
            status: "invalid",
            error_kind: Some("invalid_scene".into()),
            message: Some(error.to_string()),
            path_length_m: 0.0,
            mean_range_joints_1_3_deg: 0.0,
            weighted_joint_motion_deg: 0.0,
            alternations: 0,
            phase1_time_s: 0.0,
            phase2_time_s: 0.0,
            total_time_s: 0.0,
        }
    }

    /// One CSV line (no newline) in [`Summary::CSV_HEADER`] order; text fields quoted.
    pub fn csv_row(&self) -> String {
        let q = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
        format!(
            "{},{},{},{},{},{},{},{},{},{},{}",
            q(&self.file),
            q(&self.scene),
            self.status,
            self.error_kind.as_deref().unwrap_or(""),
            self.path_length_m,
            self.mean_range_joints_1_3_deg,
            self.weighted_joint_motion_deg,
            self.alternations,
            self.phase1_time_s,
            self.phase2_time_s,
            self.total_time_s
        )
    }
}

fn is_no_smoothing(s: &Smoothing) -> bool {
    *s == Smoothing::None
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}
