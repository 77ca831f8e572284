//! Phase 1 (SPEC §5.1–§5.2): the lattice, exact A* against a brute-force Dijkstra, and Dyna-Q /
//! Q-learning on the paper's two obstacle sets.

use proptest::prelude::*;
use rpp_core::config::Reward;
use rpp_core::lattice::{Lattice, ACTIONS};
use rpp_core::search::astar::{astar, min_steps};
use rpp_core::search::dyna_q::{train, DynaQParams, Progress};
use rpp_core::search::{LatticePath, Phase1Error, Phase1Problem};
use rpp_core::RppError;

use rpp_core::paper::{
    OBSTACLE_SET_1 as SET1, OBSTACLE_SET_2 as SET2, START, TARGET_1 as TARGET1, TARGET_2 as TARGET2,
};

/// The paper's box and lattice.
fn paper_lattice() -> Lattice {
    Lattice::new([-5.0; 3], [5.0; 3], 1.0).unwrap()
}

/// A Phase-1 set-up in reverse mode: the agent starts at the target, its goal is the start.
struct Setup {
    lattice: Lattice,
    blocked: Vec<bool>,
    start: usize,
    goal: usize,
}

impl Setup {
    fn paper(set: usize) -> Setup {
        let lattice = paper_lattice();
        let (obstacles, target): (&[[f64; 3]], _) = if set == 1 { (&SET1, TARGET1) } else { (&SET2, TARGET2) };
        let blocked = lattice.mask_of_points(obstacles);
        let start = lattice.index_of(target).unwrap();
        let goal = lattice.index_of(START).unwrap();
        Setup { lattice, blocked, start, goal }
    }
    fn problem(&self) -> Phase1Problem<'_> {
        Phase1Problem { lattice: &self.lattice, blocked: &self.blocked, start: self.start, goal: self.goal }
    }
}

/// Length, in steps, of the move between two neighbouring states (panics when not neighbours).
fn move_len(l: &Lattice, a: usize, b: usize) -> f64 {
    let (ca, cb) = (l.coords(a), l.coords(b));
    let mut axes = 0;
    for i in 0..3 {
        let d = ca[i].abs_diff(cb[i]);
        assert!(d <= 1, "states {a} and {b} are not neighbours");
        axes += d;
    }
    assert!(axes > 0, "a path repeats state {a}");
    (axes as f64).sqrt()
}

/// Checks a path is a valid lattice path of the problem and returns its length summed move by move.
fn check_path(p: &Phase1Problem<'_>, path: &LatticePath) -> f64 {
    assert_eq!(path.states.first(), Some(&p.start));
    assert_eq!(path.states.last(), Some(&p.goal));
    for &s in &path.states {
        assert!(!p.blocked[s], "path crosses blocked state {s}");
    }
    let len: f64 = path.states.windows(2).map(|w| move_len(p.lattice, w[0], w[1])).sum::<f64>() * p.lattice.step();
    assert!((len - path.length_m).abs() < 1e-9, "reported length {} != {len}", path.length_m);
    len
}

/// Brute-force Dijkstra: O(n²) selection of the closest unsettled state, neighbours found by
/// comparing coordinates of every pair (no use of the lattice's neighbour function).
fn brute_dijkstra(p: &Phase1Problem<'_>) -> Option<f64> {
    let n = p.lattice.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    dist[p.start] = 0.0;
    loop {
        let u = (0..n).filter(|&i| !done[i] && dist[i].is_finite()).min_by(|&a, &b| dist[a].total_cmp(&dist[b]))?;
        if u == p.goal {
            return Some(dist[u] * p.lattice.step());
        }
        done[u] = true;
        let cu = p.lattice.coords(u);
        for v in 0..n {
            let cv = p.lattice.coords(v);
            let d: Vec<usize> = (0..3).map(|i| cu[i].abs_diff(cv[i])).collect();
            if v == u || p.blocked[v] || d.iter().any(|&x| x > 1) {
                continue;
            }
            let w = (d.iter().sum::<usize>() as f64).sqrt();
            if dist[u] + w < dist[v] {
                dist[v] = dist[u] + w;
            }
        }
    }
}

/// Brute-force fewest moves: repeated relaxation until nothing changes.
fn brute_min_steps(p: &Phase1Problem<'_>) -> Option<usize> {
    let n = p.lattice.len();
    let mut dist = vec![usize::MAX; n];
    dist[p.start] = 0;
    let mut changed = true;
    while changed {
        changed = false;
        for u in 0..n {
            if dist[u] == usize::MAX {
                continue;
            }
            for v in 0..n {
                let (cu, cv) = (p.lattice.coords(u), p.lattice.coords(v));
                let near = (0..3).all(|i| cu[i].abs_diff(cv[i]) <= 1);
                if near && v != u && !p.blocked[v] && dist[u] + 1 < dist[v] {
                    dist[v] = dist[u] + 1;
                    changed = true;
                }
            }
        }
    }
    (dist[p.goal] != usize::MAX).then_some(dist[p.goal])
}

fn params(reward: Reward, gamma: f64, seed: u64) -> DynaQParams {
    DynaQParams { reward, gamma, seed, ..DynaQParams::default() }
}

// ---------------------------------------------------------------- lattice

#[test]
fn lattice_points_indices_and_neighbours() {
    let l = paper_lattice();
    assert_eq!(l.dims(), [11, 11, 11]);
    assert_eq!(l.len(), 1331);
    // Index formula i + nx (j + ny k).
    let s = l.index_of([-4.0, -5.0, -3.0]).unwrap();
    assert_eq!(s, 1 + 11 * 11 * 2); // i = 1, j = 0, k = 2
    assert_eq!(l.point(s), [-4.0, -5.0, -3.0]);
    // Off-lattice, outside, non-finite.
    assert_eq!(l.index_of([0.5, 0.0, 0.0]), None);
    assert_eq!(l.index_of([6.0, 0.0, 0.0]), None);
    assert_eq!(l.index_of([f64::NAN, 0.0, 0.0]), None);
    // Within 1e-6 step of a point counts.
    assert_eq!(l.index_of([1.0 + 1e-8, 2.0, 3.0]), l.index_of([1.0, 2.0, 3.0]));
    // Corner: of the 26 moves exactly 7 stay inside.
    let corner = l.index_of([-5.0; 3]).unwrap();
    assert_eq!((0..26).filter(|&a| l.neighbor(corner, a).is_some()).count(), 7);
    // ACTIONS has 26 distinct non-zero moves and 25 - a reverses a.
    for a in 0..26 {
        assert_ne!(ACTIONS[a], [0, 0, 0]);
        let r = ACTIONS[25 - a];
        assert_eq!([-r[0], -r[1], -r[2]], ACTIONS[a]);
        let centre = l.index_of([0.0; 3]).unwrap();
        let t = l.neighbor(centre, a).unwrap();
        let p = l.point(t);
        assert_eq!(p, [ACTIONS[a][0] as f64, ACTIONS[a][1] as f64, ACTIONS[a][2] as f64]);
        assert_eq!(l.neighbor(t, 25 - a), Some(centre));
    }
    let table = l.neighbor_table();
    for s in [0, 17, 600, 1330] {
        for a in 0..26 {
            assert_eq!(l.neighbor(s, a).map(|t| t as u32).unwrap_or(u32::MAX), table[s * 26 + a]);
        }
    }
}

#[test]
fn lattice_slack_and_errors() {
    // 3 * 0.3 rounds to 0.8999999999999999: the 1e-9 slack keeps the last point.
    let l = Lattice::new([0.0; 3], [0.3 * 3.0, 1.0, 0.95], 0.3).unwrap();
    assert_eq!(l.dims(), [4, 4, 4]);
    // A degenerate box has one point per flat axis.
    assert_eq!(Lattice::new([1.0; 3], [1.0; 3], 0.5).unwrap().len(), 1);
    for (min, max, step) in [
        ([0.0; 3], [1.0; 3], 0.0),
        ([0.0; 3], [1.0; 3], -1.0),
        ([0.0; 3], [1.0; 3], f64::NAN),
        ([0.0, 2.0, 0.0], [1.0; 3], 0.5),
        ([0.0; 3], [f64::INFINITY, 1.0, 1.0], 0.5),
        ([0.0; 3], [1.0; 3], 1e-300),
    ] {
        assert!(matches!(Lattice::new(min, max, step), Err(RppError::InvalidInput(_))), "{min:?} {max:?} {step}");
    }
}

proptest! {
    #[test]
    fn index_of_inverts_point(nx in 1usize..6, ny in 1usize..6, nz in 1usize..6, step in 0.05f64..3.0,
                              mx in -10.0f64..10.0, s in 0usize..1000) {
        let min = [mx, -mx, 0.5 * mx];
        let max = [min[0] + step * (nx - 1) as f64, min[1] + step * (ny - 1) as f64, min[2] + step * (nz - 1) as f64];
        let l = Lattice::new(min, max, step).unwrap();
        prop_assert_eq!(l.dims(), [nx, ny, nz]);
        let s = s % l.len();
        prop_assert_eq!(l.index_of(l.point(s)), Some(s));
    }
}

// ---------------------------------------------------------------- A* and BFS

/// A small random problem: dims 2..=5 per axis, about `density` of the states blocked.
fn small_problem() -> impl Strategy<Value = (Lattice, Vec<bool>, usize, usize)> {
    (2usize..=5, 2usize..=5, 2usize..=5, 0.0f64..0.5).prop_flat_map(|(nx, ny, nz, density)| {
        let l =
            Lattice::new([0.0; 3], [(nx - 1) as f64 * 0.5, (ny - 1) as f64 * 0.5, (nz - 1) as f64 * 0.5], 0.5).unwrap();
        let n = l.len();
        (Just(l), proptest::collection::vec(proptest::bool::weighted(density), n), 0..n, 0..n).prop_map(
            |(l, mut blocked, s, g)| {
                blocked[s] = false;
                blocked[g] = false;
                (l, blocked, s, g)
            },
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn astar_matches_brute_force_dijkstra((l, blocked, start, goal) in small_problem()) {
        let p = Phase1Problem { lattice: &l, blocked: &blocked, start, goal };
        let want = brute_dijkstra(&p);
        match astar(&p) {
            Ok(path) => {
                let len = check_path(&p, &path);
                let want = want.expect("A* found a path Dijkstra did not");
                prop_assert!((len - want).abs() < 1e-9, "A* {len} vs Dijkstra {want}");
            }
            Err(Phase1Error::Unreachable) => prop_assert!(want.is_none()),
            Err(e) => prop_assert!(false, "unexpected {e:?}"),
        }
        prop_assert_eq!(min_steps(&p), brute_min_steps(&p));
        // Deterministic: the same problem twice gives the same path.
        prop_assert_eq!(astar(&p).ok(), astar(&p).ok());
    }
}

#[test]
fn astar_on_the_paper_sets_is_optimal() {
    for set in [1, 2] {
        let su = Setup::paper(set);
        let p = su.problem();
        let path = astar(&p).unwrap();
        let len = check_path(&p, &path);
        let want = brute_dijkstra(&p).unwrap();
        assert!((len - want).abs() < 1e-9, "set {set}: A* {len} vs Dijkstra {want}");
        assert_eq!(min_steps(&p), brute_min_steps(&p));
        // The optimum is at least the obstacle-free bound and needs at least as many moves as
        // the Chebyshev distance (6 on both sets: z from -2 to 4 is 6, y from 3 to -2 is 5).
        assert!(min_steps(&p).unwrap() >= 6);
    }
}

#[test]
fn astar_and_min_steps_errors() {
    let mut su = Setup::paper(2);
    su.blocked[su.start] = true;
    assert_eq!(astar(&su.problem()), Err(Phase1Error::StartBlocked));
    assert_eq!(min_steps(&su.problem()), None);
    let mut su = Setup::paper(2);
    su.blocked[su.goal] = true;
    assert_eq!(astar(&su.problem()), Err(Phase1Error::GoalBlocked));
    let su = Setup::paper(2);
    let short = vec![false; 10];
    let p = Phase1Problem { blocked: &short, ..su.problem() };
    assert!(matches!(astar(&p), Err(Phase1Error::InvalidProblem(_))));
    let p = Phase1Problem { goal: 5000, ..su.problem() };
    assert!(matches!(astar(&p), Err(Phase1Error::InvalidProblem(_))));
}

/// The paper set-up with the goal (the scene's start) enclosed by its 26 neighbours.
fn walled_off() -> Setup {
    let mut su = Setup::paper(1);
    for a in 0..26 {
        if let Some(t) = su.lattice.neighbor(su.goal, a) {
            su.blocked[t] = true;
        }
    }
    su
}

#[test]
fn walled_off_goal_is_unreachable() {
    let su = walled_off();
    assert_eq!(astar(&su.problem()), Err(Phase1Error::Unreachable));
    assert_eq!(min_steps(&su.problem()), None);
}

// ---------------------------------------------------------------- Dyna-Q

/// Seeds the Dyna-Q tests run (each run ~50 ms at the test profile's opt-level).
const SEEDS: [u64; 3] = [1, 2, 3];

#[test]
fn paper_reward_reaches_min_steps() {
    for set in [1, 2] {
        let su = Setup::paper(set);
        let p = su.problem();
        let best = min_steps(&p).unwrap();
        for seed in SEEDS {
            let out = train(&p, &params(Reward::Paper, 0.9, seed), None).unwrap();
            check_path(&p, &out.path);
            assert_eq!(out.path.states.len() - 1, best, "set {set} seed {seed}");
            assert_eq!(out.episodes_run, 10_000);
            assert_eq!(out.stats.len(), 10_000);
        }
    }
}

#[test]
fn length_reward_with_gamma_1_reaches_the_astar_length() {
    for set in [1, 2] {
        let su = Setup::paper(set);
        let p = su.problem();
        let best = astar(&p).unwrap().length_m;
        for seed in SEEDS {
            let out = train(&p, &params(Reward::Length, 1.0, seed), None).unwrap();
            let len = check_path(&p, &out.path);
            assert!((len - best).abs() < 1e-9, "set {set} seed {seed}: {len} vs A* {best}");
        }
    }
}

#[test]
fn training_is_deterministic_and_records_convergence() {
    let su = Setup::paper(2);
    let p = su.problem();
    let a = train(&p, &params(Reward::Paper, 0.9, 7), None).unwrap();
    let b = train(&p, &params(Reward::Paper, 0.9, 7), None).unwrap();
    assert_eq!(a, b);
    // Convergence: from the recorded episode on, every roll-out has the final path's move count,
    // and the episode before it (if any) did not have the same composition and count.
    let c = a.converged_episode.expect("converged");
    assert!(c >= 1 && c <= a.episodes_run);
    let moves = (a.path.states.len() - 1) as u32;
    assert!(a.stats[c - 1..].iter().all(|s| s.greedy_steps == Some(moves)));
    // Early on the agent wanders: the first episode takes more steps than the final path has.
    assert!(a.stats[0].steps as usize > a.path.states.len());
}

#[test]
fn q_learning_and_early_stop() {
    let su = Setup::paper(2);
    let p = su.problem();
    let best = min_steps(&p).unwrap();
    let ql = train(&p, &DynaQParams { planning_steps: 0, ..params(Reward::Paper, 0.9, 1) }, None);
    // Q-learning may or may not converge in 10^4 episodes; either way it is reported, not a panic.
    match ql {
        Ok(out) => check_path(&p, &out.path),
        Err(Phase1Error::NotConverged { episodes, .. }) => {
            assert_eq!(episodes, 10_000);
            0.0
        }
        Err(e) => panic!("unexpected {e:?}"),
    };
    let es = train(&p, &DynaQParams { early_stop: true, ..params(Reward::Paper, 0.9, 1) }, None).unwrap();
    assert!(es.episodes_run < 10_000);
    assert_eq!(es.stats.len(), es.episodes_run);
    let c = es.converged_episode.unwrap();
    assert_eq!(es.episodes_run - c + 1, rpp_core::search::dyna_q::EARLY_STOP_WINDOW);
    assert_eq!(es.path.states.len() - 1, best);
}

#[test]
fn progress_is_reported() {
    let su = Setup::paper(1);
    let p = su.problem();
    let mut calls: Vec<Progress> = Vec::new();
    let mut cb = |pr: Progress| calls.push(pr);
    let out = train(&p, &DynaQParams { episodes: 1000, ..params(Reward::Paper, 0.9, 1) }, Some(&mut cb)).unwrap();
    assert_eq!(calls.len(), 100);
    assert!(calls.windows(2).all(|w| w[0].episode < w[1].episode));
    let last = calls.last().unwrap();
    assert_eq!((last.episode, last.episodes), (1000, 1000));
    assert_eq!(last.greedy_steps, Some((out.path.states.len() - 1) as u32));
}

#[test]
fn a_corridor_is_learnt_exactly() {
    // A 5 x 1 x 1 lattice: the only path is 0 -> 1 -> 2 -> 3 -> 4.
    let l = Lattice::new([0.0; 3], [4.0, 0.0, 0.0], 1.0).unwrap();
    let blocked = vec![false; 5];
    let p = Phase1Problem { lattice: &l, blocked: &blocked, start: 0, goal: 4 };
    for reward in [Reward::Paper, Reward::Length] {
        let out = train(&p, &DynaQParams { episodes: 200, ..params(reward, 0.9, 3) }, None).unwrap();
        assert_eq!(out.path.states, vec![0, 1, 2, 3, 4]);
        assert!((out.path.length_m - 4.0).abs() < 1e-12);
    }
}

#[test]
fn dyna_q_errors() {
    let mut su = Setup::paper(1);
    su.blocked[su.start] = true;
    assert_eq!(train(&su.problem(), &DynaQParams::default(), None), Err(Phase1Error::StartBlocked));
    let mut su = Setup::paper(1);
    su.blocked[su.goal] = true;
    assert_eq!(train(&su.problem(), &DynaQParams::default(), None), Err(Phase1Error::GoalBlocked));
    // Walled off: detected by BFS before any episode, so it returns at once.
    let su = walled_off();
    let t = std::time::Instant::now();
    assert_eq!(train(&su.problem(), &DynaQParams::default(), None), Err(Phase1Error::Unreachable));
    assert!(t.elapsed().as_millis() < 100, "took {:?}", t.elapsed());
    // No training at all: the all-zero Q-table's roll-out does not reach the goal.
    let su = Setup::paper(1);
    let r = train(&su.problem(), &DynaQParams { episodes: 0, ..DynaQParams::default() }, None);
    assert!(matches!(r, Err(Phase1Error::NotConverged { episodes: 0, .. })), "{r:?}");
    let r = train(&su.problem(), &DynaQParams { alpha: 1.5, ..DynaQParams::default() }, None);
    assert!(matches!(r, Err(Phase1Error::InvalidProblem(_))));
}

/// A mask asked state by state that records what was asked (SPEC §8.2's lazy pruning).
struct Counting<'a> {
    mask: &'a [bool],
    asked: std::sync::Mutex<std::collections::BTreeSet<usize>>,
}

impl rpp_core::search::BlockedStates for Counting<'_> {
    fn is_blocked(&self, s: usize) -> bool {
        self.asked.lock().unwrap().insert(s);
        self.mask[s]
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn lazy_blocking_gives_the_eager_path((l, blocked, start, goal) in small_problem()) {
        let p = Phase1Problem { lattice: &l, blocked: &blocked, start, goal };
        let lazy = Counting { mask: &blocked, asked: Default::default() };
        prop_assert_eq!(rpp_core::search::astar::astar_on(&l, &lazy, start, goal).ok(), astar(&p).ok());
        prop_assert_eq!(rpp_core::search::astar::min_steps_on(&l, &lazy, start, goal), min_steps(&p));
    }
}

#[test]
fn lazy_astar_asks_only_near_the_path() {
    // An open 41³ lattice (68,921 states, the 0.05 m over 2 m of SPEC §8.2): a corner-to-corner
    // A* asks the states next to the straight path, a tiny share of the lattice.
    let l = Lattice::new([0.0; 3], [2.0; 3], 0.05).unwrap();
    assert_eq!(l.len(), 68_921);
    let mask = vec![false; l.len()];
    let lazy = Counting { mask: &mask, asked: Default::default() };
    let path = rpp_core::search::astar::astar_on(&l, &lazy, 0, l.len() - 1).unwrap();
    assert_eq!(path.states.len(), 41);
    let asked = lazy.asked.lock().unwrap().len();
    assert!(asked < 2_000, "asked {asked} of {} states", l.len());
}
