//! `rpp view PLAN.json -o OUT.html` and `rpp plan --html`: the animated 3D viewer. The viewer is the
//! Python package's (`rpp.viz`, Plotly); the CLI only runs `PYTHON -m rpp.viz PLAN.json OUT.html`,
//! with `PYTHON` from the environment variable `RPP_PYTHON`, else `python3`.

use crate::args::ViewArgs;
use crate::{CliError, CliResult};
use std::path::Path;
use std::process::{Command, ExitCode};

/// Environment variable naming the Python interpreter that has `rpp[viz]` installed.
pub const PYTHON_ENV: &str = "RPP_PYTHON";

/// What to install when the viewer cannot run.
const INSTALL: &str = "the viewer is the Python package's: install it with `pip install \"rpp[viz]\"` \
                       (Plotly) for the interpreter in $RPP_PYTHON (default python3)";

/// Runs `rpp view`.
pub fn run(a: ViewArgs) -> CliResult<ExitCode> {
    crate::refuse_overwriting(&a.plan, &a.output, "-o", "the plan file")?;
    render_html(&a.plan, &a.output)?;
    Ok(ExitCode::SUCCESS)
}

/// Writes the viewer HTML of the plan JSON file `plan` to `html` (atomically, by `rpp.viz`).
/// An interpreter that cannot start, lacks `rpp.viz` or Plotly, or fails is a [`CliError::Output`]
/// (exit 2) quoting the viewer's own message and saying what to install.
pub fn render_html(plan: &Path, html: &Path) -> CliResult<()> {
    let python = std::env::var_os(PYTHON_ENV).unwrap_or_else(|| "python3".into());
    let shown = Path::new(&python).display().to_string();
    let result = Command::new(&python).args(["-m", "rpp.viz"]).arg(plan).arg(html).output();
    let output = result.map_err(|e| CliError::output(html, format!("cannot run {shown} ({e}); {INSTALL}")))?;
    if output.status.success() {
        return Ok(());
    }
    let stderr = String::from_utf8_lossy(&output.stderr);
    let last = stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("no message").trim();
    Err(CliError::output(html, format!("`{shown} -m rpp.viz` failed: {last}\n  {INSTALL}")))
}
