//! The one error type of the crate.

use thiserror::Error;

/// Everything that can go wrong before planning starts: bad input, unsupported robots, files.
/// A planning failure is not an error but an outcome with data (`plan::Outcome::Failed`); this
/// module imports nothing from the crate, so every module can return it.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RppError {
    /// A scene file (or dictionary) is malformed. `key` is the dotted path of the offending key
    /// (`planner.episodes`), when one is known.
    #[error("{source_name}: {}{message}", key.as_ref().map(|k| format!("`{k}`: ")).unwrap_or_default())]
    Scene {
        /// The file the scene came from (or `<dict>` / `<string>`).
        source_name: String,
        /// Dotted key path, when the problem is at one key.
        key: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path as given.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// No preset of that name.
    #[error("unknown robot preset `{name}` (known: {known})")]
    UnknownPreset {
        /// What was asked for.
        name: String,
        /// Comma-separated list of presets.
        known: String,
    },
    /// The DH table is not one the analytic IK solves (neither three consecutive parallel axes
    /// nor a spherical wrist), or is otherwise malformed.
    #[error("unsupported robot: {0}")]
    UnsupportedRobot(String),
    /// An argument is out of its domain (wrong length, non-finite, negative radius...).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The caller stopped the plan (`planner::PlanOptions::cancel`).
    #[error("planning was cancelled")]
    Cancelled,
}

impl RppError {
    /// A scene error at one key.
    pub fn scene(source_name: impl Into<String>, key: impl Into<String>, message: impl Into<String>) -> Self {
        RppError::Scene { source_name: source_name.into(), key: Some(key.into()), message: message.into() }
    }
}

/// Result alias of the crate.
pub type Result<T, E = RppError> = std::result::Result<T, E>;
