//! A planning problem: a scene validated as a whole, with its lattice and collision world built
//! once. The planner, `rpp check`, the figures and the Python `Scene` all take one; nothing else
//! builds a lattice or a collision checker from a scene.

use crate::collision::{CollisionChecker, CollisionWorld, LinkClearance};
use crate::config::{Interpolation, Mode, SearchKind};
use crate::error::{Result, RppError};
use crate::lattice::Lattice;
use crate::robot::Robot;
use crate::scene::{describe, finite, Overrides, Scene};
use nalgebra::Point3;

/// Largest `planner.certify_depth` accepted: an interval is cut into at most 2^depth pieces, so a
/// larger value could make one motion check run for hours instead of rejecting it.
pub const MAX_CERTIFY_DEPTH: u32 = 20;

/// A validated scene with everything built from it. Immutable; fields private so it stays valid.
#[derive(Clone, Debug)]
pub struct Problem {
    scene: Scene,
    lattice: Lattice,
    checker: CollisionChecker,
    start_state: Option<usize>,
    target_state: Option<usize>,
    start_corners: Vec<usize>,
    target_corners: Vec<usize>,
}

/// Memory (bytes) a lattice may take at most (SPEC §8.2): a scene whose lattice would need more,
/// by [`state_bytes`], is refused before anything is allocated. 1 GiB: a 2-core, few-GiB machine
/// still plans it; a finer lattice than that is better cut to a smaller box.
pub const MAX_LATTICE_BYTES: usize = 1 << 30;

/// The bytes per lattice state a plan allocates with `search` (an upper estimate of the tables
/// that grow with the lattice). Dyna-Q / Q-learning: Q-table and its neighbour table (26 × (8 + 4)),
/// the visited flags and deterministic model (26 × (1 + 8)), per-state maxima, stamps, masks and the
/// Phase-2 cache slot (≈ 64), 600 in all. A*: costs, move counts, parents, flags, the lazy pruning
/// memo, the Phase-2 cache slot and its share of the open list, 160 in all.
pub fn state_bytes(search: SearchKind) -> usize {
    match search {
        SearchKind::DynaQ | SearchKind::QLearning => 600,
        SearchKind::Astar => 160,
    }
}

impl Problem {
    /// Validates every value and relation of `scene` (SPEC §6: start and target inside the box,
    /// anywhere (SPEC §8.2), outside every obstacle and apart; settings in range) and builds its lattice and
    /// collision checker. Errors name the key and the scene's source.
    pub fn new(scene: Scene) -> Result<Problem> {
        let (lattice, world) = validate(&scene)?;
        let src = scene.source.as_str();
        let checker = CollisionChecker::new(
            scene.robot.clone(),
            world,
            scene.planner.collision_model,
            scene.planner.safety_factor,
        )
        .map_err(|e| RppError::scene(src, "planner.safety_factor", e.to_string()))?
        .with_self_collision(scene.planner.self_collision.unwrap_or(false));
        let start_state = lattice.index_of(scene.start);
        let target_state = lattice.index_of(scene.target);
        let start_corners = anchor_candidates(&lattice, checker.world(), scene.start);
        let target_corners = anchor_candidates(&lattice, checker.world(), scene.target);
        Ok(Problem { scene, lattice, checker, start_state, target_state, start_corners, target_corners })
    }

    /// Loads and validates a scene file.
    pub fn from_toml_file(path: impl AsRef<std::path::Path>) -> Result<Problem> {
        Problem::new(Scene::from_toml_file(path)?)
    }

    /// The same problem with `overrides` set in its scene, validated again.
    pub fn with_overrides(&self, overrides: &Overrides) -> Result<Problem> {
        if overrides.is_empty() {
            return Ok(self.clone());
        }
        Problem::new(self.scene.with_overrides(overrides)?)
    }

    /// The scene as loaded.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The Phase-1 lattice of the workspace box (SPEC §5.1).
    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }
    /// The arm's envelope against the obstacles, with the scene's collision model and safety factor.
    pub fn checker(&self) -> &CollisionChecker {
        &self.checker
    }
    /// The obstacles as the collision checker holds them.
    pub fn world(&self) -> &CollisionWorld {
        self.checker.world()
    }
    /// The arm, with the scene's radii and weights.
    pub fn robot(&self) -> &Robot {
        self.checker.robot()
    }
    /// Lattice index of the start position, when it is a lattice point (SPEC §8.2: it may not be).
    pub fn start_state(&self) -> Option<usize> {
        self.start_state
    }
    /// Lattice index of the target position, when it is a lattice point.
    pub fn target_state(&self) -> Option<usize> {
        self.target_state
    }
    /// The start's anchor candidates (SPEC §8.2) in the order they are taken: the start itself
    /// when it is a lattice point; else the corners of its lattice cell, nearest first (ties: lower
    /// state index), without those inside or on an obstacle or whose segment to the start touches
    /// one. Pruning and alternations can still rule out a candidate; the planner takes the first
    /// that is left.
    pub fn start_anchor_candidates(&self) -> &[usize] {
        &self.start_corners
    }
    /// The target's anchor candidates, as [`Problem::start_anchor_candidates`].
    pub fn target_anchor_candidates(&self) -> &[usize] {
        &self.target_corners
    }
    /// RPP or FP.
    pub fn mode(&self) -> Mode {
        self.scene.mode
    }

    /// The least clearance over the arm's capsules at `q` (metres; negative when a capsule
    /// penetrates an obstacle, `+inf` with no obstacles) and the capsule attaining it.
    pub fn min_clearance(&self, q: &[f64; 6]) -> Option<LinkClearance> {
        min_clearance(&self.checker, q)
    }
}

/// The capsule of least clearance at `q` (`None` for an arm without capsules).
pub fn min_clearance(checker: &CollisionChecker, q: &[f64; 6]) -> Option<LinkClearance> {
    checker.clearance(q).into_iter().min_by(|a, b| a.clearance_m.total_cmp(&b.clearance_m))
}

/// The static part of SPEC §8.2's anchor rule for the end point `p`: the cell's corners in order,
/// less those the end-effector cannot stand on or reach from `p` in a straight line (touching
/// counts). A lattice point is its own candidate (it was validated outside every obstacle).
fn anchor_candidates(lattice: &Lattice, world: &CollisionWorld, p: [f64; 3]) -> Vec<usize> {
    let corners = lattice.cell_corners(p);
    if lattice.index_of(p).is_some() {
        return corners;
    }
    let pp = Point3::from(p);
    corners
        .into_iter()
        .filter(|&s| {
            let c = Point3::from(lattice.point(s));
            world.point_obstacle(&c).is_none() && world.capsule_contact(&pp, &c, 0.0).is_none()
        })
        .collect()
}

/// Largest `planner.safety_factor`: the capsule radii it scales are squared in the distance
/// tests, and a k of 1e155 overflowed them so that nothing collided. 100 is far past any real
/// safety margin (the paper uses 1 to 2).
pub const MAX_SAFETY_FACTOR: f64 = 100.0;

/// A number for a message: plain when it is of everyday size, `1e300` style when huge or tiny
/// (a 300-digit decimal helps no one).
pub fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// SPEC §6: every value and relation; the lattice and the obstacle world it needed on the way.
fn validate(scene: &Scene) -> Result<(Lattice, CollisionWorld)> {
    let src = scene.source.as_str();
    let err = |key: &str, msg: String| Err(RppError::scene(src, key, msg));
    let p = &scene.planner;
    for (k, v) in [
        ("planner.alpha", p.alpha),
        ("planner.posture_step_deg", p.posture_step_deg),
        ("planner.singularity_eps", p.singularity_eps),
        ("planner.safety_factor", p.safety_factor),
        ("planner.motion_step_m", p.motion_step_m),
        ("planner.max_joint_step_deg", p.max_joint_step_deg),
        ("planner.posture_weight_deg", p.posture_weight_deg),
    ] {
        finite(src, k, v)?;
    }
    if let Some(g) = p.gamma {
        finite(src, "planner.gamma", g)?;
        if !(g > 0.0 && g <= 1.0) {
            return err("planner.gamma", format!("must lie in (0, 1], got {g}"));
        }
    }
    if !(p.alpha > 0.0 && p.alpha <= 1.0) {
        return err("planner.alpha", format!("must lie in (0, 1], got {}", p.alpha));
    }
    if p.episodes == 0 {
        return err("planner.episodes", "must be at least 1".into());
    }
    if p.episode_step_limit == 0 {
        return err("planner.episode_step_limit", "must be at least 1".into());
    }
    let n = 180.0 / p.posture_step_deg;
    if !(p.posture_step_deg > 0.0 && (n - n.round()).abs() < 1e-9 && (1.0..=36.0).contains(&n.round())) {
        return err(
            "planner.posture_step_deg",
            format!("must be 180°/n for a whole n from 1 to 36 (45 gives n = 4), got {}", p.posture_step_deg),
        );
    }
    if p.certify_depth > MAX_CERTIFY_DEPTH {
        return err(
            "planner.certify_depth",
            format!("must be at most {MAX_CERTIFY_DEPTH} (2^depth pieces per interval), got {}", p.certify_depth),
        );
    }
    // Global Phase 2 tabulates M between every two grid orientations ((2n)³ of them before aliases).
    if p.phase2 == crate::config::Phase2Kind::Global && n.round() > 6.0 {
        return err(
            "planner.posture_step_deg",
            format!(
                "phase2 = \"global\" needs posture_step_deg >= 30 (n <= 6), got {}; use phase2 = \"greedy\" for finer steps",
                p.posture_step_deg
            ),
        );
    }
    if p.singularity_eps < 0.0 {
        return err("planner.singularity_eps", format!("must be >= 0, got {}", p.singularity_eps));
    }
    if !(1.0..=MAX_SAFETY_FACTOR).contains(&p.safety_factor) {
        return err(
            "planner.safety_factor",
            format!("must lie in [1, {MAX_SAFETY_FACTOR}] (paper §3.3.1), got {}", num(p.safety_factor)),
        );
    }
    if p.posture_weight_deg < 0.0 {
        return err("planner.posture_weight_deg", format!("must be >= 0, got {}", p.posture_weight_deg));
    }
    if p.motion_step_m.is_nan() || p.motion_step_m <= 0.0 {
        return err("planner.motion_step_m", format!("must be > 0, got {}", p.motion_step_m));
    }
    finite(src, "planner.blend_radius_m", p.blend_radius_m)?;
    if p.blend_radius_m < 0.0 {
        return err("planner.blend_radius_m", format!("must be >= 0, got {}", p.blend_radius_m));
    }
    if p.blend_radius_m > 0.0 && p.interpolation == Interpolation::Joint {
        // Blends round the corners of the tool's polyline (SPEC §8.6); joint interpolation has
        // no polyline to round, and refusing is better than silently planning sharp corners.
        return err(
            "planner.blend_radius_m",
            format!(
                "corner blends round the tool path of interpolation = \"cartesian\"; with \"joint\" only 0 is \
                 accepted, got {}",
                p.blend_radius_m
            ),
        );
    }
    if p.max_joint_step_deg.is_nan() || p.max_joint_step_deg <= 0.0 {
        return err("planner.max_joint_step_deg", format!("must be > 0, got {}", p.max_joint_step_deg));
    }
    let w = &scene.workspace;
    if w.step.is_nan() || w.step <= 0.0 {
        return err("workspace.step", format!("must be > 0, got {}", w.step));
    }
    for a in 0..3 {
        if w.min[a] > w.max[a] {
            return err(
                "workspace.min",
                format!("min {:?} exceeds max {:?} on axis {}", w.min, w.max, "xyz".as_bytes()[a] as char),
            );
        }
    }
    let extent = (0..3).map(|a| w.max[a] - w.min[a]).fold(0.0, f64::max);
    if extent > 0.0 && w.step > extent {
        return err(
            "workspace.step",
            format!("{} is larger than the workspace box (its widest side is {} m)", num(w.step), num(extent)),
        );
    }
    let lattice = Lattice::new(w.min, w.max, w.step).map_err(|e| RppError::scene(src, "workspace", e.to_string()))?;
    let per_state = state_bytes(p.search);
    let need = lattice.len().saturating_mul(per_state);
    if need > MAX_LATTICE_BYTES {
        let dims = lattice.dims();
        return err(
            "workspace.step",
            format!(
                "the lattice of step {} would have {} states ({} x {} x {}), about {} MiB for search \"{}\" \
                 ({per_state} bytes a state); the limit is {} MiB ({} states): use a coarser step or a smaller box",
                w.step,
                lattice.len(),
                dims[0],
                dims[1],
                dims[2],
                need >> 20,
                p.search.as_str(),
                MAX_LATTICE_BYTES >> 20,
                MAX_LATTICE_BYTES / per_state
            ),
        );
    }
    let world =
        CollisionWorld::new(scene.obstacles.clone()).map_err(|e| RppError::scene(src, "obstacles", e.to_string()))?;
    for (key, p) in [("start.position", scene.start), ("target.position", scene.target)] {
        for a in 0..3 {
            if p[a] < w.min[a] - 1e-9 || p[a] > w.max[a] + 1e-9 {
                return err(key, format!("{p:?} lies outside the workspace box [{:?}, {:?}]", w.min, w.max));
            }
        }
        if let Some(j) = world.point_obstacle(&Point3::from(p)) {
            return err(key, format!("{p:?} lies inside obstacle {j} ({})", describe(&scene.obstacles[j])));
        }
    }
    // One rule for equal and for merely close end points: the same lattice state, or (off the
    // lattice, SPEC §8.2) closer than the tolerance that makes a point a lattice point.
    let same_state = matches!(
        (lattice.index_of(scene.start), lattice.index_of(scene.target)),
        (Some(a), Some(b)) if a == b
    );
    let gap = (0..3).map(|a| (scene.start[a] - scene.target[a]).powi(2)).sum::<f64>().sqrt();
    if same_state || gap <= crate::lattice::POINT_TOLERANCE * w.step {
        return err(
            "target.position",
            format!(
                "{:?} is {} m from start.position {:?}, the same point on a lattice of step {}: there is nothing to plan",
                scene.target,
                num(gap),
                scene.start,
                num(w.step)
            ),
        );
    }
    Ok((lattice, world))
}
