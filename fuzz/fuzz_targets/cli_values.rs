//! The CLI's argument values through its own clap definition (`crates/rpp-cli/src/args.rs`, the
//! same file the binary compiles): `rpp ik --pose`, `rpp fk --joints-deg`, `rpp plan --seed`,
//! `--threads` and `--set KEY=VALUE` (the core's override parser), each override then applied to
//! exp3 and validated as `rpp plan` would.
#![no_main]

#[allow(dead_code)]
#[path = "../../crates/rpp-cli/src/args.rs"]
mod args;

use args::{Cli, Command};
use clap::Parser;
use libfuzzer_sys::fuzz_target;
use rpp_core::Problem;
use std::sync::OnceLock;

fn exp3() -> &'static Problem {
    static P: OnceLock<Problem> = OnceLock::new();
    P.get_or_init(|| {
        let scene = rpp_core::scene::Scene::from_toml_str(include_str!("../../scenes/exp3.toml"), "exp3.toml")
            .expect("exp3 loads");
        Problem::new(scene).expect("exp3 is valid")
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, rest)) = data.split_first() else { return };
    let Ok(value) = std::str::from_utf8(rest) else { return };
    let argv: Vec<&str> = match which % 5 {
        0 => vec!["rpp", "ik", "--pose", value],
        1 => vec!["rpp", "fk", "--joints-deg", value],
        2 => vec!["rpp", "plan", "s.toml", "--seed", value],
        3 => vec!["rpp", "plan", "s.toml", "--threads", value],
        _ => vec!["rpp", "plan", "s.toml", "--set", value],
    };
    let Ok(cli) = Cli::try_parse_from(argv) else { return };
    if let Command::Plan(a) = cli.command {
        match a.run.overrides() {
            Ok(o) => match exp3().with_overrides(&o) {
                Ok(p) => {
                    let _ = rpp_core::planner::work_budget(&p);
                }
                Err(e) => assert!(!e.to_string().is_empty()),
            },
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
});
