//! Fixed-shape kernels for batch callers (the Python binding's `ik_batch`): one pose in, a fixed-size
//! row out, no allocation, so a caller can fill one preallocated buffer from many threads.

use crate::robot::Robot;
use nalgebra::Isometry3;

/// Most closed-form IK branches of a 6R arm with a Pieper structure (the size of [`LimitedIk::solve`]'s
/// output, in rows of 6).
pub const MAX_BRANCHES: usize = 8;

/// Slack on the joint limits, as [`Robot::nearest_equivalent`] and [`Robot::within_limits`] use.
const LIMIT_SLACK: f64 = 1e-9;

/// IK restricted to the joint limits with one solution per closed-form branch: for each solution of
/// [`Robot::ik_raw`], `nearest_equivalent(q, q)` (the branch's wrapped angle when it is inside the
/// limits, else its nearest 2π-equivalent inside them), branches without one dropped.
///
/// Built once per batch: it keeps the slackened limits, so the common case (every wrapped angle
/// already inside its limits) costs six comparisons instead of `nearest_equivalent`'s per-joint
/// divisions and roundings. The result is bit-for-bit that of `nearest_equivalent`.
#[derive(Clone, Debug)]
pub struct LimitedIk<'a> {
    robot: &'a Robot,
    lo: [f64; 6],
    hi: [f64; 6],
}

impl<'a> LimitedIk<'a> {
    /// The solver for `robot`.
    pub fn new(robot: &'a Robot) -> Self {
        let j = robot.joints();
        LimitedIk {
            robot,
            lo: std::array::from_fn(|i| j[i].min - LIMIT_SLACK),
            hi: std::array::from_fn(|i| j[i].max + LIMIT_SLACK),
        }
    }

    /// Writes the solutions of `pose` (radians, branch order) as rows of 6 at the front of `out`
    /// and returns how many; the rest of `out` is left as it was. Out of reach: 0.
    pub fn solve(&self, pose: &Isometry3<f64>, out: &mut [[f64; 6]; MAX_BRANCHES]) -> usize {
        let mut k = 0;
        for s in self.robot.ik_raw(pose).iter() {
            if let Some(q) = self.in_limits(&s.q) {
                out[k] = q;
                k += 1;
            }
        }
        k
    }

    /// `nearest_equivalent(q, q).ok()`. With the reference equal to `q` the preferred shift is k = 0;
    /// `equivalent_range` gives `lo <= 0 <= hi` exactly when `min - slack <= q <= max + slack` (the
    /// sign of a rounded difference is the sign of the exact one), and then the result is `q + 0.0`.
    /// Anything else (outside the limits, non-finite) goes to the core function.
    #[inline]
    fn in_limits(&self, q: &[f64; 6]) -> Option<[f64; 6]> {
        if (0..6).all(|i| self.lo[i] <= q[i] && q[i] <= self.hi[i]) {
            // `+ 0.0` turns -0.0 into 0.0, as `q + 2π·0` does in `nearest_equivalent`.
            Some(q.map(|v| v + 0.0))
        } else {
            self.robot.nearest_equivalent(q, q).ok()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    /// The arm with limits narrower than 360° on some joints and wider on others, so both the fast
    /// path and the fallback (shifted or rejected angles) are exercised.
    fn arm() -> Robot {
        Robot::preset("paper-6dof").expect("preset")
    }

    proptest! {
        #[test]
        fn in_limits_is_nearest_equivalent_of_itself(q in proptest::array::uniform6(-4.0 * PI..4.0 * PI)) {
            let robot = arm();
            let ik = LimitedIk::new(&robot);
            let want = robot.nearest_equivalent(&q, &q).ok();
            let got = ik.in_limits(&q);
            prop_assert_eq!(got.map(|v| v.map(f64::to_bits)), want.map(|v| v.map(f64::to_bits)));
        }

        #[test]
        fn solve_matches_ik_raw_then_nearest_equivalent(q in proptest::array::uniform6(-PI..PI)) {
            let robot = arm();
            let pose = robot.fk(&q);
            let mut out = [[f64::NAN; 6]; MAX_BRANCHES];
            let k = LimitedIk::new(&robot).solve(&pose, &mut out);
            let want: Vec<[f64; 6]> =
                robot.ik_raw(&pose).iter().filter_map(|s| robot.nearest_equivalent(&s.q, &s.q).ok()).collect();
            prop_assert_eq!(k, want.len());
            for (a, b) in out[..k].iter().zip(&want) {
                prop_assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
            }
            prop_assert!(out[k..].iter().all(|r| r.iter().all(|v| v.is_nan())));
        }
    }

    #[test]
    fn edges_of_the_limits_and_signed_zero() {
        let robot = arm();
        let ik = LimitedIk::new(&robot);
        let j = robot.joints();
        let cases: [[f64; 6]; 4] = [
            std::array::from_fn(|i| j[i].min - LIMIT_SLACK),
            std::array::from_fn(|i| j[i].max + LIMIT_SLACK),
            std::array::from_fn(|i| j[i].max + 2.0 * LIMIT_SLACK),
            [-0.0; 6],
        ];
        for q in cases {
            let want = robot.nearest_equivalent(&q, &q).ok().map(|v| v.map(f64::to_bits));
            assert_eq!(ik.in_limits(&q).map(|v| v.map(f64::to_bits)), want, "q = {q:?}");
        }
        assert!(ik.in_limits(&[f64::NAN; 6]).is_none());
    }
}
