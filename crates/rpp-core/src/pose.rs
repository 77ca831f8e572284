//! Poses and the RPY convention of SPEC §2: `R = Rz(rz) * Ry(ry) * Rx(rx)` (URDF/ROS),
//! a pose being `PA = [x, y, z, rx, ry, rz]` (paper eq. 1). Radians here; degrees only at the edges.

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// Rotation of roll `rx` about world X, then pitch `ry` about world Y, then yaw `rz` about world Z.
pub fn rpy_to_rotation(rpy: [f64; 3]) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), rpy[2])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), rpy[1])
        * Rotation3::from_axis_angle(&Vector3::x_axis(), rpy[0])
}

/// The canonical RPY triple of a rotation (`ry` in [-π/2, π/2]), each angle wrapped to (-π, π].
pub fn rotation_to_rpy(r: &Rotation3<f64>) -> [f64; 3] {
    let m = r.matrix();
    // R = Rz Ry Rx  =>  R[2,0] = -sin(ry), R[2,1] = cos(ry) sin(rx), R[2,2] = cos(ry) cos(rx),
    // R[1,0] = sin(rz) cos(ry), R[0,0] = cos(rz) cos(ry).
    let sy = (-m[(2, 0)]).clamp(-1.0, 1.0);
    let ry = sy.asin();
    let cy = (m[(0, 0)].powi(2) + m[(1, 0)].powi(2)).sqrt();
    let (rx, rz) = if cy > 1e-9 {
        (m[(2, 1)].atan2(m[(2, 2)]), m[(1, 0)].atan2(m[(0, 0)]))
    } else {
        // Gimbal lock: only rx - rz (ry = +90°) or rx + rz (ry = -90°) is defined; put it in rx.
        (if sy > 0.0 { m[(0, 1)].atan2(m[(1, 1)]) } else { (-m[(0, 1)]).atan2(m[(1, 1)]) }, 0.0)
    };
    [wrap_angle(rx), wrap_angle(ry), wrap_angle(rz)]
}

/// Wraps an angle in radians to (-π, π].
///
/// For `|a| < 2π` (differences of two joint values, sums of two wrapped angles: nearly every
/// call) `a % 2π` is `a` itself, so `rem_euclid` is `a` or `a + 2π` and the rest is the same
/// arithmetic: that path skips `fmod`, a software routine on this target, with the same bits
/// ([`wrap_angle_fmod`] is the definition; a test compares the two).
#[inline(always)]
pub fn wrap_angle(a: f64) -> f64 {
    const TWO_PI: f64 = 2.0 * PI;
    if a.abs() < TWO_PI {
        let mut w = if a < 0.0 { a + TWO_PI } else { a };
        if w > PI {
            w -= TWO_PI;
        }
        w
    } else {
        wrap_angle_fmod(a)
    }
}

/// [`wrap_angle`] by its definition, `a mod 2π` moved into (-π, π].
#[inline(never)]
fn wrap_angle_fmod(a: f64) -> f64 {
    let mut w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w -= 2.0 * PI;
    }
    w
}

/// Wraps an angle in degrees to (-180, 180].
pub fn wrap_deg(a: f64) -> f64 {
    let mut w = a.rem_euclid(360.0);
    if w > 180.0 {
        w -= 360.0;
    }
    // Rounding noise of exact multiples (e.g. -180 + 1e-13) must not flip a printed -180 vs 180.
    if (w + 180.0).abs() < 1e-9 {
        w = 180.0;
    }
    w
}

/// A pose from a position and an RPY triple in radians.
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_rotation_matrix(&rpy_to_rotation(rpy)),
    )
}

/// A pose from `[x, y, z, rx, ry, rz]` with angles in degrees (the unit of every file a person reads).
pub fn pose_from_array_deg(p: [f64; 6]) -> Isometry3<f64> {
    pose_from_xyz_rpy([p[0], p[1], p[2]], [p[3].to_radians(), p[4].to_radians(), p[5].to_radians()])
}

/// `[x, y, z, rx, ry, rz]` of a pose, angles in degrees, canonical RPY.
pub fn pose_to_array_deg(t: &Isometry3<f64>) -> [f64; 6] {
    let rpy = rotation_to_rpy(&t.rotation.to_rotation_matrix());
    let p = t.translation.vector;
    [p.x, p.y, p.z, rpy[0].to_degrees(), rpy[1].to_degrees(), rpy[2].to_degrees()]
}

/// Angle of the rotation between two orientations, radians in [0, π].
pub fn rotation_angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

/// Rounds away float noise of degree conversions (89.99999999999999 → 90) so files read cleanly.
pub fn clean(x: f64) -> f64 {
    let r = (x * 1e9).round() / 1e9;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// Degrees → radians, per component (an RPY triple of a file).
pub fn deg3_to_rad(v: [f64; 3]) -> [f64; 3] {
    v.map(f64::to_radians)
}

/// Joint values in radians → degrees as files and tables show them (rounding noise removed by
/// [`clean`]).
pub fn joints_to_deg(q: &[f64; 6]) -> [f64; 6] {
    q.map(|x| clean(x.to_degrees()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_is_its_fmod_definition_bit_for_bit() {
        // Dense over ±5π, the seams at 0, ±π, ±2π and their neighbours, signed zeros and non-finite.
        let mut xs: Vec<f64> =
            (-500_000..=500_000).map(|i| i as f64 * (PI / 100_000.0) + 1e-9 * (i % 11) as f64).collect();
        for base in [0.0, PI, -PI, 2.0 * PI, -2.0 * PI, 3.0 * PI, -3.0 * PI] {
            let mut up = base;
            let mut down = base;
            for _ in 0..64 {
                xs.extend([up, down]);
                up = f64::from_bits(if up >= 0.0 { up.to_bits() + 1 } else { up.to_bits() - 1 });
                down = -(-down).next_up_compat();
            }
        }
        xs.extend([-0.0, f64::MIN_POSITIVE, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300]);
        for x in xs {
            let (a, b) = (wrap_angle(x), wrap_angle_fmod(x));
            assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{x:e}: {a:e} vs {b:e}");
        }
    }

    /// `next_up` for the MSRV (stable `f64::next_up` is newer).
    trait NextUp {
        fn next_up_compat(self) -> f64;
    }
    impl NextUp for f64 {
        fn next_up_compat(self) -> f64 {
            if self == 0.0 {
                f64::from_bits(1)
            } else if self > 0.0 {
                f64::from_bits(self.to_bits() + 1)
            } else {
                f64::from_bits(self.to_bits() - 1)
            }
        }
    }

    #[test]
    fn rpy_round_trip_on_canonical_range() {
        for &(rx, ry, rz) in &[(0.3, -0.4, 1.2), (-3.0, 1.2, 2.9), (0.75, 0.14, 0.37)] {
            let r = rpy_to_rotation([rx, ry, rz]);
            let back = rotation_to_rpy(&r);
            assert!((back[0] - rx).abs() < 1e-12 && (back[1] - ry).abs() < 1e-12 && (back[2] - rz).abs() < 1e-12);
        }
    }

    #[test]
    fn rpy_is_extrinsic_xyz() {
        // Roll 90° about X maps world Y to world Z.
        let r = rpy_to_rotation([PI / 2.0, 0.0, 0.0]);
        let y = r * Vector3::y();
        assert!((y - Vector3::z()).norm() < 1e-12);
        // Roll then yaw: yaw applied last, about world Z.
        let r = rpy_to_rotation([PI / 2.0, 0.0, PI / 2.0]);
        let v = r * Vector3::y(); // Rx: y -> z, then Rz leaves z.
        assert!((v - Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn gimbal_lock_reconstructs_rotation() {
        let r = rpy_to_rotation([0.4, PI / 2.0, -0.3]);
        let back = rpy_to_rotation(rotation_to_rpy(&r));
        assert!(r.angle_to(&back) < 1e-9);
        let r = rpy_to_rotation([0.4, -PI / 2.0, -0.3]);
        let back = rpy_to_rotation(rotation_to_rpy(&r));
        assert!(r.angle_to(&back) < 1e-9);
    }

    #[test]
    fn wrap_ranges() {
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(540.0), 180.0);
        assert!((wrap_deg(-190.0) - 170.0).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
    }
}
