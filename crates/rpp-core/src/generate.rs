//! Random scenes for benchmarks and tests (SPEC §8.7, `rpp generate`, `rpp.generate`): obstacles,
//! a start and a target in the robot's reach, both reachable without collision, as scene TOML.
//!
//! Deterministic in the seed: scene `i` of seed `s` is drawn from its own ChaCha8 stream (`s`,
//! stream `i`), so it does not depend on the count asked for, on the other scenes, or on the
//! thread count, and its TOML text is the same bytes on every run.
//!
//! How a scene is drawn:
//! - the workspace is the cube `[-H, H]³` with `H = 5 · step`, `step` the robot's reach / 5 rounded
//!   down to 1, 2 or 5 × 10^k (the paper arm's reach gives its `[-5, 5]³`, step 1); the reach is the
//!   farthest tool point over 4096 configurations within the limits (a fixed stream, not the seed);
//! - the start and the target are tool points of random configurations within the limits, moved to
//!   the nearest lattice point, at least two steps apart; the target's orientation is that
//!   configuration's, in whole degrees;
//! - 2–8 spheres and 0–2 axis-aligned boxes, sizes 0.3–0.9 steps, every other one within 1.5 steps
//!   (per axis) of the straight line from the start to the target, each at least one step clear of
//!   the start and the target;
//! - kept only when the scene loads and the planner's own classifier
//!   ([`reachability_of_end_points`]) finds a valid (within the limits, non-singular, collision-free)
//!   configuration at the start (some orientation of the posture grid) and at the target (its
//!   orientation); otherwise drawn again, at most [`MAX_ATTEMPTS`] times.
//!
//! The scenes set `planner.search = "astar"` (fast, exact Phase 1); every other key has its default.

use crate::error::{Result, RppError};
use crate::planner::{reachability_of_end_points, with_threads};
use crate::pose::rotation_to_rpy;
use crate::problem::Problem;
use crate::robot::Robot;
use crate::scene::Scene;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Lattice steps from the centre to a face of the workspace cube; also the reach over the step.
const HALF_CELLS: i64 = 5;

/// Draws per scene before `generate` gives up on it (an arm that reaches almost nothing).
pub const MAX_ATTEMPTS: usize = 500;

/// Most scenes one call makes.
pub const MAX_COUNT: usize = 1_000_000;

/// One generated scene: its name, its TOML document (what `rpp generate` writes) and the problem
/// loaded from it.
#[derive(Clone, Debug)]
pub struct GeneratedScene {
    /// `gen-<seed>-<index>`, also the scene's `name` and the file stem.
    pub name: String,
    /// The scene file's text.
    pub toml: String,
    /// The scene loaded from `toml` and validated.
    pub problem: Problem,
}

/// `count` scenes for the preset `robot`, numbered 0.. in order, each a function of (`seed`, its
/// index) alone, drawn on `threads` Rayon threads (None: one per core; see
/// [`with_threads`]); the result does not depend on the thread count.
pub fn generate(robot: &str, count: usize, seed: u64, threads: Option<usize>) -> Result<Vec<GeneratedScene>> {
    if count > MAX_COUNT {
        return Err(RppError::InvalidInput(format!("count must be at most {MAX_COUNT}, got {count}")));
    }
    let setup = Setup::new(robot)?;
    with_threads(threads, || (0..count).into_par_iter().map(|i| setup.scene(seed, i as u64)).collect())
}

/// What every scene of one call shares: the preset's name, the arm and the lattice step.
struct Setup<'a> {
    robot: &'a str,
    arm: Robot,
    step: f64,
}

impl<'a> Setup<'a> {
    fn new(robot: &'a str) -> Result<Self> {
        let arm = Robot::preset(robot)?;
        let step = lattice_step(&arm);
        Ok(Setup { robot, arm, step })
    }

    /// Scene `index` of `seed`.
    fn scene(&self, seed: u64, index: u64) -> Result<GeneratedScene> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index);
        let name = format!("gen-{seed}-{index:04}");
        for _ in 0..MAX_ATTEMPTS {
            let Some(text) = self.draw(&name, &mut rng) else { continue };
            let Ok(scene) = Scene::from_toml_str(&text, &name) else { continue };
            let Ok(problem) = Problem::new(scene) else { continue };
            let (start, target) = reachability_of_end_points(&problem);
            if start.feasible_orientations > 0 && target.feasible_orientations > 0 {
                return Ok(GeneratedScene { name, toml: text, problem });
            }
        }
        Err(RppError::InvalidInput(format!(
            "robot `{}`: no scene with a reachable, collision-free start and target in {MAX_ATTEMPTS} draws \
             (seed {seed}, scene {index})",
            self.robot
        )))
    }

    /// A lattice point near the tool point of a random configuration, inside the cube, or None.
    fn lattice_point(&self, rng: &mut ChaCha8Rng) -> (Option<[f64; 3]>, [f64; 6]) {
        let q = random_q(&self.arm, rng);
        let p = tool_point(&self.arm, &q);
        let k = [p.x, p.y, p.z].map(|c| (c / self.step).round() as i64);
        let inside = k.iter().all(|c| c.abs() <= HALF_CELLS);
        (inside.then(|| k.map(|c| tidy(c as f64 * self.step))), q)
    }

    /// One candidate scene's TOML text, or None when the draw is degenerate.
    fn draw(&self, name: &str, rng: &mut ChaCha8Rng) -> Option<String> {
        let (robot, arm, step) = (self.robot, &self.arm, self.step);
        let (start, _) = self.lattice_point(rng);
        let (target, q) = self.lattice_point(rng);
        let (start, target) = (start?, target?);
        if dist(start, target) < 2.0 * step - 1e-9 {
            return None;
        }
        let rpy = rotation_to_rpy(&arm.fk(&q).rotation.to_rotation_matrix()).map(|a| tidy(a.to_degrees().round()));
        let h = tidy(HALF_CELLS as f64 * step);
        let scene_seed: u32 = rng.random();
        let mut obstacles = String::new();
        let n_spheres = rng.random_range(2..=8);
        let n_boxes = rng.random_range(0..=2);
        for k in 0..n_spheres + n_boxes {
            // Every other obstacle near the straight line from the start to the target, where it is
            // in the way; the rest anywhere in the box.
            let center = if k % 2 == 0 {
                let u: f64 = rng.random();
                std::array::from_fn(|c| {
                    let on_line = start[c] + u * (target[c] - start[c]);
                    tidy((on_line + rng.random_range(-1.5..=1.5) * step).clamp(-h, h))
                })
            } else {
                [0; 3].map(|_| tidy(rng.random_range(-h..=h)))
            };
            let size = tidy(rng.random_range(0.3..=0.9) * step);
            // A box's corner is √3 half-extents from its centre.
            let extent = if k < n_spheres { size } else { size * 3f64.sqrt() };
            if dist(center, start) < extent + step || dist(center, target) < extent + step {
                continue;
            }
            if k < n_spheres {
                obstacles +=
                    &format!("\n[[obstacles]]\nkind = \"sphere\"\ncenter = {}\nradius = {size:?}\n", fmt3(center));
            } else {
                obstacles += &format!(
                    "\n[[obstacles]]\nkind = \"box\"\ncenter = {}\nhalf_extents = {}\n",
                    fmt3(center),
                    fmt3([size; 3])
                );
            }
        }
        Some(format!(
            "# rpp generate: scene {name}\nname = \"{name}\"\nseed = {scene_seed}\n\n[robot]\npreset = \"{robot}\"\n\n\
             [workspace]\nstep = {step:?}\nmin = {lo}\nmax = {hi}\n\n[start]\nposition = {start}\n\n\
             [target]\nposition = {target}\nrpy_deg = {rpy}\n{obstacles}\n[planner]\nsearch = \"astar\"\n",
            lo = fmt3([-h; 3]),
            hi = fmt3([h; 3]),
            start = fmt3(start),
            target = fmt3(target),
            rpy = fmt3(rpy),
        ))
    }
}

/// The lattice step for an arm: its reach / [`HALF_CELLS`], rounded down to 1, 2 or 5 × 10^k.
fn lattice_step(arm: &Robot) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let reach = (0..4096).map(|_| tool_point(arm, &random_q(arm, &mut rng)).norm()).fold(0.0, f64::max);
    let raw = reach / HALF_CELLS as f64;
    let unit = 10f64.powf(raw.log10().floor());
    let mantissa = [5.0, 2.0, 1.0].into_iter().find(|m| m * unit <= raw * (1.0 + 1e-9)).unwrap_or(1.0);
    tidy(mantissa * unit)
}

fn random_q(arm: &Robot, rng: &mut ChaCha8Rng) -> [f64; 6] {
    let j = arm.joints();
    std::array::from_fn(|k| {
        let (lo, hi) = (j[k].min.max(-std::f64::consts::PI), j[k].max.min(std::f64::consts::PI));
        rng.random_range(lo..=hi)
    })
}

fn tool_point(arm: &Robot, q: &[f64; 6]) -> nalgebra::Vector3<f64> {
    arm.fk(q).translation.vector
}

/// Rounded to micrometres, so that lattice multiples print as the numbers they are (0.3, not
/// 0.30000000000000004).
fn tidy(x: f64) -> f64 {
    let r = (x * 1e6).round() / 1e6;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn fmt3(v: [f64; 3]) -> String {
    format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2])
}
