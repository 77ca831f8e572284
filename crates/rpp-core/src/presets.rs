//! Built-in arms.

use crate::error::{Result, RppError};
use crate::robot::{DhJoint, Robot, PRESETS};

/// The paper's weights Ω (§4.1).
pub const PAPER_WEIGHTS: [f64; 6] = [1.0, 1.2, 1.2, 0.6, 0.2, 0.1];

/// The arm of the paper's Table 1 (SPEC §3).
pub fn paper_6dof() -> Robot {
    let j = [
        DhJoint::from_deg(0.0, 0.0, 0.0, 0.0, -180.0, 180.0),
        DhJoint::from_deg(90.0, 0.0, -1.14, 0.0, -160.0, 160.0),
        DhJoint::from_deg(0.0, -3.0, 1.14, 0.0, -160.0, 160.0),
        DhJoint::from_deg(0.0, -3.0, -1.06, 0.0, -180.0, 180.0),
        DhJoint::from_deg(90.0, 0.0, 1.14, 0.0, -180.0, 180.0),
        DhJoint::from_deg(-90.0, 0.0, 1.0, 0.0, -360.0, 360.0),
    ];
    Robot::new("paper-6dof", j, 0.5, PAPER_WEIGHTS).expect("paper arm is valid")
}

/// A built-in arm by name.
pub fn preset(name: &str) -> Result<Robot> {
    match name {
        "paper-6dof" => Ok(paper_6dof()),
        _ => Err(RppError::UnknownPreset { name: name.to_string(), known: PRESETS.join(", ") }),
    }
}
