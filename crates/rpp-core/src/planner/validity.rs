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
    *r.entry(*why).or_insert(0) += 1;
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
