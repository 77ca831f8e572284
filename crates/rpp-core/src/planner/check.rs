//! `rpp check` (and Python's `rpp.check`): what a scene looks like to the planner, without planning
//! — the lattice, what pruning removes, and how many IK solutions at the start and the target pass
//! each test of the validity classifier.

use super::direction::Direction;
use super::phase2::pose_at;
use super::prune::blocked_mask;
use super::validity::Validity;
use super::Context;
use crate::motion::Rejection;
use crate::pose::{deg3_to_rad, rpy_to_rotation};
use crate::posture::{Candidate, Increment};
use crate::problem::Problem;
use nalgebra::UnitQuaternion;

/// Reachability of one end point: how many IK solutions pass each test, in the order they are
/// applied (limits, then `|det J| > ε`, then collision).
#[derive(Clone, Debug, PartialEq)]
pub struct Reachability {
    /// Position, metres.
    pub position: [f64; 3],
    /// Orientations tried: 1 at the end whose orientation is fixed (the target in RPP), every
    /// orientation of the posture grid at the free one.
    pub orientations: usize,
    /// Orientations with at least one valid configuration.
    pub feasible_orientations: usize,
    /// IK solutions over all orientations tried.
    pub ik_solutions: usize,
    /// Of those, within the joint limits (nearest 2π-equivalent).
    pub within_limits: usize,
    /// Of those, also non-singular.
    pub non_singular: usize,
    /// Of those, also collision-free: the valid configurations.
    pub collision_free: usize,
    /// Whether the position is a lattice point (then it is its own anchor, SPEC §8.2).
    pub on_lattice: bool,
    /// The anchor Phase 1 starts with (SPEC §8.2): the position itself on the lattice, else the
    /// first candidate corner not pruned; `None` when there is none (`no_anchor`).
    pub anchor: Option<[f64; 3]>,
}

impl Reachability {
    /// What a report shows of the anchor (SPEC §8.2): `None` on the lattice (the end is its own
    /// anchor), else the anchor or `Some(None)` when there is none.
    pub fn off_lattice_anchor(&self) -> Option<Option<[f64; 3]>> {
        (!self.on_lattice).then_some(self.anchor)
    }
}

/// What `rpp check` reports: the scene is valid, and how hard it looks.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneReport {
    /// Lattice points per axis.
    pub lattice_dims: [usize; 3],
    /// Lattice states in all.
    pub lattice_states: usize,
    /// States blocked because they lie inside or on an obstacle.
    pub blocked_by_obstacles: usize,
    /// States blocked by `prune_unreachable` (0 when off).
    pub pruned_unreachable: usize,
    /// Reachability at the start position.
    pub start: Reachability,
    /// Reachability at the target position.
    pub target: Reachability,
    /// Whether self-collision is tested (SPEC §8.5).
    pub self_collision: bool,
    /// The capsule pairs exempt from self-collision, as segment labels (SPEC §8.5: adjacent, or at a
    /// distance fixed by the design); listed whether or not self-collision is on.
    pub self_collision_exempt: Vec<(String, String)>,
}

/// Measures a problem's lattice and the reachability of its end points without planning.
pub fn check(problem: &Problem) -> SceneReport {
    let cx = Context::new(problem, None);
    let keep: Vec<usize> = [problem.start_state(), problem.target_state()].into_iter().flatten().collect();
    let grid = cx.orientation_grid();
    let (blocked, by_obstacles, pruned) = blocked_mask(problem, &cx.validity, &grid, &keep, None);
    let lattice = problem.lattice();
    let anchor = |candidates: &[usize]| candidates.iter().find(|&&s| !blocked[s]).map(|&s| lattice.point(s));
    let (start, target) = end_points(&cx, &grid);
    SceneReport {
        lattice_dims: problem.lattice().dims(),
        lattice_states: problem.lattice().len(),
        blocked_by_obstacles: by_obstacles,
        pruned_unreachable: pruned,
        start: Reachability {
            on_lattice: problem.start_state().is_some(),
            anchor: anchor(problem.start_anchor_candidates()),
            ..start
        },
        target: Reachability {
            on_lattice: problem.target_state().is_some(),
            anchor: anchor(problem.target_anchor_candidates()),
            ..target
        },
        self_collision: problem.checker().self_collision(),
        self_collision_exempt: problem
            .checker()
            .self_collision_exempt()
            .into_iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect(),
    }
}

/// Reachability of the start and the target alone (what [`check`] reports for them), without the
/// lattice pruning: cheap enough to test every scene `generate` draws.
pub fn reachability_of_end_points(problem: &Problem) -> (Reachability, Reachability) {
    let cx = Context::new(problem, None);
    end_points(&cx, &cx.orientation_grid())
}

fn end_points(cx: &Context<'_>, grid: &[Candidate]) -> (Reachability, Reachability) {
    let fixed = [fixed_orientation(&cx.direction)];
    let (start_grid, target_grid): (&[Candidate], &[Candidate]) =
        if cx.direction.fixed.name == "start" { (&fixed, grid) } else { (grid, &fixed) };
    let scene = cx.problem.scene();
    (reachability(&cx.validity, scene.start, start_grid), reachability(&cx.validity, scene.target, target_grid))
}

/// The fixed end's orientation as the one candidate tried there.
fn fixed_orientation(direction: &Direction) -> Candidate {
    let rpy = deg3_to_rad(direction.fixed.rpy_deg);
    Candidate {
        increment: Increment([0, 0, 0]),
        rpy,
        rotation: UnitQuaternion::from_rotation_matrix(&rpy_to_rotation(rpy)),
    }
}

fn reachability(validity: &Validity<'_>, p: [f64; 3], grid: &[Candidate]) -> Reachability {
    let mut r = Reachability {
        position: p,
        orientations: grid.len(),
        feasible_orientations: 0,
        ik_solutions: 0,
        within_limits: 0,
        non_singular: 0,
        collision_free: 0,
        on_lattice: true,
        anchor: None,
    };
    for c in grid {
        let mut feasible = false;
        for v in validity.verdicts(&pose_at(p, c)) {
            // Each verdict passed every test before the one that rejected it.
            let passed = match v {
                Err(Rejection::NoIk) => continue,
                Err(Rejection::Limits { .. }) => 0,
                Err(Rejection::Singular) => 1,
                Err(_) => 2,
                Ok(_) => 3,
            };
            r.ik_solutions += 1;
            r.within_limits += usize::from(passed >= 1);
            r.non_singular += usize::from(passed >= 2);
            r.collision_free += usize::from(passed >= 3);
            feasible |= passed == 3;
        }
        r.feasible_orientations += usize::from(feasible);
    }
    r
}
