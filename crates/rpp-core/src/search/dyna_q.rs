//! Dyna-Q and Q-learning on the lattice (SPEC §5.2; paper eq. 2, 6, 7, §3.2.5).

use super::astar::bfs;
use super::chacha8::ChaCha8Rng;
use super::{LatticePath, Phase1Error, Phase1Problem};
use crate::config::Reward;
use crate::lattice::{action_axes, ACTIONS, MOVE_LENGTH};
use rand::{Rng, RngCore};

/// Learning parameters of eq. 2, 6 and 7 (SPEC §5.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynaQParams {
    /// Episodes `N_Q` (default 10^4).
    pub episodes: usize,
    /// Simulated updates per real step `N_d` (default 80; 0 is plain Q-learning).
    pub planning_steps: usize,
    /// Learning rate α (default 0.05).
    pub alpha: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Reward variant.
    pub reward: Reward,
    /// Cap on the steps of one episode (default 1000).
    pub episode_step_limit: usize,
    /// Stop once converged.
    pub early_stop: bool,
    /// RNG seed.
    pub seed: u64,
}

impl Default for DynaQParams {
    fn default() -> Self {
        DynaQParams {
            episodes: 10_000,
            planning_steps: 80,
            alpha: 0.05,
            gamma: 0.9,
            reward: Reward::Paper,
            episode_step_limit: 1000,
            early_stop: false,
            seed: 1,
        }
    }
}

/// Statistics of one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStats {
    /// Real steps taken (the paper's Fig. 6 "number of nodes").
    pub steps: u32,
    /// Whether the episode reached the goal.
    pub reached_goal: bool,
    /// Number of moves of the greedy roll-out after the episode, when it reaches the goal.
    pub greedy_steps: Option<u32>,
}

/// Progress report, sent every few episodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Episodes done so far in this run.
    pub episode: usize,
    /// Episodes this run will do at most (`N_Q`).
    pub episodes: usize,
    /// Moves of the current greedy roll-out, when it reaches the goal.
    pub greedy_steps: Option<u32>,
}

/// What training produced.
#[derive(Clone, Debug, PartialEq)]
pub struct DynaQOutcome {
    /// The greedy roll-out from the agent's start.
    pub path: LatticePath,
    /// Episodes actually run.
    pub episodes_run: usize,
    /// First episode (1-based) from which the greedy roll-out reaches the goal with a length no
    /// later episode changes.
    pub converged_episode: Option<usize>,
    /// One entry per episode run.
    pub stats: Vec<EpisodeStats>,
}

/// With `early_stop`, training stops once the greedy roll-out has reached the goal with the same
/// composition of moves (hence the same number of moves and the same Euclidean length) after this
/// many consecutive episodes. `converged_episode` is then the first episode of that run. (On the
/// paper's two scenes, 20 seeds each, a window of 500 stopped 2 of 40 runs on a path with more
/// than the fewest moves; 1000 stopped none, after ~1300 episodes with the paper reward.)
pub const EARLY_STOP_WINDOW: usize = 1000;

/// Number of actions.
const NA: usize = ACTIONS.len();

/// Reward of eq. 7 (and of the `length` variant) for the goal, a blocked state, leaving the box.
const R_GOAL: f64 = 200.0;
const R_BLOCKED: f64 = -100.0;
const R_OUTSIDE: f64 = -5.0;

/// The deterministic environment, tabulated once: for every `(s, a)` (index `s * 26 + a`) the state
/// the agent is in afterwards (`s` itself after a blocked or out-of-box move) and the reward.
/// Dyna-Q's model of a pair is exactly this entry, so the model only records *which* pairs it
/// has seen.
///
/// Each entry is packed in one `u32`, `next << 4 | reward code`, with the reward itself in a
/// 16-entry table: the planning loop is bound by memory traffic, and 4 bytes a pair keeps the
/// table (138 kB on the paper's lattice) in L2 next to the Q-table.
struct Env {
    packed: Vec<u32>,
    rewards: [f64; 16],
}

/// Reward codes of [`Env`]: the index into `Env::rewards`.
const CODE_OUTSIDE: u32 = 0;
const CODE_BLOCKED: u32 = 1;
const CODE_CLOSER: u32 = 2;
const CODE_NOT_CLOSER: u32 = 3;
/// `CODE_MOVE + axes`: a free move along `axes` axes (length reward); `CODE_GOAL + axes`: the move
/// into the goal.
const CODE_MOVE: u32 = 4;
const CODE_GOAL: u32 = 8;

/// Largest state count: the packed table keeps 28 bits of a state, and a model entry 32 bits of
/// a pair index `s * 26 + a` (beyond that the pair would spill into the entry's other half, which
/// the unchecked indexing of [`QTable::update_with`] relies on). Either way a Q-table of this size
/// is tens of gigabytes.
const MAX_STATES: usize = {
    let by_pair = ((1u64 << 32) / NA as u64) as usize;
    if by_pair < 1 << 28 {
        by_pair
    } else {
        1 << 28
    }
};

impl Env {
    fn new(problem: &Phase1Problem<'_>, reward: Reward) -> Self {
        let lattice = problem.lattice;
        let n = lattice.len();
        let neighbors = lattice.neighbor_table();
        let goal_c = lattice.coords(problem.goal);
        // Squared distance to the goal in lattice units: exact integers, so "shrinks" is exact.
        let d2 = |s: usize| -> u64 {
            let c = lattice.coords(s);
            (0..3).map(|i| (c[i].abs_diff(goal_c[i]) as u64).pow(2)).sum()
        };
        let mut rewards = [0.0; 16];
        rewards[CODE_OUTSIDE as usize] = R_OUTSIDE;
        rewards[CODE_BLOCKED as usize] = R_BLOCKED;
        rewards[CODE_CLOSER as usize] = 1.0;
        rewards[CODE_NOT_CLOSER as usize] = -1.0;
        for axes in 1..=3 {
            let len = MOVE_LENGTH[axes];
            rewards[CODE_MOVE as usize + axes] = -len;
            rewards[CODE_GOAL as usize + axes] = if reward == Reward::Paper { R_GOAL } else { R_GOAL - len };
        }
        let mut packed = vec![0u32; n * NA];
        for s in 0..n {
            let ds = d2(s);
            for a in 0..NA {
                let sa = s * NA + a;
                let t = neighbors[sa];
                let axes = action_axes(a) as u32;
                let (t, code) = if t == u32::MAX {
                    (s as u32, CODE_OUTSIDE)
                } else if problem.blocked[t as usize] {
                    (s as u32, CODE_BLOCKED)
                } else if t as usize == problem.goal {
                    (t, CODE_GOAL + axes)
                } else {
                    let code = match reward {
                        Reward::Paper if d2(t as usize) < ds => CODE_CLOSER,
                        Reward::Paper => CODE_NOT_CLOSER,
                        Reward::Length => CODE_MOVE + axes,
                    };
                    (t, code)
                };
                packed[sa] = t << 4 | code;
            }
        }
        Env { packed, rewards }
    }

    /// The state after `(s, a)`.
    #[inline(always)]
    fn next(&self, sa: usize) -> usize {
        (self.packed[sa] >> 4) as usize
    }
}

/// Planning draws are made in batches of at most this many words.
const BATCH: usize = 256;

/// Lemire's multiply-and-reject for a draw from `0..n` (`0 < n`): the index for the word `w`,
/// exact (no modulo bias), or `None` when the word is rejected (probability below `n / 2^32`)
/// and the next word of the stream must be tried instead.
#[inline(always)]
fn lemire(n: u32, w: u32) -> Option<usize> {
    let m = w as u64 * n as u64;
    if (m as u32) < n {
        return lemire_slow(n, m);
    }
    Some((m >> 32) as usize)
}

/// [`lemire`]'s rare path: the low half of `m` is below `n`, so the word may be rejected.
#[cold]
#[inline(never)]
fn lemire_slow(n: u32, m: u64) -> Option<usize> {
    let threshold = n.wrapping_neg() % n;
    ((m as u32) >= threshold).then_some((m >> 32) as usize)
}

/// A pick of a planning batch whose word [`lemire`] rejected, redrawn after the batch's words. No
/// model entry equals it: an entry's bits 32..36 are a reward code, below 12.
const REJECTED: u64 = u64::MAX;

/// Fills `picked` with `entry(i)` for an index `i` drawn from `0..n` by [`lemire`] per word of
/// `rng`, in order: the words are read in the RNG's buffer ([`ChaCha8Rng::with_words`]), not
/// copied out. A rejected word is redrawn from the words after the batch's, as drawing the batch's
/// words first and then each pick in turn does; that is done once the batch's words are all read.
///
/// `entry` is only called with `i < n`: [`lemire`]'s index is the high half of `w * n`, a `u32`
/// times `n` (callers may rely on this to skip bounds checks).
#[inline(always)]
fn draw_batch(n: u32, picked: &mut [u64], rng: &mut ChaCha8Rng, mut entry: impl FnMut(usize) -> u64) {
    let mut done = 0;
    let mut rejected = false;
    rng.with_words(picked.len(), |words| {
        for (&w, p) in words.iter().zip(&mut picked[done..]) {
            *p = match lemire(n, w) {
                Some(i) => entry(i),
                None => {
                    rejected = true;
                    REJECTED
                }
            };
        }
        done += words.len();
    });
    if rejected {
        redraw_rejected(n, picked, rng, entry);
    }
}

/// [`draw_batch`]'s redraws: the picks of `picked` marked [`REJECTED`], in order, each from the
/// next words of `rng` until one is accepted.
#[cold]
#[inline(never)]
fn redraw_rejected(n: u32, picked: &mut [u64], rng: &mut ChaCha8Rng, mut entry: impl FnMut(usize) -> u64) {
    for p in picked.iter_mut().filter(|p| **p == REJECTED) {
        let i = loop {
            if let Some(i) = lemire(n, rng.next_u32()) {
                break i;
            }
        };
        *p = entry(i);
    }
}

/// The Q-table (flat, `s * 26 + a`) and each row's maximum, kept exact so `max_a Q(s', a)` and
/// the greedy choice cost O(1) instead of a 26-wide scan.
struct QTable {
    q: Vec<f64>,
    vmax: Vec<f64>,
}

impl QTable {
    /// All zeros (eq. 2 starts there) for `n` states.
    fn new(n: usize) -> Self {
        QTable { q: vec![0.0; n * NA], vmax: vec![0.0; n] }
    }

    /// Eq. 2: `Q(s,a) ← (1-α) Q(s,a) + α (r + γ max_a' Q(s',a'))`. The goal's row is never
    /// updated (no step starts there), so `vmax[goal]` stays 0: the terminal value.
    #[inline(always)]
    fn update(&mut self, env: &Env, sa: usize, alpha: f64, gamma: f64) {
        self.update_with(env, sa, env.packed[sa], alpha, gamma);
    }

    /// [`QTable::update`] with the pair's packed environment entry `e` already at hand.
    ///
    /// The indices are not bounds-checked: on the hot path the checks are a sizeable share of
    /// the instructions of an update. Every caller passes a pair of the lattice (`sa < n * 26`)
    /// and its own entry of `env`, whose successor is a state (`< n`, by [`Env::new`]); the
    /// Q-table has `n * 26` entries and `n` row maxima ([`QTable::new`]). So `sa`, `sa / 26` and
    /// `e >> 4` are in bounds.
    #[inline(always)]
    fn update_with(&mut self, env: &Env, sa: usize, e: u32, alpha: f64, gamma: f64) {
        let s = sa / NA;
        let next = (e >> 4) as usize;
        debug_assert!(sa < self.q.len() && next < self.vmax.len() && self.q.len() == self.vmax.len() * NA);
        // SAFETY: in bounds, as above.
        let (vmax_next, old) = unsafe { (*self.vmax.get_unchecked(next), *self.q.get_unchecked(sa)) };
        let target = env.rewards[(e & 15) as usize] + gamma * vmax_next;
        let new = (1.0 - alpha) * old + alpha * target;
        // SAFETY: in bounds, as above.
        let (q_sa, m_s) = unsafe { (self.q.get_unchecked_mut(sa), self.vmax.get_unchecked_mut(s)) };
        *q_sa = new;
        let m = *m_s;
        // Branch-free in the common case: which way `new` compares to the row maximum is a coin
        // flip for the predictor, and so is whether `old` was the maximum (about one update in
        // eight on the paper's scenes). Only their conjunction, a drop of the maximum itself
        // (about one update in 10^4), branches: `old == m && new < m` is tested as `lo < m`
        // with a select, which the compiler keeps branch-free where it splits `&&` (and `&`)
        // into two branches. (`inf < m` is false for every `m`, NaN included.)
        *m_s = if new > m { new } else { m };
        let lo = if old == m { new } else { f64::INFINITY };
        if lo < m {
            // The maximum may have dropped.
            self.vmax[s] = self.q[s * NA..s * NA + NA].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        }
    }

    /// One planning batch of `picked.len()` simulated updates: for each of as many words of
    /// `rng`, in order, a pair drawn uniformly from `model` ([`draw_batch`]), then the updates
    /// of those pairs in the same order.
    ///
    /// The pairs' model entries are gathered into `picked` before any update: the random reads
    /// of the model then overlap instead of lying on each update's dependency chain. The model
    /// does not change during a batch and the updates do not touch the RNG, so this draws and
    /// updates exactly what drawing one pair per update would. (Each pair's Q entry was also
    /// prefetched here; with the words read in place that made a run ~10 % slower: 40.1–41.7 →
    /// 35.9–36.4 ms without it, medians of 15 runs, four alternations. The tables fit in L2.)
    ///
    /// Kept out of line, and the updates in a function of their own: in a small function the
    /// constants and table bases stay in registers (with the drawing's state live as well, the
    /// update loop reloaded three of them from the stack each iteration).
    #[inline(never)]
    fn plan_batch(
        &mut self,
        env: &Env,
        model: &[u64],
        picked: &mut [u64],
        rng: &mut ChaCha8Rng,
        alpha: f64,
        gamma: f64,
    ) {
        draw_batch(model.len() as u32, picked, rng, |i| {
            debug_assert!(i < model.len());
            // SAFETY: `draw_batch` passes indices below its `n`, here `model.len()`, which fits
            // in a `u32` (at most `MAX_STATES * 26 < 2^32` pairs), so the cast kept it whole.
            unsafe { *model.get_unchecked(i) }
        });
        self.update_batch(env, picked, alpha, gamma);
    }

    /// [`QTable::update_with`] on each model entry of `picked`, in order.
    #[inline(never)]
    fn update_batch(&mut self, env: &Env, picked: &[u64], alpha: f64, gamma: f64) {
        for &m in picked {
            self.update_with(env, m as u32 as usize, (m >> 32) as u32, alpha, gamma);
        }
    }

    /// The greedy action at `s`, ties broken uniformly at random (eq. 6).
    #[inline]
    fn greedy_random_tie(&self, s: usize, rng: &mut ChaCha8Rng) -> usize {
        let row = &self.q[s * NA..s * NA + NA];
        let m = self.vmax[s];
        let mut ties = [0u8; NA];
        let mut count = 0;
        // Branch-free: whether an action ties is data the predictor cannot learn. Each action is
        // written at the end of the list, which only grows past it when it ties (`count <= a`).
        for (a, &v) in row.iter().enumerate() {
            ties[count] = a as u8;
            count += (v == m) as usize;
        }
        if count == 1 {
            ties[0] as usize
        } else {
            ties[rng.random_range(0..count)] as usize
        }
    }

    /// The greedy action at `s`, ties broken by the lowest action index (the roll-out must not
    /// draw from the training RNG, and must be a function of Q alone).
    #[inline]
    fn greedy_first(&self, s: usize) -> usize {
        let m = self.vmax[s];
        self.q[s * NA..s * NA + NA].iter().position(|&v| v == m).unwrap_or(0)
    }
}

/// How a greedy roll-out ended.
enum Rollout {
    /// Reached the goal with this composition (face, edge, space moves).
    Reached([u32; 3]),
    /// After `moves` moves it would enter `state` again (`state` is where it stands when the move
    /// is blocked or leaves the box).
    Revisits { moves: usize, state: usize },
}

/// Follows the greedy policy (lowest-index ties) from `start` until the goal or a revisit.
/// `stamp`/`stamp_id` mark visited states without clearing an array each episode; `states`, when
/// given, receives the states visited.
fn rollout(
    env: &Env,
    qt: &QTable,
    start: usize,
    goal: usize,
    stamp: &mut [u32],
    stamp_id: &mut u32,
    mut states: Option<&mut Vec<usize>>,
) -> Rollout {
    *stamp_id = stamp_id.wrapping_add(1);
    if *stamp_id == 0 {
        stamp.fill(0);
        *stamp_id = 1;
    }
    let id = *stamp_id;
    let mut counts = [0u32; 3];
    let mut s = start;
    stamp[s] = id;
    if let Some(v) = states.as_deref_mut() {
        v.push(s);
    }
    for moves in 0.. {
        let a = qt.greedy_first(s);
        let t = env.next(s * NA + a);
        if t != goal && stamp[t] == id {
            return Rollout::Revisits { moves, state: t };
        }
        counts[action_axes(a) - 1] += 1;
        if let Some(v) = states.as_deref_mut() {
            v.push(t);
        }
        if t == goal {
            return Rollout::Reached(counts);
        }
        stamp[t] = id;
        s = t;
    }
    unreachable!("a roll-out visits each state at most once")
}

/// Trains and returns the greedy path. `progress` is called every ~1% of the episodes and at the
/// end.
///
/// The algorithm is SPEC §5.2 to the letter: reward eq. 7 (or the `length` variant), update eq. 2
/// with Q starting at 0, ε = `1 / N^0.1` in episode `N` (eq. 6) with random tie-breaking among
/// greedy actions, and after every real step `planning_steps` simulated updates on pairs drawn
/// uniformly from those seen so far (Dyna-Q, §3.2.5). The greedy roll-out after each episode
/// (ties by lowest action index) gives [`EpisodeStats::greedy_steps`] and the convergence episode;
/// the convergence criterion is that the roll-out's composition of moves (so its number of moves
/// and its Euclidean length) no longer changes. With `early_stop` training ends once that has
/// held for [`EARLY_STOP_WINDOW`] consecutive episodes.
///
/// Errors: [`Phase1Error::StartBlocked`], [`Phase1Error::GoalBlocked`], [`Phase1Error::Unreachable`]
/// (checked by BFS before training), [`Phase1Error::NotConverged`] when the final roll-out does
/// not reach the goal, [`Phase1Error::InvalidProblem`] for a malformed problem or parameters out
/// of range (α, γ outside [0, 1]).
///
/// When start and goal coincide the path is that one state and no episode runs.
pub fn train(
    problem: &Phase1Problem<'_>,
    params: &DynaQParams,
    progress: Option<&mut dyn FnMut(Progress)>,
) -> Result<DynaQOutcome, Phase1Error> {
    train_until(problem, params, progress, &|| false)
}

/// [`train`] that asks `stop()` before each episode and, when it says yes, ends training there
/// (the result is then that of the episodes run so far; a caller that stops discards it).
pub fn train_until(
    problem: &Phase1Problem<'_>,
    params: &DynaQParams,
    mut progress: Option<&mut dyn FnMut(Progress)>,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<DynaQOutcome, Phase1Error> {
    problem.validate()?;
    for (name, v) in [("alpha", params.alpha), ("gamma", params.gamma)] {
        if !(0.0..=1.0).contains(&v) {
            return Err(Phase1Error::InvalidProblem(format!("{name} must be in [0, 1], got {v}")));
        }
    }
    let lattice = problem.lattice;
    let n = lattice.len();
    if n > MAX_STATES {
        return Err(Phase1Error::InvalidProblem(format!("{n} states are too many for a Q-table")));
    }
    let (start, goal) = (problem.start, problem.goal);
    if start == goal {
        return Ok(DynaQOutcome {
            path: LatticePath { states: vec![start], length_m: 0.0 },
            episodes_run: 0,
            converged_episode: None,
            stats: Vec::new(),
        });
    }
    if bfs(problem, Some(goal))[goal] == u32::MAX {
        return Err(Phase1Error::Unreachable);
    }

    let env = Env::new(problem, params.reward);
    let mut qt = QTable::new(n);
    // The model: which pairs have been seen, and the list to draw from. Sized once, so the
    // episode loop never allocates.
    let mut seen = vec![false; n * NA];
    // Each entry holds the pair and its environment entry (`sa | packed << 32`), so a simulated
    // update makes one random memory access fewer.
    let mut model: Vec<u64> = Vec::with_capacity(n * NA);
    let mut picked = vec![0u64; params.planning_steps.min(BATCH)];
    let mut stamp = vec![0u32; n];
    let mut stamp_id = 0u32;
    // (Capped so an absurd episode count cannot abort on allocation before the first episode.)
    let mut stats = Vec::with_capacity(params.episodes.min(1 << 20));
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let (alpha, gamma) = (params.alpha, params.gamma);
    let report_every = (params.episodes / 100).max(1);

    // Convergence: the composition of the latest roll-out and the episode it first appeared in an
    // unbroken run.
    let mut current: Option<[u32; 3]> = None;
    let mut since = 0usize;

    for episode in 1..=params.episodes {
        if stop() {
            break;
        }
        let epsilon = (episode as f64).powf(-0.1);
        let mut s = start;
        let mut steps = 0u32;
        let mut reached_goal = false;
        for _ in 0..params.episode_step_limit {
            let a =
                if rng.random::<f64>() < epsilon { rng.random_range(0..NA) } else { qt.greedy_random_tie(s, &mut rng) };
            let sa = s * NA + a;
            qt.update(&env, sa, alpha, gamma);
            if !seen[sa] {
                seen[sa] = true;
                model.push(sa as u64 | (env.packed[sa] as u64) << 32);
            }
            let mut left = params.planning_steps;
            while left > 0 {
                let len = left.min(BATCH);
                left -= len;
                qt.plan_batch(&env, &model, &mut picked[..len], &mut rng, alpha, gamma);
            }
            steps += 1;
            s = env.next(sa);
            if s == goal {
                reached_goal = true;
                break;
            }
        }
        let roll = match rollout(&env, &qt, start, goal, &mut stamp, &mut stamp_id, None) {
            Rollout::Reached(c) => Some(c),
            Rollout::Revisits { .. } => None,
        };
        if roll.is_none() || roll != current {
            since = episode;
        }
        current = roll;
        let greedy_steps = roll.map(|c| c.iter().sum::<u32>());
        stats.push(EpisodeStats { steps, reached_goal, greedy_steps });
        let done = params.early_stop && roll.is_some() && episode + 1 - since >= EARLY_STOP_WINDOW;
        if let Some(cb) = progress.as_deref_mut() {
            if episode % report_every == 0 || episode == params.episodes || done {
                cb(Progress { episode, episodes: params.episodes, greedy_steps });
            }
        }
        if done {
            break;
        }
    }

    let episodes_run = stats.len();
    if episodes_run == 0 {
        // No episode ran, so the loop made no report; the end still gets one.
        if let Some(cb) = progress {
            cb(Progress { episode: 0, episodes: params.episodes, greedy_steps: None });
        }
    }
    let mut states = Vec::new();
    match rollout(&env, &qt, start, goal, &mut stamp, &mut stamp_id, Some(&mut states)) {
        Rollout::Reached(_) => Ok(DynaQOutcome {
            path: LatticePath::from_states(lattice, states),
            episodes_run,
            converged_episode: current.map(|_| since),
            stats,
        }),
        Rollout::Revisits { moves, state } => Err(Phase1Error::NotConverged {
            episodes: episodes_run,
            detail: if state == *states.last().unwrap_or(&usize::MAX) {
                format!(
                    "after {moves} moves the greedy action at {:?} is blocked or leaves the box",
                    lattice.point(state)
                )
            } else {
                format!("after {moves} moves it would revisit {:?}", lattice.point(state))
            },
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// What a batch of `len` picks from `0..n` was before the words were read in place: the
    /// batch's words copied out first (`Rng::fill`), then each pick in turn with an immediate
    /// redraw (`rand_chacha`'s generator, word by word) while Lemire's method rejects.
    fn reference_batch(n: u32, len: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<u64> {
        let mut words = vec![0u32; len];
        rng.fill(&mut words[..]);
        let threshold = n.wrapping_neg() % n;
        words
            .iter()
            .map(|&w| {
                let mut m = u64::from(w) * u64::from(n);
                while (m as u32) < threshold {
                    m = u64::from(rng.next_u32()) * u64::from(n);
                }
                m >> 32
            })
            .collect()
    }

    /// Batches drawn in place, rejections deferred to after the batch, against the reference, on
    /// model sizes that reject often (`2^31 + 1`: half the words; `3 * 2^30`: a quarter), rarely
    /// and never (powers of two), with batches that straddle refills; and the stream after them.
    #[test]
    fn batch_draws_are_the_sequential_draws() {
        for n in [1u32, 3, 26, 26 * 1331, 1 << 20, 3 << 30, (1 << 31) + 1, u32::MAX] {
            for seed in [0u64, 9] {
                let mut ours = ChaCha8Rng::seed_from_u64(seed);
                let mut theirs = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                for len in [80usize, 1, 127, 256, 80, 80, 200, 3, 256, 129] {
                    let mut picked = vec![0u64; len];
                    draw_batch(n, &mut picked, &mut ours, |i| i as u64);
                    assert_eq!(picked, reference_batch(n, len, &mut theirs), "n {n}, seed {seed}, len {len}");
                    assert_eq!(ours.next_u32(), theirs.next_u32());
                }
            }
        }
    }
}
