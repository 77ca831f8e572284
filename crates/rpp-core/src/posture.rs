//! Phase 2 posture candidates (SPEC §5.3; paper §3.3.2, eq. 10, Algorithm 1).
//!
//! For node t the candidate orientations are `RPY(t) = RPY(t-1) + ΔRPY` with
//! `ΔRPY = (ix, iy, iz) · 180°/n`, each `i ∈ {-(n-1), …, n}` (eq. 10): `8n³` increments.

use crate::pose::{rpy_to_rotation, wrap_angle};
use crate::rounding::floor_to_i64;
use nalgebra::UnitQuaternion;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::{Arc, Mutex};

/// One posture increment `(ix, iy, iz)` in units of `180°/n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Increment(pub [i32; 3]);

impl Increment {
    /// `M = |ix| + |iy| + |iz|`, the group of Algorithm 1.
    pub fn m(&self) -> i32 {
        self.0.iter().map(|i| i.abs()).sum()
    }
    /// Number of rotated axes.
    pub fn axes(&self) -> usize {
        self.0.iter().filter(|i| **i != 0).count()
    }
    /// `ΔRPY` in radians for `n` divisions of 180°.
    pub fn delta(&self, n: usize) -> [f64; 3] {
        let s = PI / n as f64;
        [self.0[0] as f64 * s, self.0[1] as f64 * s, self.0[2] as f64 * s]
    }
}

/// How the increments are ordered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CandidateOrder {
    /// RPP (SPEC §5.3): by M; one rotated axis before two before three; then axes and signs
    /// `+X, -X, +Y, -Y, +Z, -Z`; pairs `XY, XZ, YZ` with signs `++, +-, -+, --`; triples with signs
    /// `+++ … ---`; remaining ties (same axes and signs, other magnitudes, such as `(1,0,-2)` and
    /// `(2,0,-1)`) by the magnitudes `(|ix|, |iy|, |iz|)` in ascending lexicographic order.
    Symmetric,
    /// FP baseline (SPEC §5.5): by M, then plain ascending lexicographic order of `(ix, iy, iz)`.
    Lexicographic,
}

/// All `8n³` increments for `n` divisions, in the given order.
pub fn increments(n: usize, order: CandidateOrder) -> Vec<Increment> {
    let n = n as i32;
    let range: Vec<i32> = (-(n - 1)..=n).collect();
    let mut out = Vec::with_capacity(range.len().pow(3));
    for &ix in &range {
        for &iy in &range {
            for &iz in &range {
                out.push(Increment([ix, iy, iz]));
            }
        }
    }
    // Each key is computed once per increment (a sort by key computes it at every comparison: 3 %
    // of a plan of exp1 for the 46,656 increments of its 10° grid). The keys are distinct, so any
    // sort gives the one order.
    match order {
        CandidateOrder::Symmetric => out.sort_by_cached_key(symmetric_key),
        CandidateOrder::Lexicographic => out.sort_by_cached_key(|c| (c.m(), c.0)),
    }
    out
}

/// The order of [`CandidateOrder::Symmetric`] as a key: `(M, rotated axes, axis pattern, signs,
/// magnitudes)`, which determines the increment (so no two increments share a key).
fn symmetric_key(c: &Increment) -> (i32, usize, usize, usize, [i32; 3]) {
    let mut nz = [0usize; 3];
    let mut len = 0;
    for k in 0..3 {
        if c.0[k] != 0 {
            nz[len] = k;
            len += 1;
        }
    }
    let nz = &nz[..len];
    // Axis pattern rank within its size: X, Y, Z / XY, XZ, YZ / XYZ.
    let pattern = match nz {
        [] => 0,
        [a] => *a,
        [0, 1] => 0,
        [0, 2] => 1,
        [1, 2] => 2,
        _ => 0,
    };
    // Signs in axis order, + before -, read as a binary number (+ = 0).
    let signs = nz.iter().fold(0usize, |acc, &k| acc * 2 + usize::from(c.0[k] < 0));
    let mags = [c.0[0].abs(), c.0[1].abs(), c.0[2].abs()];
    (c.m(), len, pattern, signs, mags)
}

/// A candidate orientation for one node: its increment and the accumulated RPY triple.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// The posture increment `(ix, iy, iz)` in steps of 180°/n.
    pub increment: Increment,
    /// `RPY(t-1) + ΔRPY`, each angle wrapped to (-π, π], radians.
    pub rpy: [f64; 3],
    /// Its rotation `Rz·Ry·Rx` of `rpy`, as a unit quaternion.
    pub rotation: UnitQuaternion<f64>,
}

/// The candidates of a node whose predecessor has orientation `prev_rpy`, in order, skipping any
/// whose rotation equals an earlier candidate's (component-wise RPY sums alias: at ry = ±90° several
/// triples are one rotation).
pub fn candidates(prev_rpy: [f64; 3], increments: &[Increment], n: usize) -> Vec<Candidate> {
    CandidateGroups::new(prev_rpy, increments, n).flatten().collect()
}

/// The candidates of one node, one M group at a time, generated lazily: Phase 2 usually stops at
/// M = 0.
pub struct CandidateGroups<'a> {
    prev_rpy: [f64; 3],
    increments: &'a [Increment],
    n: usize,
    next: usize,
    seen: Seen,
}

/// The rotations of the candidates so far, bucketed by their quaternion's coordinates so that the
/// alias test looks at the few nearby ones instead of all (it was quadratic: 7·10¹⁰ dot products,
/// minutes, for the 373,248 increments of `posture_step_deg = 5`). The test itself is unchanged.
///
/// A cell's rotations are a list threaded through one vector (no allocation per cell), and the
/// cells are hashed by [`CellHasher`]: with std's SipHash and a vector per cell, the bookkeeping
/// cost more than the rotations it tests (about 2,000 instructions a candidate).
#[derive(Default)]
struct Seen {
    /// Cell → its latest rotation, an index into `rotations`.
    heads: HashMap<[i64; 4], u32, BuildHasherDefault<CellHasher>>,
    /// Each rotation and the one inserted before it in its cell ([`Seen::END`]: none).
    rotations: Vec<(UnitQuaternion<f64>, u32)>,
}

impl Seen {
    /// Bucket width in quaternion coordinates.
    const CELL: f64 = 1e-3;
    /// `|<q1, q2>| > 1 - 1e-12` puts `q2` or `-q2` within `√(2·1e-12) ≈ 1.42e-6` of `q1`, so each
    /// coordinate within this.
    const REACH: f64 = 2e-6;
    /// The end of a cell's list.
    const END: u32 = u32::MAX;

    fn cell(x: f64) -> i64 {
        floor_to_i64(x / Self::CELL)
    }

    /// Whether `q` is the rotation of an earlier candidate (either quaternion sign).
    fn contains(&self, q: &UnitQuaternion<f64>) -> bool {
        for sign in [1.0, -1.0] {
            let c: [f64; 4] = std::array::from_fn(|i| sign * q.coords[i]);
            let lo: [i64; 4] = std::array::from_fn(|i| Self::cell(c[i] - Self::REACH));
            let hi: [i64; 4] = std::array::from_fn(|i| Self::cell(c[i] + Self::REACH));
            for a in lo[0]..=hi[0] {
                for b in lo[1]..=hi[1] {
                    for d in lo[2]..=hi[2] {
                        for e in lo[3]..=hi[3] {
                            let Some(&head) = self.heads.get(&[a, b, d, e]) else { continue };
                            let mut i = head;
                            while i != Self::END {
                                let (s, before) = &self.rotations[i as usize];
                                // |<q1, q2>| = cos(θ/2): equal rotations (either sign) within ~3e-6 rad.
                                if s.coords.dot(&q.coords).abs() > 1.0 - 1e-12 {
                                    return true;
                                }
                                i = *before;
                            }
                        }
                    }
                }
            }
        }
        false
    }

    fn insert(&mut self, q: UnitQuaternion<f64>) {
        let key = std::array::from_fn(|i| Self::cell(q.coords[i]));
        // At most 8n³ ≤ 373,248 rotations (n ≤ 36), far below `END`.
        let index = self.rotations.len() as u32;
        let before = self.heads.insert(key, index).unwrap_or(Self::END);
        self.rotations.push((q, before));
    }
}

/// A multiply–rotate hash (the FxHash recipe) for [`Seen`]'s cell keys: four small integers, so
/// neither SipHash's resistance to chosen keys nor its cost is needed. Only lookups use it (no
/// map is iterated), so it cannot change an order.
#[derive(Default)]
struct CellHasher(u64);

impl CellHasher {
    const K: u64 = 0xf135_7aea_2e62_a9c5;

    #[inline(always)]
    fn add(&mut self, word: u64) {
        self.0 = (self.0 ^ word).wrapping_mul(Self::K).rotate_left(26);
    }
}

impl Hasher for CellHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(word));
        }
    }

    #[inline]
    fn write_i64(&mut self, v: i64) {
        self.add(v as u64);
    }

    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }
}

impl<'a> CandidateGroups<'a> {
    /// Groups for a predecessor orientation; `increments` must be ordered by M (as [`increments`] returns).
    pub fn new(prev_rpy: [f64; 3], increments: &'a [Increment], n: usize) -> Self {
        CandidateGroups { prev_rpy, increments, n, next: 0, seen: Seen::default() }
    }
}

impl Iterator for CandidateGroups<'_> {
    type Item = Vec<Candidate>;

    fn next(&mut self) -> Option<Vec<Candidate>> {
        next_group(self.prev_rpy, self.increments, self.n, &mut self.next, &mut self.seen)
    }
}

/// The next non-empty M group after increment `*next` (advanced past it), aliases of earlier
/// candidates (in `seen`) removed.
fn next_group(
    prev_rpy: [f64; 3],
    increments: &[Increment],
    n: usize,
    next: &mut usize,
    seen: &mut Seen,
) -> Option<Vec<Candidate>> {
    while *next < increments.len() {
        let m = increments[*next].m();
        let size = increments[*next..].iter().take_while(|i| i.m() == m).count();
        let mut group = Vec::with_capacity(size);
        let members = &increments[*next..*next + size];
        *next += size;
        for &inc in members {
            let d = inc.delta(n);
            let p = prev_rpy;
            let rpy = [wrap_angle(p[0] + d[0]), wrap_angle(p[1] + d[1]), wrap_angle(p[2] + d[2])];
            let rotation = UnitQuaternion::from_rotation_matrix(&rpy_to_rotation(rpy));
            if seen.contains(&rotation) {
                continue;
            }
            seen.insert(rotation);
            group.push(Candidate { increment: inc, rpy, rotation });
        }
        if !group.is_empty() {
            return Some(group);
        }
    }
    None
}

/// [`CandidateGroups`] remembered per predecessor orientation (its exact bits), for a planner
/// that asks the same node's groups again and again: from every first configuration, and after
/// every alternation. Groups are still generated lazily, one M at a time. A grid finer than
/// [`GROUP_CACHE_MAX_INCREMENTS`] is not remembered: a failing node asks for every group, and
/// hundreds of thousands of candidates per predecessor orientation would take gigabytes.
pub(crate) struct GroupCache {
    increments: Vec<Increment>,
    n: usize,
    per_rpy: Mutex<HashMap<[u64; 3], Arc<Mutex<Groups>>>>,
}

/// The groups of one predecessor orientation generated so far, and where generation stopped.
#[derive(Default)]
struct Groups {
    done: Vec<Arc<[Candidate]>>,
    next: usize,
    seen: Seen,
    exhausted: bool,
}

impl GroupCache {
    /// A cache over `increments` (ordered by M) of the posture step 180°/n.
    pub(crate) fn new(increments: Vec<Increment>, n: usize) -> Self {
        GroupCache { increments, n, per_rpy: Mutex::new(HashMap::new()) }
    }

    /// The groups of [`CandidateGroups::new`]`(prev_rpy, increments, n)`, in order: remembered
    /// ones, or freshly generated on a fine grid.
    pub(crate) fn groups(&self, prev_rpy: [f64; 3]) -> Box<dyn Iterator<Item = Arc<[Candidate]>> + '_> {
        if self.increments.len() > GROUP_CACHE_MAX_INCREMENTS {
            return Box::new(CandidateGroups::new(prev_rpy, &self.increments, self.n).map(Arc::from));
        }
        Box::new((0..).map_while(move |g| self.group(prev_rpy, g)))
    }

    /// The `index`-th group of [`CandidateGroups::new`]`(prev_rpy, increments, n)`, or `None` past
    /// the last.
    fn group(&self, prev_rpy: [f64; 3], index: usize) -> Option<Arc<[Candidate]>> {
        let entry = {
            let mut map = self.per_rpy.lock().unwrap_or_else(|e| e.into_inner());
            map.entry(prev_rpy.map(f64::to_bits)).or_default().clone()
        };
        let mut g = entry.lock().unwrap_or_else(|e| e.into_inner());
        while g.done.len() <= index && !g.exhausted {
            let Groups { next, seen, .. } = &mut *g;
            match next_group(prev_rpy, &self.increments, self.n, next, seen) {
                Some(group) => g.done.push(group.into()),
                None => g.exhausted = true,
            }
        }
        g.done.get(index).cloned()
    }
}

/// Increments (`8n³`) up to which [`GroupCache`] remembers groups: `n = 8`, a 22.5° posture step
/// (the paper's 45° has 512).
pub(crate) const GROUP_CACHE_MAX_INCREMENTS: usize = 4096;

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        #[test]
        fn seen_finds_what_a_scan_of_all_finds(
            picks in proptest::collection::vec((proptest::array::uniform4(-1.0f64..1.0), 0usize..4, -3i32..=3), 1..60),
        ) {
            // Rotations, some repeated with a nudge of a few 1e-7 (inside the test's reach), some
            // with the other sign, some near a cell boundary: each asked before it is inserted.
            let mut seen = Seen::default();
            let mut all: Vec<UnitQuaternion<f64>> = Vec::new();
            for (i, (v, kind, nudge)) in picks.iter().enumerate() {
                let base = match (kind, all.len()) {
                    (1 | 2, len) if len > 0 => all[i % len].coords,
                    _ => nalgebra::Vector4::from(*v),
                };
                let mut c = base * if *kind == 2 { -1.0 } else { 1.0 };
                c[i % 4] += *nudge as f64 * 3e-7;
                if *kind == 3 {
                    c[0] = (c[0] / Seen::CELL).round() * Seen::CELL + *nudge as f64 * 1e-7;
                }
                if c.norm() < 1e-3 {
                    continue;
                }
                let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(c));
                let scan = all.iter().any(|s| s.coords.dot(&q.coords).abs() > 1.0 - 1e-12);
                proptest::prop_assert_eq!(seen.contains(&q), scan);
                seen.insert(q);
                all.push(q);
            }
        }
    }

    #[test]
    fn seen_looks_past_the_latest_rotation_of_a_cell() {
        // Three rotations in one cell, none an alias of another (about 1e-4 apart): each is
        // found again under either sign, wherever it sits in the cell's list.
        // Unit coordinates (0.6 cos φ, 0.6 sin φ, d, e), all mid-cell for these φ.
        let (d, e) = (0.4805, (1.0f64 - 0.36 - 0.4805 * 0.4805).sqrt());
        let q = |x: f64| {
            let phi = 0.7 + x;
            UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(e, 0.6 * phi.cos(), 0.6 * phi.sin(), d))
        };
        let (a, b, c) = (q(0.0), q(2e-4), q(4e-4));
        let mut seen = Seen::default();
        for r in [a, b, c] {
            assert!(!seen.contains(&r));
            seen.insert(r);
        }
        assert_eq!(seen.heads.len(), 1, "one cell");
        for r in [a, b, c] {
            assert!(seen.contains(&r));
            assert!(seen.contains(&UnitQuaternion::new_unchecked(-r.into_inner())));
        }
        assert!(!seen.contains(&q(1e-4)));
    }

    #[test]
    fn symmetric_keys_are_distinct() {
        // So the order does not depend on how the sort treats ties (`increments` relies on it).
        for n in 1..=8 {
            let mut keys: Vec<_> = increments(n, CandidateOrder::Symmetric).iter().map(symmetric_key).collect();
            let all = keys.len();
            keys.sort();
            keys.dedup();
            assert_eq!(keys.len(), all, "n = {n}");
        }
    }

    #[test]
    fn group_cache_gives_the_generator_s_groups_in_any_order() {
        for (n, order) in
            [(4, CandidateOrder::Symmetric), (2, CandidateOrder::Symmetric), (3, CandidateOrder::Lexicographic)]
        {
            let incs = increments(n, order);
            let cache = GroupCache::new(incs.clone(), n);
            for rpy in [[0.0, 0.0, 0.0], [0.75, 0.14, 0.37], [PI, -PI / 2.0, 0.1]] {
                let want: Vec<Vec<Candidate>> = CandidateGroups::new(rpy, &incs, n).collect();
                // Ask a late group first, then all of them, then past the end.
                let late = want.len() / 2;
                assert_eq!(cache.group(rpy, late).as_deref(), Some(want[late].as_slice()));
                for (g, group) in want.iter().enumerate() {
                    assert_eq!(cache.group(rpy, g).as_deref(), Some(group.as_slice()), "n = {n}, group {g}");
                }
                assert!(cache.group(rpy, want.len()).is_none());
                let all: Vec<Vec<Candidate>> = cache.groups(rpy).map(|g| g.to_vec()).collect();
                assert_eq!(all, want);
            }
        }
    }

    fn names(v: &[Increment]) -> Vec<[i32; 3]> {
        v.iter().map(|c| c.0).collect()
    }

    #[test]
    fn count_is_8n3() {
        for n in 1..=5 {
            assert_eq!(increments(n, CandidateOrder::Symmetric).len(), 8 * n * n * n);
        }
    }

    #[test]
    fn order_matches_algorithm_1_groups_0_to_2() {
        // Algorithm 1's D_0, D_1 and D_2 lists, in the paper's order.
        let v = increments(4, CandidateOrder::Symmetric);
        let want: Vec<[i32; 3]> = vec![
            [0, 0, 0],
            [1, 0, 0],
            [-1, 0, 0],
            [0, 1, 0],
            [0, -1, 0],
            [0, 0, 1],
            [0, 0, -1],
            [2, 0, 0],
            [-2, 0, 0],
            [0, 2, 0],
            [0, -2, 0],
            [0, 0, 2],
            [0, 0, -2],
            [1, 1, 0],
            [1, -1, 0],
            [-1, 1, 0],
            [-1, -1, 0],
            [1, 0, 1],
            [1, 0, -1],
            [-1, 0, 1],
            [-1, 0, -1],
            [0, 1, 1],
            [0, 1, -1],
            [0, -1, 1],
            [0, -1, -1],
        ];
        assert_eq!(names(&v[..want.len()]), want);
    }

    #[test]
    fn group_3_singles_then_pairs_then_triple_with_magnitude_ties() {
        let v = increments(4, CandidateOrder::Symmetric);
        let g3: Vec<[i32; 3]> = v.iter().filter(|c| c.m() == 3).map(|c| c.0).collect();
        assert_eq!(&g3[..6], &[[3, 0, 0], [-3, 0, 0], [0, 3, 0], [0, -3, 0], [0, 0, 3], [0, 0, -3]]);
        // XY ++ with magnitudes (1,2) before (2,1).
        assert_eq!(&g3[6..8], &[[1, 2, 0], [2, 1, 0]]);
        let p1 = g3.iter().position(|c| *c == [1, 0, -2]).unwrap();
        let p2 = g3.iter().position(|c| *c == [2, 0, -1]).unwrap();
        assert!(p1 + 1 == p2);
        // The paper's §3.3.2 example: [3,0,0] and [0,3,0] come before [1,0,-2] and [2,0,-1].
        assert!(g3.iter().position(|c| *c == [0, 3, 0]).unwrap() < p1);
        // Triples come last within M = 3, starting with +++.
        assert_eq!(g3[g3.len() - 8], [1, 1, 1]);
        assert_eq!(g3[g3.len() - 1], [-1, -1, -1]);
    }

    #[test]
    fn only_plus_n_is_allowed() {
        let v = increments(4, CandidateOrder::Symmetric);
        assert!(v.iter().any(|c| c.0 == [4, 0, 0]));
        assert!(!v.iter().any(|c| c.0[0] == -4));
    }

    #[test]
    fn lexicographic_order_for_fp() {
        let v = increments(4, CandidateOrder::Lexicographic);
        assert_eq!(
            names(&v[..7]),
            vec![[0, 0, 0], [-1, 0, 0], [0, -1, 0], [0, 0, -1], [0, 0, 1], [0, 1, 0], [1, 0, 0]]
        );
    }

    #[test]
    fn aliases_are_skipped_at_gimbal_lock() {
        let inc = increments(4, CandidateOrder::Symmetric);
        let c = candidates([0.0, PI / 2.0, 0.0], &inc, 4);
        assert!(c.len() < inc.len(), "at ry = 90° some candidates alias");
        for (i, a) in c.iter().enumerate() {
            for b in &c[..i] {
                assert!(a.rotation.angle_to(&b.rotation) > 1e-9);
            }
        }
        // Away from gimbal lock, only exact 2π aliases could collide; with i in -(n-1)..=n there are none
        // except the rotations that RPY itself double-covers: (rx+π, π-ry, rz+π).
        let c0 = candidates([0.1, 0.2, 0.3], &inc, 4);
        assert_eq!(c0[0].increment.0, [0, 0, 0]);
        assert!(c0.len() <= inc.len());
    }
}
