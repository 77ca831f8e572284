//! `rpp batch`: plans many scenes on every core (SPEC §8.7) and writes one plan JSON per scene
//! plus `summary.csv` and `summary.json`. A failed plan is a result; a scene that does not load is
//! reported in the summaries (and makes the exit status 2) while the others still plan.

use super::plan::write_file;
use crate::args::BatchArgs;
use crate::{err_out, out, CliError, CliResult};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rpp_core::plan::Summary;
use rpp_core::planner::plan_many;
use rpp_core::scene::Overrides;
use rpp_core::Problem;
use std::collections::BTreeSet;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// Runs `rpp batch`: exit 0 when every scene loaded (whatever the plans), 2 when any did not.
pub fn run(a: BatchArgs) -> CliResult<ExitCode> {
    let mut overrides = Overrides::new();
    for s in &a.set {
        overrides.add_assignment(s)?;
    }
    std::fs::create_dir_all(&a.output).map_err(|e| CliError::output(&a.output, e))?;
    let loaded: Vec<(String, rpp_core::Result<Problem>)> = a
        .scenes
        .iter()
        .map(|p| {
            let problem = Problem::from_toml_file(p).and_then(|pr| pr.with_overrides(&overrides)).and_then(|pr| {
                // The core's work estimate: a scene above the hard budget does not load.
                super::warn_work_budget(&pr)?;
                Ok(pr)
            });
            (p.display().to_string(), problem)
        })
        .collect();
    let problems: Vec<Problem> = loaded.iter().filter_map(|(_, r)| r.as_ref().ok().cloned()).collect();

    let bar = (!a.quiet && std::io::stderr().is_terminal()).then(|| {
        let b = ProgressBar::with_draw_target(Some(problems.len() as u64), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template("plans [{bar:30}] {pos}/{len} scenes {elapsed}")
                .expect("template is valid")
                .progress_chars("=> "),
        );
        b
    });
    let report = |n: usize| {
        if let Some(b) = &bar {
            b.set_position(n as u64);
        }
    };
    let outcomes = plan_many(&problems, a.jobs.map(|j| j as usize), Some(&report))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let mut outcomes = outcomes.into_iter();
    let mut rows = Vec::new();
    let mut taken = BTreeSet::new();
    for ((file, loaded), path) in loaded.iter().zip(&a.scenes) {
        match loaded {
            Ok(_) => {
                let outcome = outcomes.next().expect("one outcome per loaded scene");
                write_file(&a.output.join(unique_name(path, &mut taken)), &outcome.to_json())?;
                rows.push(Summary::of_outcome(file, &outcome));
            }
            Err(e) => {
                err_out(&format!("error: {e}\n"));
                rows.push(Summary::invalid(file, e));
            }
        }
    }
    let mut csv = format!("{}\n", Summary::CSV_HEADER);
    for r in &rows {
        csv.push_str(&r.csv_row());
        csv.push('\n');
    }
    write_file(&a.output.join("summary.csv"), &csv)?;
    let json = serde_json::to_string_pretty(&rows).expect("summaries serialise");
    write_file(&a.output.join("summary.json"), &format!("{json}\n"))?;
    if !a.quiet {
        let count = |s: &str| rows.iter().filter(|r| r.status == s).count();
        out(&format!(
            "{} scenes: {} planned, {} failed, {} invalid; plans and summaries in {}\n",
            rows.len(),
            count("ok"),
            count("failed"),
            count("invalid"),
            a.output.display()
        ))?;
    }
    let all_loaded = rows.iter().all(|r| r.status != "invalid");
    Ok(if all_loaded { ExitCode::SUCCESS } else { ExitCode::from(crate::EXIT_BAD_INPUT) })
}

/// `<stem>.json`, or `<stem>-2.json`, ... when scenes of different folders share a stem.
fn unique_name(path: &std::path::Path, taken: &mut BTreeSet<String>) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let mut name = format!("{stem}.json");
    let mut k = 2;
    while !taken.insert(name.clone()) || name == "summary.json" {
        name = format!("{stem}-{k}.json");
        k += 1;
    }
    PathBuf::from(name)
}
