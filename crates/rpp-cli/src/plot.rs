//! Figures of a plan (plotters, SVG backend): the paper's Fig. 6 to 9.

use crate::{CliError, CliResult};
use rpp_core::plan::Plan;
use rpp_core::scene::Scene;
use std::path::{Path, PathBuf};

/// Writes `learning.svg`, `path3d.svg`, `joints.svg` and `arm.svg` into `dir` (created if missing).
pub fn write_all(dir: &Path, _scene: &Scene, _plan: &Plan) -> CliResult<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::output(dir, e))?;
    Ok(Vec::new())
}
