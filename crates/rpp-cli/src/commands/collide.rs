//! `rpp collide`: contact and clearance of the scene's arm at one configuration.

use super::{num, q_rad, warn_limits};
use crate::args::CollideArgs;
use crate::{out, CliResult};
use rpp_core::Problem;
use serde::Serialize;
use std::process::ExitCode;

/// The JSON of `rpp collide --json`.
#[derive(Serialize)]
struct CollideDoc {
    collides: bool,
    min_clearance_m: Option<f64>,
    links: Vec<LinkDoc>,
}

/// One capsule's clearance.
#[derive(Serialize)]
struct LinkDoc {
    link: usize,
    label: &'static str,
    clearance_m: Option<f64>,
    obstacle: Option<usize>,
    /// The nearest obstacle's kind (`sphere`, `box`, `cylinder`, `capsule`).
    #[serde(skip_serializing_if = "Option::is_none")]
    obstacle_kind: Option<&'static str>,
    /// Its name, when the scene gives one.
    #[serde(skip_serializing_if = "Option::is_none")]
    obstacle_name: Option<String>,
}

/// Runs `rpp collide`. A collision is an answer, not a failure: exit 0 either way.
pub fn run(a: CollideArgs) -> CliResult<ExitCode> {
    let problem = Problem::from_toml_file(&a.scene)?;
    let q = q_rad(&a.joints_deg);
    warn_limits(problem.robot(), &q);
    let checker = problem.checker();
    let obstacles = problem.world().obstacles();
    let contact = checker.first_contact(&q);
    let links = checker.clearance(&q);
    // With no obstacles every clearance is infinite: JSON gets null, text "none".
    let min = problem.min_clearance(&q).map_or(f64::INFINITY, |l| l.clearance_m);
    let finite = |x: f64| if x.is_finite() { Some(x) } else { None };
    if a.json {
        let doc = CollideDoc {
            collides: contact.is_some(),
            min_clearance_m: finite(min),
            links: links
                .iter()
                .map(|l| LinkDoc {
                    link: l.link,
                    label: l.label,
                    clearance_m: finite(l.clearance_m),
                    obstacle: l.obstacle,
                    obstacle_kind: l.obstacle.map(|o| obstacles[o].shape.kind()),
                    obstacle_name: l.obstacle.and_then(|o| obstacles[o].name.clone()),
                })
                .collect(),
        };
        out(&format!("{}\n", serde_json::to_string_pretty(&doc).expect("JSON value serialises")))?;
        return Ok(ExitCode::SUCCESS);
    }
    let mut text = match contact {
        Some(c) => {
            format!("collides: yes (first contact: {} of link {} with obstacle {})\n", c.label, c.link, c.obstacle)
        }
        None => "collides: no\n".to_string(),
    };
    text.push_str(&format!(
        "min clearance: {}\n\nlink  segment   clearance (m)  nearest obstacle\n",
        if min.is_finite() { format!("{} m", num(min, 4)) } else { "none (no obstacles)".into() }
    ));
    for l in &links {
        text.push_str(&format!(
            "{:<5} {:<9} {:>13}  {}\n",
            l.link,
            l.label,
            if l.clearance_m.is_finite() { num(l.clearance_m, 4) } else { "-".into() },
            l.obstacle
                .map(|o| match &obstacles[o].name {
                    Some(n) => format!("{o} ({} `{n}`)", obstacles[o].shape.kind()),
                    None => format!("{o} ({})", obstacles[o].shape.kind()),
                })
                .unwrap_or_else(|| "-".into())
        ));
    }
    out(&text)?;
    Ok(ExitCode::SUCCESS)
}
