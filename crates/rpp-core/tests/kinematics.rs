//! Kinematics: FK of the presets against independent formulas, closed-form IK round trips
//! (property tests, 10,000 cases per preset), singular and unreachable poses, family detection,
//! limit filtering, 2π equivalents and the Jacobian against finite differences.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
mod common;

use common::limits_strategy;
use proptest::prelude::*;
use rpp_core::pose::wrap_angle;
use rpp_core::robot::kinematics::ik::{detect_family, IkFamily};
use rpp_core::robot::presets::{paper_6dof, puma560, ur5e};
use rpp_core::{DhJoint, Robot, RppError};
use std::f64::consts::PI;

/// Position and rotation error between two poses.
fn pose_err(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    ((a.translation.vector - b.translation.vector).norm(), a.rotation.angle_to(&b.rotation))
}

/// Largest per-joint difference modulo 2π.
fn dist_mod_2pi(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    (0..6).map(|i| wrap_angle(a[i] - b[i]).abs()).fold(0.0, f64::max)
}

/// Length scale of an arm (sum of |a| and |d|), to make |det J| (m³) dimensionless.
fn scale(r: &Robot) -> f64 {
    r.joints().iter().map(|j| j.a.abs() + j.d.abs()).sum()
}

/// Standard DH product `Π RotZ(θ) TransZ(d) TransX(a) RotX(α)`, written out independently of the crate.
fn std_dh_fk(table: &[(f64, f64, f64); 6], q: &[f64; 6]) -> Isometry3<f64> {
    let mut t = Isometry3::identity();
    for (i, &(d, a, alpha)) in table.iter().enumerate() {
        t =
            t * Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[i]),
            ) * Isometry3::translation(0.0, 0.0, d)
                * Isometry3::translation(a, 0.0, 0.0)
                * Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha),
                );
    }
    t
}

/// Published UR5e standard DH: (d, a, alpha).
const UR5E_STD: [(f64, f64, f64); 6] = [
    (0.1625, 0.0, PI / 2.0),
    (0.0, -0.425, 0.0),
    (0.0, -0.3922, 0.0),
    (0.1333, 0.0, PI / 2.0),
    (0.0997, 0.0, -PI / 2.0),
    (0.0996, 0.0, 0.0),
];

/// The round-trip property: every raw solution reproduces the pose to 1e-9, the generating q is among
/// them modulo 2π unless q is near-singular, and `ik` (limits applied, equivalents expanded) contains q
/// itself. Returns the number of raw solutions.
fn round_trip(r: &Robot, q: &[f64; 6]) -> Result<usize, TestCaseError> {
    let pose = r.fk(q);
    let sols = r.ik_raw(&pose);
    prop_assert!(!sols.is_empty(), "no solution for reachable q = {q:?}");
    let mut best = f64::INFINITY;
    let mut last_branch = None;
    for s in sols.iter() {
        prop_assert!(s.q.iter().all(|v| v.is_finite() && *v > -PI - 1e-12 && *v <= PI + 1e-12), "{:?}", s.q);
        let (ep, er) = pose_err(&r.fk(&s.q), &pose);
        prop_assert!(ep < 1e-9 && er < 1e-9, "branch {} misses the pose by {ep:e} m, {er:e} rad (q = {q:?})", s.branch);
        prop_assert!(last_branch.is_none_or(|b| b < s.branch), "branches out of order");
        last_branch = Some(s.branch);
        best = best.min(dist_mod_2pi(&s.q, q));
    }
    let near_singular = r.manipulability(q) / scale(r).powi(3) < 1e-7;
    if !near_singular {
        prop_assert!(best < 1e-6, "q = {q:?} not recovered (closest {best:e}), det J = {}", r.jacobian_det(q));
    }
    if !near_singular && r.within_limits(q) {
        let limited = r.ik(&pose);
        let exact = limited
            .iter()
            .map(|s| (0..6).map(|i| (s.q[i] - q[i]).abs()).fold(0.0, f64::max))
            .fold(f64::INFINITY, f64::min);
        prop_assert!(exact < 1e-6, "q = {q:?} inside the limits is not in ik() (closest {exact:e})");
        prop_assert!(limited.iter().all(|s| r.within_limits(&s.q)));
    }
    Ok(sols.len())
}

const CASES: u32 = 10_000;

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn ik_round_trip_paper(q in limits_strategy(&paper_6dof())) {
        round_trip(&paper_6dof(), &q)?;
    }

    #[test]
    fn ik_round_trip_ur5e(q in limits_strategy(&ur5e())) {
        round_trip(&ur5e(), &q)?;
    }

    #[test]
    fn ik_round_trip_puma560(q in limits_strategy(&puma560())) {
        round_trip(&puma560(), &q)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    /// Arbitrary poses (most not reachable): whatever `ik_raw` returns is finite, in (-π, π] and exact.
    #[test]
    fn ik_of_arbitrary_poses_is_exact_or_empty(
        which in 0usize..3,
        p in prop::array::uniform3(-1.2f64..1.2),
        w in prop::array::uniform3(-PI..PI),
    ) {
        let r = [paper_6dof(), ur5e(), puma560()][which].clone();
        let s = scale(&r) * 0.6;
        let pose = Isometry3::new(Vector3::new(p[0] * s, p[1] * s, p[2] * s), Vector3::from(w));
        for sol in r.ik_raw(&pose).iter() {
            prop_assert!(sol.q.iter().all(|v| v.is_finite() && *v > -PI - 1e-12 && *v <= PI + 1e-12));
            let (ep, er) = pose_err(&r.fk(&sol.q), &pose);
            prop_assert!(ep < 1e-9 && er < 1e-9, "{ep:e} {er:e}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, failure_persistence: None, ..ProptestConfig::default() })]

    /// Offsets, negative lengths and flipped twists: a UR-like table with every sign changed and
    /// non-zero offsets, and a tool transform, must round-trip too (the closed form reads the signs
    /// from the table, nothing is hard-coded).
    #[test]
    fn ik_round_trip_general_signs_and_offsets(q in prop::array::uniform6(-PI..PI)) {
        let j = [
            DhJoint::from_deg(-90.0, 0.2, 0.3, 10.0, -180.0, 180.0),
            DhJoint::from_deg(-90.0, -0.1, 0.25, -20.0, -180.0, 180.0),
            DhJoint::from_deg(180.0, 0.9, -0.1, 30.0, -180.0, 180.0),
            DhJoint::from_deg(0.0, -0.7, 0.15, 5.0, -180.0, 180.0),
            DhJoint::from_deg(-90.0, 0.12, -0.11, -40.0, -180.0, 180.0),
            DhJoint::from_deg(90.0, 0.0, -0.09, 60.0, -180.0, 180.0),
        ];
        let tool = Isometry3::new(Vector3::new(0.01, -0.02, 0.15), Vector3::new(0.3, -0.2, 0.1));
        let r = Robot::new("ur-signs", j, 0.05, [1.0; 6]).unwrap().with_tool(tool).unwrap();
        prop_assert_eq!(r.family(), IkFamily::ParallelAxes234);
        round_trip(&r, &q)?;
        let j = [
            DhJoint::from_deg(90.0, 0.1, 0.4, -15.0, -180.0, 180.0),
            DhJoint::from_deg(90.0, 0.15, -0.05, 25.0, -180.0, 180.0),
            DhJoint::from_deg(180.0, -0.6, 0.12, -35.0, -180.0, 180.0),
            DhJoint::from_deg(90.0, -0.08, -0.55, 45.0, -180.0, 180.0),
            DhJoint::from_deg(-90.0, 0.0, 0.0, 12.0, -180.0, 180.0),
            DhJoint::from_deg(90.0, 0.0, 0.1, -70.0, -180.0, 180.0),
        ];
        let r = Robot::new("sw-signs", j, 0.05, [1.0; 6]).unwrap().with_tool(tool).unwrap();
        prop_assert_eq!(r.family(), IkFamily::SphericalWrist);
        round_trip(&r, &q)?;
        // Oblique wrist twists (60°, -75°): the θ5 law without the ±90° shortcuts.
        let mut jo = j;
        jo[4].alpha = 60f64.to_radians();
        jo[5].alpha = -75f64.to_radians();
        let r = Robot::new("sw-oblique", jo, 0.05, [1.0; 6]).unwrap();
        prop_assert_eq!(r.family(), IkFamily::SphericalWrist);
        round_trip(&r, &q)?;
        let mut jo = *paper_6dof().joints();
        jo[4].alpha = 70f64.to_radians();
        jo[5].alpha = 120f64.to_radians();
        let r = Robot::new("ur-oblique", jo, 0.05, [1.0; 6]).unwrap();
        prop_assert_eq!(r.family(), IkFamily::ParallelAxes234);
        round_trip(&r, &q)?;
    }

    /// The geometric Jacobian equals the finite-difference derivative of FK: linear rows from the
    /// tool point, angular rows from `log(R(q + h) R(q - h)ᵀ) / 2h`.
    #[test]
    fn jacobian_matches_finite_differences(q in prop::array::uniform6(-PI..PI), which in 0usize..3) {
        let tool = Isometry3::new(Vector3::new(0.05, 0.0, 0.2), Vector3::new(0.0, 0.4, 0.0));
        let r = [paper_6dof(), ur5e(), puma560().with_tool(tool).unwrap()][which].clone();
        let j = r.jacobian(&q);
        let h = 1e-6;
        for i in 0..6 {
            let (mut qp, mut qm) = (q, q);
            qp[i] += h;
            qm[i] -= h;
            let (tp, tm) = (r.fk(&qp), r.fk(&qm));
            let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            let w = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
            for k in 0..3 {
                prop_assert!((j[(k, i)] - v[k]).abs() < 1e-6 * scale(&r), "linear J[{k},{i}]");
                prop_assert!((j[(k + 3, i)] - w[k]).abs() < 1e-6, "angular J[{},{i}]", k + 3);
            }
        }
    }
}

#[test]
fn paper_fk_at_zero() {
    // SPEC §3.
    let p = paper_6dof().fk(&[0.0; 6]).translation.vector;
    assert!((p - Vector3::new(-6.0, 0.06, -1.14)).norm() < 1e-12, "{p}");
}

#[test]
fn ur5e_fk_matches_the_published_standard_dh() {
    let r = ur5e();
    // UR5e at zero: (a2 + a3, -(d4 + d6), d1 - d5) = (-0.8172, -0.2329, 0.0628).
    let p = r.fk(&[0.0; 6]).translation.vector;
    assert!((p - Vector3::new(-0.8172, -0.2329, 0.0628)).norm() < 1e-12, "{p}");
    for q in [[0.3, -1.2, 2.1, -0.4, 1.3, 2.9], [-2.0, 0.5, -0.1, 3.0, -1.0, 0.2]] {
        let (ep, er) = pose_err(&r.fk(&q), &std_dh_fk(&UR5E_STD, &q));
        assert!(ep < 1e-12 && er < 1e-12, "{ep} {er}");
    }
}

#[test]
fn puma_fk_matches_craigs_closed_form() {
    // Craig, eq. 3.14: wrist-centre position of the PUMA 560 in his modified DH frames.
    let (a2, a3, d3, d4) = (0.4318, 0.0203, 0.15005, 0.4318);
    let r = puma560();
    for q in [[0.0f64; 6], [0.3, -1.0, 0.7, 0.2, -0.5, 1.1], [-2.5, 0.4, -2.0, 1.0, 1.5, -3.0]] {
        let (c1, s1) = (q[0].cos(), q[0].sin());
        let (c2, s2) = (q[1].cos(), q[1].sin());
        let (c23, s23) = ((q[1] + q[2]).cos(), (q[1] + q[2]).sin());
        let reach = a2 * c2 + a3 * c23 - d4 * s23;
        let expect = Vector3::new(c1 * reach - d3 * s1, s1 * reach + d3 * c1, -a3 * s23 - a2 * s2 - d4 * c23);
        // d6 = 0: the flange origin is the wrist centre.
        let p = r.fk(&q).translation.vector;
        assert!((p - expect).norm() < 1e-12, "{p} vs {expect}");
    }
    assert_eq!(r.family(), IkFamily::SphericalWrist);
}

#[test]
fn presets_by_name() {
    for name in rpp_core::robot::presets::names() {
        let r = Robot::preset(name).unwrap();
        assert_eq!(r.name(), name);
    }
    assert_eq!(paper_6dof().family(), IkFamily::ParallelAxes234);
    assert_eq!(ur5e().family(), IkFamily::ParallelAxes234);
}

#[test]
fn generic_paper_poses_have_eight_solutions() {
    let r = paper_6dof();
    for q in [[0.3, 0.4, -1.0, 0.6, 0.9, -0.5], [-1.0, 0.9, 1.2, -0.4, -1.7, 2.0], [2.0, -0.5, 0.8, 1.5, 0.6, 0.3]] {
        let pose = r.fk(&q);
        let sols = r.ik_raw(&pose);
        assert_eq!(sols.len(), 8, "q = {q:?}");
        assert!(sols.iter().enumerate().all(|(i, s)| s.branch as usize == i && !s.singular));
        // Eight genuinely different configurations.
        for a in 0..8 {
            for b in 0..a {
                assert!(dist_mod_2pi(&sols[a].q, &sols[b].q) > 1e-3, "branches {a} and {b} coincide");
            }
        }
    }
}

/// Every raw solution reproduces `pose` to 1e-9, carries the singular flag, and one of them equals
/// `expect` modulo 2π on the joints listed in `joints`.
fn check_singular(r: &Robot, q: &[f64; 6], joints: &[usize]) {
    let pose = r.fk(q);
    let sols = r.ik_raw(&pose);
    assert!(!sols.is_empty(), "q = {q:?}");
    for s in sols.iter() {
        let (ep, er) = pose_err(&r.fk(&s.q), &pose);
        assert!(ep < 1e-9 && er < 1e-9, "branch {} off by {ep:e} m, {er:e} rad", s.branch);
    }
    assert!(sols.iter().any(|s| s.singular), "no solution flagged singular");
    let found = sols.iter().any(|s| joints.iter().all(|&i| wrap_angle(s.q[i] - q[i]).abs() < 1e-6));
    assert!(found, "no solution agrees with q on joints {joints:?}");
    assert!(r.manipulability(q) < 1e-9 * scale(r).powi(3), "det J = {}", r.jacobian_det(q));
}

#[test]
fn wrist_aligned_theta5_zero() {
    // θ4 and θ6 (or θ6 and θ2+θ3+θ4) are coupled: joints 1 and 5 are determined, the rest is split.
    let q = [0.4, 0.3, -0.9, 0.5, 0.0, 1.2];
    check_singular(&paper_6dof(), &q, &[0, 4]);
    check_singular(&ur5e(), &q, &[0, 4]);
    check_singular(&puma560(), &q, &[0, 1, 2, 4]);
    // The free θ6 is set to 0 where that keeps O4 within reach (here: original θ6 = 0.1)...
    let r = paper_6dof();
    let q = [0.4, 0.3, -0.9, 0.5, 0.0, 0.1];
    let sols = r.ik_raw(&r.fk(&q));
    let aligned: Vec<_> = sols.iter().filter(|s| s.q[4].abs() < 1e-9).collect();
    assert!(aligned.len() == 4 && aligned.iter().all(|s| s.q[5] == 0.0), "{aligned:?}");
    // ... and otherwise moved just enough: with θ6 = 2.5 rad the circle of O4 (radius d5 = 1.14 m)
    // leaves the 6 m reach at θ6 = 0, yet the pose is reproduced (check_singular above did q6 = 1.2).
    check_singular(&r, &[0.4, 0.3, -0.3, 0.5, 0.0, 2.5], &[0, 4]);
    // Just off the singularity the solver still recovers q exactly.
    let q = [0.4, 0.3, -0.9, 0.5, 1e-7, 1.2];
    let sols = r.ik_raw(&r.fk(&q));
    assert!(sols.iter().any(|s| dist_mod_2pi(&s.q, &q) < 1e-6));
}

#[test]
fn elbow_stretched_and_folded() {
    for q3 in [0.0, PI] {
        let q = [0.4, 0.3, q3, 0.5, 0.7, 1.2];
        check_singular(&ur5e(), &q, &[0, 1, 2, 3, 4, 5]);
    }
    let q = [0.4, 0.3, 0.0, 0.5, 0.7, 1.2];
    check_singular(&paper_6dof(), &q, &[0, 1, 2, 3, 4, 5]);
    // Paper arm folded: a3 = a4, so O4 falls on axis 2 and θ2 is free; joints 1, 5, 6 are still fixed.
    let q = [0.4, 0.3, PI, 0.5, 0.7, 1.2];
    check_singular(&paper_6dof(), &q, &[0, 4, 5]);
    // PUMA stretched: the forearm vector (a3, d4) lines up with a2.
    let beta = -(0.4318f64).atan2(0.0203);
    check_singular(&puma560(), &[0.4, 0.3, beta, 0.5, 0.7, 1.2], &[0, 1, 2, 3, 4, 5]);
}

#[test]
fn wrist_centre_on_joint1_axis() {
    // Paper arm: the 1.06 m wrist offset keeps the wrist point off the axis (SPEC §5.1): a pose that
    // puts it there is unreachable.
    let r = paper_6dof();
    let pose = Isometry3::translation(0.0, 0.0, 2.0) * Isometry3::rotation(Vector3::new(PI, 0.0, 0.0));
    // O5 = O6 - d6 z6 = (0, 0, 2) + (0, 0, 1) on the axis.
    assert!(r.ik_raw(&pose).is_empty());

    // A PUMA without shoulder offset (d3 = 0): the wrist centre can sit on axis 1, θ1 is free.
    let mut j = *puma560().joints();
    j[2].d = 0.0;
    let r = Robot::new("puma-no-offset", j, 0.05, [1.0; 6]).unwrap();
    // With a2 = d2 = 0 and d3 = 0, O4 turns about z2 = world y (at θ1 = 0) through the origin, so its x
    // is X0 cos θ2 + X1 sin θ2 (X0, X1: x at θ2 = 0 and 90°); zero it.
    let x_at = |t2: f64| r.frames(&[0.0, t2, 0.6, 0.0, 0.0, 0.0])[4].translation.vector.x;
    let (x0, x1) = (x_at(0.0), x_at(PI / 2.0));
    let q = [0.4, (-x0).atan2(x1), 0.6, 0.3, 0.8, -0.2];
    let w = r.frames(&q)[4].translation.vector;
    assert!(w.x.hypot(w.y) < 1e-12, "{w}");
    let pose = r.fk(&q);
    let sols = r.ik_raw(&pose);
    assert!(sols.len() >= 2);
    for s in sols.iter() {
        let (ep, er) = pose_err(&r.fk(&s.q), &pose);
        assert!(ep < 1e-9 && er < 1e-9 && s.singular, "branch {}: {ep:e} {er:e}", s.branch);
    }
    // θ1 = 0 and θ1 = π for the two shoulder branches.
    assert!(sols.iter().any(|s| s.q[0].abs() < 1e-12) && sols.iter().any(|s| (s.q[0] - PI).abs() < 1e-12));
}

#[test]
fn unreachable_poses_are_empty() {
    for r in [paper_6dof(), ur5e(), puma560()] {
        let far = Isometry3::translation(100.0, 3.0, -2.0);
        assert!(r.ik_raw(&far).is_empty());
        assert!(r.ik(&far).is_empty());
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(r.ik_raw(&nan).is_empty());
    }
    // Just past the reach of the paper arm (sum of all lengths) along a random direction.
    let r = paper_6dof();
    let t = Isometry3::new(Vector3::new(7.0, -8.0, 5.0).normalize() * scale(&r) * 1.0001, Vector3::new(0.3, 0.2, 0.1));
    assert!(r.ik_raw(&t).is_empty());
}

#[test]
fn non_pieper_tables_are_rejected() {
    let err = |j: [DhJoint; 6]| match detect_family(&j) {
        Err(RppError::UnsupportedRobot(m)) => m,
        other => panic!("expected UnsupportedRobot, got {other:?}"),
    };
    // Twisted chain, offsets everywhere.
    let general = [
        DhJoint::from_deg(0.0, 0.0, 0.3, 0.0, -180.0, 180.0),
        DhJoint::from_deg(90.0, 0.1, 0.0, 0.0, -180.0, 180.0),
        DhJoint::from_deg(30.0, 0.5, 0.1, 0.0, -180.0, 180.0),
        DhJoint::from_deg(90.0, 0.4, 0.2, 0.0, -180.0, 180.0),
        DhJoint::from_deg(-90.0, 0.1, 0.1, 0.0, -180.0, 180.0),
        DhJoint::from_deg(90.0, 0.05, 0.1, 0.0, -180.0, 180.0),
    ];
    let m = err(general);
    assert!(m.contains("neither Pieper family"), "{m}");
    assert!(Robot::new("x", general, 0.1, [1.0; 6]).is_err());
    // Parallel 2, 3, 4 but axes 5 and 6 skew.
    let mut j = *paper_6dof().joints();
    j[5].a = 0.05;
    assert!(err(j).contains("axes 5 and 6 do not intersect"));
    // Nearly parallel is not parallel.
    let mut j = *paper_6dof().joints();
    j[3].alpha = 1e-6;
    assert!(err(j).contains("neither"));
    // Spherical wrist without parallel 2, 3.
    let mut j = *puma560().joints();
    j[2].alpha = 0.5;
    assert!(err(j).contains("quartic"));
    // Four parallel axes: fewer than 6 DOF.
    let mut j = *paper_6dof().joints();
    j[1].alpha = 0.0;
    assert!(err(j).contains("fewer than 6"));
}

#[test]
fn ik_filters_limits_and_expands_joint6() {
    let r = paper_6dof();
    let q = [0.3, 0.4, -1.0, 0.6, 0.9, -0.5];
    let pose = r.fk(&q);
    let raw = r.ik_raw(&pose);
    let lim = r.ik(&pose);
    // Joint 6 has ±360°: a raw value v != 0 in (-π, π] has exactly two equivalents, v and v - 2π sign(v).
    let mut expect = Vec::new();
    for s in raw.iter() {
        let (q2, q3) = (s.q[1], s.q[2]);
        if q2.abs() > 160f64.to_radians() || q3.abs() > 160f64.to_radians() {
            continue; // joints 2, 3 have ±160° and no other equivalent within
        }
        let v = s.q[5];
        let mut pair = [v, v - 2.0 * PI * v.signum()];
        pair.sort_by(f64::total_cmp);
        for x in pair {
            let mut e = s.q;
            e[5] = x;
            expect.push((s.branch, e));
        }
    }
    assert!(raw.len() == 8 && expect.len() < 16, "the pose should exercise the filter");
    assert_eq!(lim.len(), expect.len());
    for (s, (b, e)) in lim.iter().zip(&expect) {
        assert_eq!(s.branch, *b);
        assert!((0..6).all(|i| (s.q[i] - e[i]).abs() < 1e-12), "{:?} vs {e:?}", s.q);
        assert!(r.within_limits(&s.q));
    }
    // θ6 = 0 exactly (the free value at θ5 = 0) has three equivalents: -2π, 0, 2π.
    let q = [0.3, 0.4, -1.0, 0.6, 0.0, 0.0];
    let lim = r.ik(&r.fk(&q));
    let aligned = lim.iter().find(|s| s.q[4].abs() < 1e-9).expect("the θ5 = 0 branch").branch;
    let sixes: Vec<f64> = lim.iter().filter(|s| s.branch == aligned).map(|s| s.q[5]).collect();
    assert_eq!(sixes.len(), 3, "{sixes:?}");
    assert!((sixes[0] + 2.0 * PI).abs() < 1e-12 && sixes[1] == 0.0 && (sixes[2] - 2.0 * PI).abs() < 1e-12);
}

#[test]
fn nearest_equivalent_picks_the_closest_admissible() {
    let r = paper_6dof();
    let q = [0.1, 0.2, 0.3, 0.4, 0.5, 3.0];
    // Joint 6 (±360°): 3.0 - 2π is nearer to -3.0 than 3.0 is.
    let e = r.nearest_equivalent(&q, &[0.0, 0.0, 0.0, 0.0, 0.0, -3.0]).unwrap();
    assert!((e[5] - (3.0 - 2.0 * PI)).abs() < 1e-12 && e[..5] == q[..5]);
    // A reference far away still gets an equivalent inside the limits (here 3.0 + 2π... clamped to 3.0 - 2π? no:
    // the admissible ones are 3 - 2π and 3; the nearest to 20 is 3).
    let e = r.nearest_equivalent(&q, &[0.0, 0.0, 0.0, 0.0, 0.0, 20.0]).unwrap();
    assert_eq!(e[5], 3.0);
    // Joint 1 (±180°): 0.1 + 2π is outside, so 0.1 stays even with reference 6.
    let e = r.nearest_equivalent(&q, &[6.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    assert_eq!(e[0], 0.1);
    // Joint 2 at 172°: neither 172° nor -188° is inside ±160°.
    let bad = [0.1, 172f64.to_radians(), 0.3, 0.4, 0.5, 3.0];
    assert_eq!(r.nearest_equivalent(&bad, &[0.0; 6]), Err(1));
    // Joint 3 given as 400° maps to 40°.
    let wide = [0.1, 0.2, 400f64.to_radians(), 0.4, 0.5, 3.0];
    let e = r.nearest_equivalent(&wide, &[0.0; 6]).unwrap();
    assert!((e[2] - 40f64.to_radians()).abs() < 1e-12);
}

/// The closed-form `det J` (`Robot::jacobian_det`) against the LU determinant of the Jacobian built
/// column by column from the frames (`Robot::jacobian`): equal to 1e-9 relative. The floor `1e-15 L³`
/// (L = sum of |a|, |d|) is the LU's own rounding, which dominates only at a near-singular q.
fn det_matches_lu(r: &Robot, q: &[f64; 6]) -> Result<(), TestCaseError> {
    let fast = r.jacobian_det(q);
    let lu = r.jacobian(q).determinant();
    let tol = 1e-9 * lu.abs() + 1e-15 * scale(r).powi(3);
    prop_assert!((fast - lu).abs() <= tol, "{}: det J = {fast:e} (closed form) vs {lu:e} (LU) at {q:?}", r.name());
    Ok(())
}

/// Tables of both families with every sign flipped, offsets, oblique wrist twists and a tool (which
/// must not change the determinant).
fn general_tables() -> Vec<Robot> {
    let tool = Isometry3::new(Vector3::new(0.01, -0.02, 0.15), Vector3::new(0.3, -0.2, 0.1));
    let ur = [
        DhJoint::from_deg(-90.0, 0.2, 0.3, 10.0, -180.0, 180.0),
        DhJoint::from_deg(-90.0, -0.1, 0.25, -20.0, -180.0, 180.0),
        DhJoint::from_deg(180.0, 0.9, -0.1, 30.0, -180.0, 180.0),
        DhJoint::from_deg(0.0, -0.7, 0.15, 5.0, -180.0, 180.0),
        DhJoint::from_deg(-90.0, 0.12, -0.11, -40.0, -180.0, 180.0),
        DhJoint::from_deg(90.0, 0.0, -0.09, 60.0, -180.0, 180.0),
    ];
    let mut ur_flip = ur;
    ur_flip[3].alpha = PI; // z4 = -z3: the sign s3 s4 of the closed form.
    let sw = [
        DhJoint::from_deg(90.0, 0.1, 0.4, -15.0, -180.0, 180.0),
        DhJoint::from_deg(90.0, 0.15, -0.05, 25.0, -180.0, 180.0),
        DhJoint::from_deg(180.0, -0.6, 0.12, -35.0, -180.0, 180.0),
        DhJoint::from_deg(90.0, -0.08, -0.55, 45.0, -180.0, 180.0),
        DhJoint::from_deg(-90.0, 0.0, 0.0, 12.0, -180.0, 180.0),
        DhJoint::from_deg(90.0, 0.0, 0.1, -70.0, -180.0, 180.0),
    ];
    let mut sw_oblique = sw;
    sw_oblique[4].alpha = 60f64.to_radians();
    sw_oblique[5].alpha = -75f64.to_radians();
    let mut ur_oblique = *paper_6dof().joints();
    ur_oblique[4].alpha = 70f64.to_radians();
    ur_oblique[5].alpha = 120f64.to_radians();
    let out = vec![
        Robot::new("ur-signs", ur, 0.05, [1.0; 6]).unwrap().with_tool(tool).unwrap(),
        Robot::new("ur-flip", ur_flip, 0.05, [1.0; 6]).unwrap(),
        Robot::new("sw-signs", sw, 0.05, [1.0; 6]).unwrap().with_tool(tool).unwrap(),
        Robot::new("sw-oblique", sw_oblique, 0.05, [1.0; 6]).unwrap(),
        Robot::new("ur-oblique", ur_oblique, 0.05, [1.0; 6]).unwrap(),
        paper_6dof().with_tool(tool).unwrap(),
    ];
    let families: Vec<_> = out.iter().map(|r| r.family()).collect();
    assert_eq!(families.iter().filter(|f| **f == IkFamily::SphericalWrist).count(), 2, "{families:?}");
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn jacobian_det_closed_form_paper(q in limits_strategy(&paper_6dof())) {
        det_matches_lu(&paper_6dof(), &q)?;
    }

    #[test]
    fn jacobian_det_closed_form_ur5e(q in limits_strategy(&ur5e())) {
        det_matches_lu(&ur5e(), &q)?;
    }

    #[test]
    fn jacobian_det_closed_form_puma560(q in limits_strategy(&puma560())) {
        det_matches_lu(&puma560(), &q)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2_000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn jacobian_det_closed_form_general_tables(q in prop::array::uniform6(-PI..PI)) {
        for r in general_tables() {
            det_matches_lu(&r, &q)?;
        }
    }
}

#[test]
fn jacobian_det_vanishes_at_singularities() {
    let r = paper_6dof();
    let generic = [0.3, 0.4, -1.0, 0.6, 0.9, -0.5];
    assert!(r.manipulability(&generic) > 1e-3 * scale(&r).powi(3) * 1e-3, "{}", r.jacobian_det(&generic));
    // Wrist aligned (θ5 = 0: z4 ∥ z6), elbow stretched (θ3 = 0).
    assert!(r.jacobian_det(&[0.3, 0.4, -1.0, 0.6, 0.0, -0.5]).abs() < 1e-9);
    assert!(r.jacobian_det(&[0.3, 0.4, 0.0, 0.6, 0.9, -0.5]).abs() < 1e-9);
    // The flag and det J agree on random configurations: flagged solutions have a tiny det J and
    // solutions with a clearly non-zero det J are not flagged.
    let mut rng = 12345u64;
    let mut next = || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((rng >> 11) as f64 / (1u64 << 53) as f64) * 2.0 * PI - PI
    };
    for _ in 0..2000 {
        let q = [next(), next(), next(), next(), next(), next()];
        for s in r.ik_raw(&r.fk(&q)).iter() {
            let m = r.manipulability(&s.q) / scale(&r).powi(3);
            if s.singular {
                assert!(m < 1e-5, "flagged but det J / L³ = {m}");
            } else {
                assert!(m > 1e-12, "not flagged but det J / L³ = {m}");
            }
        }
    }
}

/// Newton's method from many random starts finds no solution the closed form missed: an independent
/// check that poses with fewer than 8 solutions really have fewer (and that 8-solution poses have no 9th).
#[test]
fn no_solution_is_missed_numerical_cross_check() {
    let mut rng = 2024u64;
    let mut next = || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((rng >> 11) as f64 / (1u64 << 53) as f64) * 2.0 * PI - PI
    };
    for r in [paper_6dof(), ur5e(), puma560()] {
        let mut counts = [0usize; 9];
        for _ in 0..12 {
            let q0: [f64; 6] = std::array::from_fn(|_| next());
            let target = r.fk(&q0);
            let sols = r.ik_raw(&target);
            counts[sols.len()] += 1;
            let mut converged = 0;
            for _ in 0..150 {
                let mut q: [f64; 6] = std::array::from_fn(|_| next());
                for _ in 0..60 {
                    let t = r.fk(&q);
                    let dp = target.translation.vector - t.translation.vector;
                    let dw = (target.rotation * t.rotation.inverse()).scaled_axis();
                    if dp.norm() < 1e-12 && dw.norm() < 1e-12 {
                        break;
                    }
                    let e = nalgebra::Vector6::new(dp.x, dp.y, dp.z, dw.x, dw.y, dw.z);
                    let Some(step) = r.jacobian(&q).lu().solve(&e) else { break };
                    // Damp large steps: Newton far from a root can jump anywhere.
                    let k = (0.5 / step.norm()).min(1.0);
                    for i in 0..6 {
                        q[i] += k * step[i];
                    }
                }
                let (ep, er) = pose_err(&r.fk(&q), &target);
                if ep < 1e-10 && er < 1e-10 && r.manipulability(&q) > 1e-6 {
                    converged += 1;
                    let best = sols.iter().map(|s| dist_mod_2pi(&s.q, &q)).fold(f64::INFINITY, f64::min);
                    assert!(
                        best < 1e-6,
                        "{}: Newton found {q:?}, not among the {} closed-form solutions",
                        r.name(),
                        sols.len()
                    );
                }
            }
            assert!(converged > 10, "{}: the cross-check is void, Newton converged {converged} times", r.name());
        }
        eprintln!("{}: solution counts {counts:?}", r.name());
    }
}

/// CPU-time probe for a loaded machine: `RPP_KIN_TIMING=1 cargo test -p rpp-core --test kinematics
/// timing_probe -- --ignored --nocapture` under `time` (user time / calls). Not a correctness test.
#[test]
#[ignore]
fn timing_probe() {
    let n: usize = std::env::var("RPP_KIN_CALLS").ok().and_then(|v| v.parse().ok()).unwrap_or(2_000_000);
    let which = std::env::var("RPP_KIN_WHAT").unwrap_or_else(|_| "ik:paper-6dof".into());
    let (what, name) = which.split_once(':').unwrap();
    let r = Robot::preset(name).unwrap();
    let qs = [
        [0.3, 0.4, -1.0, 0.6, 0.9, -0.5],
        [-1.0, 0.9, 1.2, -0.4, -1.7, 2.0],
        [2.0, -0.5, 0.8, 1.5, 0.6, 0.3],
        [0.1, -0.2, 0.5, -2.0, 1.2, -1.0],
    ];
    let poses = qs.map(|q| r.fk(&q));
    let mut acc = 0.0;
    for i in 0..n {
        if what == "ik" {
            acc += std::hint::black_box(r.ik_raw(std::hint::black_box(&poses[i & 3]))).len() as f64;
        } else {
            acc += std::hint::black_box(r.fk(std::hint::black_box(&qs[i & 3]))).translation.x;
        }
    }
    eprintln!("{which}: {n} calls, acc {acc}");
}
