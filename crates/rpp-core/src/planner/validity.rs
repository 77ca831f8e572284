//! One validity classifier (SPEC §5.3's static tests: IK, joint limits, `|det J| > ε`, collision):
//! pose → the verdict of each IK solution. Pruning (§5.1), Phase 2 and `rpp check` all ask it, so
//! the order of the tests and what counts as a reason live in one place.

use crate::collision::CollisionChecker;
use crate::motion::{check_configuration, Rejection};
use crate::robot::kinematics::ik::IkSolutions;
use crate::robot::Robot;
use nalgebra::Isometry3;
use std::collections::BTreeMap;

/// Count of each rejection reason. Keyed by the rejection itself on the hot path; turned into the
/// JSON's string keys only when a node is reported.
pub(crate) type Reasons = BTreeMap<Rejection, usize>;

/// Counts one rejection.
pub(crate) fn add_reason(r: &mut Reasons, why: &Rejection) {
    add_reasons(r, why, 1);
}

/// Counts `n` rejections for the same reason (none: no entry).
pub(crate) fn add_reasons(r: &mut Reasons, why: &Rejection, n: usize) {
    if n > 0 {
        *r.entry(*why).or_insert(0) += n;
    }
}

/// Rejection counts gathered one at a time on a hot path (greedy Phase 2 adds one for every
/// rejected IK solution and motion of every candidate), turned into [`Reasons`] once. A node
/// sees a handful of distinct reasons, so a short list compared by label address (no string
/// comparison) beats a B-tree search with string comparisons for each of tens of thousands of
/// additions. Two equal labels at different addresses only make two entries, which
/// [`Tally::into_reasons`] adds up: the counts are the same either way.
#[derive(Default)]
pub(crate) struct Tally {
    counts: Vec<(Rejection, usize)>,
}

impl Tally {
    /// Counts one rejection.
    pub(crate) fn add(&mut self, why: &Rejection) {
        match self.counts.iter_mut().find(|(r, _)| same_at_address(r, why)) {
            Some((_, n)) => *n += 1,
            None => self.counts.push((*why, 1)),
        }
    }

    /// The counts as [`Reasons`].
    pub(crate) fn into_reasons(self) -> Reasons {
        let mut r = Reasons::new();
        for (why, n) in self.counts {
            add_reasons(&mut r, &why, n);
        }
        r
    }
}

/// `a == b` with labels compared by address: true implies equal, false may still be equal
/// labels at two addresses.
#[inline]
fn same_at_address(a: &Rejection, b: &Rejection) -> bool {
    match (a, b) {
        (Rejection::Collision { label: la, obstacle: oa }, Rejection::Collision { label: lb, obstacle: ob }) => {
            oa == ob && std::ptr::eq(*la, *lb)
        }
        (Rejection::SelfCollision { a: a1, b: b1 }, Rejection::SelfCollision { a: a2, b: b2 }) => {
            std::ptr::eq(*a1, *a2) && std::ptr::eq(*b1, *b2)
        }
        _ => a == b,
    }
}

/// The JSON form: reason key (`collision:O2->M2`, ...) → count.
pub(crate) fn keyed(r: &Reasons) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    for (k, v) in r {
        *out.entry(k.key()).or_insert(0) += v;
    }
    out
}

/// One line for a message: `limits:j2 x3, singular x1`, or `no candidate`.
pub(crate) fn summarize(r: &Reasons) -> String {
    if r.is_empty() {
        return "no candidate".into();
    }
    keyed(r).iter().map(|(k, v)| format!("{k} x{v}")).collect::<Vec<_>>().join(", ")
}

/// The static tests of one plan: the collision checker and the singularity threshold ε.
#[derive(Clone, Copy)]
pub(crate) struct Validity<'p> {
    checker: &'p CollisionChecker,
    eps: f64,
}

impl<'p> Validity<'p> {
    pub(crate) fn new(checker: &'p CollisionChecker, eps: f64) -> Self {
        Validity { checker, eps }
    }

    pub(crate) fn checker(&self) -> &'p CollisionChecker {
        self.checker
    }

    pub(crate) fn robot(&self) -> &'p Robot {
        self.checker.robot()
    }

    /// One IK solution: the 2π-equivalent nearest `reference` inside the limits, then singularity
    /// and collision.
    pub(crate) fn admit(&self, raw: &[f64; 6], reference: &[f64; 6]) -> Result<[f64; 6], Rejection> {
        let q =
            self.robot().nearest_equivalent(raw, reference).map_err(|j| Rejection::Limits { joint: j as u8 + 1 })?;
        check_configuration(self.checker, &q, self.eps)?;
        Ok(q)
    }

    /// [`Validity::admit`] of a raw IK solution at itself (`reference = raw`), bit for bit, with the
    /// in-limits fast path of `Robot::nearest_equivalent_of_itself`.
    pub(crate) fn admit_itself(&self, raw: &[f64; 6]) -> Result<[f64; 6], Rejection> {
        let q = self.robot().nearest_equivalent_of_itself(raw).map_err(|j| Rejection::Limits { joint: j as u8 + 1 })?;
        check_configuration(self.checker, &q, self.eps)?;
        Ok(q)
    }

    /// The verdict of every raw IK solution of `pose`, each admitted at itself, in IK order; a pose
    /// without IK solution yields one `Err(NoIk)`.
    pub(crate) fn verdicts(&self, pose: &Isometry3<f64>) -> Verdicts<'p> {
        Verdicts { validity: *self, sols: self.robot().ik_raw(pose), next: 0 }
    }

    /// Whether some IK solution of `pose` is valid (stops at the first).
    pub(crate) fn any_valid(&self, pose: &Isometry3<f64>) -> bool {
        self.verdicts(pose).any(|v| v.is_ok())
    }

    /// Whether some IK solution of `pose` is valid, counting the reasons of every rejected one.
    pub(crate) fn classify(&self, pose: &Isometry3<f64>, reasons: &mut Reasons) -> bool {
        let mut ok = false;
        for v in self.verdicts(pose) {
            match v {
                Ok(_) => ok = true,
                Err(why) => add_reason(reasons, &why),
            }
        }
        ok
    }

    /// Valid configurations at a fixed pose: every in-limit IK solution (2π-equivalents listed) that
    /// is non-singular and collision-free, in IK order; and the reasons of the rejected raw solutions.
    pub(crate) fn valid_configs(&self, pose: &Isometry3<f64>) -> (Vec<[f64; 6]>, Reasons) {
        let mut reasons = Reasons::new();
        self.classify(pose, &mut reasons);
        let configs = self
            .robot()
            .ik(pose)
            .into_iter()
            .map(|s| s.q)
            .filter(|q| check_configuration(self.checker, q, self.eps).is_ok());
        (configs.collect(), reasons)
    }
}

/// Iterator of [`Validity::verdicts`].
pub(crate) struct Verdicts<'p> {
    validity: Validity<'p>,
    sols: IkSolutions,
    next: usize,
}

impl Iterator for Verdicts<'_> {
    type Item = Result<[f64; 6], Rejection>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.sols.is_empty() {
            // usize::MAX marks the one NoIk verdict as given.
            if self.next == 0 {
                self.next = usize::MAX;
                return Some(Err(Rejection::NoIk));
            }
            return None;
        }
        let s = self.sols.get(self.next)?;
        self.next += 1;
        Some(self.validity.admit_itself(&s.q))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn a_tally_counts_what_add_reason_counts(picks in proptest::collection::vec(0usize..9, 0..200)) {
            // The same label at a second address, as a label built at run time would be.
            let copy: &'static str = Box::leak(String::from("O2->M2").into_boxed_str());
            let pool = [
                Rejection::NoIk,
                Rejection::Limits { joint: 2 },
                Rejection::Limits { joint: 5 },
                Rejection::Singular,
                Rejection::Collision { label: "O2->M2", obstacle: 0 },
                Rejection::Collision { label: copy, obstacle: 0 },
                Rejection::Collision { label: "O2->M2", obstacle: 3 },
                Rejection::SelfCollision { a: "O2->M2", b: copy },
                Rejection::Jump,
            ];
            let (mut tally, mut want) = (Tally::default(), Reasons::new());
            for &i in &picks {
                tally.add(&pool[i]);
                add_reason(&mut want, &pool[i]);
            }
            prop_assert_eq!(tally.into_reasons(), want);
        }
    }
}
