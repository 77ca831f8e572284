//! One module per subcommand; each has `run(args) -> CliResult<ExitCode>`. Shared formatting here.

pub mod batch;
pub mod check;
pub mod collide;
pub mod fk;
pub mod generate;
pub mod ik;
pub mod paper;
pub mod plan;
pub mod view;

use rpp_core::plan::clean;
use rpp_core::Robot;

/// `x` with `prec` decimals, without a distracting `-0.000`.
pub fn num(x: f64, prec: usize) -> String {
    let s = format!("{:.*}", prec, x);
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Numbers joined by `sep`, each with `prec` decimals.
pub fn nums(xs: &[f64], prec: usize, sep: &str) -> String {
    xs.iter().map(|x| num(*x, prec)).collect::<Vec<_>>().join(sep)
}

/// Degrees of a radian configuration, float noise rounded away (as the plan JSON does).
pub fn q_deg(q: &[f64; 6]) -> [f64; 6] {
    q.map(|v| clean(v.to_degrees()))
}

/// Radians of a degree configuration.
pub fn q_rad(q: &[f64; 6]) -> [f64; 6] {
    q.map(f64::to_radians)
}

/// The arm `--robot` names, or the URDF chain of `--urdf` (the core loads it, SPEC §8.4).
pub fn arm_robot(a: &crate::args::ArmArgs) -> crate::CliResult<Robot> {
    Ok(match (&a.urdf, &a.base_link, &a.tip_link) {
        (Some(file), Some(b), Some(t)) => rpp_core::robot::urdf::robot_from_urdf_tip(file, b, t)?,
        _ => Robot::preset(&a.robot)?,
    })
}

/// A stderr note when `q` (radians) lies outside the robot's joint limits; the computation goes on.
pub fn warn_limits(robot: &Robot, q: &[f64; 6]) {
    if let Some(j) = robot.first_limit_violation(q) {
        let dh = &robot.joints()[j];
        crate::err_out(&format!(
            "warning: joint {} = {}° lies outside its limits [{}°, {}°]\n",
            j + 1,
            num(q[j].to_degrees(), 3),
            num(dh.min.to_degrees(), 1),
            num(dh.max.to_degrees(), 1)
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_zero_prints_as_zero() {
        assert_eq!(num(-1e-12, 3), "0.000");
        assert_eq!(num(-0.5, 1), "-0.5");
        assert_eq!(num(2.0, 0), "2");
    }
}

/// The core's work estimate of `problem`: an error above the hard budget, a warning on stderr for
/// each soft one.
pub fn warn_work_budget(problem: &rpp_core::Problem) -> rpp_core::Result<()> {
    for w in rpp_core::planner::work_budget(problem)? {
        crate::err_out(&format!("warning: {}\n", w.message));
    }
    Ok(())
}
