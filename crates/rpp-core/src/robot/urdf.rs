//! URDF import (SPEC §8.4): the serial chain between two links of a URDF, and its exact conversion
//! to the modified DH model (SPEC §2) the closed-form IK solves.
//!
//! # The chain
//!
//! [`load_chain`] (file) and [`load_chain_str`] (text) parse with `urdf-rs` and walk from `tip_link`
//! up the parent joints to `base_link`. The chain must hold exactly 6 `revolute` or `continuous`
//! joints; `fixed` joints are folded into the origin of the next moving joint (or into
//! [`UrdfChain::tip`] after the last one); any other joint type is refused. Joint values are the
//! URDF's: radians, positive about the URDF `<axis>` (normalised), zero where the URDF's zero is.
//!
//! # The DH model
//!
//! [`UrdfChain::to_dh`] builds a [`DhModel`] with `URDF_FK(q) = base · DH_FK(q) · flange` for every
//! q, with the *same* joint values (no sign flips, no offsets to add by hand). See [`DhModel`] for
//! the construction rules and tolerances.

use crate::error::{Result, RppError};
use crate::robot::kinematics::fk::link_transform;
use crate::robot::kinematics::ik::{detect_family, IkFamily};
use crate::robot::{DhJoint, Robot};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::f64::consts::{FRAC_PI_2, PI};
use std::path::Path;

/// How a moving joint of the chain turns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// `revolute`: limited by the URDF's `<limit lower upper>`.
    Revolute,
    /// `continuous`: no position limits in the URDF; given ±360° here (see [`UrdfJoint::lower`]).
    Continuous,
}

/// One moving joint of the chain, with the fixed joints before it folded in.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfJoint {
    /// The URDF joint name.
    pub name: String,
    /// The link the joint hangs from.
    pub parent_link: String,
    /// The link it moves (its frame is the joint frame rotated by the joint value).
    pub child_link: String,
    /// Revolute or continuous.
    pub kind: JointKind,
    /// Pose of the joint frame in the child frame of the previous moving joint (in `base_link` for
    /// the first joint): the `<origin>` (xyz, then `R = Rz(yaw) Ry(pitch) Rx(roll)`) of this joint,
    /// preceded by those of the fixed joints between.
    pub origin: Isometry3<f64>,
    /// The `<axis>` in the joint frame, normalised; positive joint values turn right-handed about it.
    pub axis: Unit<Vector3<f64>>,
    /// Lower position limit, radians: the URDF's for `revolute`; -2π for `continuous` and for a
    /// `revolute` joint whose URDF (1.2) limit is absent (infinite).
    pub lower: f64,
    /// Upper position limit, radians (see [`UrdfJoint::lower`]; +2π when unlimited).
    pub upper: f64,
    /// `<limit velocity>`, rad/s; `None` when the URDF gives none, zero or infinity.
    pub max_velocity: Option<f64>,
}

/// The 6-joint serial chain between two links of a URDF.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfChain {
    /// Where the URDF came from (the path as given, or the name passed to [`load_chain_str`]).
    pub source: String,
    /// `<robot name>`.
    pub robot_name: String,
    /// The link the chain starts from (its frame is the chain's base frame).
    pub base_link: String,
    /// The link whose pose [`UrdfChain::fk`] gives.
    pub tip_link: String,
    /// The six moving joints, from the base out.
    pub joints: [UrdfJoint; 6],
    /// Pose of `tip_link` in the child link of the sixth joint (the fixed joints after it).
    pub tip: Isometry3<f64>,
    /// Names of the fixed joints folded in, from the base out.
    pub fixed_joints: Vec<String>,
}

/// Reads a URDF file and extracts the chain from `base_link` to `tip_link` (module docs).
///
/// Errors: [`RppError::Io`] if the file cannot be read; [`RppError::Scene`] (naming the file and the
/// link or joint) for malformed XML, a missing link, a tip that is not below the base, a joint that
/// is neither revolute, continuous nor fixed, or a count of moving joints other than 6.
pub fn load_chain(path: impl AsRef<Path>, base_link: &str, tip_link: &str) -> Result<UrdfChain> {
    let path = path.as_ref();
    let text =
        std::fs::read_to_string(path).map_err(|source| RppError::Io { path: path.display().to_string(), source })?;
    load_chain_str(&text, &path.display().to_string(), base_link, tip_link)
}

/// [`load_chain`] from URDF text; `source_name` names it in errors (e.g. `<string>`).
pub fn load_chain_str(text: &str, source_name: &str, base_link: &str, tip_link: &str) -> Result<UrdfChain> {
    let err = |message: String| RppError::Scene { source_name: source_name.to_string(), key: None, message };
    let robot = urdf_rs::read_from_string(text).map_err(|e| err(format!("malformed URDF: {e}")))?;
    let link_names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    let known = || {
        let mut s = link_names.iter().take(30).map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ");
        if link_names.len() > 30 {
            s.push_str(", ...");
        }
        s
    };
    for (what, name) in [("base_link", base_link), ("tip_link", tip_link)] {
        if !link_names.contains(&name) {
            return Err(err(format!("{what} `{name}`: no such link in robot `{}` (links: {})", robot.name, known())));
        }
    }
    // The joint above each link; a link with two parents is not a tree.
    let mut parent_of: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for j in &robot.joints {
        if let Some(other) = parent_of.insert(j.child.link.as_str(), j) {
            return Err(err(format!(
                "link `{}` is the child of two joints, `{}` and `{}`: not a tree",
                j.child.link, other.name, j.name
            )));
        }
    }
    let mut path: Vec<&urdf_rs::Joint> = Vec::new();
    let mut cur = tip_link;
    while cur != base_link {
        let Some(j) = parent_of.get(cur) else {
            return Err(err(format!(
                "tip_link `{tip_link}` is not below base_link `{base_link}`: walking up from `{tip_link}` reaches \
                 the root link `{cur}` without passing `{base_link}`"
            )));
        };
        if path.len() > robot.joints.len() {
            return Err(err(format!("the joints above link `{tip_link}` form a cycle (through joint `{}`)", j.name)));
        }
        path.push(j);
        cur = j.parent.link.as_str();
    }
    path.reverse();
    let chain_name = format!("the chain from `{base_link}` to `{tip_link}`");
    for j in &path {
        use urdf_rs::JointType as T;
        let kind = match j.joint_type {
            T::Revolute | T::Continuous | T::Fixed => continue,
            T::Prismatic => "prismatic",
            T::Floating => "floating",
            T::Planar => "planar",
            T::Spherical => "spherical",
        };
        return Err(err(format!(
            "joint `{}` (`{}` -> `{}`) is {kind}: {chain_name} may hold only revolute, continuous and fixed joints",
            j.name, j.parent.link, j.child.link
        )));
    }
    let moving: Vec<&str> = path.iter().filter(|j| is_moving(j)).map(|j| j.name.as_str()).collect();
    if moving.len() != 6 {
        let list = if moving.is_empty() {
            "none".to_string()
        } else {
            moving.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
        };
        return Err(err(format!(
            "{chain_name} has {} moving (revolute or continuous) joints ({list}); exactly 6 are needed",
            moving.len()
        )));
    }
    let mut joints = Vec::with_capacity(6);
    let mut fixed_joints = Vec::new();
    let mut acc = Isometry3::identity();
    for j in &path {
        let origin = pose_of(&j.origin);
        if !is_moving(j) {
            acc *= origin;
            fixed_joints.push(j.name.clone());
            continue;
        }
        if j.mimic.is_some() {
            return Err(err(format!(
                "joint `{}` mimics joint `{}`: {chain_name} needs 6 independent joints",
                j.name,
                j.mimic.as_ref().map(|m| m.joint.as_str()).unwrap_or("?")
            )));
        }
        let axis = Vector3::from(j.axis.xyz.0);
        if !(axis.iter().all(|v| v.is_finite()) && axis.norm() > 1e-12) {
            return Err(err(format!("joint `{}`: axis {:?} has no direction", j.name, j.axis.xyz.0)));
        }
        let continuous = j.joint_type == urdf_rs::JointType::Continuous;
        let (mut lower, mut upper) = if continuous { (-2.0 * PI, 2.0 * PI) } else { (j.limit.lower, j.limit.upper) };
        if lower == f64::NEG_INFINITY {
            lower = -2.0 * PI;
        }
        if upper == f64::INFINITY {
            upper = 2.0 * PI;
        }
        if !(lower.is_finite() && upper.is_finite()) || lower > upper {
            return Err(err(format!("joint `{}`: limits [{lower}, {upper}] rad are not a range", j.name)));
        }
        if lower == upper {
            return Err(err(format!(
                "joint `{}` is revolute with lower = upper = {lower} rad: no range (is `<limit>` missing?)",
                j.name
            )));
        }
        let v = j.limit.velocity;
        joints.push(UrdfJoint {
            name: j.name.clone(),
            parent_link: j.parent.link.clone(),
            child_link: j.child.link.clone(),
            kind: if continuous { JointKind::Continuous } else { JointKind::Revolute },
            origin: acc * origin,
            axis: Unit::new_normalize(axis),
            lower,
            upper,
            max_velocity: (v.is_finite() && v > 0.0).then_some(v),
        });
        acc = Isometry3::identity();
    }
    let joints: [UrdfJoint; 6] = joints.try_into().expect("six moving joints counted above");
    Ok(UrdfChain {
        source: source_name.to_string(),
        robot_name: robot.name.clone(),
        base_link: base_link.to_string(),
        tip_link: tip_link.to_string(),
        joints,
        tip: acc,
        fixed_joints,
    })
}

fn is_moving(j: &urdf_rs::Joint) -> bool {
    matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous)
}

/// A URDF `<origin>`: translation `xyz`, rotation `Rz(yaw) Ry(pitch) Rx(roll)` (fixed axes X, Y, Z).
fn pose_of(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, pi, y] = p.rpy.0;
    Isometry3::from_parts(Translation3::from(Vector3::from(p.xyz.0)), UnitQuaternion::from_euler_angles(r, pi, y))
}

impl UrdfChain {
    /// Frames of the six child links at `q` (radians), in `base_link`.
    pub fn link_frames(&self, q: &[f64; 6]) -> [Isometry3<f64>; 6] {
        let mut out = [Isometry3::identity(); 6];
        let mut t = Isometry3::identity();
        for (i, j) in self.joints.iter().enumerate() {
            t = t
                * j.origin
                * Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&j.axis, q[i]));
            out[i] = t;
        }
        out
    }

    /// Pose of `tip_link` in `base_link` at `q` (radians, URDF joint values).
    pub fn fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        self.link_frames(q)[5] * self.tip
    }

    /// The joint axes at q = 0 in `base_link`: a point of each (the joint frame's origin) and its
    /// direction (the URDF axis, so positive joint values turn right-handed about it).
    pub fn axis_lines(&self) -> [(Point3<f64>, Unit<Vector3<f64>>); 6] {
        let mut t = Isometry3::identity();
        std::array::from_fn(|i| {
            t *= self.joints[i].origin;
            (Point3::from(t.translation.vector), Unit::new_normalize(t.rotation * self.joints[i].axis.into_inner()))
        })
    }

    /// Joint limits `(lower, upper)`, radians.
    pub fn limits(&self) -> [(f64, f64); 6] {
        std::array::from_fn(|i| (self.joints[i].lower, self.joints[i].upper))
    }

    /// Velocity limits, rad/s (`None` where the URDF gives none).
    pub fn max_velocities(&self) -> [Option<f64>; 6] {
        std::array::from_fn(|i| self.joints[i].max_velocity)
    }

    /// The six joint names.
    pub fn joint_names(&self) -> [&str; 6] {
        std::array::from_fn(|i| self.joints[i].name.as_str())
    }

    /// The modified DH model of the chain (see [`DhModel`] for the rules), checked to reproduce
    /// [`UrdfChain::fk`] and to be a family the closed-form IK solves.
    ///
    /// Errors ([`RppError::UnsupportedRobot`], naming the file, the chain and the axes): the model,
    /// after snapping, misses the URDF by more than [`MATCH_TOL`]; or `detect_family` rejects it
    /// (the message then lists, for each pair of consecutive axes, whether they are parallel,
    /// intersect or are skew, with angle and distance).
    pub fn to_dh(&self) -> Result<DhModel> {
        let lines = self.axis_lines();
        let unsupported = |msg: String| {
            RppError::UnsupportedRobot(format!(
                "{}: the chain from `{}` to `{}` ({}): {msg}",
                self.source,
                self.base_link,
                self.tip_link,
                describe_axes(&lines)
            ))
        };
        let frames = dh_frames(&lines, &self.fk(&[0.0; 6]));
        let mut joints = [DhJoint { alpha: 0.0, a: 0.0, d: 0.0, offset: 0.0, min: 0.0, max: 0.0 }; 6];
        for i in 0..6 {
            let (alpha, a, theta, d) = dh_params(&frames[i], &frames[i + 1]);
            joints[i] = DhJoint { alpha, a, d, offset: theta, min: self.joints[i].lower, max: self.joints[i].upper };
        }
        // Snap to the exact values the family detection tests for (URDFs write π/2 as 1.570796325).
        let mut snapped = Vec::new();
        for (i, j) in joints.iter_mut().enumerate() {
            let k = (j.alpha / FRAC_PI_2).round();
            let exact = if k.abs() == 2.0 { PI } else { k * FRAC_PI_2 };
            let dev = (j.alpha - k * FRAC_PI_2).abs();
            if dev < TWIST_SNAP_TOL && j.alpha != exact {
                if dev > 1e-14 {
                    snapped.push(format!(
                        "alpha of joint {} {:.12}° -> {}°",
                        i + 1,
                        j.alpha.to_degrees(),
                        exact.to_degrees() + 0.0 // no "-0°"
                    ));
                }
                j.alpha = exact;
            }
            for (name, v) in [("a", &mut j.a), ("d", &mut j.d)] {
                if v.abs() < LENGTH_SNAP_TOL && *v != 0.0 {
                    if v.abs() > 1e-14 {
                        snapped.push(format!("{name} of joint {} {:e} m -> 0", i + 1, *v));
                    }
                    *v = 0.0;
                }
            }
        }
        let base = if frames[0].translation.vector.norm() < 1e-14 && frames[0].rotation.angle() < 1e-14 {
            Isometry3::identity()
        } else {
            frames[0]
        };
        let dh_fk = |q: &[f64; 6]| (0..6).fold(Isometry3::identity(), |t, i| t * link_transform(&joints[i], q[i]));
        // The flange from q = 0, so the model meets the URDF exactly there.
        let mut flange = (base * dh_fk(&[0.0; 6])).inverse() * self.fk(&[0.0; 6]);
        // Rounding noise on an identity flange would cost the IK a product per call.
        let near_identity = |t: &Isometry3<f64>| t.translation.vector.norm() < 1e-14 && t.rotation.angle() < 1e-14;
        if near_identity(&flange) {
            flange = Isometry3::identity();
        }
        let (mut err_m, mut err_rad) = (0.0f64, 0.0f64);
        for q in check_configurations() {
            let (a, b) = (base * dh_fk(&q) * flange, self.fk(&q));
            err_m = err_m.max((a.translation.vector - b.translation.vector).norm());
            err_rad = err_rad.max(a.rotation.angle_to(&b.rotation));
        }
        if !(err_m <= MATCH_TOL && err_rad <= MATCH_TOL) {
            return Err(unsupported(format!(
                "no exact modified-DH model: the nearest one{} misses the URDF by {err_m:.3e} m, {err_rad:.3e} rad \
                 (tolerance {MATCH_TOL:e}); axes that are nearly but not exactly parallel or intersecting are the \
                 usual cause",
                if snapped.is_empty() { String::new() } else { format!(" (snapped: {})", snapped.join(", ")) }
            )));
        }
        let family = detect_family(&joints).map_err(|e| {
            let why = match e {
                RppError::UnsupportedRobot(m) => m,
                other => other.to_string(),
            };
            unsupported(format!("not a family the closed-form IK solves: {why}"))
        })?;
        Ok(DhModel { base, joints, flange, family, max_error_m: err_m, max_error_rad: err_rad, snapped })
    }
}

/// Twists within this many radians of a multiple of 90° are snapped to it.
pub const TWIST_SNAP_TOL: f64 = 1e-6;
/// DH lengths (`a`, `d`) shorter than this many metres are snapped to 0.
pub const LENGTH_SNAP_TOL: f64 = 1e-9;
/// The DH model must reproduce the URDF to this many metres and radians at every check configuration.
pub const MATCH_TOL: f64 = 1e-8;
/// Consecutive axes with `|sin(angle)|` below this are treated as parallel when the frames are built.
const PARALLEL_TOL: f64 = 1e-6;

/// A URDF chain as modified DH: `URDF_FK(q) = base · DH_FK(q) · flange` for every q (same joint values).
///
/// # Construction
///
/// With the axes at q = 0 in `base_link` (`z_i` along the URDF axis of joint i, so the joint sign is
/// kept and no joint needs negating):
/// * frame i (i = 1..5) lies on axis i, with `x_i` along the common normal to axis i+1: for skew
///   axes the unique one; for intersecting axes (closer than 1e-9 m) `x_i = ±z_i × z_(i+1)` at the
///   intersection; for parallel axes (`|sin| < 1e-6`) the normal through the URDF origin of joint i
///   (so `d` offsets sit where the URDF puts the links, as the `ur5` preset does); for coinciding
///   axes, `x_(i-1)` carried over. The sign of each `x_i` is the one that keeps the zero-configuration
///   angle `offset_i` within ±90° (+90° on a tie); `a` may then be negative.
/// * frame 0: `z_0 = z_1`, origin the foot of `base_link`'s origin on axis 1, `x_0` from `base_link`'s
///   x axis (its y axis if x is within 60° of axis 1), so `alpha_0 = a_0 = 0` and `base` is the
///   identity when axis 1 is `base_link`'s z axis through its origin.
/// * frame 6: on axis 6 at the foot of `tip_link`'s origin, `x_6` from `tip_link`'s x (or y) axis,
///   so `flange` is the identity when `tip_link` sits on axis 6 with its z along it (`tool0`).
/// * `alpha`, `a`, `theta` (→ `offset`), `d` are read off consecutive frames; `base` and `flange`
///   within 1e-14 (m and rad) of the identity are set to it.
///
/// # Tolerances
///
/// URDFs round (π/2 as 1.570796325), while `detect_family` wants parallel axes and zero lengths to
/// 1e-10. So twists within [`TWIST_SNAP_TOL`] of a multiple of 90° and lengths below
/// [`LENGTH_SNAP_TOL`] are snapped (listed in [`DhModel::snapped`]), `flange` is then fitted at
/// q = 0, and the model is accepted only if it reproduces the URDF within [`MATCH_TOL`] (m and rad)
/// at q = 0, at ±90° on each joint and at 64 fixed pseudo-random configurations (the largest
/// deviations are in [`DhModel::max_error_m`], [`DhModel::max_error_rad`]).
///
/// # Use
///
/// A [`Robot`] built from `joints` (see [`robot_from_urdf`]) computes `DH_FK`, i.e. frame 6 in
/// frame 0. The caller applies the two transforms: `flange` belongs in the tool (`Robot::with_tool
/// (flange * tcp)`), and `base` in the world placement (`world_T_frame0 = world_T_base_link * base`).
#[derive(Clone, Debug, PartialEq)]
pub struct DhModel {
    /// Pose of DH frame 0 in `base_link`.
    pub base: Isometry3<f64>,
    /// The modified DH table, limits from the URDF (radians).
    pub joints: [DhJoint; 6],
    /// Pose of `tip_link` in DH frame 6.
    pub flange: Isometry3<f64>,
    /// The closed-form family `detect_family` found.
    pub family: IkFamily,
    /// Largest position deviation from the URDF over the check configurations, metres.
    pub max_error_m: f64,
    /// Largest rotation deviation from the URDF over the check configurations, radians.
    pub max_error_rad: f64,
    /// What was snapped, in words (empty when nothing moved by more than 1e-14).
    pub snapped: Vec<String>,
}

impl DhModel {
    /// `base · DH_FK(q) · flange`: the pose of `tip_link` in `base_link` by the model.
    pub fn fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        let t = (0..6).fold(Isometry3::identity(), |t, i| t * link_transform(&self.joints[i], q[i]));
        self.base * t * self.flange
    }
}

/// The configurations [`UrdfChain::to_dh`] checks the model at: zero, ±90° on each joint, and 64
/// pseudo-random ones in [-π, π)⁶ (fixed seed).
fn check_configurations() -> Vec<[f64; 6]> {
    let mut out = vec![[0.0; 6]];
    for i in 0..6 {
        for s in [-FRAC_PI_2, FRAC_PI_2] {
            let mut q = [0.0; 6];
            q[i] = s;
            out.push(q);
        }
    }
    // SplitMix64: deterministic without pulling a generator into the public behaviour.
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..64 {
        out.push(std::array::from_fn(|_| (2.0 * next() - 1.0) * PI));
    }
    out
}

/// A frame from its x and z axes (orthonormalised: z kept, x made perpendicular) and origin.
fn frame(x: Vector3<f64>, z: Vector3<f64>, o: Vector3<f64>) -> Isometry3<f64> {
    let z = z.normalize();
    let x = (x - z * x.dot(&z)).normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(Translation3::from(o), UnitQuaternion::from_rotation_matrix(&r))
}

/// The part of `v` perpendicular to the unit vector `z`.
fn perp(v: Vector3<f64>, z: &Vector3<f64>) -> Vector3<f64> {
    v - z * v.dot(z)
}

/// `v`'s direction perpendicular to `z`, or `w`'s if `v` is within 60° of `z`.
fn perp_dir(v: Vector3<f64>, w: Vector3<f64>, z: &Vector3<f64>) -> Vector3<f64> {
    let p = perp(v, z);
    if p.norm() >= 0.5 {
        p.normalize()
    } else {
        perp(w, z).normalize()
    }
}

/// Closest points of two lines (unit directions, not parallel): `(on line 1, on line 2)`.
fn closest_points(
    p1: &Vector3<f64>,
    u1: &Vector3<f64>,
    p2: &Vector3<f64>,
    u2: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let w = p1 - p2;
    let b = u1.dot(u2);
    let (d, e) = (u1.dot(&w), u2.dot(&w));
    let den = 1.0 - b * b;
    let t1 = (b * e - d) / den;
    let t2 = (e - b * d) / den;
    (p1 + u1 * t1, p2 + u2 * t2)
}

/// DH frames 0..=6 at q = 0 in `base_link` (rules in [`DhModel`]); `tip0` is the tip pose at q = 0.
fn dh_frames(lines: &[(Point3<f64>, Unit<Vector3<f64>>); 6], tip0: &Isometry3<f64>) -> [Isometry3<f64>; 7] {
    let p: [Vector3<f64>; 6] = std::array::from_fn(|i| lines[i].0.coords);
    let z: [Vector3<f64>; 6] = std::array::from_fn(|i| lines[i].1.into_inner());
    let mut out = [Isometry3::identity(); 7];
    // Frame 0.
    let o0 = p[0] + z[0] * (-p[0]).dot(&z[0]);
    let x0 = perp_dir(Vector3::x(), Vector3::y(), &z[0]);
    out[0] = frame(x0, z[0], o0);
    let mut x_prev = x0;
    for i in 0..5 {
        let (zi, zn) = (&z[i], &z[i + 1]);
        let c = zi.cross(zn);
        let (o, dir) = if c.norm() < PARALLEL_TOL {
            // Parallel: the normal through the URDF joint origin (which lies on axis i).
            let v = perp(p[i + 1] - p[i], zi);
            (p[i], if v.norm() > LENGTH_SNAP_TOL { v.normalize() } else { perp(x_prev, zi).normalize() })
        } else {
            let (f1, _) = closest_points(&p[i], zi, &p[i + 1], zn);
            (f1, c.normalize())
        };
        // The sign that keeps the zero angle from x_(i-1) within ±90° (+90° on a tie).
        let dot = dir.dot(&x_prev);
        let flip = if dot.abs() > 1e-9 { dot < 0.0 } else { x_prev.cross(&dir).dot(zi) < 0.0 };
        let x = if flip { -dir } else { dir };
        out[i + 1] = frame(x, *zi, o);
        x_prev = x;
    }
    // Frame 6: on axis 6 at the foot of the tip origin, x from the tip's axes.
    let t = tip0.translation.vector;
    let o6 = p[5] + z[5] * (t - p[5]).dot(&z[5]);
    let r = tip0.rotation;
    let x6 = perp_dir(r * Vector3::x(), r * Vector3::y(), &z[5]);
    out[6] = frame(x6, z[5], o6);
    out
}

/// `(alpha, a, theta, d)` of `T(prev -> next) = RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`.
fn dh_params(prev: &Isometry3<f64>, next: &Isometry3<f64>) -> (f64, f64, f64, f64) {
    let rel = prev.inverse() * next;
    let r = rel.rotation.to_rotation_matrix().into_inner();
    let t = rel.translation.vector;
    let alpha = (-r[(1, 2)]).atan2(r[(2, 2)]);
    let theta = (-r[(0, 1)]).atan2(r[(0, 0)]);
    let d = -alpha.sin() * t.y + alpha.cos() * t.z;
    (alpha, t.x, theta, d)
}

/// For each pair of consecutive axes: parallel (with distance), intersecting (with angle) or skew
/// (distance and angle); and whether axes 4, 5, 6 meet in one point.
pub fn describe_axes(lines: &[(Point3<f64>, Unit<Vector3<f64>>); 6]) -> String {
    let mut parts = Vec::new();
    for i in 0..5 {
        let (p1, u1) = (lines[i].0.coords, lines[i].1.into_inner());
        let (p2, u2) = (lines[i + 1].0.coords, lines[i + 1].1.into_inner());
        let s = u1.cross(&u2).norm();
        let ang = s.atan2(u1.dot(&u2)).to_degrees();
        let pair = format!("axes {}-{}", i + 1, i + 2);
        if s < PARALLEL_TOL {
            let dist = perp(p2 - p1, &u1).norm();
            let how = if u1.dot(&u2) > 0.0 { "parallel" } else { "antiparallel" };
            if dist < LENGTH_SNAP_TOL {
                parts.push(format!("{pair} coincide"));
            } else {
                parts.push(format!("{pair} {how} {dist:.6} m apart (angle {:.3e}°)", s.asin().to_degrees()));
            }
        } else {
            let (f1, f2) = closest_points(&p1, &u1, &p2, &u2);
            let dist = (f2 - f1).norm();
            if dist < LENGTH_SNAP_TOL {
                parts.push(format!("{pair} intersect at {ang:.6}°"));
            } else {
                parts.push(format!("{pair} skew at {ang:.6}°, {dist:.6} m apart"));
            }
        }
    }
    // Axes 4, 5, 6 through one point: the 4-5 and 5-6 closest points on axis 5 coincide and are close.
    let (p4, u4) = (lines[3].0.coords, lines[3].1.into_inner());
    let (p5, u5) = (lines[4].0.coords, lines[4].1.into_inner());
    let (p6, u6) = (lines[5].0.coords, lines[5].1.into_inner());
    let spherical = u4.cross(&u5).norm() >= PARALLEL_TOL && u5.cross(&u6).norm() >= PARALLEL_TOL && {
        let (a4, a5) = closest_points(&p4, &u4, &p5, &u5);
        let (b5, b6) = closest_points(&p5, &u5, &p6, &u6);
        (a4 - a5).norm() < LENGTH_SNAP_TOL && (b5 - b6).norm() < LENGTH_SNAP_TOL && (a5 - b5).norm() < LENGTH_SNAP_TOL
    };
    parts.push(if spherical {
        "axes 4, 5, 6 meet in one point".into()
    } else {
        "axes 4, 5, 6 do not meet in one point".into()
    });
    parts.join("; ")
}

/// The robot of a URDF chain: [`UrdfChain::to_dh`], then `Robot::new` with the chain's robot name,
/// the DH table (URDF limits), one capsule radius (m) and the eq. 11 weights.
///
/// The returned [`Robot`] knows neither transform of the [`DhModel`]: its FK is DH frame 6 in DH
/// frame 0. For the URDF's `tip_link` pose, give it `with_tool(dh.flange)` (then any TCP after it:
/// `dh.flange * tcp`), and place DH frame 0 at `world_T_base_link * dh.base`.
pub fn robot_from_urdf(chain: &UrdfChain, link_radius: f64, weights: [f64; 6]) -> Result<(Robot, DhModel)> {
    let dh = chain.to_dh()?;
    let robot = Robot::new(chain.robot_name.clone(), dh.joints, link_radius, weights)?;
    Ok((robot, dh))
}

/// [`load_chain`] then [`robot_from_urdf`]; also returns the chain (names, velocity limits, FK).
pub fn robot_from_urdf_file(
    path: impl AsRef<Path>,
    base_link: &str,
    tip_link: &str,
    link_radius: f64,
    weights: [f64; 6],
) -> Result<(Robot, DhModel, UrdfChain)> {
    let chain = load_chain(path, base_link, tip_link)?;
    let (robot, dh) = robot_from_urdf(&chain, link_radius, weights)?;
    Ok((robot, dh, chain))
}

/// The robot of the chain from `base_link` to `tip_link` of a URDF file with both conversion
/// transforms applied (`with_base(dh.base)`, `with_tool(dh.flange)`): its FK is `tip_link`'s pose in
/// `base_link`, with the URDF's joint values. What `rpp fk/ik --urdf` and Python's
/// `Robot.from_urdf` use; `base` (world pose of `base_link`) and `tool` (`tip_link` -> TCP) are
/// composed around it.
pub fn robot_from_urdf_mounted(
    path: impl AsRef<Path>,
    base_link: &str,
    tip_link: &str,
    base: Isometry3<f64>,
    tool: Isometry3<f64>,
) -> Result<Robot> {
    let weights = crate::robot::presets::PAPER_WEIGHTS;
    let file = path.as_ref().display().to_string();
    let (robot, dh, chain) = robot_from_urdf_file(path, base_link, tip_link, 0.06, weights)?;
    let velocity = chain.max_velocities();
    let source = crate::robot::UrdfSource {
        file,
        base_link: base_link.to_string(),
        tip_link: tip_link.to_string(),
        chain,
        dh_base: dh.base,
        dh_flange: dh.flange,
    };
    Ok(robot
        .with_base(base * dh.base)?
        .with_tool(dh.flange * tool)?
        .with_dynamic_limits(velocity, [None; 6])?
        .with_urdf_source(source))
}

/// [`robot_from_urdf_mounted`] with no base or tool: FK gives `tip_link` in `base_link`.
pub fn robot_from_urdf_tip(path: impl AsRef<Path>, base_link: &str, tip_link: &str) -> Result<Robot> {
    robot_from_urdf_mounted(path, base_link, tip_link, Isometry3::identity(), Isometry3::identity())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dh_params_invert_the_link_transform() {
        let j = DhJoint { alpha: 0.7, a: -0.3, d: 0.45, offset: -2.1, min: -1.0, max: 1.0 };
        let prev = Isometry3::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.4, -0.5, 0.6));
        let next = prev * link_transform(&j, 0.0);
        let (alpha, a, theta, d) = dh_params(&prev, &next);
        assert!((alpha - 0.7).abs() < 1e-12 && (a + 0.3).abs() < 1e-12, "{alpha} {a}");
        assert!((theta + 2.1).abs() < 1e-12 && (d - 0.45).abs() < 1e-12, "{theta} {d}");
    }

    #[test]
    fn check_configurations_are_fixed_and_spread() {
        let a = check_configurations();
        assert_eq!(a, check_configurations());
        assert_eq!(a.len(), 1 + 12 + 64);
        assert!(a.iter().flatten().all(|v| (-PI..=PI).contains(v)));
        let mean: f64 = a[13..].iter().flatten().sum::<f64>() / (64.0 * 6.0);
        assert!(mean.abs() < 0.3, "{mean}");
    }
}
