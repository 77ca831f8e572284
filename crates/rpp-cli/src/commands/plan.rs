//! `rpp plan`: plan a scene, write the plan JSON, the trajectory CSV and the figures, print a summary.

use super::{num, nums};
use crate::args::PlanArgs;
use crate::{err_out, out, CliError, CliResult};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rpp_core::config::Mode;
use rpp_core::plan::{Outcome, Plan};
use rpp_core::planner::{plan_with, PlanOptions, PlanProgress, Stage};
use rpp_core::Problem;
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;

/// Runs `rpp plan`. Planning failure: the failed-plan JSON is still written to `-o`, and the error
/// goes back to `main` (exit 1).
pub fn run(a: PlanArgs) -> CliResult<ExitCode> {
    for (flag, path) in [("-o", &a.output), ("--csv", &a.csv), ("--html", &a.html)] {
        if let Some(p) = path {
            crate::refuse_overwriting_input(&a.scene, p, flag)?;
        }
    }
    if let (Some(json), Some(html)) = (&a.output, &a.html) {
        crate::refuse_overwriting(json, html, "--html", "the plan JSON (-o)")?;
    }
    let problem = Problem::from_toml_file(&a.scene)?.with_overrides(&a.run.overrides()?)?;
    // The core's work estimate: refused above the hard budget, a warning above the soft one.
    super::warn_work_budget(&problem)?;
    let show_progress = !a.quiet && std::io::stderr().is_terminal();
    match run_planner(&problem, a.run.threads(), show_progress)? {
        Outcome::Planned(plan) => {
            let json = plan.to_json();
            if let Some(path) = &a.output {
                write_file(path, &json)?;
            }
            if let Some(path) = &a.csv {
                write_file(path, &trajectory_csv(&problem, &plan))?;
            }
            if let Some(dir) = &a.svg {
                crate::plot::write_all(dir, &problem, &plan)?;
            }
            if let Some(html) = &a.html {
                write_html(html, a.output.as_deref(), &json)?;
            }
            if a.json {
                out(&format!("{json}\n"))?;
            }
            if !a.quiet {
                let text = summary(&problem, &plan);
                if a.json {
                    err_out(&text);
                } else {
                    out(&text)?;
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Outcome::Failed(failure) => {
            let json = failure.to_json();
            if let Some(path) = &a.output {
                write_file(path, &json)?;
            }
            if let Some(html) = &a.html {
                write_html(html, a.output.as_deref(), &json)?;
            }
            if a.json {
                out(&format!("{json}\n"))?;
            }
            Err(CliError::PlanFailed(failure))
        }
    }
}

/// Calls the planner, with a progress bar on stderr when `show_progress`: Phase-1 episodes, pruned
/// lattice states, Phase-2 nodes.
fn run_planner(problem: &Problem, threads: Option<usize>, show_progress: bool) -> rpp_core::Result<Outcome> {
    if !show_progress {
        return plan_with(problem, PlanOptions { threads, ..PlanOptions::default() });
    }
    let global = problem.scene().planner.phase2 == rpp_core::config::Phase2Kind::Global;
    // The bar appears with the first report.
    let mut bar: Option<ProgressBar> = None;
    let mut last = (usize::MAX, None::<Stage>);
    let result = {
        let mut report = |p: PlanProgress| {
            let b = bar.get_or_insert_with(|| {
                // Configured while hidden, so the first frame already has its prefix.
                let b = ProgressBar::with_draw_target(Some(p.total as u64), ProgressDrawTarget::hidden());
                b.set_style(
                    // Short enough for an 80-column terminal.
                    ProgressStyle::with_template("{prefix} [{bar:24}] {pos}/{len} {msg} {elapsed}")
                        .expect("template is valid")
                        .progress_chars("=> "),
                );
                b
            });
            if (p.run, Some(p.stage)) != last {
                last = (p.run, Some(p.stage));
                b.set_length(p.total as u64);
                b.reset();
                let name = match p.stage {
                    Stage::Phase1 => "Phase 1",
                    Stage::Prune => "Pruning",
                    Stage::Phase2 => "Phase 2",
                };
                b.set_prefix(if p.run == 0 || p.stage == Stage::Prune {
                    name.to_string()
                } else {
                    format!("{name}, rerun {}", p.run)
                });
                b.set_draw_target(ProgressDrawTarget::stderr());
            }
            b.set_position(p.done as u64);
            b.set_message(match (p.stage, p.greedy_steps) {
                (Stage::Phase1, Some(s)) => format!("episodes, greedy path {s} moves"),
                (Stage::Phase1, None) => "episodes".into(),
                (Stage::Prune, _) => "states".into(),
                (Stage::Phase2, _) if global => "nodes + checks".into(),
                (Stage::Phase2, _) => "nodes".into(),
            });
        };
        plan_with(problem, PlanOptions { threads, progress: Some(&mut report), ..PlanOptions::default() })
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    result
}

/// `--html`: the viewer of the plan JSON `-o` wrote, or of `json` in a temporary file beside `html`.
fn write_html(html: &Path, written: Option<&Path>, json: &str) -> CliResult<()> {
    if let Some(plan) = written {
        return super::view::render_html(plan, html);
    }
    let mut name = std::ffi::OsString::from(".");
    name.push(html.file_name().ok_or_else(|| CliError::output(html, "is not a file name"))?);
    name.push(format!(".plan-{}.json", std::process::id()));
    let tmp = html.with_file_name(name);
    write_file(&tmp, json)?;
    let rendered = super::view::render_html(&tmp, html);
    let _ = std::fs::remove_file(&tmp);
    rendered
}

pub(crate) fn write_file(path: &Path, text: &str) -> CliResult<()> {
    crate::write_atomic(path, text)
}

/// One row per trajectory sample: segment, joints (degrees), end-effector position by the core's FK,
/// and the sample's time `t_s` (seconds; empty if the plan is untimed).
fn trajectory_csv(problem: &Problem, plan: &Plan) -> String {
    let mut s = String::from("sample,segment,j1_deg,j2_deg,j3_deg,j4_deg,j5_deg,j6_deg,x_m,y_m,z_m,t_s\n");
    let path = plan.tool_path(problem.robot());
    for (i, (smp, p)) in plan.trajectory.iter().zip(&path).enumerate() {
        s.push_str(&format!(
            "{i},{},{},{},{}\n",
            smp.segment,
            smp.joints_deg.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(","),
            nums(p, 9, ","),
            smp.t_s.map(|t| format!("{t}")).unwrap_or_default()
        ));
    }
    s
}

fn opt_num(x: Option<f64>, prec: usize, unit: &str) -> String {
    x.map(|v| format!("{}{unit}", num(v, prec))).unwrap_or_else(|| "-".into())
}

/// The paper's Table 2 (node, position, RPY, joints) and the metrics.
fn summary(problem: &Problem, plan: &Plan) -> String {
    let m = &plan.metrics;
    let mut t = format!(
        "scene `{}`: {} mode, {} search, seed {}\n\n",
        plan.header.scene,
        match plan.header.mode {
            Mode::Rpp => "reverse (RPP)",
            Mode::Fp => "forward (FP)",
        },
        plan.header.planner.search.as_str(),
        problem.scene().seed
    );
    t.push_str(&format!("{:>4}  {:<22}  {:<22}  {}\n", "node", "position (m)", "RPY (deg)", "joints (deg)"));
    for (i, n) in plan.nodes.iter().enumerate() {
        let (pos, rpy, q) = (nums(&n.position, 2, ", "), nums(&n.rpy_deg, 1, ", "), nums(&n.joints_deg, 1, ", "));
        t.push_str(&format!("{:>4}  {:<22}  {:<22}  [{q}]\n", i + 1, format!("[{pos}]"), format!("[{rpy}]")));
    }
    let p1 = &m.phase1;
    t.push('\n');
    let row = |k: &str, v: String| format!("{k:<26}{v}\n");
    t.push_str(&row(
        "path length",
        format!(
            "{} m  (A* optimum {}, fewest moves {})",
            num(m.path_length_m, 3),
            opt_num(p1.optimal_length_m, 3, " m"),
            p1.min_steps.map(|s| s.to_string()).unwrap_or_else(|| "-".into())
        ),
    ));
    t.push_str(&row("nodes", m.nodes.to_string()));
    t.push_str(&row("alternations", m.alternations.to_string()));
    t.push_str(&row("joint range (deg)", format!("[{}]", nums(&m.joint_range_deg, 1, ", "))));
    t.push_str(&row("mean range joints 1-3", format!("{}°", num(m.mean_range_joints_1_3_deg, 2))));
    t.push_str(&row(
        "weighted joint motion",
        format!("{}° (eq. 11 summed over nodes)", num(m.weighted_joint_motion_deg, 2)),
    ));
    t.push_str(&row("joint travel (deg)", format!("[{}]", nums(&m.joint_travel_deg, 1, ", "))));
    t.push_str(&row(
        "target pose error",
        format!("{} m, {}°", num(m.target_pose_error.position_m, 6), num(m.target_pose_error.rotation_deg, 4)),
    ));
    t.push_str(&row(
        "phase 1",
        format!(
            "{}: {} run(s), {} episodes in the last, converged at episode {}, {} s",
            p1.search.as_str(),
            p1.runs,
            p1.episodes,
            p1.converged_episode.map(|e| e.to_string()).unwrap_or_else(|| "-".into()),
            num(p1.time_s, 3)
        ),
    ));
    t.push_str(&row("phase 2", format!("{} s", num(m.phase2_time_s, 3))));
    t.push_str(&row("total", format!("{} s", num(m.total_time_s, 3))));
    t
}
