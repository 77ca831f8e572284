//! `rpp check`: validate a scene and report how hard it looks, without planning.

use super::nums;
use crate::args::CheckArgs;
use crate::{out, CliResult};
use rpp_core::planner::{check, Reachability, SceneReport};
use rpp_core::scene::Scene;
use rpp_core::Problem;
use serde::Serialize;
use std::process::ExitCode;

/// Runs `rpp check`. A scene that loads is valid (exit 0), whatever its reachability says;
/// the reachability is reported for the reader to judge.
pub fn run(a: CheckArgs) -> CliResult<ExitCode> {
    let problem = Problem::from_toml_file(&a.scene)?;
    let report = check(&problem);
    let scene = problem.scene();
    if a.json {
        out(&format!("{}\n", serde_json::to_string_pretty(&to_json(scene, &report)).expect("JSON serialises")))?;
    } else {
        out(&to_text(scene, &report))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The JSON of `rpp check --json`.
#[derive(Serialize)]
struct CheckDoc<'a> {
    scene: &'a str,
    valid: bool,
    lattice_dims: [usize; 3],
    lattice_states: usize,
    blocked_by_obstacles: usize,
    pruned_unreachable: usize,
    start: ReachDoc,
    target: ReachDoc,
    self_collision: bool,
    self_collision_exempt: Vec<[&'a str; 2]>,
}

/// Reachability of one end point.
#[derive(Serialize)]
struct ReachDoc {
    position: [f64; 3],
    orientations: usize,
    feasible_orientations: usize,
    ik_solutions: usize,
    within_limits: usize,
    non_singular: usize,
    collision_free: usize,
    /// SPEC §8.2: the first anchor, present when the point is off the lattice (null: no anchor).
    #[serde(skip_serializing_if = "Option::is_none")]
    anchor: Option<Option<[f64; 3]>>,
}

impl From<&Reachability> for ReachDoc {
    fn from(r: &Reachability) -> Self {
        ReachDoc {
            position: r.position,
            orientations: r.orientations,
            feasible_orientations: r.feasible_orientations,
            ik_solutions: r.ik_solutions,
            within_limits: r.within_limits,
            non_singular: r.non_singular,
            collision_free: r.collision_free,
            anchor: r.off_lattice_anchor(),
        }
    }
}

fn to_json<'a>(scene: &'a Scene, r: &'a SceneReport) -> CheckDoc<'a> {
    CheckDoc {
        scene: &scene.name,
        valid: true,
        lattice_dims: r.lattice_dims,
        lattice_states: r.lattice_states,
        blocked_by_obstacles: r.blocked_by_obstacles,
        pruned_unreachable: r.pruned_unreachable,
        start: (&r.start).into(),
        target: (&r.target).into(),
        self_collision: r.self_collision,
        self_collision_exempt: r.self_collision_exempt.iter().map(|(a, b)| [a.as_str(), b.as_str()]).collect(),
    }
}

fn reach_text(name: &str, r: &Reachability) -> String {
    format!(
        "{name} [{}]: {} of {} orientation(s) feasible; IK solutions {}, within limits {}, non-singular {}, \
         collision-free {}\n",
        nums(&r.position, 2, ", "),
        r.feasible_orientations,
        r.orientations,
        r.ik_solutions,
        r.within_limits,
        r.non_singular,
        r.collision_free
    )
}

fn to_text(scene: &Scene, r: &SceneReport) -> String {
    let d = r.lattice_dims;
    let mut t = format!("scene `{}` ({}) is valid\n", scene.name, scene.source);
    t.push_str(&format!(
        "lattice: {} x {} x {} = {} states, {} blocked by obstacles, {} pruned as unreachable\n",
        d[0], d[1], d[2], r.lattice_states, r.blocked_by_obstacles, r.pruned_unreachable
    ));
    t.push_str(&reach_text("start ", &r.start));
    t.push_str(&reach_text("target", &r.target));
    let pairs: Vec<String> = r.self_collision_exempt.iter().map(|(a, b)| format!("{a}/{b}")).collect();
    t.push_str(&format!(
        "self-collision: {}; exempt pairs (adjacent or fixed distance): {}\n",
        if r.self_collision { "on" } else { "off" },
        if pairs.is_empty() { "none".to_string() } else { pairs.join(", ") }
    ));
    for (name, x) in [("start", &r.start), ("target", &r.target)] {
        match (x.on_lattice, x.anchor) {
            (true, _) => {}
            (false, Some(a)) => t.push_str(&format!("{name} is off the lattice: anchor [{}]\n", nums(&a, 2, ", "))),
            (false, None) => t.push_str(&format!(
                "note: the {name} is off the lattice and no corner of its cell can be its anchor (no_anchor)\n"
            )),
        }
        if x.feasible_orientations == 0 {
            t.push_str(&format!("note: the {name} has no valid configuration; planning will fail there\n"));
        }
    }
    t
}
