//! Validity of a configuration and of the motion between two nodes (SPEC §5.4).
//! STUB: signatures are the contract; bodies are being written.

use crate::collision::CollisionChecker;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use std::fmt;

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

/// Parameters of validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionParams {
    /// Cartesian or joint interpolation.
    pub interpolation: Interpolation,
    /// Sample spacing along the segment, metres (default 0.1).
    pub step_m: f64,
    /// Largest joint change between two samples, radians (default 10°).
    pub max_joint_step: f64,
    /// Singular when `|det J| <= singularity_eps` (default 1e-3).
    pub singularity_eps: f64,
}

impl Default for MotionParams {
    fn default() -> Self {
        MotionParams {
            interpolation: Interpolation::Cartesian,
            step_m: 0.1,
            max_joint_step: 10f64.to_radians(),
            singularity_eps: 1e-3,
        }
    }
}

/// Why a configuration or a motion is invalid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rejection {
    /// The pose has no IK solution.
    NoIk,
    /// Joint `joint` (1-based) out of its limits.
    Limits {
        /// 1-based joint.
        joint: u8,
    },
    /// `|det J| <= ε`.
    Singular,
    /// A capsule touches an obstacle.
    Collision {
        /// Segment label, as `"O2->M2"`.
        label: &'static str,
        /// Obstacle index.
        obstacle: usize,
    },
    /// The joints still jump after 6 halvings.
    Jump,
}

impl Rejection {
    /// The reason key of the plan JSON (SPEC §7): `no_ik`, `limits:j4`, `singular`,
    /// `collision:O2->M2`, `jump`.
    pub fn key(&self) -> String {
        match self {
            Rejection::NoIk => "no_ik".into(),
            Rejection::Limits { joint } => format!("limits:j{joint}"),
            Rejection::Singular => "singular".into(),
            Rejection::Collision { label, .. } => format!("collision:{label}"),
            Rejection::Jump => "jump".into(),
        }
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejection::NoIk => write!(f, "no IK solution"),
            Rejection::Limits { joint } => write!(f, "joint {joint} out of its limits"),
            Rejection::Singular => write!(f, "singular configuration"),
            Rejection::Collision { label, obstacle } => write!(f, "link {label} touches obstacle {obstacle}"),
            Rejection::Jump => write!(f, "joint jump between samples"),
        }
    }
}

/// Limits, then `|det J| > ε`, then collision, at one configuration.
pub fn check_configuration(_checker: &CollisionChecker, _q: &[f64; 6], _eps: f64) -> Result<(), Rejection> {
    todo!("check_configuration")
}

/// Pose at fraction `s` in [0, 1] of the straight segment / slerp from `from` to `to`.
pub fn interpolate_pose(_from: &Isometry3<f64>, _to: &Isometry3<f64>, _s: f64) -> Isometry3<f64> {
    todo!("interpolate_pose")
}

/// Cartesian motion from configuration `q_from` (at pose `from`) to pose `to`: returns every
/// sample's configuration, first `q_from`, last the configuration reached at `to` on the tracked branch.
pub fn cartesian_motion(
    _checker: &CollisionChecker,
    _params: &MotionParams,
    _from: &Isometry3<f64>,
    _q_from: &[f64; 6],
    _to: &Isometry3<f64>,
) -> Result<Vec<[f64; 6]>, Rejection> {
    todo!("cartesian_motion")
}

/// Joint-space motion from `q_from` to `q_to`, collision-checked at the Cartesian density of
/// `params.step_m` (and no coarser than `max_joint_step`); returns the samples, both ends included.
pub fn joint_motion(
    _checker: &CollisionChecker,
    _params: &MotionParams,
    _q_from: &[f64; 6],
    _q_to: &[f64; 6],
) -> Result<Vec<[f64; 6]>, Rejection> {
    todo!("joint_motion")
}
