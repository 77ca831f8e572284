//! `rpp fk`: the end-effector pose of a configuration.

use super::{num, nums, q_rad, warn_limits};
use crate::args::FkArgs;
use crate::{out, CliResult};
use rpp_core::plan::clean;
use rpp_core::pose::pose_to_array_deg;
use rpp_core::Robot;
use std::process::ExitCode;

/// Runs `rpp fk`.
pub fn run(a: FkArgs) -> CliResult<ExitCode> {
    let robot = Robot::preset(&a.robot)?;
    let q = q_rad(&a.joints_deg);
    warn_limits(&robot, &q);
    let p = pose_to_array_deg(&robot.fk(&q)).map(clean);
    if a.json {
        let doc = serde_json::json!({ "position": &p[..3], "rpy_deg": &p[3..] });
        out(&format!("{doc}\n"))?;
    } else {
        out(&format!(
            "position (m)   {}\nrpy (deg)      {}\n",
            nums(&p[..3], 6, "  "),
            p[3..].iter().map(|v| num(*v, 4)).collect::<Vec<_>>().join("  ")
        ))?;
    }
    Ok(ExitCode::SUCCESS)
}
