//! `rpp ik`: every configuration within the limits that reaches a pose.

use super::{arm_robot, nums, q_deg};
use crate::args::IkArgs;
use crate::{err_out, out, CliResult, EXIT_NO_RESULT};
use rpp_core::pose::pose_from_array_deg;
use std::process::ExitCode;

/// Runs `rpp ik`. No solution is "no result" (exit 1), the empty list still printed.
pub fn run(a: IkArgs) -> CliResult<ExitCode> {
    let robot = arm_robot(&a.arm)?;
    let sols = robot.ik(&pose_from_array_deg(a.pose));
    let degs: Vec<[f64; 6]> = sols.iter().map(|s| q_deg(&s.q)).collect();
    if a.json {
        out(&format!("{}\n", serde_json::json!({ "solutions": degs })))?;
    } else if degs.is_empty() {
        err_out("no IK solution within the joint limits\n");
    } else {
        let mut text = format!("{} solution(s), joints in degrees:\n", degs.len());
        for (s, d) in sols.iter().zip(&degs) {
            text.push_str(&format!(
                "  branch {}  [{}]{}\n",
                s.branch,
                nums(d, 4, ", "),
                if s.singular { "  (near-singular)" } else { "" }
            ));
        }
        out(&text)?;
    }
    Ok(if degs.is_empty() { ExitCode::from(EXIT_NO_RESULT) } else { ExitCode::SUCCESS })
}
