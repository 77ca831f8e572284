//! Exact shortest path on the lattice (26-connected, Euclidean step cost), and the fewest-moves
//! count (BFS) that is the optimum of the paper's reward.
//!
//! Costs are kept as the composition of a path, `(face moves, edge diagonals, space diagonals)`,
//! and turned into a length by [`composition_length`]: two paths of the same composition get
//! bit-identical lengths, so "equal length" in the tie-break below is exact, not subject to the
//! order in which floating-point steps were summed (1, √2 and √3 are linearly independent over the
//! rationals, so paths of different composition have different true lengths).

use super::{BlockedStates, LatticePath, Mask, Phase1Error, Phase1Problem};
use crate::lattice::{action_axes, composition_length, Lattice, ACTIONS};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, VecDeque};

/// Exact lower bound, in steps, on the 26-connected length from `a` to `b` with no obstacles: with
/// the absolute offsets sorted `d0 >= d1 >= d2`, `d2` space diagonals, `d1 - d2` edge diagonals and
/// `d0 - d1` face moves. It is consistent (it is the obstacle-free distance), so A* is exact.
fn octile_counts(a: [usize; 3], b: [usize; 3]) -> [u32; 3] {
    let mut d = [a[0].abs_diff(b[0]), a[1].abs_diff(b[1]), a[2].abs_diff(b[2])];
    d.sort_unstable_by(|x, y| y.cmp(x));
    [(d[0] - d[1]) as u32, (d[1] - d[2]) as u32, d[2] as u32]
}

/// One open-list entry. The heap pops the smallest `f`, then the largest `g` (deeper nodes first,
/// which ends ties along the optimal front sooner), then the smallest state index.
#[derive(Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    state: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // BinaryHeap is a max-heap: "greater" means "popped first".
        other.f.total_cmp(&self.f).then(self.g.total_cmp(&other.g)).then(other.state.cmp(&self.state))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The neighbour of the state at coordinates `c` by `ACTIONS[a]`: one division-free step (the
/// hot loop of both searches).
#[inline]
fn step(lattice: &Lattice, c: [usize; 3], a: usize) -> Option<usize> {
    let d = ACTIONS[a];
    let dims = lattice.dims();
    let mut t = [0usize; 3];
    for axis in 0..3 {
        t[axis] = c[axis].checked_add_signed(d[axis] as isize).filter(|&v| v < dims[axis])?;
    }
    Some(t[0] + dims[0] * (t[1] + dims[1] * t[2]))
}

/// The shortest path by Euclidean length (26-connected, a move along `n` axes costs
/// `√n · step`), exact (A* with the obstacle-free 26-connected distance as heuristic).
///
/// Tie-break, so the same problem always gives the same path: the open state with the smallest
/// `f = g + h` is expanded first, then the one with the largest `g`, then the smallest state
/// index; a state's parent is only replaced by a strictly shorter one, and neighbours are
/// relaxed in [`ACTIONS`] order — so among equal-length paths the one found first in that order
/// is kept.
///
/// Errors: [`Phase1Error::StartBlocked`], [`Phase1Error::GoalBlocked`],
/// [`Phase1Error::Unreachable`], [`Phase1Error::InvalidProblem`].
pub fn astar(problem: &Phase1Problem<'_>) -> Result<LatticePath, Phase1Error> {
    problem.validate()?;
    astar_on(problem.lattice, &Mask(problem.blocked), problem.start, problem.goal)
}

/// [`astar`] with blocking asked state by state: only states next to an expanded one are asked
/// (each once), so a lazy [`BlockedStates`] gives the path the full mask would. The neighbours of
/// each expanded state are announced together with [`BlockedStates::prefetch`].
///
/// Errors: as [`astar`] (`start` and `goal` must be below `lattice.len()`).
pub fn astar_on(
    lattice: &Lattice,
    blocked: &dyn BlockedStates,
    start: usize,
    goal: usize,
) -> Result<LatticePath, Phase1Error> {
    let n = lattice.len();
    if start >= n || goal >= n {
        return Err(Phase1Error::InvalidProblem(format!("start {start} or goal {goal} is not below {n}")));
    }
    if blocked.is_blocked(start) {
        return Err(Phase1Error::StartBlocked);
    }
    if blocked.is_blocked(goal) {
        return Err(Phase1Error::GoalBlocked);
    }
    let mut fresh: Vec<usize> = Vec::with_capacity(ACTIONS.len());
    let goal_c = lattice.coords(goal);
    let mut g_counts = vec![[0u32; 3]; n];
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    let mut open = BinaryHeap::new();
    g[start] = 0.0;
    open.push(Open { f: composition_length(octile_counts(lattice.coords(start), goal_c)), g: 0.0, state: start });
    while let Some(Open { g: gs, state: s, .. }) = open.pop() {
        if closed[s] || gs > g[s] {
            continue; // a stale entry
        }
        if s == goal {
            let mut states = vec![goal];
            let mut cur = goal;
            while cur != start {
                cur = parent[cur];
                states.push(cur);
            }
            states.reverse();
            return Ok(LatticePath { states, length_m: g[goal] * lattice.step() });
        }
        closed[s] = true;
        let cs = lattice.coords(s);
        fresh.clear();
        fresh.extend((0..ACTIONS.len()).filter_map(|a| step(lattice, cs, a)).filter(|&t| !closed[t]));
        blocked.prefetch(&fresh);
        for a in 0..ACTIONS.len() {
            let Some(t) = step(lattice, cs, a) else { continue };
            if closed[t] || blocked.is_blocked(t) {
                continue;
            }
            let mut counts = g_counts[s];
            counts[action_axes(a) - 1] += 1;
            let gt = composition_length(counts);
            if gt < g[t] {
                g[t] = gt;
                g_counts[t] = counts;
                parent[t] = s;
                let h = composition_length(octile_counts(lattice.coords(t), goal_c));
                open.push(Open { f: gt + h, g: gt, state: t });
            }
        }
    }
    Err(Phase1Error::Unreachable)
}

/// BFS move counts from `start` over free states (`u32::MAX` where unreachable). Stops early once
/// `stop` is reached.
pub(crate) fn bfs(problem: &Phase1Problem<'_>, stop: Option<usize>) -> Vec<u32> {
    let lattice = problem.lattice;
    let mut dist = vec![u32::MAX; lattice.len()];
    let mut queue = VecDeque::new();
    dist[problem.start] = 0;
    if Some(problem.start) == stop {
        return dist;
    }
    queue.push_back(problem.start);
    while let Some(s) = queue.pop_front() {
        let cs = lattice.coords(s);
        for a in 0..ACTIONS.len() {
            if let Some(t) = step(lattice, cs, a) {
                if !problem.blocked[t] && dist[t] == u32::MAX {
                    dist[t] = dist[s] + 1;
                    // BFS labels are final when set: the goal can stop the search here.
                    if Some(t) == stop {
                        return dist;
                    }
                    queue.push_back(t);
                }
            }
        }
    }
    dist
}

/// The fewest moves from start to goal (the optimum of the paper's reward), `None` if unreachable
/// (or if start or goal is blocked, or the problem is malformed).
pub fn min_steps(problem: &Phase1Problem<'_>) -> Option<usize> {
    problem.validate().ok()?;
    min_steps_on(problem.lattice, &Mask(problem.blocked), problem.start, problem.goal)
}

/// [`min_steps`] with blocking asked state by state: A* on move counts with the Chebyshev
/// distance (the obstacle-free fewest moves, so consistent) as heuristic. It asks only states next
/// to expanded ones, where a breadth-first search would ask every state nearer than the goal.
pub fn min_steps_on(lattice: &Lattice, blocked: &dyn BlockedStates, start: usize, goal: usize) -> Option<usize> {
    let n = lattice.len();
    if start >= n || goal >= n || blocked.is_blocked(start) || blocked.is_blocked(goal) {
        return None;
    }
    let goal_c = lattice.coords(goal);
    let h = |c: [usize; 3]| (0..3).map(|a| c[a].abs_diff(goal_c[a])).max().unwrap_or(0) as u32;
    let mut g = vec![u32::MAX; n];
    let mut closed = vec![false; n];
    // Min-heap on (f, larger g first, state): `Reverse` of (f, MAX - g, state).
    let mut open = BinaryHeap::new();
    let mut fresh: Vec<usize> = Vec::with_capacity(ACTIONS.len());
    g[start] = 0;
    open.push(std::cmp::Reverse((h(lattice.coords(start)), u32::MAX, start)));
    while let Some(std::cmp::Reverse((_, inv_g, s))) = open.pop() {
        let gs = u32::MAX - inv_g;
        if closed[s] || gs > g[s] {
            continue;
        }
        if s == goal {
            return Some(gs as usize);
        }
        closed[s] = true;
        let cs = lattice.coords(s);
        fresh.clear();
        fresh.extend((0..ACTIONS.len()).filter_map(|a| step(lattice, cs, a)).filter(|&t| !closed[t]));
        blocked.prefetch(&fresh);
        for &t in &fresh {
            if blocked.is_blocked(t) {
                continue;
            }
            let gt = gs + 1;
            if gt < g[t] {
                g[t] = gt;
                open.push(std::cmp::Reverse((gt + h(lattice.coords(t)), u32::MAX - gt, t)));
            }
        }
    }
    None
}
