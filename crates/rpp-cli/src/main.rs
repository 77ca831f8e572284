//! `rpp`: the command line front end. Thin by design: it parses arguments, calls `rpp-core` and
//! formats what comes back; every decision (kinematics, collision, planning, metrics) is the core's.

mod args;
mod commands;
mod plot;

use clap::Parser;
use rpp_core::plan::PlanFailure;
use rpp_core::RppError;
use std::error::Error;
use std::fmt;
use std::io::Write;
use std::process::ExitCode;

/// Exit status when there is no result: planning failed, or a pose has no IK solution.
pub const EXIT_NO_RESULT: u8 = 1;
/// Exit status of bad input: arguments, scene files, unknown presets, unwritable outputs.
pub const EXIT_BAD_INPUT: u8 = 2;

/// What a command can fail with. Each variant knows its exit status.
#[derive(Debug)]
pub enum CliError {
    /// Bad input, as the core reports it (exit 2).
    Core(RppError),
    /// Planning ran and failed (exit 1); the failure's paragraph is the whole message.
    PlanFailed(Box<PlanFailure>),
    /// An output file could not be written or drawn.
    Output {
        /// The file as given.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// Stdout was closed by its reader before the output was written (`rpp plan ... | head -c0`):
    /// exit 2 with a message, so that a lost output is never mistaken for a success (issue 19).
    BrokenPipe,
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Core(e) => write!(f, "{e}"),
            CliError::PlanFailed(e) => write!(f, "{e}"),
            CliError::Output { path, message } => write!(f, "{path}: {message}"),
            CliError::BrokenPipe => {
                write!(f, "<stdout>: closed by the reader before the output was written (broken pipe)")
            }
        }
    }
}

impl Error for CliError {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        match self {
            CliError::Core(e) => e.source(),
            _ => None,
        }
    }
}

impl From<RppError> for CliError {
    fn from(e: RppError) -> Self {
        CliError::Core(e)
    }
}

impl CliError {
    /// An output error from anything printable.
    pub fn output(path: &std::path::Path, message: impl fmt::Display) -> Self {
        CliError::Output { path: path.display().to_string(), message: message.to_string() }
    }

    fn exit_code(&self) -> ExitCode {
        match self {
            CliError::PlanFailed(_) => ExitCode::from(EXIT_NO_RESULT),
            _ => ExitCode::from(EXIT_BAD_INPUT),
        }
    }
}

/// Result of the commands.
pub type CliResult<T> = Result<T, CliError>;

/// Writes `text` to stdout; a reader that went away becomes [`CliError::BrokenPipe`] (exit 2 with a
/// message) instead of a panic or a silent success. (A stdout closed before `rpp` starts, `>&-`, is
/// reopened on `/dev/null` by Rust's runtime and so cannot be told from `>/dev/null`.)
pub fn out(text: &str) -> CliResult<()> {
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(text.as_bytes()).and_then(|_| stdout.flush()).map_err(|e| {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            CliError::BrokenPipe
        } else {
            CliError::Output { path: "<stdout>".into(), message: e.to_string() }
        }
    })
}

/// Writes `text` to the file `path` atomically: into a temporary file in the same folder, flushed
/// to disk, then renamed over `path`. A failure (full disk, no permission) leaves any old file
/// whole and no partial one behind.
pub fn write_atomic(path: &std::path::Path, text: &str) -> CliResult<()> {
    let name = path.file_name().ok_or_else(|| CliError::output(path, "is not a file name"))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp-{}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let written = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    written.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        CliError::output(path, e)
    })
}

/// Refuses an output path that names the same file as the input `input` (`rpp plan s.toml -o
/// s.toml` would replace the scene with its plan). An output that does not exist yet is never it.
pub fn refuse_overwriting_input(input: &std::path::Path, output: &std::path::Path, flag: &str) -> CliResult<()> {
    refuse_overwriting(input, output, flag, "the scene file")
}

/// [`refuse_overwriting_input`] for any input, named by `what` (`"the plan file"`) in the message.
/// Two spellings of one path that does not exist yet are refused too.
pub fn refuse_overwriting(input: &std::path::Path, output: &std::path::Path, flag: &str, what: &str) -> CliResult<()> {
    match (std::fs::canonicalize(input), std::fs::canonicalize(output)) {
        (Ok(a), Ok(b)) if a == b => {}
        _ if input == output => {}
        _ => return Ok(()),
    }
    Err(CliError::output(output, format!("{flag} would overwrite {what} {}; choose another path", input.display())))
}

/// Writes `text` to stderr, ignoring failures (there is nowhere left to report them).
pub fn err_out(text: &str) {
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

fn run(cli: args::Cli) -> CliResult<ExitCode> {
    match cli.command {
        args::Command::Fk(a) => commands::fk::run(a),
        args::Command::Ik(a) => commands::ik::run(a),
        args::Command::Collide(a) => commands::collide::run(a),
        args::Command::Plan(a) => commands::plan::run(a),
        args::Command::Check(a) => commands::check::run(a),
        args::Command::Paper(a) => commands::paper::run(a),
        args::Command::Batch(a) => commands::batch::run(a),
        args::Command::Generate(a) => commands::generate::run(a),
        args::Command::View(a) => commands::view::run(a),
    }
}

/// The message of an error followed by each cause that it does not already quote.
fn describe(e: &CliError) -> String {
    let mut msg = format!("error: {e}");
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !msg.contains(&text) {
            msg.push_str(&format!("\n  caused by: {text}"));
        }
        cause = c.source();
    }
    msg
}

fn main() -> ExitCode {
    let cli = match args::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout with status 0; usage errors to stderr with status 2.
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(EXIT_BAD_INPUT) } else { ExitCode::SUCCESS };
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            match &e {
                // The failure's own paragraph (kind, message, blocked nodes) is the whole story.
                CliError::PlanFailed(f) => err_out(&format!("{f}\n")),
                _ => err_out(&format!("{}\n", describe(&e))),
            }
            e.exit_code()
        }
    }
}
