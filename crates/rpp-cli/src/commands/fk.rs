//! `rpp fk`: the end-effector pose of a configuration.

use super::{arm_robot, num, nums, q_rad, warn_limits};
use crate::args::FkArgs;
use crate::{out, CliResult};
use rpp_core::plan::clean;
use rpp_core::pose::pose_to_array_deg;
use serde::Serialize;
use std::process::ExitCode;

/// The JSON of `rpp fk --json`.
#[derive(Serialize)]
struct PoseDoc {
    position: [f64; 3],
    rpy_deg: [f64; 3],
}

/// Runs `rpp fk`.
pub fn run(a: FkArgs) -> CliResult<ExitCode> {
    let robot = arm_robot(&a.arm)?;
    let q = q_rad(&a.joints_deg);
    warn_limits(&robot, &q);
    let p = pose_to_array_deg(&robot.fk(&q)).map(clean);
    if a.json {
        let doc = PoseDoc { position: [p[0], p[1], p[2]], rpy_deg: [p[3], p[4], p[5]] };
        out(&format!("{}\n", serde_json::to_string(&doc).expect("pose serialises")))?;
    } else {
        out(&format!(
            "position (m)   {}\nrpy (deg)      {}\n",
            nums(&p[..3], 6, "  "),
            p[3..].iter().map(|v| num(*v, 4)).collect::<Vec<_>>().join("  ")
        ))?;
    }
    Ok(ExitCode::SUCCESS)
}
