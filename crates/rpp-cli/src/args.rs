//! The command line: raw flags (clap derive; the `///` comments are the help text) and the parsers
//! of comma-separated number lists.

use clap::{Args, Parser, Subcommand, ValueEnum};
use rpp_core::config::SearchKind;
use rpp_core::scene::Overrides;
use std::path::PathBuf;

/// Reverse path planning for 6-joint arms: Dyna-Q on a lattice, then posture and joint selection
/// from the target back to the start.
///
/// Units: metres, and degrees for every angle on the command line and in files.
///
/// Exit status: 0 success, 1 no result (planning failed, or an IK pose has no solution),
/// 2 bad input (arguments, scene file, unknown preset).
#[derive(Debug, Parser)]
#[command(name = "rpp", version, about, long_about, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Forward kinematics: the end-effector pose of a joint configuration.
    Fk(FkArgs),
    /// Inverse kinematics: every joint configuration within the limits that reaches a pose.
    Ik(IkArgs),
    /// Whether the arm of a scene collides at a configuration, and the clearance of each link.
    Collide(CollideArgs),
    /// Plans a scene: writes the plan JSON and prints a summary (nodes and metrics).
    Plan(PlanArgs),
    /// Validates a scene and reports the lattice and the reachability of start and target, without planning.
    Check(CheckArgs),
    /// Plans many scenes at once: one plan JSON per scene in a directory, and summary.csv/summary.json.
    Batch(BatchArgs),
    /// Writes random scenes (obstacles, a reachable start and target) as scene files, deterministic in the seed.
    Generate(GenerateArgs),
    /// Writes the animated 3D view of a plan JSON as one self-contained HTML file (runs the Python
    /// package's viewer, `rpp.viz`: needs `pip install "rpp[viz]"`).
    View(ViewArgs),
    /// Plans the paper's four experiments (scenes fp, exp1, exp2, exp3) and prints them beside the
    /// paper's Table 2 and §4.3 figures.
    Paper(PaperArgs),
}

/// `rpp fk`.
#[derive(Debug, Args)]
pub struct FkArgs {
    #[command(flatten)]
    pub arm: ArmArgs,
    /// Six joint angles in degrees, comma-separated (e.g. 0,-90,45,0,30,0).
    #[arg(long, value_name = "A,B,C,D,E,F", allow_hyphen_values = true, value_parser = parse_joints)]
    pub joints_deg: [f64; 6],
    /// Print {"position": [x, y, z], "rpy_deg": [rx, ry, rz]} instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The arm of `rpp fk` / `rpp ik`: a preset, or a URDF chain.
#[derive(Debug, Args)]
pub struct ArmArgs {
    /// Built-in robot (paper-6dof, ...).
    #[arg(long, value_name = "PRESET", default_value = "paper-6dof")]
    pub robot: String,
    /// URDF file: use the chain from --base-link to --tip-link instead of --robot (SPEC §8.4); the
    /// pose is `tip_link`'s in `base_link`.
    #[arg(long, value_name = "FILE", requires_all = ["base_link", "tip_link"])]
    pub urdf: Option<std::path::PathBuf>,
    /// First link of the URDF chain (with --urdf).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    pub base_link: Option<String>,
    /// Last link of the URDF chain (with --urdf).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    pub tip_link: Option<String>,
}

/// `rpp ik`.
#[derive(Debug, Args)]
pub struct IkArgs {
    #[command(flatten)]
    pub arm: ArmArgs,
    /// End-effector pose x,y,z,rx,ry,rz: position in metres, roll/pitch/yaw in degrees about the
    /// world X, Y, Z axes (R = Rz·Ry·Rx).
    #[arg(long, value_name = "X,Y,Z,RX,RY,RZ", allow_hyphen_values = true, value_parser = parse_pose)]
    pub pose: [f64; 6],
    /// Print {"solutions": [[six angles in degrees], ...]} instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `rpp collide`.
#[derive(Debug, Args)]
pub struct CollideArgs {
    /// Scene file (TOML): its robot, obstacles, collision model and safety factor are used.
    #[arg(value_name = "SCENE.toml")]
    pub scene: PathBuf,
    /// Six joint angles in degrees, comma-separated.
    #[arg(long, value_name = "A,B,C,D,E,F", allow_hyphen_values = true, value_parser = parse_joints)]
    pub joints_deg: [f64; 6],
    /// Print {"collides", "min_clearance_m", "links": [...]} instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The Phase-1 search, as chosen on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SearchArg {
    /// Dyna-Q: Q-learning with simulated updates from a learned model (the paper's method).
    DynaQ,
    /// Plain Q-learning (no simulated updates).
    QLearning,
    /// Exact A* shortest path on the lattice (fast; the reference optimum).
    Astar,
}

impl From<SearchArg> for SearchKind {
    fn from(s: SearchArg) -> Self {
        match s {
            SearchArg::DynaQ => SearchKind::DynaQ,
            SearchArg::QLearning => SearchKind::QLearning,
            SearchArg::Astar => SearchKind::Astar,
        }
    }
}

/// Flags of `plan` and `paper` that override the scene or set the worker threads.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Override the scene's RNG seed, a non-negative integer.
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = parse_seed)]
    pub seed: Option<u64>,
    /// Override the scene's Phase-1 search (the paper's is dyna-q).
    #[arg(long, value_enum, value_name = "SEARCH")]
    pub search: Option<SearchArg>,
    /// Set any scene key, as the scene file spells it: `--set planner.episodes=2000`,
    /// `--set planner.interpolation=joint`, `--set workspace.step=0.5` (a bare name such as
    /// `episodes` is a `[planner]` key). Repeatable; applied after --seed and --search.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Worker threads, 1..=1024 (default: one per core). The plan does not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=rpp_core::planner::MAX_THREADS as i64))]
    pub threads: Option<u32>,
}

impl RunArgs {
    /// The core's overrides for these flags (the core sets and validates them).
    pub fn overrides(&self) -> rpp_core::Result<Overrides> {
        let mut o = Overrides::new();
        if let Some(seed) = self.seed {
            // Seeds above i64::MAX have no TOML integer; the core reports the key.
            o.set(
                "seed",
                i64::try_from(seed).map_or_else(|_| toml::Value::String(seed.to_string()), toml::Value::Integer),
            );
        }
        if let Some(search) = self.search {
            o.set("planner.search", toml::Value::String(SearchKind::from(search).as_str().into()));
        }
        for s in &self.set {
            o.add_assignment(s)?;
        }
        Ok(o)
    }

    /// The thread count for `PlanOptions`.
    pub fn threads(&self) -> Option<usize> {
        self.threads.map(|t| t as usize)
    }
}

/// `rpp plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Scene file (TOML).
    #[arg(value_name = "SCENE.toml")]
    pub scene: PathBuf,
    /// Write the plan JSON here (also when planning fails: then it holds status "failed" and the error).
    #[arg(short, long, value_name = "plan.json")]
    pub output: Option<PathBuf>,
    /// Print the plan JSON on stdout (the summary then goes to stderr).
    #[arg(long)]
    pub json: bool,
    /// Write the trajectory as CSV: one row per sample with its segment, the joints in degrees and
    /// the end-effector position in metres.
    #[arg(long, value_name = "trajectory.csv")]
    pub csv: Option<PathBuf>,
    /// Write figures into this directory (created if missing): learning.svg (Phase-1 steps per
    /// episode), path3d.svg (end-effector path among the obstacles), joints.svg (joint angles along
    /// the trajectory), arm.svg (the arm at every node).
    #[arg(long, value_name = "DIR")]
    pub svg: Option<PathBuf>,
    /// Write the animated 3D view (self-contained HTML) here, as `rpp view` does; also for a failed
    /// plan (obstacles and blocked nodes).
    #[arg(long, value_name = "out.html")]
    pub html: Option<PathBuf>,
    /// Scene overrides and threads.
    #[command(flatten)]
    pub run: RunArgs,
    /// Print neither the summary nor the progress bar (errors are still printed).
    #[arg(short, long)]
    pub quiet: bool,
}

/// `rpp view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Plan JSON (as `rpp plan -o` writes it, failed plans included).
    #[arg(value_name = "PLAN.json")]
    pub plan: PathBuf,
    /// The HTML file to write (plotly.js embedded: opens offline, no server).
    #[arg(short, long, value_name = "out.html")]
    pub output: PathBuf,
}

/// `rpp check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scene file (TOML).
    #[arg(value_name = "SCENE.toml")]
    pub scene: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `rpp batch`.
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Scene files (TOML).
    #[arg(value_name = "SCENE.toml", required = true)]
    pub scenes: Vec<PathBuf>,
    /// Directory for the plans (`<scene file stem>.json`) and the summaries (created if missing).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Worker threads over all scenes (default: one per core). Plans do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// Set a scene key in every scene, as the file spells it (see `rpp plan --set`). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// No progress bar and no summary table.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `rpp generate`.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// Number of scenes.
    #[arg(long, value_name = "N")]
    pub count: usize,
    /// Seed: the same seed gives the same files, byte for byte, on any number of threads.
    #[arg(long, value_name = "S")]
    pub seed: u64,
    /// Built-in robot of every scene.
    #[arg(long, value_name = "PRESET", default_value = "paper-6dof")]
    pub robot: String,
    /// Directory for the scenes (`gen-<seed>-<index>.toml`; created if missing).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Worker threads (default: one per core). The scenes do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
}

/// `rpp paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Directory holding fp.toml, exp1.toml, exp2.toml and exp3.toml.
    #[arg(long, value_name = "DIR", default_value = "scenes")]
    pub scenes: PathBuf,
    /// Scene overrides and threads.
    #[command(flatten)]
    pub run: RunArgs,
}

/// Parses exactly `N` comma-separated finite numbers; the message names what is wrong.
pub fn parse_numbers<const N: usize>(s: &str, what: &str) -> Result<[f64; N], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!("expected {N} comma-separated {what}, got {}", parts.len()));
    }
    let mut out = [0.0; N];
    for (i, p) in parts.iter().enumerate() {
        let v: f64 = p.parse().map_err(|_| format!("value {} (`{p}`) is not a number", i + 1))?;
        if !v.is_finite() {
            return Err(format!("value {} (`{p}`) must be a finite number", i + 1));
        }
        out[i] = v;
    }
    Ok(out)
}

/// A seed: a whole number from 0 to 2^64 - 1. A negative one (`--seed -1`, `--seed=-1`) gets this
/// message rather than clap's advice to write `-- -1`, which does not work for an option value.
pub fn parse_seed(s: &str) -> Result<u64, String> {
    let t = s.trim();
    t.parse::<u64>().map_err(|_| format!("the seed must be a non-negative integer (0 to {}), got `{t}`", u64::MAX))
}

fn parse_joints(s: &str) -> Result<[f64; 6], String> {
    parse_numbers::<6>(s, "joint angles in degrees")
}

fn parse_pose(s: &str) -> Result<[f64; 6], String> {
    parse_numbers::<6>(s, "numbers (x, y, z in metres, rx, ry, rz in degrees)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_negative_and_spaced_values() {
        assert_eq!(parse_numbers::<3>("-1, 2.5,-3e-1", "x").unwrap(), [-1.0, 2.5, -0.3]);
    }

    #[test]
    fn rejects_wrong_count_text_and_non_finite() {
        assert!(parse_numbers::<3>("1,2", "x").unwrap_err().contains("expected 3"));
        assert!(parse_numbers::<3>("1,abc,2", "x").unwrap_err().contains("`abc`"));
        assert!(parse_numbers::<3>("1,NaN,2", "x").unwrap_err().contains("finite"));
        assert!(parse_numbers::<3>("1,inf,2", "x").unwrap_err().contains("finite"));
        assert!(parse_numbers::<3>("1,,2", "x").is_err());
    }

    #[test]
    fn a_negative_seed_says_what_a_seed_is() {
        assert_eq!(parse_seed("7").unwrap(), 7);
        for bad in ["-1", "1.5", "x", "18446744073709551616"] {
            let e = parse_seed(bad).unwrap_err();
            assert!(e.contains("non-negative integer") && !e.contains("-- "), "{bad}: {e}");
        }
        use clap::Parser;
        for argv in [&["rpp", "plan", "s.toml", "--seed", "-1"][..], &["rpp", "plan", "s.toml", "--seed=-1"]] {
            let e = Cli::try_parse_from(argv).unwrap_err().to_string();
            assert!(e.contains("non-negative integer") && !e.contains("-- -1"), "{argv:?}: {e}");
        }
    }

    #[test]
    fn clap_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
