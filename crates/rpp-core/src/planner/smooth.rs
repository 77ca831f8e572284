//! Post-processing of the placed path (SPEC §8.6): `smoothing = "shortcut"`.
//!
//! Greedy shortcuts in execution order: from the start node i, the farthest later node j whose
//! direct motion from Θ(i) is valid — the same motion check as Phase 2 (SPEC §5.4, with the
//! scene's [`crate::motion::MotionParams`]) — and arrives at Θ(j) itself (same branch, hence the
//! same configuration at j's pose) replaces the nodes between them; then the same from j. Nodes
//! are only removed, never moved or re-solved, so the target's pose and configuration (and the
//! start's) are exactly those Phase 2 placed.
//!
//! It never lengthens the path: with Cartesian interpolation the node path is a polyline and the
//! chord i→j is no longer than the nodes between (triangle inequality); the weighted joint motion
//! `Σ w·|ΔΘ|` of eq. 11 is a norm of the differences, so it cannot grow either.

use super::direction::Direction;
use super::phase2::{Phase2Ok, Placed};
use super::Context;
use crate::config::Interpolation;
use crate::motion::{cartesian_motion_from_valid, joint_motion};
use crate::plan::SmoothingMetrics;
use crate::pose::pose_from_xyz_rpy;

/// Largest joint difference (radians) between the configuration a shortcut's Cartesian motion
/// reaches at node j and Θ(j) for it to count as arriving at Θ(j). The branch tracker solves the
/// same pose in closed form, so on the same branch the two agree to rounding; another branch
/// differs by far more than this.
pub(crate) const ARRIVAL_TOLERANCE: f64 = 1e-7;

/// The placed path with shortcuts, and what it was before. `positions` and `ok` are in planning
/// order (as Phase 2 returns them) and so is the result; the scan runs in execution order.
pub(crate) fn shortcut(
    ctx: &Context<'_>,
    direction: &Direction,
    positions: &[[f64; 3]],
    ok: Phase2Ok,
) -> (Vec<[f64; 3]>, Phase2Ok, SmoothingMetrics) {
    let robot = ctx.problem.robot();
    let before = SmoothingMetrics {
        nodes_before: ok.nodes.len(),
        path_length_m_before: polyline_length(positions),
        weighted_joint_motion_deg_before: crate::pose::clean(
            ok.nodes.windows(2).map(|w| robot.weighted_distance(&w[1].q, &w[0].q)).sum::<f64>().to_degrees(),
        ),
    };
    let (pos, nodes, segments) = super::assemble::execution_order(direction, positions, ok);

    let n = nodes.len();
    let mut kept_pos = vec![pos[0]];
    let mut kept_nodes = vec![nodes[0].clone()];
    let mut kept_segments = Vec::new();
    let mut i = 0;
    while i + 1 < n {
        // The farthest j first; j = i + 1 is Phase 2's own motion, kept as it was.
        let direct = (i + 2..n).rev().find_map(|j| direct_motion(ctx, &pos, &nodes, i, j).map(|m| (j, m)));
        let (j, samples) = direct.unwrap_or_else(|| (i + 1, segments[i].clone()));
        kept_pos.push(pos[j]);
        kept_nodes.push(nodes[j].clone());
        kept_segments.push(samples);
        i = j;
    }

    let cost = kept_nodes.windows(2).map(|w| robot.weighted_distance(&w[1].q, &w[0].q)).sum();
    // Back to planning order for `assemble`, which reverses again.
    let (positions, nodes, segments) = if direction.reversed {
        (
            kept_pos.into_iter().rev().collect(),
            kept_nodes.into_iter().rev().collect(),
            kept_segments.into_iter().rev().map(|s| s.into_iter().rev().collect()).collect(),
        )
    } else {
        (kept_pos, kept_nodes, kept_segments)
    };
    (positions, Phase2Ok { nodes, segments, cost }, before)
}

/// The samples of a valid motion from node i to node j (execution order) arriving at Θ(j), if any.
fn direct_motion(ctx: &Context<'_>, pos: &[[f64; 3]], nodes: &[Placed], i: usize, j: usize) -> Option<Vec<[f64; 6]>> {
    let checker = ctx.validity.checker();
    let (from, to) = (&nodes[i], &nodes[j]);
    match ctx.motion.interpolation {
        Interpolation::Cartesian => {
            let from_pose = pose_from_xyz_rpy(pos[i], from.rpy);
            let to_pose = pose_from_xyz_rpy(pos[j], to.rpy);
            // Θ(i) is a placed node: it passed `check_configuration` when it was admitted.
            let mut samples = cartesian_motion_from_valid(checker, &ctx.motion, &from_pose, &from.q, &to_pose).ok()?;
            let end = samples.last_mut()?;
            if (0..6).any(|k| (end[k] - to.q[k]).abs() > ARRIVAL_TOLERANCE) {
                return None;
            }
            // Bit for bit the node's configuration, so the plan's nodes and samples agree exactly.
            *end = to.q;
            Some(samples)
        }
        Interpolation::Joint => joint_motion(checker, &ctx.motion, &from.q, &to.q).ok(),
    }
}

/// Length of the polyline through `points`, metres.
fn polyline_length(points: &[[f64; 3]]) -> f64 {
    points
        .windows(2)
        .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2) + (w[1][2] - w[0][2]).powi(2)).sqrt())
        .sum()
}
