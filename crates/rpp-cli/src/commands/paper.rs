//! `rpp paper`: plans the paper's four bundled set-ups and prints them beside the figures the paper
//! reports (§4.3, Table 2, Fig. 8). The figures come from `rpp_core::paper`; this only lays them out.

use super::{num, nums};
use crate::args::PaperArgs;
use crate::{out, CliResult};
use rpp_core::paper::{PaperResult, TABLE_2};
use rpp_core::plan::{Outcome, Plan};
use rpp_core::planner::{plan_with, PlanOptions};
use rpp_core::Problem;
use std::process::ExitCode;

/// Runs `rpp paper`: exit 0 when all four plan, 1 when any fails (its row says why).
pub fn run(a: PaperArgs) -> CliResult<ExitCode> {
    let mut results: Vec<(&PaperResult, Result<Plan, String>)> = Vec::new();
    let overrides = a.run.overrides()?;
    for paper in &TABLE_2 {
        let path = a.scenes.join(format!("{}.toml", paper.scene));
        let problem = Problem::from_toml_file(&path)?.with_overrides(&overrides)?;
        let r = match plan_with(&problem, PlanOptions { threads: a.run.threads(), ..PlanOptions::default() })? {
            Outcome::Planned(p) => Ok(p),
            Outcome::Failed(f) => Err(format!("{} ({})", f.kind.as_str(), f.message)),
        };
        results.push((paper, r));
    }
    let mut text = table(&results);
    // Greedy (the paper's Algorithm 1) beside global Phase 2 (SPEC §8.1), same other settings.
    let mut side: Vec<(&str, Option<Plan>, Option<Plan>)> = Vec::new();
    for paper in &TABLE_2 {
        let path = a.scenes.join(format!("{}.toml", paper.scene));
        let mut by = Vec::new();
        for kind in ["greedy", "global"] {
            let mut o = overrides.clone();
            o.add_assignment(&format!("planner.phase2={kind}"))?;
            let problem = Problem::from_toml_file(&path)?.with_overrides(&o)?;
            by.push(
                match plan_with(&problem, PlanOptions { threads: a.run.threads(), progress: None, cancel: None })? {
                    Outcome::Planned(p) => Some(p),
                    Outcome::Failed(_) => None,
                },
            );
        }
        let global = by.pop().flatten();
        side.push((paper.scene, by.pop().flatten(), global));
    }
    text.push_str(&phase2_table(&side));
    out(&text)?;
    let failed = results.iter().any(|(_, r)| r.is_err());
    Ok(if failed { ExitCode::from(crate::EXIT_NO_RESULT) } else { ExitCode::SUCCESS })
}

fn table(results: &[(&PaperResult, Result<Plan, String>)]) -> String {
    let mut t = String::from(
        "The paper's four experiments (§4.3, Table 2, Fig. 8): the paper's figures beside rpp's.\n\
         Ranges are max - min of each joint over the motion, degrees.\n\n",
    );
    let head: Vec<String> = results.iter().map(|(p, _)| format!("{} ({})", p.column, p.scene)).collect();
    t.push_str(&format!("{:<24}", ""));
    for h in &head {
        t.push_str(&format!("{h:<30}"));
    }
    t.push('\n');
    t.push_str(&format!("{:<24}", ""));
    for _ in results {
        t.push_str(&format!("{:<15}{:<15}", "paper", "rpp"));
    }
    t.push('\n');
    let mut row = |name: &str, f: &dyn Fn(&PaperResult) -> String, g: &dyn Fn(&Plan) -> String| {
        t.push_str(&format!("{name:<24}"));
        for (p, r) in results {
            let ours = match r {
                Ok(plan) => g(plan),
                Err(_) => "failed".into(),
            };
            t.push_str(&format!("{:<15}{:<15}", f(p), ours));
        }
        t.push('\n');
    };
    row("nodes", &|p| p.positions.len().to_string(), &|q| q.nodes.len().to_string());
    row("path length (m)", &|p| num(p.length_m, 2), &|q| num(q.metrics.path_length_m, 2));
    row("Phase-1 runs", &|p| p.phase1_runs.map(|r| r.to_string()).unwrap_or("-".into()), &|q| {
        q.metrics.phase1.runs.to_string()
    });
    for j in 0..6 {
        row(&format!("range joint {} (deg)", j + 1), &|p| num(p.joint_range_deg[j], 1), &|q| {
            num(q.metrics.joint_range_deg[j], 1)
        });
    }
    row("mean range 1-3 (deg)", &|p| num(p.mean_range_joints_1_3_deg, 1), &|q| {
        num(q.metrics.mean_range_joints_1_3_deg, 1)
    });
    row("time (s)", &|p| p.time_s.map(|s| num(s, 0)).unwrap_or("-".into()), &|q| num(q.metrics.total_time_s, 3));
    for (p, r) in results {
        t.push_str(&format!(
            "\n{} ({}): node (start first), paper position / RPY, rpp position / RPY\n",
            p.column, p.scene
        ));
        match r {
            Err(msg) => t.push_str(&format!("  rpp failed: {msg}\n")),
            Ok(plan) => {
                let n = p.positions.len().max(plan.nodes.len());
                for i in 0..n {
                    let paper = match (p.positions.get(i), p.rpy_at_node(i)) {
                        (Some(pos), Some(rpy)) => format!("[{}] [{}]", nums(pos, 0, ", "), nums(&rpy, 0, ", ")),
                        _ => String::new(),
                    };
                    let ours = plan
                        .nodes
                        .get(i)
                        .map(|nd| format!("[{}] [{}]", nums(&nd.position, 0, ", "), nums(&nd.rpy_deg, 1, ", ")))
                        .unwrap_or_default();
                    t.push_str(&format!("  {:>2}  {paper:<34}{ours}\n", i + 1));
                }
            }
        }
    }
    t
}

/// Greedy and global Phase 2 per scene: mean range of joints 1–3, Σ eq. 11, alternations, length.
fn phase2_table(rows: &[(&str, Option<Plan>, Option<Plan>)]) -> String {
    let mut t = String::from(
        "\nPhase 2: greedy (the paper's Algorithm 1) and global (SPEC §8.1), the other settings as above.\n",
    );
    t.push_str(&format!(
        "{:<8}{:<10}{:>16}{:>16}{:>14}{:>12}\n",
        "scene", "phase2", "mean 1-3 (deg)", "eq. 11 (deg)", "alternations", "length (m)"
    ));
    for (scene, greedy, global) in rows {
        for (name, p) in [("greedy", greedy), ("global", global)] {
            match p {
                Some(p) => t.push_str(&format!(
                    "{scene:<8}{name:<10}{:>16}{:>16}{:>14}{:>12}\n",
                    num(p.metrics.mean_range_joints_1_3_deg, 1),
                    num(p.metrics.weighted_joint_motion_deg, 1),
                    p.metrics.alternations,
                    num(p.metrics.path_length_m, 2)
                )),
                None => t.push_str(&format!("{scene:<8}{name:<10}{:>16}\n", "failed")),
            }
        }
    }
    t
}
