//! The arm: six revolute joints in modified (Craig) DH (SPEC §2), limits, capsule radii and
//! joint weights. Immutable once built, shared by `&self` across Rayon workers.

pub mod arms;
pub mod kinematics;
pub mod presets;
pub mod urdf;

use crate::error::{Result, RppError};
use crate::pose::clean;
use kinematics::fk::KinCache;
use kinematics::ik::{detect_family, IkFamily};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

/// One row of the modified DH table. Angles in radians, lengths in metres.
///
/// Link transform `T(i-1 -> i) = RotX(alpha) * TransX(a) * RotZ(theta + offset) * TransZ(d)`, where
/// `alpha` and `a` are the paper's `alpha[i-1]`, `a[i-1]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DhJoint {
    /// Twist `alpha[i-1]` between `z_{i-1}` and `z_i` about `x_{i-1}`, radians.
    pub alpha: f64,
    /// Length `a[i-1]` along `x_{i-1}`, metres.
    pub a: f64,
    /// Offset `d[i]` along `z_i`, metres.
    pub d: f64,
    /// Constant added to the joint variable, radians.
    pub offset: f64,
    /// Lower joint limit, radians.
    pub min: f64,
    /// Upper joint limit, radians.
    pub max: f64,
}

impl DhJoint {
    /// A row from degrees (the unit of scene files) and metres.
    pub fn from_deg(alpha_deg: f64, a: f64, d: f64, offset_deg: f64, min_deg: f64, max_deg: f64) -> Self {
        DhJoint {
            alpha: alpha_deg.to_radians(),
            a,
            d,
            offset: offset_deg.to_radians(),
            min: min_deg.to_radians(),
            max: max_deg.to_radians(),
        }
    }
}

/// One DH row in the units of files (degrees, metres): how scenes, the plan JSON and Python give
/// and show a [`DhJoint`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhRowDeg {
    /// `alpha[i-1]`, degrees.
    pub alpha_deg: f64,
    /// `a[i-1]`, metres.
    pub a: f64,
    /// `d[i]`, metres.
    pub d: f64,
    /// Joint offset, degrees (0 when a file leaves it out).
    #[serde(default)]
    pub offset_deg: f64,
    /// Lower limit, degrees.
    pub min_deg: f64,
    /// Upper limit, degrees.
    pub max_deg: f64,
}

impl DhRowDeg {
    /// Field names in the order of [`DhRowDeg::from_array`].
    pub const KEYS: [&'static str; 6] = ["alpha_deg", "a", "d", "offset_deg", "min_deg", "max_deg"];

    /// From `[alpha_deg, a, d, offset_deg, min_deg, max_deg]`.
    pub fn from_array(v: [f64; 6]) -> Self {
        DhRowDeg { alpha_deg: v[0], a: v[1], d: v[2], offset_deg: v[3], min_deg: v[4], max_deg: v[5] }
    }

    /// The values in [`DhRowDeg::KEYS`] order.
    pub fn to_array(&self) -> [f64; 6] {
        [self.alpha_deg, self.a, self.d, self.offset_deg, self.min_deg, self.max_deg]
    }

    /// The row in radians; the first non-finite value is an error: its key and the message.
    pub fn to_joint(&self) -> std::result::Result<DhJoint, (&'static str, String)> {
        if let Some((k, v)) = Self::KEYS.iter().zip(self.to_array()).find(|(_, v)| !v.is_finite()) {
            return Err((k, format!("must be a finite number, got {v}")));
        }
        Ok(DhJoint::from_deg(self.alpha_deg, self.a, self.d, self.offset_deg, self.min_deg, self.max_deg))
    }
}

impl DhJoint {
    /// The row in degrees, rounding noise of the conversion removed ([`crate::pose::clean`]).
    pub fn to_deg_row(&self) -> DhRowDeg {
        DhRowDeg {
            alpha_deg: clean(self.alpha.to_degrees()),
            a: self.a,
            d: self.d,
            offset_deg: clean(self.offset.to_degrees()),
            min_deg: clean(self.min.to_degrees()),
            max_deg: clean(self.max.to_degrees()),
        }
    }
}

/// Most extra tool capsules a robot carries (`[robot] tool_capsules`, SPEC §8.4).
pub const MAX_TOOL_CAPSULES: usize = 8;

/// A capsule of the tool (gripper finger, camera), in the tool frame (relative to the TCP), metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolCapsule {
    /// One end of the centre segment, tool frame, metres.
    pub a: [f64; 3],
    /// The other end, tool frame, metres (equal to `a` for a ball).
    pub b: [f64; 3],
    /// Radius, metres.
    pub radius: f64,
}

/// Where a URDF-loaded robot came from (SPEC §8.4), recorded so a plan stays checkable on its own.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfSource {
    /// The URDF file as the scene names it.
    pub file: String,
    /// The chain's first link.
    pub base_link: String,
    /// The chain's last link.
    pub tip_link: String,
    /// The loaded chain (joint origins and axes, in the URDF's frames).
    pub chain: urdf::UrdfChain,
    /// Pose of DH frame 0 in `base_link` (the conversion's `base`).
    pub dh_base: Isometry3<f64>,
    /// Pose of `tip_link` in DH frame 6 (the conversion's `flange`).
    pub dh_flange: Isometry3<f64>,
}

/// Speed limit of every joint when the scene gives none, deg/s: a conservative value (industrial
/// arms publish about 150–600 deg/s per axis), so an unconfigured plan is slow rather than unsafe.
pub const DEFAULT_MAX_VELOCITY_DEG_S: f64 = 90.0;

/// Acceleration limit of every joint when the scene gives none, deg/s² (conservative, as
/// [`DEFAULT_MAX_VELOCITY_DEG_S`]: full speed in half a second).
pub const DEFAULT_MAX_ACCELERATION_DEG_S2: f64 = 180.0;

/// A 6R arm.
#[derive(Clone, Debug)]
pub struct Robot {
    name: String,
    joints: [DhJoint; 6],
    link_radii: [f64; 6],
    weights: [f64; 6],
    tool: Isometry3<f64>,
    /// World pose of frame 0 (SPEC §8.4 `base`); identity unless set.
    base: Isometry3<f64>,
    /// `base == identity`: FK, frames and IK then skip the products, so the paper scenes stay
    /// bit-identical.
    base_is_identity: bool,
    /// Rotation matrix of `base` (the start of [`Robot::chain`]'s recursion).
    base_rot: nalgebra::Matrix3<f64>,
    /// `base⁻¹`, which IK applies to every pose it is asked.
    base_inv: Isometry3<f64>,
    /// Radius of the capsule O6 -> TCP, metres (0: none).
    tool_radius: f64,
    /// Extra tool capsules (tool frame).
    tool_capsules: Vec<ToolCapsule>,
    /// The URDF this arm was loaded from, if any.
    urdf: Option<std::sync::Arc<UrdfSource>>,
    family: IkFamily,
    /// Per-joint speed limits, rad/s (SPEC §8.6 `max_velocity_deg_s`).
    max_velocity: [f64; 6],
    /// Per-joint acceleration limits, rad/s² (SPEC §8.6 `max_acceleration_deg_s2`).
    max_acceleration: [f64; 6],
    /// Trigonometry and closed-form constants derived from `joints` (kinematics only).
    kin: KinCache,
}

/// Largest joint limit magnitude, degrees: ±720° (two turns each way) holds every industrial
/// arm's range and bounds the 2π-equivalents `ik` lists to five per joint.
pub const MAX_LIMIT_DEG: f64 = 720.0;

/// Largest eq. 11 weight: a sum of weighted joint motions over a plan must stay finite.
pub const MAX_WEIGHT: f64 = 1e6;

impl Robot {
    /// Builds and validates an arm; detects the IK family (errors if neither Pieper family).
    pub fn new(name: impl Into<String>, joints: [DhJoint; 6], link_radius: f64, weights: [f64; 6]) -> Result<Self> {
        for (i, j) in joints.iter().enumerate() {
            let vals = [j.alpha, j.a, j.d, j.offset, j.min, j.max];
            if vals.iter().any(|v| !v.is_finite()) {
                return Err(RppError::InvalidInput(format!("joint {}: DH values must be finite", i + 1)));
            }
            if j.min > j.max {
                return Err(RppError::InvalidInput(format!(
                    "joint {}: min {:.3}° exceeds max {:.3}°",
                    i + 1,
                    j.min.to_degrees(),
                    j.max.to_degrees()
                )));
            }
            // Each limit bounds how many 2π-equivalents `ik` lists per joint (at most five here).
            for (key, v) in [("min_deg", j.min), ("max_deg", j.max)] {
                if v.to_degrees().abs() > MAX_LIMIT_DEG {
                    return Err(RppError::InvalidInput(format!(
                        "joint {}: `{key}` = {}° is beyond the bound ±{MAX_LIMIT_DEG}°",
                        i + 1,
                        crate::pose::clean(v.to_degrees())
                    )));
                }
            }
        }
        if !(link_radius.is_finite() && link_radius >= 0.0) {
            return Err(RppError::InvalidInput(format!("link_radius must be finite and >= 0, got {link_radius}")));
        }
        if let Some(w) = weights.iter().find(|w| w.is_finite() && **w > MAX_WEIGHT) {
            return Err(RppError::InvalidInput(format!(
                "weights: {w:e} is beyond the bound {MAX_WEIGHT:e} (eq. 11 costs must stay finite)"
            )));
        }
        if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(RppError::InvalidInput(format!("weights must be finite and >= 0, got {weights:?}")));
        }
        let family = detect_family(&joints)?;
        Ok(Robot {
            name: name.into(),
            joints,
            link_radii: [link_radius; 6],
            weights,
            tool: Isometry3::identity(),
            base: Isometry3::identity(),
            base_is_identity: true,
            base_rot: nalgebra::Matrix3::identity(),
            base_inv: Isometry3::identity(),
            tool_radius: 0.0,
            tool_capsules: Vec::new(),
            urdf: None,
            family,
            max_velocity: [DEFAULT_MAX_VELOCITY_DEG_S.to_radians(); 6],
            max_acceleration: [DEFAULT_MAX_ACCELERATION_DEG_S2.to_radians(); 6],
            kin: KinCache::new(&joints, family),
        })
    }

    /// The same arm with other per-joint speed and acceleration limits (rad/s, rad/s²; SPEC §8.6),
    /// each finite and > 0. They bound the time parameterisation of a plan, not its geometry.
    pub fn with_speed_limits(mut self, max_velocity: [f64; 6], max_acceleration: [f64; 6]) -> Result<Self> {
        for (what, vals) in [("max_velocity", &max_velocity), ("max_acceleration", &max_acceleration)] {
            if let Some(j) = vals.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(RppError::InvalidInput(format!(
                    "{what} of joint {} must be finite and > 0, got {}",
                    j + 1,
                    vals[j]
                )));
            }
        }
        self.max_velocity = max_velocity;
        self.max_acceleration = max_acceleration;
        Ok(self)
    }

    /// Per-joint speed limits, rad/s (default [`DEFAULT_MAX_VELOCITY_DEG_S`] on every joint).
    pub fn max_velocity(&self) -> [f64; 6] {
        self.max_velocity
    }

    /// Per-joint acceleration limits, rad/s² (default [`DEFAULT_MAX_ACCELERATION_DEG_S2`]).
    pub fn max_acceleration(&self) -> [f64; 6] {
        self.max_acceleration
    }

    /// A built-in arm by name (see [`presets::TABLE`]).
    pub fn preset(name: &str) -> Result<Self> {
        presets::preset(name)
    }

    /// The same arm with another capsule radius for every link.
    pub fn with_link_radius(mut self, r: f64) -> Result<Self> {
        if !(r.is_finite() && r >= 0.0) {
            return Err(RppError::InvalidInput(format!("link_radius must be finite and >= 0, got {r}")));
        }
        self.link_radii = [r; 6];
        Ok(self)
    }

    /// The same arm with per-link capsule radii (`radii[i]` for link `i+1`).
    pub fn with_link_radii(mut self, radii: [f64; 6]) -> Result<Self> {
        if radii.iter().any(|r| !(r.is_finite() && *r >= 0.0)) {
            return Err(RppError::InvalidInput(format!("link radii must be finite and >= 0, got {radii:?}")));
        }
        self.link_radii = radii;
        Ok(self)
    }

    /// The same arm with a fixed tool transform after frame 6 (flange -> tool point). FK, IK and the
    /// Jacobian then refer to the tool point.
    pub fn with_tool(mut self, tool: Isometry3<f64>) -> Result<Self> {
        let q = tool.rotation.quaternion();
        let vals = [tool.translation.x, tool.translation.y, tool.translation.z, q.w, q.i, q.j, q.k];
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(RppError::InvalidInput(format!("tool transform must be finite, got {tool}")));
        }
        self.tool = tool;
        Ok(self)
    }

    /// The same arm mounted at `base`: the world pose of frame 0 (SPEC §8.4). FK, frames, the
    /// Jacobian, IK and the capsules are then in the world frame.
    pub fn with_base(mut self, base: Isometry3<f64>) -> Result<Self> {
        let q = base.rotation.quaternion();
        let vals = [base.translation.x, base.translation.y, base.translation.z, q.w, q.i, q.j, q.k];
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(RppError::InvalidInput(format!("base transform must be finite, got {base}")));
        }
        self.base = base;
        self.base_is_identity = base == Isometry3::identity();
        self.base_rot = base.rotation.to_rotation_matrix().into_inner();
        self.base_inv = base.inverse();
        Ok(self)
    }

    /// The same arm with tool geometry (SPEC §8.4): a capsule of `tool_radius` (m, 0 for none) from
    /// O6 to the TCP, and `capsules` in the tool frame (at most [`MAX_TOOL_CAPSULES`]).
    pub fn with_tool_geometry(mut self, tool_radius: f64, capsules: Vec<ToolCapsule>) -> Result<Self> {
        if !(tool_radius.is_finite() && tool_radius >= 0.0) {
            return Err(RppError::InvalidInput(format!("tool_radius must be finite and >= 0, got {tool_radius}")));
        }
        if capsules.len() > MAX_TOOL_CAPSULES {
            return Err(RppError::InvalidInput(format!(
                "at most {MAX_TOOL_CAPSULES} tool capsules, got {}",
                capsules.len()
            )));
        }
        for (i, c) in capsules.iter().enumerate() {
            if c.a.iter().chain(&c.b).any(|v| !v.is_finite()) {
                return Err(RppError::InvalidInput(format!("tool capsule {i}: a and b must be finite")));
            }
            if !(c.radius.is_finite() && c.radius > 0.0) {
                return Err(RppError::InvalidInput(format!(
                    "tool capsule {i}: radius must be finite and > 0, got {}",
                    c.radius
                )));
            }
        }
        self.tool_radius = tool_radius;
        self.tool_capsules = capsules;
        Ok(self)
    }

    /// The same arm with the given per-joint velocity (rad/s) and acceleration (rad/s²) limits laid
    /// over its current ones (`None`: keep), as a URDF's `<limit velocity>` is; see
    /// [`Robot::with_speed_limits`].
    pub fn with_dynamic_limits(self, velocity: [Option<f64>; 6], acceleration: [Option<f64>; 6]) -> Result<Self> {
        let v = std::array::from_fn(|j| velocity[j].unwrap_or(self.max_velocity[j]));
        let a = std::array::from_fn(|j| acceleration[j].unwrap_or(self.max_acceleration[j]));
        self.with_speed_limits(v, a)
    }

    /// The same arm with another DH table (limits, offsets), the IK family detected again; radii,
    /// weights, base, tool and everything else kept.
    pub fn with_joints(mut self, joints: [DhJoint; 6]) -> Result<Self> {
        let fresh = Robot::new(self.name.clone(), joints, 0.0, self.weights)?;
        self.joints = fresh.joints;
        self.family = fresh.family;
        self.kin = fresh.kin;
        Ok(self)
    }

    /// The same arm, recorded as loaded from a URDF (for the plan JSON).
    pub fn with_urdf_source(mut self, source: UrdfSource) -> Self {
        self.urdf = Some(std::sync::Arc::new(source));
        self
    }

    /// The same arm with another name.
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The same arm with other eq. 11 weights.
    pub fn with_weights(mut self, w: [f64; 6]) -> Result<Self> {
        if let Some(x) = w.iter().find(|x| x.is_finite() && **x > MAX_WEIGHT) {
            return Err(RppError::InvalidInput(format!(
                "weights: {x:e} is beyond the bound {MAX_WEIGHT:e} (eq. 11 costs must stay finite)"
            )));
        }
        if w.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(RppError::InvalidInput(format!("weights must be finite and >= 0, got {w:?}")));
        }
        self.weights = w;
        Ok(self)
    }

    /// Name (preset name or the scene's).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The DH table.
    pub fn joints(&self) -> &[DhJoint; 6] {
        &self.joints
    }
    /// The DH table in degrees, as files show it.
    pub fn dh_deg(&self) -> [DhRowDeg; 6] {
        self.joints.map(|j| j.to_deg_row())
    }
    /// Capsule radius of each link.
    pub fn link_radii(&self) -> &[f64; 6] {
        &self.link_radii
    }
    /// The eq. 11 weights Ω.
    pub fn weights(&self) -> &[f64; 6] {
        &self.weights
    }
    /// The fixed transform after frame 6 (identity unless set).
    pub fn tool(&self) -> &Isometry3<f64> {
        &self.tool
    }
    /// The world pose of frame 0 (identity unless set).
    pub fn base(&self) -> &Isometry3<f64> {
        &self.base
    }
    /// Whether the base is the identity (frame 0 = world).
    pub(crate) fn base_is_identity(&self) -> bool {
        self.base_is_identity
    }
    /// `base⁻¹`, kept with `base`.
    pub(crate) fn base_inv(&self) -> &Isometry3<f64> {
        &self.base_inv
    }
    /// Rotation matrix of the base.
    pub(crate) fn base_rot(&self) -> &nalgebra::Matrix3<f64> {
        &self.base_rot
    }
    /// Radius of the O6 -> TCP capsule, metres (0: none).
    pub fn tool_radius(&self) -> f64 {
        self.tool_radius
    }
    /// Extra tool capsules, tool frame.
    pub fn tool_capsules(&self) -> &[ToolCapsule] {
        &self.tool_capsules
    }
    /// The URDF this arm was loaded from, if any.
    pub fn urdf_source(&self) -> Option<&UrdfSource> {
        self.urdf.as_deref()
    }
    /// `L = Σ (|a_i| + |d_i|)` of the DH table (tool excluded), metres: the arm's size in the
    /// default `singularity_eps` of SPEC §8.4.
    pub fn chain_length(&self) -> f64 {
        self.joints.iter().map(|j| j.a.abs() + j.d.abs()).sum()
    }
    /// The default `singularity_eps` of SPEC §8.4, m³: `1e-3 · (L / L_paper)³` with `L` the
    /// [`Robot::chain_length`] (1e-3 exactly for the paper arm).
    pub fn default_singularity_eps(&self) -> f64 {
        let l_paper = presets::paper_6dof().chain_length();
        // For the paper arm the ratio is exactly 1, so this is exactly 1e-3.
        1e-3 * (self.chain_length() / l_paper).powi(3)
    }
    /// The IK family detected from the DH table.
    pub fn family(&self) -> IkFamily {
        self.family
    }
    /// Cached kinematic constants (see `kinematics::fk`).
    pub(crate) fn kin(&self) -> &KinCache {
        &self.kin
    }

    /// Whether every joint of `q` lies within its limits (with 1e-9 rad of slack for rounding).
    pub fn within_limits(&self, q: &[f64; 6]) -> bool {
        self.first_limit_violation(q).is_none()
    }

    /// Index (0-based) of the first joint of `q` outside its limits.
    pub fn first_limit_violation(&self, q: &[f64; 6]) -> Option<usize> {
        (0..6).find(|&i| q[i] < self.joints[i].min - 1e-9 || q[i] > self.joints[i].max + 1e-9)
    }

    /// Eq. 11 distance `Σ ω_i |a_i - b_i|` (radians).
    pub fn weighted_distance(&self, a: &[f64; 6], b: &[f64; 6]) -> f64 {
        (0..6).map(|i| self.weights[i] * (a[i] - b[i]).abs()).sum()
    }
}
