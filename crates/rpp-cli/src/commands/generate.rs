//! `rpp generate`: random scenes from the core's generator (SPEC §8.7), one TOML file each.

use super::plan::write_file;
use crate::args::GenerateArgs;
use crate::{out, CliError, CliResult};
use rpp_core::generate::generate;
use std::process::ExitCode;

/// Runs `rpp generate`: writes `DIR/gen-<seed>-<index>.toml` for every scene.
pub fn run(a: GenerateArgs) -> CliResult<ExitCode> {
    let scenes = generate(&a.robot, a.count, a.seed, a.threads.map(|t| t as usize))?;
    std::fs::create_dir_all(&a.output).map_err(|e| CliError::output(&a.output, e))?;
    for s in &scenes {
        write_file(&a.output.join(format!("{}.toml", s.name)), &s.toml)?;
    }
    out(&format!("{} scenes ({}, seed {}) in {}\n", scenes.len(), a.robot, a.seed, a.output.display()))?;
    Ok(ExitCode::SUCCESS)
}
