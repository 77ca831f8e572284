//! Collision model of SPEC §4 (paper §3.3.1, eq. 9): links as capsules around segments of the DH
//! chain, obstacles as spheres (fast path), boxes (axis-aligned or oriented) and cylinders (through
//! parry, behind a bounding-box and bounding-sphere cull) and capsules (closed form), SPEC §8.3.
//!
//! Eq. 9 measures the distance from an obstacle centre `P_j` to the *line* through a link's centre
//! segment; this module measures it to the *segment* (the paper's "collision monitoring points ...
//! within the length range of the link"), so a sphere beyond the end of a link is not reported as
//! touching it. The safety factor `k` lengthens every segment about its start point, as eq. 9's `k`
//! is meant to ("length correction"), instead of scaling the distance.
//!
//! Hot path: [`CollisionChecker::collides`] / [`CollisionChecker::first_contact`] take the joint
//! origins from the kinematics' reduced chain (`Robot::chain`: rotation matrices, five fast
//! `sin_cos`, no orientation of the end-effector), which the configuration check of
//! [`crate::motion::check_configuration`] shares with its `|det J|`. Each capsule is built only when
//! the ones before it are free, and tested against spheres stored as structure-of-arrays blocks of
//! four, each block behind an axis-aligned bounding box. They do not allocate.
//!
//! Clearance (signed surface distance) of a link capsule with axis segment `s` and radius `r` against
//! an obstacle `O` is `min over points p of s of sd_O(p) - r`, where `sd_O` is the signed distance of a
//! point to `O` (negative inside: minus the depth below the nearest surface point). When the two are
//! apart it is their surface distance; when they overlap it is `-(depth of the capsule's deepest axis
//! point below the surface of O) - r`. For spheres this is `|P_j - s| - r - R_j`, as before. (Note:
//! this is not parry's penetration depth, the least translation that separates the two, which is at
//! least as deep.) A box apart from the capsule's axis takes parry's segment–box distance (GJK on two
//! polytopes; relative error below ~5e-8); a box the axis enters, and a cylinder, take a
//! golden-section search along the axis (the signed distance of a convex shape is convex along a
//! segment; to ~1e-13 m); capsule obstacles the closed form. [`CollisionChecker::clearance_min`]
//! is the fast minimum over every capsule and obstacle, for callers that need a distance rather than
//! yes/no.
//!
//! Contact with boxes and cylinders is parry's GJK distance between the link capsule and the shape
//! (`<= 0`, or `<=` [`TOUCH_TOLERANCE_M`]); its error is relative to the distance, so it is exact near
//! contact. Every non-sphere obstacle is first culled by its bounding box and bounding ball (with
//! [`TOUCH_TOLERANCE_M`]-sized slack, so a cull never changes an answer), and an oriented box or
//! cylinder accepts a capsule reaching its inscribed ball without GJK. Axis-aligned boxes skip the
//! inscribed-ball accept and keep exactly the parry query they always had, so their answers are
//! bit-identical to before.
//!
//! Touching counts as collision for every shape. Spheres and axis-aligned boxes (a box whose rotation
//! is exactly the identity) are judged exactly, as before; oriented boxes, cylinders and capsule
//! obstacles, whose local frames come from rounded rotations, are judged within
//! [`TOUCH_TOLERANCE_M`].

pub use crate::config::CollisionModel;
use crate::error::{Result, RppError};
use crate::robot::kinematics::fk::{Chain, M2, M3, O1, O2, O3, O4, O5, O6};
use crate::robot::Robot;
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule as ParryCapsule, Cuboid, Cylinder as ParryCylinder};
use std::f64::consts::PI;

/// Points within this distance (metres) outside an oriented box, a cylinder or a capsule obstacle count
/// as on it, and a link capsule within it of such an obstacle touches it: their local frames come from
/// rounded rotations (`cos 90° ≠ 0` in floating point), and a point meant to lie on a face must not
/// fall off it by rounding. Spheres and axis-aligned boxes are judged exactly.
pub const TOUCH_TOLERANCE_M: f64 = 1e-9;

/// The geometry of an obstacle, world frame, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A ball.
    Sphere {
        /// Centre `P_j`.
        center: Point3<f64>,
        /// Radius `R_j`.
        radius: f64,
    },
    /// A box; axis-aligned when `rotation` is exactly the identity.
    Box {
        /// Centre.
        center: Point3<f64>,
        /// Half the edge lengths along the box's local x, y, z.
        half_extents: Vector3<f64>,
        /// Orientation of the box's local frame in the world (`world = rotation * local + center`).
        rotation: UnitQuaternion<f64>,
    },
    /// A solid cylinder whose axis is its local z.
    Cylinder {
        /// Centre (midpoint of the axis).
        center: Point3<f64>,
        /// Radius.
        radius: f64,
        /// Full length along the axis (the flat ends lie at `±length / 2`).
        length: f64,
        /// Orientation of the local frame in the world; the axis is `rotation * z`.
        rotation: UnitQuaternion<f64>,
    },
    /// A capsule obstacle: every point within `radius` of the segment `a`–`b`.
    Capsule {
        /// One end of the centre segment.
        a: Point3<f64>,
        /// The other end.
        b: Point3<f64>,
        /// Radius.
        radius: f64,
    },
}

/// An obstacle in world coordinates: a shape and an optional name (a MoveIt object's `id`, the
/// scene's `name` key), which `[planner] allowed_contacts` refers to.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    /// The geometry.
    pub shape: Shape,
    /// The name given in the scene, if any.
    pub name: Option<String>,
}

impl Obstacle {
    /// An unnamed obstacle of this shape.
    pub fn new(shape: Shape) -> Self {
        Obstacle { shape, name: None }
    }
    /// An unnamed ball.
    pub fn sphere(center: Point3<f64>, radius: f64) -> Self {
        Self::new(Shape::Sphere { center, radius })
    }
    /// An unnamed axis-aligned box (`half_extents` along world x, y, z).
    pub fn aabb(center: Point3<f64>, half_extents: Vector3<f64>) -> Self {
        Self::new(Shape::Box { center, half_extents, rotation: UnitQuaternion::identity() })
    }
    /// An unnamed oriented box (`half_extents` along its local axes).
    pub fn oriented_box(center: Point3<f64>, half_extents: Vector3<f64>, rotation: UnitQuaternion<f64>) -> Self {
        Self::new(Shape::Box { center, half_extents, rotation })
    }
    /// An unnamed cylinder of full `length` along `rotation * z`.
    pub fn cylinder(center: Point3<f64>, radius: f64, length: f64, rotation: UnitQuaternion<f64>) -> Self {
        Self::new(Shape::Cylinder { center, radius, length, rotation })
    }
    /// An unnamed capsule around segment `a`–`b`.
    pub fn capsule(a: Point3<f64>, b: Point3<f64>, radius: f64) -> Self {
        Self::new(Shape::Capsule { a, b, radius })
    }
    /// The same obstacle with a name.
    pub fn named(mut self, name: impl Into<String>) -> Self {
        self.name = Some(name.into());
        self
    }
    /// Whether `p` lies inside the obstacle or on its boundary (see [`Shape::contains`]).
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        self.shape.contains(p)
    }
}

/// Whether a rotation is exactly the identity (so a box with it is axis-aligned and judged exactly).
fn is_identity(r: &UnitQuaternion<f64>) -> bool {
    r.to_rotation_matrix().matrix() == &Matrix3::identity()
}

/// Distance from `p` to segment `a + t d`, `t` in [0, 1] (a point when `d` = 0).
#[inline]
fn point_segment_dist2(p: &Vector3<f64>, a: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
    let w = p - a;
    let l2 = d.norm_squared();
    let t = if l2 > 0.0 { (w.dot(d) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (w - d * t).norm_squared()
}

/// Squared distance between segments `p1 + s d1` and `p2 + t d2` (s, t in [0, 1]); Ericson's closest
/// points, then the four endpoint distances, so nearly parallel segments lose nothing.
fn segment_segment_dist2(p1: &Vector3<f64>, d1: &Vector3<f64>, p2: &Vector3<f64>, d2: &Vector3<f64>) -> f64 {
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let ends = point_segment_dist2(p1, p2, d2)
        .min(point_segment_dist2(&(p1 + d1), p2, d2))
        .min(point_segment_dist2(p2, p1, d1))
        .min(point_segment_dist2(&(p2 + d2), p1, d1));
    if a == 0.0 || e == 0.0 {
        return ends;
    }
    let c = d1.dot(&r);
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    if denom <= 0.0 {
        return ends;
    }
    let s = ((b * f - c * e) / denom).clamp(0.0, 1.0);
    let t = ((b * s + f) / e).clamp(0.0, 1.0);
    let s = ((b * t - c) / a).clamp(0.0, 1.0);
    (r + d1 * s - d2 * t).norm_squared().min(ends)
}

impl Shape {
    /// Whether this is a box whose rotation is exactly the identity (judged exactly, as before).
    pub fn is_axis_aligned_box(&self) -> bool {
        matches!(self, Shape::Box { rotation, .. } if is_identity(rotation))
    }

    /// Whether `p` lies inside or on the shape. Spheres and axis-aligned boxes: exactly, as before;
    /// oriented boxes, cylinders and capsules: within [`TOUCH_TOLERANCE_M`] of the surface.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        const TOL: f64 = TOUCH_TOLERANCE_M;
        match self {
            Shape::Sphere { center, radius } => (p - center).norm_squared() <= radius * radius,
            Shape::Box { center, half_extents, rotation } => {
                if is_identity(rotation) {
                    (0..3).all(|a| (p[a] - center[a]).abs() <= half_extents[a])
                } else {
                    let l = rotation.inverse_transform_vector(&(p - center));
                    (0..3).all(|a| l[a].abs() <= half_extents[a] + TOL)
                }
            }
            Shape::Cylinder { center, radius, length, rotation } => {
                let l = rotation.inverse_transform_vector(&(p - center));
                l.z.abs() <= length / 2.0 + TOL && l.x.hypot(l.y) <= radius + TOL
            }
            Shape::Capsule { a, b, radius } => {
                point_segment_dist2(&p.coords, &a.coords, &(b - a)).sqrt() <= radius + TOL
            }
        }
    }

    /// Signed distance from `p` to the surface, metres: positive outside, negative inside (minus the
    /// distance to the nearest surface point).
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        match self {
            Shape::Sphere { center, radius } => (p - center).norm() - radius,
            Shape::Box { center, half_extents, rotation } => {
                box_sd(&rotation.inverse_transform_vector(&(p - center)), half_extents)
            }
            Shape::Cylinder { center, radius, length, rotation } => {
                cylinder_sd(&rotation.inverse_transform_vector(&(p - center)), *radius, length / 2.0)
            }
            Shape::Capsule { a, b, radius } => point_segment_dist2(&p.coords, &a.coords, &(b - a)).sqrt() - radius,
        }
    }

    /// A ball containing the shape: centre and radius.
    pub fn bounding_sphere(&self) -> (Point3<f64>, f64) {
        match self {
            Shape::Sphere { center, radius } => (*center, *radius),
            Shape::Box { center, half_extents, .. } => (*center, half_extents.norm()),
            Shape::Cylinder { center, radius, length, .. } => (*center, radius.hypot(length / 2.0)),
            Shape::Capsule { a, b, radius } => (nalgebra::center(a, b), (b - a).norm() / 2.0 + radius),
        }
    }

    /// Checks the values: finite, sizes > 0, a finite rotation. The error names the field
    /// (`radius`, `half_extents`, ...) and says what is wrong.
    pub fn check(&self) -> std::result::Result<(), (&'static str, String)> {
        fn finite_point(field: &'static str, p: &Point3<f64>) -> std::result::Result<(), (&'static str, String)> {
            if p.iter().all(|c| c.is_finite()) {
                Ok(())
            } else {
                Err((field, format!("must be finite, got {:?}", p.coords.as_slice())))
            }
        }
        fn positive(field: &'static str, v: f64) -> std::result::Result<(), (&'static str, String)> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((field, format!("must be finite and > 0, got {v}")))
            }
        }
        fn rot(r: &UnitQuaternion<f64>) -> std::result::Result<(), (&'static str, String)> {
            if r.coords.iter().all(|c| c.is_finite()) {
                Ok(())
            } else {
                Err(("rotation", format!("must be finite, got {:?}", r.coords.as_slice())))
            }
        }
        match self {
            Shape::Sphere { center, radius } => {
                finite_point("center", center)?;
                positive("radius", *radius)
            }
            Shape::Box { center, half_extents, rotation } => {
                finite_point("center", center)?;
                if !half_extents.iter().all(|h| h.is_finite() && *h > 0.0) {
                    return Err(("half_extents", format!("must be finite and > 0, got {:?}", half_extents.as_slice())));
                }
                rot(rotation)
            }
            Shape::Cylinder { center, radius, length, rotation } => {
                finite_point("center", center)?;
                positive("radius", *radius)?;
                positive("length", *length)?;
                rot(rotation)
            }
            Shape::Capsule { a, b, radius } => {
                finite_point("a", a)?;
                finite_point("b", b)?;
                positive("radius", *radius)
            }
        }
    }

    /// The plan JSON's `kind` of the shape: `"sphere"`, `"box"`, `"cylinder"` or `"capsule"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Sphere { .. } => "sphere",
            Shape::Box { .. } => "box",
            Shape::Cylinder { .. } => "cylinder",
            Shape::Capsule { .. } => "capsule",
        }
    }

    /// What it is, for messages: `"box at [1, 2, 0], half extents [0.5, 0.5, 0.5]"`.
    pub fn describe(&self) -> String {
        let v = |p: &[f64]| format!("[{}, {}, {}]", p[0], p[1], p[2]);
        match self {
            Shape::Sphere { center, radius } => format!("sphere at {}, radius {radius}", v(center.coords.as_slice())),
            Shape::Box { center, half_extents, rotation } => {
                let mut s =
                    format!("box at {}, half extents {}", v(center.coords.as_slice()), v(half_extents.as_slice()));
                if !is_identity(rotation) {
                    let q = rotation.coords;
                    s += &format!(", quat_xyzw [{}, {}, {}, {}]", q.x, q.y, q.z, q.w);
                }
                s
            }
            Shape::Cylinder { center, radius, length, rotation } => {
                let q = rotation.coords;
                format!(
                    "cylinder at {}, radius {radius}, length {length}, quat_xyzw [{}, {}, {}, {}]",
                    v(center.coords.as_slice()),
                    q.x,
                    q.y,
                    q.z,
                    q.w
                )
            }
            Shape::Capsule { a, b, radius } => {
                format!("capsule from {} to {}, radius {radius}", v(a.coords.as_slice()), v(b.coords.as_slice()))
            }
        }
    }
}

/// Signed distance of local point `l` to the box of half extents `h` centred at the origin.
#[inline]
fn box_sd(l: &Vector3<f64>, h: &Vector3<f64>) -> f64 {
    let q = l.abs() - h;
    let outside = q.map(|v| v.max(0.0)).norm();
    let inside = q.x.max(q.y).max(q.z).min(0.0);
    outside + inside
}

/// Signed distance of local point `l` to the cylinder of radius `r`, half length `hl` about local z.
#[inline]
fn cylinder_sd(l: &Vector3<f64>, r: f64, hl: f64) -> f64 {
    let dr = l.x.hypot(l.y) - r;
    let dz = l.z.abs() - hl;
    dr.max(dz).min(0.0) + dr.max(0.0).hypot(dz.max(0.0))
}

/// One capsule of the arm at a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// Start of the centre segment (after the safety factor is applied).
    pub a: Point3<f64>,
    /// End of the centre segment.
    pub b: Point3<f64>,
    /// Capsule radius `r_i`.
    pub radius: f64,
    /// The DH link (1-based) it envelops.
    pub link: usize,
    /// Its name, as `"O2->M2"`.
    pub label: &'static str,
}

/// A touching link and obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Contact {
    /// Segment label, as `"O2->M2"`.
    pub label: &'static str,
    /// DH link (1-based).
    pub link: usize,
    /// Index of the obstacle in the world.
    pub obstacle: usize,
}

/// Clearance of one capsule: distance between its surface and the nearest obstacle surface
/// (negative when they overlap).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkClearance {
    /// Segment label.
    pub label: &'static str,
    /// DH link (1-based).
    pub link: usize,
    /// Surface distance, metres (`+inf` when the world is empty).
    pub clearance_m: f64,
    /// Obstacle attaining it (`None` when the world is empty).
    pub obstacle: Option<usize>,
}

/// Spheres per structure-of-arrays block.
const LANES: usize = 4;

/// Four spheres side by side, so the distance loop runs lane-wise (LLVM vectorises it).
#[derive(Clone, Copy, Debug)]
struct SphereBlock {
    x: [f64; LANES],
    y: [f64; LANES],
    z: [f64; LANES],
    r: [f64; LANES],
    /// Bit `l` set when lane `l` holds a real sphere (the last block is padded).
    valid: u32,
    /// Bounding box of the block's spheres (radius included).
    lo: [f64; 3],
    hi: [f64; 3],
}

/// The parry or closed-form geometry of a non-sphere obstacle.
#[derive(Clone, Debug)]
enum SolidShape {
    Cuboid(Cuboid),
    /// Parry's cylinder has its axis along its local y; `Solid::pose` turns it onto the shape's z.
    Cylinder(ParryCylinder),
    /// Segment `a + t d`, radius: judged in closed form.
    Capsule {
        a: Vector3<f64>,
        d: Vector3<f64>,
        radius: f64,
    },
}

/// A non-sphere obstacle, ready for the checks: parry pose and shape, culling spheres and box.
#[derive(Clone, Debug)]
struct Solid {
    /// Scene index.
    index: usize,
    /// Pose of the parry shape in the world.
    pose: Isometry3<f64>,
    shape: SolidShape,
    /// The obstacle's own shape (for the exact signed distance, in its local frame).
    exact: Shape,
    /// `local_from_world` rotation and the centre, for [`Solid::signed_distance`].
    rot_t: Matrix3<f64>,
    center: Vector3<f64>,
    /// Distance at or below which a capsule touches: 0 for axis-aligned boxes (exact, as before),
    /// [`TOUCH_TOLERANCE_M`] for the rest.
    tol: f64,
    /// Bounding ball.
    bs_center: Vector3<f64>,
    bs_radius: f64,
    /// Radius of a ball about `bs_center` inside the shape (0: no early accept).
    in_radius: f64,
    /// World bounding box, widened by [`CULL_MARGIN`].
    lo: [f64; 3],
    hi: [f64; 3],
}

/// Culls (bounding box, bounding ball) keep this much slack (metres), so that a culled pair is apart
/// by more than any rounding of the exact test: culling never changes an answer.
const CULL_MARGIN: f64 = 1e-9;

impl Solid {
    fn new(index: usize, shape: &Shape) -> Self {
        let (bs_c, bs_r) = shape.bounding_sphere();
        let (pose, solid, rotation, center, tol, in_radius, half): (_, _, _, _, _, _, Vector3<f64>) = match shape {
            Shape::Box { center, half_extents, rotation } => {
                let axis_aligned = is_identity(rotation);
                let pose = if axis_aligned {
                    // Exactly the pose the axis-aligned path always had.
                    Isometry3::from_parts(Translation3::from(center.coords), Default::default())
                } else {
                    Isometry3::from_parts(Translation3::from(center.coords), *rotation)
                };
                let m = rotation.to_rotation_matrix().into_inner().abs();
                (
                    pose,
                    SolidShape::Cuboid(Cuboid::new(*half_extents)),
                    *rotation,
                    center.coords,
                    if axis_aligned { 0.0 } else { TOUCH_TOLERANCE_M },
                    if axis_aligned { 0.0 } else { half_extents.min() },
                    m * half_extents,
                )
            }
            Shape::Cylinder { center, radius, length, rotation } => {
                let y_to_z = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
                let pose = Isometry3::from_parts(Translation3::from(center.coords), rotation * y_to_z);
                let axis = rotation * Vector3::z();
                let half = Vector3::from_fn(|i, _| {
                    axis[i].abs() * length / 2.0 + radius * (1.0 - axis[i] * axis[i]).max(0.0).sqrt()
                });
                (
                    pose,
                    SolidShape::Cylinder(ParryCylinder::new(length / 2.0, *radius)),
                    *rotation,
                    center.coords,
                    TOUCH_TOLERANCE_M,
                    radius.min(length / 2.0),
                    half,
                )
            }
            Shape::Capsule { a, b, radius } => {
                let half = (b - a).abs() / 2.0 + Vector3::repeat(*radius);
                (
                    Isometry3::identity(),
                    SolidShape::Capsule { a: a.coords, d: b - a, radius: *radius },
                    UnitQuaternion::identity(),
                    bs_c.coords,
                    TOUCH_TOLERANCE_M,
                    0.0,
                    half,
                )
            }
            Shape::Sphere { .. } => unreachable!("spheres take the fast path"),
        };
        let aabb_c = match shape {
            Shape::Capsule { .. } => bs_c.coords,
            _ => center,
        };
        Solid {
            index,
            pose,
            shape: solid,
            exact: *shape,
            rot_t: rotation.to_rotation_matrix().into_inner().transpose(),
            center,
            tol,
            bs_center: bs_c.coords,
            bs_radius: bs_r,
            in_radius,
            lo: std::array::from_fn(|i| aabb_c[i] - half[i] - CULL_MARGIN),
            hi: std::array::from_fn(|i| aabb_c[i] + half[i] + CULL_MARGIN),
        }
    }

    /// Signed distance from world point `p` to the shape (see [`Shape::signed_distance`]).
    #[inline]
    fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        match (&self.exact, &self.shape) {
            (Shape::Box { half_extents, .. }, _) => box_sd(&(self.rot_t * (p - self.center)), half_extents),
            (Shape::Cylinder { radius, length, .. }, _) => {
                cylinder_sd(&(self.rot_t * (p - self.center)), *radius, length / 2.0)
            }
            (_, SolidShape::Capsule { a, d, radius }) => point_segment_dist2(p, a, d).sqrt() - radius,
            _ => unreachable!("spheres take the fast path"),
        }
    }

    /// The parry shape, for `query::distance`.
    #[inline]
    fn parry_shape(&self) -> &dyn parry3d_f64::shape::Shape {
        match &self.shape {
            SolidShape::Cuboid(c) => c,
            SolidShape::Cylinder(c) => c,
            SolidShape::Capsule { .. } => unreachable!("capsules are judged in closed form"),
        }
    }
}

/// All obstacles of a scene.
#[derive(Clone, Debug, Default)]
pub struct CollisionWorld {
    obstacles: Vec<Obstacle>,
    /// The spheres, scene order, in blocks of [`LANES`].
    blocks: Vec<SphereBlock>,
    /// Scene index of the sphere in block `k`, lane `l`, at `k * LANES + l`.
    sphere_index: Vec<usize>,
    /// The other obstacles (boxes, cylinders, capsules), scene order.
    solids: Vec<Solid>,
    /// Position in `solids` of obstacle `j` (`usize::MAX` for spheres).
    solid_slot: Vec<usize>,
    /// Bounding box of all the sphere blocks (min / max of theirs, so a capsule box apart from it is
    /// apart from every block's: the one test rejects most capsules before the block loop).
    spheres_lo: [f64; 3],
    spheres_hi: [f64; 3],
    /// Bounding box of every obstacle's culling box (sphere blocks and solids): a finite capsule
    /// whose box is apart from it passes every obstacle's box cull, so it touches nothing.
    all_lo: [f64; 3],
    all_hi: [f64; 3],
}

impl CollisionWorld {
    /// Validates every obstacle ([`Shape::check`]; the error names `obstacles[i]` and the field) and
    /// builds the world.
    pub fn new(obstacles: Vec<Obstacle>) -> Result<Self> {
        for (i, o) in obstacles.iter().enumerate() {
            if let Err((field, msg)) = o.shape.check() {
                let kind = match o.shape {
                    Shape::Sphere { .. } => "sphere",
                    Shape::Box { .. } => "box",
                    Shape::Cylinder { .. } => "cylinder",
                    Shape::Capsule { .. } => "capsule",
                };
                let name = o.name.as_ref().map(|n| format!(" (`{n}`)")).unwrap_or_default();
                return Err(RppError::InvalidInput(format!("obstacles[{i}]{name}: {kind} {field} {msg}")));
            }
        }

        let mut sphere_index = Vec::new();
        let mut solids = Vec::new();
        let mut solid_slot = Vec::with_capacity(obstacles.len());
        let mut spheres = Vec::new();
        for (i, o) in obstacles.iter().enumerate() {
            match &o.shape {
                Shape::Sphere { center, radius } => {
                    sphere_index.push(i);
                    spheres.push((*center, *radius));
                    solid_slot.push(usize::MAX);
                }
                other => {
                    solid_slot.push(solids.len());
                    solids.push(Solid::new(i, other));
                }
            }
        }
        let blocks = spheres
            .chunks(LANES)
            .map(|chunk| {
                // Padding lanes: far away, radius 0, and masked out by `valid` anyway.
                let mut b = SphereBlock {
                    x: [1e100; LANES],
                    y: [1e100; LANES],
                    z: [1e100; LANES],
                    r: [0.0; LANES],
                    valid: 0,
                    lo: [f64::INFINITY; 3],
                    hi: [f64::NEG_INFINITY; 3],
                };
                for (l, (c, r)) in chunk.iter().enumerate() {
                    b.x[l] = c.x;
                    b.y[l] = c.y;
                    b.z[l] = c.z;
                    b.r[l] = *r;
                    b.valid |= 1 << l;
                    for a in 0..3 {
                        b.lo[a] = b.lo[a].min(c[a] - r);
                        b.hi[a] = b.hi[a].max(c[a] + r);
                    }
                }
                b
            })
            .collect::<Vec<SphereBlock>>();
        let (mut spheres_lo, mut spheres_hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for b in &blocks {
            for a in 0..3 {
                spheres_lo[a] = spheres_lo[a].min(b.lo[a]);
                spheres_hi[a] = spheres_hi[a].max(b.hi[a]);
            }
        }
        let (mut all_lo, mut all_hi) = (spheres_lo, spheres_hi);
        for o in &solids {
            for a in 0..3 {
                all_lo[a] = all_lo[a].min(o.lo[a]);
                all_hi[a] = all_hi[a].max(o.hi[a]);
            }
        }
        Ok(CollisionWorld {
            obstacles,
            blocks,
            sphere_index,
            solids,
            solid_slot,
            spheres_lo,
            spheres_hi,
            all_lo,
            all_hi,
        })
    }

    /// The obstacles, in scene order.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The first obstacle containing point `p` (boundary included), if any.
    pub fn point_obstacle(&self, p: &Point3<f64>) -> Option<usize> {
        self.obstacles.iter().position(|o| o.contains(p))
    }
}

impl CollisionWorld {
    /// The first obstacle (scene order) touching the capsule of `radius` around segment `a`–`b`
    /// (touching counts; see the module docs). A non-finite capsule touches everything.
    pub fn capsule_contact(&self, a: &Point3<f64>, b: &Point3<f64>, radius: f64) -> Option<usize> {
        self.first_obstacle(&HotSegment::free(a, b, radius))
    }

    /// The least clearance (signed surface distance, metres; module docs) of the capsule of `radius`
    /// around `a`–`b` to any obstacle, and the obstacle attaining it (ties: the lower index); `(+inf,
    /// None)` for an empty world.
    pub fn capsule_clearance(&self, a: &Point3<f64>, b: &Point3<f64>, radius: f64) -> (f64, Option<usize>) {
        self.segment_clearance(&HotSegment::free(a, b, radius))
    }

    /// Scene index of the first obstacle touching capsule `s`.
    #[inline(always)]
    fn first_obstacle(&self, s: &HotSegment) -> Option<usize> {
        let sphere = self.first_sphere(s);
        let limit = sphere.unwrap_or(usize::MAX);
        let solid = self.solids.iter().take_while(|b| b.index < limit).find(|b| solid_touches(s, b));
        solid.map(|b| b.index).or(sphere)
    }

    /// [`Self::first_obstacle`] compiled for AVX2, where the sphere lanes of a block take one
    /// instruction instead of two. The same operations in the same order (no fused multiply-add), so
    /// bit for bit the same answer. Not inlined: the one-configuration path is faster calling it (measured:
    /// 10 % on `collision/set1/with_fk`) while the four-lane batch is faster with the body inlined
    /// into its own AVX2 code (9 %), so the batch calls [`Self::first_obstacle`].
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    unsafe fn first_obstacle_avx2(&self, s: &HotSegment) -> Option<usize> {
        self.first_obstacle(s)
    }

    /// Clearance of capsule `s` to the nearest obstacle and that obstacle (ties: lower index).
    fn segment_clearance(&self, s: &HotSegment) -> (f64, Option<usize>) {
        let mut best = (f64::INFINITY, None);
        for (j, o) in self.obstacles.iter().enumerate() {
            let c = match &o.shape {
                Shape::Sphere { center, radius } => s.dist2(&center.coords).sqrt() - s.radius - radius,
                _ => solid_clearance(s, &self.solids[self.solid_slot[j]]),
            };
            // Strictly less: ties keep the lower obstacle index.
            if best.1.is_none() || c < best.0 {
                best = (c, Some(j));
            }
        }
        best
    }

    /// Scene index of the first sphere touching capsule `s`.
    #[inline(always)]
    fn first_sphere(&self, s: &HotSegment) -> Option<usize> {
        let (ax, ay, az) = (s.a.x, s.a.y, s.a.z);
        let (dx, dy, dz) = (s.d.x, s.d.y, s.d.z);
        let nan_q =
            !(ax.is_finite() && ay.is_finite() && az.is_finite() && dx.is_finite() && dy.is_finite() && dz.is_finite());
        let (lo, hi) = (&self.spheres_lo, &self.spheres_hi);
        let apart_all = (s.lo[0] > hi[0])
            | (s.hi[0] < lo[0])
            | (s.lo[1] > hi[1])
            | (s.hi[1] < lo[1])
            | (s.lo[2] > hi[2])
            | (s.hi[2] < lo[2]);
        if apart_all && !nan_q {
            return None;
        }
        for (k, b) in self.blocks.iter().enumerate() {
            // Bounding test: the capsule's box against the block's box (both include the radii).
            // NaN compares false, so a NaN segment is never culled here. `|`, not `||`: one branch on
            // the result instead of six hard-to-predict ones.
            let apart = (s.lo[0] > b.hi[0])
                | (s.hi[0] < b.lo[0])
                | (s.lo[1] > b.hi[1])
                | (s.hi[1] < b.lo[1])
                | (s.lo[2] > b.hi[2])
                | (s.hi[2] < b.lo[2]);
            if apart && !nan_q {
                continue;
            }
            let mut mask = 0u32;
            for l in 0..LANES {
                let (wx, wy, wz) = (b.x[l] - ax, b.y[l] - ay, b.z[l] - az);
                let t = ((wx * dx + wy * dy + wz * dz) * s.inv_len2).clamp(0.0, 1.0);
                let (ex, ey, ez) = (wx - t * dx, wy - t * dy, wz - t * dz);
                let d2 = ex * ex + ey * ey + ez * ez;
                let thr = s.radius + b.r[l];
                // `!(d2 > thr²)`: touching exactly counts (SPEC §4), and NaN counts as touching.
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                let touching = !(d2 > thr * thr);
                mask |= (touching as u32) << l;
            }
            mask &= b.valid;
            if mask != 0 {
                return Some(self.sphere_index[k * LANES + mask.trailing_zeros() as usize]);
            }
        }
        None
    }

    /// `min(best, clearance of capsule s to every obstacle)`, skipping what cannot go below `best`.
    #[inline]
    fn segment_clearance_min(&self, s: &HotSegment, mut best: f64) -> f64 {
        if !(s.a.iter().all(|v| v.is_finite()) && s.d.iter().all(|v| v.is_finite())) {
            return f64::NAN;
        }
        let (ax, ay, az) = (s.a.x, s.a.y, s.a.z);
        let (dx, dy, dz) = (s.d.x, s.d.y, s.d.z);
        for b in &self.blocks {
            // Both boxes contain their shapes (radii included): the gap between them bounds the distance.
            // (0 when the boxes meet: then it bounds nothing, clearances may be negative.)
            let gap = aabb_gap(&s.lo, &s.hi, &b.lo, &b.hi);
            if gap > 0.0 && gap >= best {
                continue;
            }
            let mut m = f64::INFINITY;
            for l in 0..LANES {
                let (wx, wy, wz) = (b.x[l] - ax, b.y[l] - ay, b.z[l] - az);
                let t = ((wx * dx + wy * dy + wz * dz) * s.inv_len2).clamp(0.0, 1.0);
                let (ex, ey, ez) = (wx - t * dx, wy - t * dy, wz - t * dz);
                let c = (ex * ex + ey * ey + ez * ez).sqrt() - s.radius - b.r[l];
                // Padding lanes sit 1e100 away: never the minimum.
                m = m.min(c);
            }
            best = best.min(m);
        }
        for o in &self.solids {
            let gap = aabb_gap(&s.lo, &s.hi, &o.lo, &o.hi);
            if gap > 0.0 && gap >= best {
                continue;
            }
            // The bounding ball's signed distance is a lower bound of the shape's, inside too.
            if s.dist2(&o.bs_center).sqrt() - s.radius - o.bs_radius >= best {
                continue;
            }
            best = best.min(solid_clearance(s, o));
        }
        best
    }
}

/// One centre segment of a model: start point, end point, the link it envelops, its label.
#[derive(Clone, Copy, Debug)]
struct SegmentDef {
    start: u8,
    end: u8,
    link: u8,
    label: &'static str,
}

const fn seg(start: u8, end: u8, link: u8, label: &'static str) -> SegmentDef {
    SegmentDef { start, end, link, label }
}

/// Model `full`, chain order. The link of a segment is the frame index of its start.
const FULL_SEGMENTS: [SegmentDef; 7] = [
    seg(O1, O2, 1, "O1->O2"),
    seg(O2, M2, 2, "O2->M2"),
    seg(M2, O3, 2, "M2->O3"),
    seg(O3, M3, 3, "O3->M3"),
    seg(M3, O4, 3, "M3->O4"),
    seg(O4, O5, 4, "O4->O5"),
    seg(O5, O6, 5, "O5->O6"),
];

/// Model `paper`: the five blocks `BB_1..BB_5` of §3.3.1.
const PAPER_SEGMENTS: [SegmentDef; 5] = [
    seg(O1, O2, 1, "O1->O2"),
    seg(O2, M2, 2, "O2->M2"),
    seg(O3, M3, 3, "O3->M3"),
    seg(O4, O5, 4, "O4->O5"),
    seg(O5, O6, 5, "O5->O6"),
];

/// Most arm segments of a model (`full`).
const MAX_ARM_SEGMENTS: usize = 7;

/// The cull of one arm capsule against the box around every obstacle, lane by lane (the `x, y,
/// z` of one configuration, or one coordinate of four): the capsule from `a` to `e` lengthened by
/// the safety factor `k`, `d = (e - a) k`, `b = a + d`, box `[min(a, b) - r, max(a, b) + r]`, as
/// `hot_segment` builds it. Returns the lanes where that box lies beyond `[wlo, whi]`, and those
/// where `a` and `d` are finite (the cull is only valid for finite capsules: a NaN capsule touches
/// everything).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn capsule_off_box(
    a: std::arch::x86_64::__m256d,
    e: std::arch::x86_64::__m256d,
    k: std::arch::x86_64::__m256d,
    r: std::arch::x86_64::__m256d,
    wlo: std::arch::x86_64::__m256d,
    whi: std::arch::x86_64::__m256d,
) -> (std::arch::x86_64::__m256d, std::arch::x86_64::__m256d) {
    use std::arch::x86_64::*;
    let d = _mm256_mul_pd(_mm256_sub_pd(e, a), k);
    let b = _mm256_add_pd(a, d);
    let lo = _mm256_sub_pd(_mm256_min_pd(a, b), r);
    let hi = _mm256_add_pd(_mm256_max_pd(a, b), r);
    let off = _mm256_or_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(lo, whi), _mm256_cmp_pd::<_CMP_LT_OQ>(hi, wlo));
    let (inf, abs_mask) = (_mm256_set1_pd(f64::INFINITY), _mm256_set1_pd(-0.0));
    let fa = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_andnot_pd(abs_mask, a), inf);
    let fd = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_andnot_pd(abs_mask, d), inf);
    (off, _mm256_and_pd(fa, fd))
}

/// Most capsules an envelope holds: arm segments, the O6 -> TCP capsule and the tool capsules
/// (SPEC §8.4).
pub const MAX_SEGMENTS: usize = MAX_ARM_SEGMENTS + 1 + crate::robot::MAX_TOOL_CAPSULES;

/// Labels of the tool segments: the O6 -> TCP capsule, then `tool[i]` of `[robot] tool_capsules`.
const TOOL_LABELS: [&str; 1 + crate::robot::MAX_TOOL_CAPSULES] =
    ["O6->TCP", "tool[0]", "tool[1]", "tool[2]", "tool[3]", "tool[4]", "tool[5]", "tool[6]", "tool[7]"];

/// A tool segment in the flange frame (frame 6): start and `end - start`, metres.
#[derive(Clone, Copy, Debug)]
struct ToolSegment {
    a: Vector3<f64>,
    d: Vector3<f64>,
}

/// A centre segment at a configuration, ready for distance queries.
#[derive(Clone, Copy, Debug)]
struct HotSegment {
    a: Vector3<f64>,
    /// `b - a` (safety factor applied).
    d: Vector3<f64>,
    /// `1 / |d|^2` (segments are never zero-length: those are dropped at construction).
    inv_len2: f64,
    radius: f64,
    /// Bounding box of the capsule.
    lo: [f64; 3],
    hi: [f64; 3],
    def: SegmentDef,
}

impl HotSegment {
    /// Squared distance from `p` to the segment.
    #[inline(always)]
    fn dist2(&self, p: &Vector3<f64>) -> f64 {
        let w = p - self.a;
        let t = (w.dot(&self.d) * self.inv_len2).clamp(0.0, 1.0);
        (w - self.d * t).norm_squared()
    }

    /// A capsule not on the arm (for [`CollisionWorld::capsule_contact`]); a zero-length segment is a
    /// ball.
    fn free(a: &Point3<f64>, b: &Point3<f64>, radius: f64) -> Self {
        let d = b - a;
        let l2 = d.norm_squared();
        HotSegment {
            a: a.coords,
            d,
            inv_len2: if l2 > 0.0 { 1.0 / l2 } else { 0.0 },
            radius,
            lo: std::array::from_fn(|i| a[i].min(b[i]) - radius),
            hi: std::array::from_fn(|i| a[i].max(b[i]) + radius),
            def: seg(O1, O2, 0, "capsule"),
        }
    }

    fn capsule(&self) -> Capsule {
        Capsule {
            a: Point3::from(self.a),
            b: Point3::from(self.a + self.d),
            radius: self.radius,
            link: self.def.link as usize,
            label: self.def.label,
        }
    }

    fn parry(&self) -> ParryCapsule {
        ParryCapsule::new(Point3::from(self.a), Point3::from(self.a + self.d), self.radius)
    }
}

/// The capsules of the arm at one configuration, in a fixed array (no allocation), as
/// [`CollisionChecker::envelope`] builds them.
#[derive(Clone, Copy, Debug)]
pub struct Envelope {
    segments: [HotSegment; MAX_SEGMENTS],
    len: usize,
}

impl Envelope {
    /// Number of capsules.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether the model has no capsule at all (a degenerate DH table).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Capsule `i` in chain order.
    pub fn capsule(&self, i: usize) -> Option<Capsule> {
        self.segments[..self.len].get(i).map(HotSegment::capsule)
    }
}

/// The arm's envelope against a world: thread-safe (`&self`), built once.
#[derive(Clone, Debug)]
pub struct CollisionChecker {
    robot: Robot,
    world: CollisionWorld,
    model: CollisionModel,
    safety_factor: f64,
    /// The model's segments, zero-length ones dropped.
    segments: [SegmentDef; MAX_SEGMENTS],
    segment_radius: [f64; MAX_SEGMENTS],
    /// `1 / (k |b - a|)^2`: a constant of the DH table, so no division per check.
    segment_inv_len2: [f64; MAX_SEGMENTS],
    n_segments: usize,
    /// Segments `n_arm..n_segments` are the tool's, in the flange frame (`tool[k - n_arm]`).
    n_arm: usize,
    tool_segments: [ToolSegment; 1 + crate::robot::MAX_TOOL_CAPSULES],
    /// Self-collision in force (SPEC §8.5); [`CollisionChecker::with_self_collision`].
    self_collision: bool,
    /// The capsule pairs tested against each other (indices into `segments`, lower first, in
    /// order), and the pairs never tested: adjacent, or at a distance fixed by the design (SPEC
    /// §8.5). Classified on first use: it samples a thousand configurations, which a checker
    /// without self-collision (the paper's scenes) never needs.
    self_pair_classes: std::sync::OnceLock<(PairList, PairList)>,
    /// `reach[k][j]`: bound on the distance from axis j+1 to any point of capsule k's centre segment,
    /// at every configuration (0 when joint j+1 does not move capsule k); see [`CollisionChecker::reach`].
    reach: [[f64; 6]; MAX_SEGMENTS],
}

impl CollisionChecker {
    /// `safety_factor` is the paper's k >= 1 (lengthens each centre segment about its start).
    pub fn new(robot: Robot, world: CollisionWorld, model: CollisionModel, safety_factor: f64) -> Result<Self> {
        if !(safety_factor.is_finite() && safety_factor >= 1.0) {
            return Err(RppError::InvalidInput(format!("safety_factor must be finite and >= 1, got {safety_factor}")));
        }
        let mut c = CollisionChecker {
            segments: [FULL_SEGMENTS[0]; MAX_SEGMENTS],
            segment_radius: [0.0; MAX_SEGMENTS],
            segment_inv_len2: [1.0; MAX_SEGMENTS],
            n_segments: 0,
            n_arm: 0,
            tool_segments: [ToolSegment { a: Vector3::zeros(), d: Vector3::zeros() };
                1 + crate::robot::MAX_TOOL_CAPSULES],
            robot,
            world,
            model,
            safety_factor,
            self_collision: false,
            self_pair_classes: std::sync::OnceLock::new(),
            reach: [[0.0; 6]; MAX_SEGMENTS],
        };
        // Segment lengths are constants of the DH table (|O_i O_{i+1}| = sqrt(a^2 + d^2), |O_i M_i| = |a_i|,
        // |M_i O_{i+1}| = |d_{i+1}|), so which ones are zero is decided once, at any configuration.
        let pts = c.robot.chain(&[0.0; 6]).pts;
        let defs: &[SegmentDef] = match model {
            CollisionModel::Full => &FULL_SEGMENTS,
            CollisionModel::Paper => &PAPER_SEGMENTS,
        };
        for def in defs {
            let len = (pts[def.end as usize] - pts[def.start as usize]).norm();
            if len > 1e-12 {
                c.segments[c.n_segments] = *def;
                c.segment_inv_len2[c.n_segments] = 1.0 / (safety_factor * len).powi(2);
                c.segment_radius[c.n_segments] = c.robot.link_radii()[def.link as usize - 1];
                c.n_segments += 1;
            }
        }
        c.n_arm = c.n_segments;
        // Tool geometry (SPEC §8.4), in the flange frame: the capsule O6 -> TCP, then each tool
        // capsule (tool frame, so `tool * a`). Labelled with the link of the flange, 6.
        let tool = *c.robot.tool();
        let mut tool_defs: Vec<(usize, Vector3<f64>, Vector3<f64>, f64)> = Vec::new();
        if c.robot.tool_radius() > 0.0 {
            tool_defs.push((0, Vector3::zeros(), tool.translation.vector, c.robot.tool_radius()));
        }
        for (i, tc) in c.robot.tool_capsules().iter().enumerate() {
            let a = (tool * Point3::from(tc.a)).coords;
            let b = (tool * Point3::from(tc.b)).coords;
            tool_defs.push((i + 1, a, b, tc.radius));
        }
        for (label, a, b, r) in tool_defs {
            let len = (b - a).norm();
            let k = c.n_segments;
            c.segments[k] = seg(O6, O6, 6, TOOL_LABELS[label]);
            c.tool_segments[k - c.n_arm] = ToolSegment { a, d: b - a };
            // A ball (a = b) has no direction: `t` is then 0 and the distance is to `a`.
            c.segment_inv_len2[k] = if len > 1e-12 { 1.0 / (safety_factor * len).powi(2) } else { 0.0 };
            c.segment_radius[k] = r;
            c.n_segments += 1;
        }
        c.reach = c.capsule_reach_table();
        Ok(c)
    }

    /// The same checker with self-collision on or off (SPEC §8.5; off by [`CollisionChecker::new`]).
    pub fn with_self_collision(mut self, on: bool) -> Self {
        self.self_collision = on;
        self
    }

    /// Whether non-adjacent capsules are tested against each other.
    pub fn self_collision(&self) -> bool {
        self.self_collision
    }

    /// The capsule pairs exempt from self-collision (SPEC §8.5), as segment labels in chain order:
    /// *adjacent* pairs (both centre segments have an end on the axis line of one joint — lying
    /// along it included — at every one of [`SELF_PAIR_SAMPLES`] seeded configurations), and pairs
    /// whose distance varies by less than [`FIXED_DISTANCE_TOL_M`] over them. Computed once per
    /// checker, on first use, over whatever capsules the envelope holds.
    pub fn self_collision_exempt(&self) -> Vec<(&'static str, &'static str)> {
        self.self_classes()
            .1
            .iter()
            .map(|&(a, b)| (self.segments[a as usize].label, self.segments[b as usize].label))
            .collect()
    }

    /// The capsule pairs tested for self-collision, as segment labels (the complement of
    /// [`CollisionChecker::self_collision_exempt`]).
    pub fn self_collision_pairs(&self) -> Vec<(&'static str, &'static str)> {
        self.self_pair_indices()
            .iter()
            .map(|&(a, b)| (self.segments[a as usize].label, self.segments[b as usize].label))
            .collect()
    }

    /// ρ_j of SPEC §8.5 (metres, `[ρ_1, ..., ρ_6]`): a bound, valid at every configuration, on the
    /// distance from the axis line of joint j to any point of any capsule's centre segment that joint
    /// j moves (tool included, radius excluded). Derivation (docs/METHOD.md): a point `p` of a
    /// segment of link l (rigid in frame l, j <= l) satisfies
    /// `dist(p, axis j) <= |p - O_j| <= |O_l - O_j| + |p - O_l|`; `|p - O_l|` is a constant of the
    /// link (measured once, safety factor included) and `|O_l - O_j| <= Σ_{r=j+1..l} (|a_{r-1}| + |d_r|)`
    /// by the DH recursion `O_r = O_{r-1} + a_{r-1} x_{r-1} + d_r z_r`. A segment's points are convex
    /// combinations of its ends, and the distance to a line is convex, so its ends suffice.
    pub fn reach(&self) -> [f64; 6] {
        std::array::from_fn(|j| (0..self.n_segments).map(|k| self.reach[k][j]).fold(0.0, f64::max))
    }

    /// The reach of capsule `k` alone (chain order): `[ρ_1, ..., ρ_6]` restricted to its points, 0 for
    /// a joint beyond its link. `None` past the last capsule.
    pub fn capsule_reach(&self, k: usize) -> Option<[f64; 6]> {
        (k < self.n_segments).then(|| self.reach[k])
    }

    /// SPEC §8.5's `δ = Σ_j |Δθ_j| ρ_j` for the joint-linear motion from `qa` to `qb` (metres): no
    /// point of any centre segment moves farther.
    pub fn motion_bound(&self, qa: &[f64; 6], qb: &[f64; 6]) -> f64 {
        let rho = self.reach();
        (0..6).map(|j| (qb[j] - qa[j]).abs() * rho[j]).sum()
    }

    /// The DH link (1-based frame whose rigid body carries it) of capsule `k`.
    pub(crate) fn capsule_link(&self, k: usize) -> usize {
        self.segments[k].link as usize
    }

    /// Number of capsules of the model.
    pub(crate) fn n_capsules(&self) -> usize {
        self.n_segments
    }

    /// The tested self-collision pairs as indices into the capsules.
    pub(crate) fn self_pair_indices(&self) -> &[(u8, u8)] {
        &self.self_classes().0
    }

    /// The tested and the exempt pairs (see `self_pair_classes`).
    fn self_classes(&self) -> &(PairList, PairList) {
        self.self_pair_classes.get_or_init(|| self.classify_pairs())
    }

    fn capsule_reach_table(&self) -> [[f64; 6]; MAX_SEGMENTS] {
        let rows = self.robot.joints();
        let chain = self.robot.chain(&[0.0; 6]);
        let pts = chain.pts;
        let (segs, n) = self.hot_segments_at(&chain);
        let mut out = [[0.0; 6]; MAX_SEGMENTS];
        for (k, s) in segs[..n].iter().enumerate() {
            let l = s.def.link as usize;
            // `|p - O_l|` for both ends: constants of link l's rigid body.
            let o_l = pts[l - 1];
            let own = (s.a - o_l).norm().max((s.a + s.d - o_l).norm());
            for j in 1..=l {
                // Rows r = j+1..l (0-based j..l-1): `a` is a_{r-1}, `d` is d_r.
                let path: f64 = rows[j..l].iter().map(|r| r.a.abs() + r.d.abs()).sum();
                out[k][j - 1] = path + own;
            }
        }
        out
    }

    /// Splits the capsule pairs into tested and exempt (see [`CollisionChecker::self_collision_exempt`]).
    fn classify_pairs(&self) -> (PairList, PairList) {
        let n = self.n_segments;
        let mut adjacent = vec![vec![true; n]; n];
        let mut dmin = vec![vec![f64::INFINITY; n]; n];
        let mut dmax = vec![vec![f64::NEG_INFINITY; n]; n];
        let mut rng = SplitMix64(0x5e1f_c011_1510_0001);
        let limits = self.robot.joints();
        for sample in 0..SELF_PAIR_SAMPLES {
            let q: [f64; 6] = if sample == 0 {
                [0.0; 6]
            } else {
                std::array::from_fn(|j| {
                    let (lo, hi) = (limits[j].min.max(-2.0 * PI), limits[j].max.min(2.0 * PI));
                    lo + (hi - lo) * rng.unit()
                })
            };
            let chain = self.robot.chain(&q);
            let (segs, _) = self.hot_segments_at(&chain);
            // Which joint axes each (unlengthened) centre segment has an end on, as bits.
            let on_axis: Vec<u8> = (0..n)
                .map(|k| {
                    let def = self.segments[k];
                    let ends = [chain.pts[def.start as usize], chain.pts[def.end as usize]];
                    (0..6).fold(0u8, |bits, j| {
                        let (o, z) = (chain.pts[j], chain.z[j]);
                        let hit = ends.iter().any(|e| {
                            let w = e - o;
                            (w - z * w.dot(&z)).norm() <= AXIS_TOL_M
                        });
                        bits | (u8::from(hit) << j)
                    })
                })
                .collect();
            for a in 0..n {
                for b in a + 1..n {
                    adjacent[a][b] &= on_axis[a] & on_axis[b] != 0;
                    let d = segment_segment_dist2(&segs[a].a, &segs[a].d, &segs[b].a, &segs[b].d).sqrt();
                    dmin[a][b] = dmin[a][b].min(d);
                    dmax[a][b] = dmax[a][b].max(d);
                }
            }
        }
        let (mut tested, mut exempt) = (Vec::new(), Vec::new());
        for a in 0..n {
            for b in a + 1..n {
                let fixed = dmax[a][b] - dmin[a][b] < FIXED_DISTANCE_TOL_M;
                let pair = (a as u8, b as u8);
                if adjacent[a][b] || fixed {
                    exempt.push(pair);
                } else {
                    tested.push(pair);
                }
            }
        }
        (tested, exempt)
    }

    /// The first tested pair of capsules that touch (surface distance <= 0), in pair order, as labels;
    /// `None` when self-collision is off. A NaN distance counts as touching.
    pub fn first_self_contact(&self, q: &[f64; 6]) -> Option<(&'static str, &'static str)> {
        self.first_self_contact_chain(&self.robot.chain(q))
    }

    #[inline]
    pub(crate) fn first_self_contact_chain(&self, chain: &Chain) -> Option<(&'static str, &'static str)> {
        if !self.self_collision || self.self_pair_indices().is_empty() {
            return None;
        }
        let (segs, _) = self.hot_segments_at(chain);
        self.self_pair_indices().iter().find_map(|&(a, b)| {
            let (sa, sb) = (&segs[a as usize], &segs[b as usize]);
            let reach = sa.radius + sb.radius;
            let d2 = segment_segment_dist2(&sa.a, &sa.d, &sb.a, &sb.d);
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            let touching = !(d2 > reach * reach);
            touching.then_some((sa.def.label, sb.def.label))
        })
    }

    /// What the clearance certificate (SPEC §8.5) needs at one configuration: for each capsule its
    /// clearance to the obstacles, and for each tested self pair its surface distance, each capped:
    /// `min(value, cap)` (exact below the cap; an obstacle or block whose lower bound reaches the cap
    /// is skipped, which is the early exit). `caps` gives one cap per capsule, then one per pair.
    pub fn clearance_profile(&self, q: &[f64; 6], caps: &ProfileCaps) -> ClearanceProfile {
        let (segs, n) = self.hot_segments(q);
        // Entries past the model's capsules stay infinite: no capsule there, so no contact.
        let mut out = ClearanceProfile { capsules: [f64::INFINITY; MAX_SEGMENTS], pairs: Vec::new() };
        for (k, seg) in segs[..n].iter().enumerate() {
            out.capsules[k] = self.world.segment_clearance_min(seg, caps.capsules[k]);
        }
        if self.self_collision {
            out.pairs = self
                .self_pair_indices()
                .iter()
                .zip(&caps.pairs)
                .map(|(&(a, b), &cap)| {
                    let (sa, sb) = (&segs[a as usize], &segs[b as usize]);
                    let d = segment_segment_dist2(&sa.a, &sa.d, &sb.a, &sb.d).sqrt() - sa.radius - sb.radius;
                    d.min(cap)
                })
                .collect();
        }
        out
    }

    /// The arm.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    /// The obstacles.
    pub fn world(&self) -> &CollisionWorld {
        &self.world
    }
    /// The envelope model.
    pub fn model(&self) -> CollisionModel {
        self.model
    }
    /// The safety factor k.
    pub fn safety_factor(&self) -> f64 {
        self.safety_factor
    }

    /// The model's segments at `q`, safety factor applied, in a fixed array.
    #[inline]
    fn hot_segments(&self, q: &[f64; 6]) -> ([HotSegment; MAX_SEGMENTS], usize) {
        self.hot_segments_at(&self.robot.chain(q))
    }

    /// The model's segments on chain points already computed.
    #[inline]
    fn hot_segments_at(&self, chain: &Chain) -> ([HotSegment; MAX_SEGMENTS], usize) {
        let mut out = [HotSegment {
            a: Vector3::zeros(),
            d: Vector3::x(),
            inv_len2: 1.0,
            radius: 0.0,
            lo: [0.0; 3],
            hi: [0.0; 3],
            def: FULL_SEGMENTS[0],
        }; MAX_SEGMENTS];
        for (k, hs) in out.iter_mut().enumerate().take(self.n_segments) {
            *hs = self.hot_segment(chain, k);
        }
        (out, self.n_segments)
    }

    /// Segment `k` of the model on the chain of a configuration, safety factor applied.
    #[inline(always)]
    fn hot_segment(&self, chain: &Chain, k: usize) -> HotSegment {
        let def = self.segments[k];
        let pts = &chain.pts;
        let (a, d) = if k < self.n_arm {
            let a = pts[def.start as usize];
            (a, (pts[def.end as usize] - a) * self.safety_factor)
        } else {
            // Tool segment: from the flange frame (O6; x6, y6, z6) to the world.
            let t = &self.tool_segments[k - self.n_arm];
            let (x6, y6, z6) = (&chain.x6, &chain.y6, &chain.z[5]);
            let a = pts[O6 as usize] + x6 * t.a.x + y6 * t.a.y + z6 * t.a.z;
            (a, (x6 * t.d.x + y6 * t.d.y + z6 * t.d.z) * self.safety_factor)
        };
        self.hot_from(k, a, d)
    }

    /// Segment `k` from its start `a` and its (lengthened) direction `d`.
    #[inline(always)]
    fn hot_from(&self, k: usize, a: Vector3<f64>, d: Vector3<f64>) -> HotSegment {
        let def = self.segments[k];
        let r = self.segment_radius[k];
        let b = a + d;
        HotSegment {
            a,
            d,
            inv_len2: self.segment_inv_len2[k],
            radius: r,
            lo: [a.x.min(b.x) - r, a.y.min(b.y) - r, a.z.min(b.z) - r],
            hi: [a.x.max(b.x) + r, a.y.max(b.y) + r, a.z.max(b.z) + r],
            def,
        }
    }

    /// The capsules at `q` (zero-length segments dropped).
    pub fn capsules(&self, q: &[f64; 6]) -> Vec<Capsule> {
        let (segs, n) = self.hot_segments(q);
        segs[..n].iter().map(HotSegment::capsule).collect()
    }

    /// The envelope at `q` without allocation: the forward-kinematics half of a configuration check
    /// (see [`CollisionChecker::first_contact_in`]).
    pub fn envelope(&self, q: &[f64; 6]) -> Envelope {
        let (segments, len) = self.hot_segments(q);
        Envelope { segments, len }
    }

    /// Whether any capsule touches any obstacle (distance <= r_i + R_j), with early exit.
    #[inline]
    pub fn collides(&self, q: &[f64; 6]) -> bool {
        self.first_contact(q).is_some()
    }

    /// [`CollisionChecker::collides`] of many configurations: `out[i]` for `qs[i]` (the two slices
    /// of one length). With AVX2, four configurations share each register ([`Self::collides4_avx2`]).
    ///
    /// # Panics
    /// When `out` and `qs` differ in length.
    pub fn collides_many(&self, qs: &[[f64; 6]], out: &mut [bool]) {
        assert_eq!(qs.len(), out.len(), "one answer per configuration");
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let (four, rest) = qs.split_at(qs.len() / 4 * 4);
            let (out4, out_rest) = out.split_at_mut(four.len());
            for (q, o) in four.chunks_exact(4).zip(out4.chunks_exact_mut(4)) {
                let q: &[[f64; 6]; 4] = q.try_into().expect("chunks of four");
                // SAFETY: the CPU supports AVX2 (checked just above).
                o.copy_from_slice(&unsafe { self.collides4_avx2(q) });
            }
            for (q, o) in rest.iter().zip(out_rest) {
                *o = self.collides(q);
            }
            return;
        }
        for (q, o) in qs.iter().zip(out) {
            *o = self.collides(q);
        }
    }

    /// `collides` of four configurations, one per lane: their chains in one pass
    /// (`fk::simd::chain4`), then each arm capsule against the box around all obstacles as
    /// [`Self::first_contact_chain_avx2`] tests it, four lanes at once. A configuration whose every
    /// capsule lies finite and apart from that box touches nothing; any other (a capsule that
    /// reaches the box, a tool capsule, a non-finite value) takes the one-configuration path on its
    /// own lane's chain, which is bit for bit the chain that path would compute. So each answer is
    /// `collides`'s.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn collides4_avx2(&self, qs: &[[f64; 6]; 4]) -> [bool; 4] {
        use crate::robot::kinematics::fk::simd::chain4;
        use std::arch::x86_64::*;
        let chain = chain4(&self.robot, qs);
        let w = &self.world;
        // Per arm capsule, the lanes (bits 0..4) whose capsule the cull does not clear.
        let mut uncleared = [0u8; MAX_ARM_SEGMENTS];
        let k = _mm256_set1_pd(self.safety_factor);
        let wlo: [__m256d; 3] = std::array::from_fn(|c| _mm256_set1_pd(w.all_lo[c]));
        let whi: [__m256d; 3] = std::array::from_fn(|c| _mm256_set1_pd(w.all_hi[c]));
        for (i, out) in uncleared.iter_mut().enumerate().take(self.n_arm) {
            let def = self.segments[i];
            let r = _mm256_set1_pd(self.segment_radius[i]);
            let (pa, pe) = (&chain.pts[def.start as usize], &chain.pts[def.end as usize]);
            let mut apart = _mm256_setzero_pd();
            let mut finite = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
            for c in 0..3 {
                let (off, fin) = capsule_off_box(pa[c], pe[c], k, r, wlo[c], whi[c]);
                apart = _mm256_or_pd(apart, off);
                finite = _mm256_and_pd(finite, fin);
            }
            *out = (!_mm256_movemask_pd(_mm256_and_pd(apart, finite)) & 0b1111) as u8;
        }
        let uncleared = &uncleared[..self.n_arm];
        let tool = self.n_segments > self.n_arm;
        let open = uncleared.iter().fold(if tool { 0b1111 } else { 0 }, |a, &u| a | u);
        let mut hits = [false; 4];
        for (lane, hit) in hits.iter_mut().enumerate() {
            if open & (1 << lane) == 0 {
                continue;
            }
            // The capsules the cull left, in chain order, then the tool's: what
            // `first_contact_chain_avx2` tests on this lane's chain (the arm capsules built from
            // their two points as `hot_segment` builds them).
            for (i, &u) in uncleared.iter().enumerate() {
                if u & (1 << lane) == 0 {
                    continue;
                }
                let def = self.segments[i];
                let a = chain.point(def.start as usize, lane);
                let d = (chain.point(def.end as usize, lane) - a) * self.safety_factor;
                if self.segment_contact(&self.hot_from(i, a, d)).is_some() {
                    *hit = true;
                    break;
                }
            }
            if !*hit && tool {
                let chain = chain.lane(lane);
                *hit =
                    (self.n_arm..self.n_segments).any(|k| self.segment_contact(&self.hot_segment(&chain, k)).is_some());
            }
        }
        hits
    }

    /// The first touching (capsule, obstacle) pair in chain order, then obstacle order.
    ///
    /// A non-finite `q` never passes as free: its NaN distances count as touching.
    #[inline]
    pub fn first_contact(&self, q: &[f64; 6]) -> Option<Contact> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { self.first_contact_avx2(q) };
        }
        self.first_contact_chain_scalar(&self.robot.chain(q))
    }

    /// [`CollisionChecker::first_contact`] compiled for AVX2: the chain and the capsule culls in one
    /// function, so the chain stays in registers and the culls of the first capsules overlap the
    /// rest of the chain.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn first_contact_avx2(&self, q: &[f64; 6]) -> Option<Contact> {
        let chain = self.robot.chain_avx2(q);
        self.first_contact_chain_avx2(&chain)
    }

    /// [`CollisionChecker::first_contact`] on the chain of the configuration, already computed (for
    /// the singularity test): each capsule is built only when the ones before it are free.
    #[inline(always)]
    pub(crate) fn first_contact_chain(&self, chain: &Chain) -> Option<Contact> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { self.first_contact_chain_avx2(chain) };
        }
        self.first_contact_chain_scalar(chain)
    }

    /// The reference path, and the one without AVX2: every capsule built and tested in chain order.
    #[inline(always)]
    fn first_contact_chain_scalar(&self, chain: &Chain) -> Option<Contact> {
        (0..self.n_segments).find_map(|k| self.segment_contact(&self.hot_segment(chain, k)))
    }

    /// [`CollisionChecker::first_contact_chain`] with AVX2: an arm capsule is first tested, as
    /// `x, y, z` lanes of one register, against the box around every obstacle's culling box. A finite
    /// capsule apart from it touches nothing (each of its per-obstacle culls would reject it, with
    /// the same capsule box bit for bit), so only the capsules that pass (a few percent of random
    /// configurations on exp1) and the tool's go through the scalar path. The answer, the first
    /// contact in chain order then obstacle order, is the scalar path's.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn first_contact_chain_avx2(&self, chain: &Chain) -> Option<Contact> {
        use std::arch::x86_64::*;
        let load = |v: &Vector3<f64>| _mm256_set_pd(0.0, v.z, v.y, v.x);
        let w = &self.world;
        let wlo = _mm256_set_pd(0.0, w.all_lo[2], w.all_lo[1], w.all_lo[0]);
        let whi = _mm256_set_pd(0.0, w.all_hi[2], w.all_hi[1], w.all_hi[0]);
        let k = _mm256_set1_pd(self.safety_factor);
        for i in 0..self.n_arm {
            let def = self.segments[i];
            let r = _mm256_set1_pd(self.segment_radius[i]);
            let (a, e) = (load(&chain.pts[def.start as usize]), load(&chain.pts[def.end as usize]));
            let (apart, finite) = capsule_off_box(a, e, k, r, wlo, whi);
            let finite = _mm256_movemask_pd(finite) & 0b111 == 0b111;
            if finite && _mm256_movemask_pd(apart) & 0b111 != 0 {
                continue;
            }
            if let Some(c) = self.segment_contact_avx2(&self.hot_segment(chain, i)) {
                return Some(c);
            }
        }
        (self.n_arm..self.n_segments).find_map(|k| self.segment_contact_avx2(&self.hot_segment(chain, k)))
    }

    /// [`CollisionChecker::first_contact`] on an envelope already computed (the distance half of a
    /// configuration check).
    pub fn first_contact_in(&self, envelope: &Envelope) -> Option<Contact> {
        envelope.segments[..envelope.len].iter().find_map(|s| self.segment_contact(s))
    }

    /// The first obstacle (scene order) touching capsule `s`, as a contact.
    #[inline(always)]
    fn segment_contact(&self, s: &HotSegment) -> Option<Contact> {
        self.world.first_obstacle(s).map(|obstacle| self.contact(s, obstacle))
    }

    /// [`Self::segment_contact`] through [`CollisionWorld::first_obstacle_avx2`].
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn segment_contact_avx2(&self, s: &HotSegment) -> Option<Contact> {
        self.world.first_obstacle_avx2(s).map(|obstacle| self.contact(s, obstacle))
    }

    #[inline(always)]
    fn contact(&self, s: &HotSegment, obstacle: usize) -> Contact {
        Contact { label: s.def.label, link: s.def.link as usize, obstacle }
    }

    /// Clearance of every capsule, in chain order: for each, the least signed surface distance to any
    /// obstacle (module docs) and the obstacle attaining it (ties: the lower index).
    pub fn clearance(&self, q: &[f64; 6]) -> Vec<LinkClearance> {
        let (segs, n) = self.hot_segments(q);
        segs[..n]
            .iter()
            .map(|s| {
                let (clearance_m, obstacle) = self.world.segment_clearance(s);
                LinkClearance { label: s.def.label, link: s.def.link as usize, clearance_m, obstacle }
            })
            .collect()
    }

    /// The least clearance (signed surface distance, metres; module docs) of any capsule at `q` to any
    /// obstacle: `+inf` for an empty world, NaN for a non-finite `q`. Stops as soon as a value below
    /// `stop_below` is found and returns that value (pass `f64::NEG_INFINITY` for the exact minimum):
    /// the answer is exact when it is `>= stop_below`, and otherwise some clearance `< stop_below`.
    ///
    /// Spheres run lane-wise; a sphere block or another obstacle is skipped when a lower bound on its
    /// distance (bounding boxes, bounding ball) is not below the best so far. Does not allocate.
    pub fn clearance_min(&self, q: &[f64; 6], stop_below: f64) -> f64 {
        self.clearance_min_chain(&self.robot.chain(q), stop_below)
    }

    /// [`CollisionChecker::clearance_min`] on an envelope already computed.
    pub fn clearance_min_in(&self, envelope: &Envelope, stop_below: f64) -> f64 {
        let mut best = f64::INFINITY;
        for s in &envelope.segments[..envelope.len] {
            best = self.world.segment_clearance_min(s, best);
            if best.is_nan() || best < stop_below {
                break;
            }
        }
        best
    }

    #[inline]
    fn clearance_min_chain(&self, chain: &Chain, stop_below: f64) -> f64 {
        let mut best = f64::INFINITY;
        for k in 0..self.n_segments {
            best = self.world.segment_clearance_min(&self.hot_segment(chain, k), best);
            if best.is_nan() || best < stop_below {
                break;
            }
        }
        best
    }
}

/// Capsule pairs as indices into a checker's capsules, lower first.
type PairList = Vec<(u8, u8)>;

/// Seeded configurations over which self-collision pairs are classified (SPEC §8.5: 1,000).
pub const SELF_PAIR_SAMPLES: usize = 1000;

/// A pair whose distance varies by less than this (metres) over [`SELF_PAIR_SAMPLES`] configurations
/// is fixed by the arm's design and exempt from self-collision (SPEC §8.5).
pub const FIXED_DISTANCE_TOL_M: f64 = 1e-9;

/// A segment end this close (metres) to a joint's axis line lies on it (rounding of the chain).
const AXIS_TOL_M: f64 = 1e-9;

/// Per-capsule and per-pair caps of [`CollisionChecker::clearance_profile`].
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileCaps {
    /// One per capsule, chain order (unused entries ignored).
    pub capsules: [f64; MAX_SEGMENTS],
    /// One per tested self pair, in [`CollisionChecker::self_collision_pairs`] order.
    pub pairs: Vec<f64>,
}

/// Capped clearances at one configuration ([`CollisionChecker::clearance_profile`]), metres.
#[derive(Clone, Debug, PartialEq)]
pub struct ClearanceProfile {
    /// Capsule k's clearance to the obstacles (`+inf`-free: capped), chain order.
    pub capsules: [f64; MAX_SEGMENTS],
    /// Surface distance of each tested self pair (empty with self-collision off).
    pub pairs: Vec<f64>,
}

/// A small seeded generator (SplitMix64) for the fixed configurations of the pair classification:
/// a constant of the code, independent of any crate's stream.
struct SplitMix64(u64);

impl SplitMix64 {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Lower bound on the distance between two sets given their bounding boxes (0 when the boxes meet).
#[inline(always)]
fn aabb_gap(alo: &[f64; 3], ahi: &[f64; 3], blo: &[f64; 3], bhi: &[f64; 3]) -> f64 {
    let mut g2 = 0.0;
    for i in 0..3 {
        let g = (alo[i] - bhi[i]).max(blo[i] - ahi[i]).max(0.0);
        g2 += g * g;
    }
    g2.sqrt()
}

/// Whether capsule `s` touches solid `o`: bounding box and bounding ball culls, an inner-ball accept,
/// then parry's distance (GJK; its error is relative, so it is exact near contact) or the closed form
/// for capsules, against the solid's tolerance.
#[inline]
fn solid_touches(s: &HotSegment, o: &Solid) -> bool {
    // Parry's support-map queries misbehave on NaN; a NaN capsule is treated as touching.
    if !(s.a.iter().all(|v| v.is_finite()) && s.d.iter().all(|v| v.is_finite())) {
        return true;
    }
    let apart = (s.lo[0] > o.hi[0])
        | (s.hi[0] < o.lo[0])
        | (s.lo[1] > o.hi[1])
        | (s.hi[1] < o.lo[1])
        | (s.lo[2] > o.hi[2])
        | (s.hi[2] < o.lo[2]);
    if apart {
        return false;
    }
    let d2 = s.dist2(&o.bs_center);
    let reach = s.radius + o.bs_radius + CULL_MARGIN;
    if d2 > reach * reach {
        return false;
    }
    let inner = s.radius + o.in_radius;
    if o.in_radius > 0.0 && d2 <= inner * inner {
        return true;
    }
    match &o.shape {
        SolidShape::Capsule { a, d, radius } => {
            segment_segment_dist2(&s.a, &s.d, a, d).sqrt() <= s.radius + radius + o.tol
        }
        _ => match query::distance(&Isometry3::identity(), &s.parry(), &o.pose, o.parry_shape()) {
            Ok(d) => d <= o.tol,
            Err(_) => true,
        },
    }
}

/// Clearance of capsule `s` to solid `o` (module docs): `min over the axis of the signed distance - r`:
/// parry's segment–box distance for a box apart from the axis, else golden-section search (the signed
/// distance of a convex shape is convex along a segment) to float resolution; closed form for capsules. (Parry's GJK distance between a capsule and a shape is
/// only good to ~1e-5 relative: fine for a yes/no near contact, where its error shrinks with the
/// distance, not for a clearance.)
fn solid_clearance(s: &HotSegment, o: &Solid) -> f64 {
    if !(s.a.iter().all(|v| v.is_finite()) && s.d.iter().all(|v| v.is_finite())) {
        return f64::NAN;
    }
    if let SolidShape::Capsule { a, d, radius } = &o.shape {
        return segment_segment_dist2(&s.a, &s.d, a, d).sqrt() - s.radius - radius;
    }
    if let SolidShape::Cuboid(c) = &o.shape {
        // Segment against box: both polytopes, so GJK ends on the exact closest features (to its
        // relative tolerance, ~5e-8); only an axis that enters the box needs the search.
        let seg = parry3d_f64::shape::Segment::new(Point3::from(s.a), Point3::from(s.a + s.d));
        if let Ok(d) = query::distance(&Isometry3::identity(), &seg, &o.pose, c) {
            if d > 0.0 {
                return d - s.radius;
            }
        }
    }
    axis_min(|t| o.signed_distance(&(s.a + s.d * t))) - s.radius
}

/// Minimum over `t` in [0, 1] of a convex function: golden-section search (to 4e-14 in `t`), with
/// both ends.
fn axis_min(f: impl Fn(f64) -> f64) -> f64 {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let mut x1 = hi - INV_PHI * (hi - lo);
    let mut x2 = lo + INV_PHI * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    // 64 steps: the bracket shrinks to 0.618^64 ≈ 4e-14 of the segment.
    for _ in 0..64 {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - INV_PHI * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + INV_PHI * (hi - lo);
            f2 = f(x2);
        }
    }
    f1.min(f2).min(f(0.0)).min(f(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::presets::paper_6dof;

    #[test]
    fn hot_chain_matches_frames() {
        let robot = paper_6dof();
        let c = CollisionChecker::new(robot.clone(), CollisionWorld::default(), CollisionModel::Full, 1.0).unwrap();
        let q = [0.3, -1.1, 2.0, 0.7, -0.4, 1.9];
        let f = robot.frames(&q);
        let pts = c.robot.chain(&q).pts;
        for i in 0..6 {
            assert!((pts[i] - f[i + 1].translation.vector).norm() < 1e-12, "O{}", i + 1);
        }
        for (k, i) in [(M2, 2usize), (M3, 3)] {
            let m = f[i].translation.vector + f[i].rotation * Vector3::x() * robot.joints()[i].a;
            assert!((pts[k as usize] - m).norm() < 1e-12, "M{i}");
        }
    }
}

#[cfg(test)]
mod fast_path_tests {
    use super::*;
    use crate::robot::presets::paper_6dof;
    use crate::robot::ToolCapsule;
    use proptest::prelude::*;

    /// exp1's obstacle set 1: 14 spheres of radius 0.3 m.
    fn set_1() -> Vec<Obstacle> {
        let mut out: Vec<Obstacle> =
            (-5..=3).map(|z| Obstacle::sphere(Point3::new(0.0, 2.0, f64::from(z)), 0.3)).collect();
        out.extend((-5..=-1).map(|z| Obstacle::sphere(Point3::new(0.0, 3.0, f64::from(z)), 0.3)));
        out
    }

    /// Spheres, boxes (axis-aligned and oriented), cylinders and capsules, interleaved.
    fn mixed() -> Vec<Obstacle> {
        let r = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
        vec![
            Obstacle::sphere(Point3::new(2.0, 1.0, 0.5), 0.4),
            Obstacle::aabb(Point3::new(-2.0, 2.0, -1.0), Vector3::new(0.5, 0.3, 0.8)),
            Obstacle::oriented_box(Point3::new(1.0, -3.0, 1.0), Vector3::new(0.4, 0.6, 0.2), r),
            Obstacle::sphere(Point3::new(-1.0, -1.0, 3.0), 0.7),
            Obstacle::cylinder(Point3::new(3.0, 3.0, -2.0), 0.5, 1.5, r),
            Obstacle::capsule(Point3::new(-4.0, 0.0, 0.0), Point3::new(-3.0, 2.0, 1.0), 0.3),
            Obstacle::sphere(Point3::new(0.0, 4.0, -3.0), 0.5),
        ]
    }

    fn checkers() -> Vec<CollisionChecker> {
        let tool = paper_6dof()
            .with_tool(Isometry3::new(Vector3::new(0.0, 0.1, 0.8), Vector3::new(0.2, 0.0, 0.1)))
            .unwrap()
            .with_tool_geometry(0.2, vec![ToolCapsule { a: [0.0, 0.0, 0.0], b: [0.3, 0.0, 0.2], radius: 0.15 }])
            .unwrap();
        let mut out = Vec::new();
        for robot in [paper_6dof(), tool, Robot::preset("ur5").unwrap().with_link_radius(0.3).unwrap()] {
            for obstacles in [set_1(), mixed(), Vec::new()] {
                for (model, k) in [(CollisionModel::Full, 1.0), (CollisionModel::Paper, 1.2)] {
                    let world = CollisionWorld::new(obstacles.clone()).unwrap();
                    out.push(CollisionChecker::new(robot.clone(), world, model, k).unwrap());
                }
            }
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// The AVX2 cull, with the chain it computes, reports exactly the contact of the scalar path
        /// (every capsule built and tested in chain order) on the scalar chain.
        #[test]
        fn first_contact_is_the_scalar_paths(
            q in proptest::array::uniform6(-7.0f64..7.0),
            nan_at in proptest::option::weighted(0.05, 0usize..6),
        ) {
            let mut q = q;
            if let Some(j) = nan_at {
                q[j] = f64::NAN;
            }
            for c in checkers() {
                let want = c.first_contact_chain_scalar(&c.robot.chain_with(&q));
                prop_assert_eq!(c.first_contact(&q), want);
                prop_assert_eq!(c.first_contact_chain(&c.robot.chain(&q)), want);
            }
        }

        /// The four-lane batch gives each configuration `collides`'s answer, whatever the count
        /// (a remainder below four), the mix of free and touching ones, or a NaN in any lane.
        #[test]
        fn collides_many_is_collides_of_each(
            qs in proptest::collection::vec(proptest::array::uniform6(-7.0f64..7.0), 0..11),
            nan_at in proptest::option::weighted(0.1, (0usize..11, 0usize..6)),
        ) {
            let mut qs = qs;
            if let Some((i, j)) = nan_at {
                if let Some(q) = qs.get_mut(i) {
                    q[j] = f64::NAN;
                }
            }
            for c in checkers() {
                let want: Vec<bool> = qs.iter().map(|q| c.first_contact_chain_scalar(&c.robot.chain_with(q)).is_some()).collect();
                let mut got = vec![!want.first().copied().unwrap_or(false); qs.len()];
                c.collides_many(&qs, &mut got);
                prop_assert_eq!(got, want);
            }
        }
    }

    /// Random configurations of exp1's set 1 are mostly culled in all four lanes at once, but a
    /// quarter touch: both kinds occur in one batch, so the lane bookkeeping is exercised.
    #[test]
    fn collides_many_on_set_1_mixes_culled_and_touching_lanes() {
        let c = CollisionChecker::new(paper_6dof(), CollisionWorld::new(set_1()).unwrap(), CollisionModel::Full, 1.0)
            .unwrap();
        let mut rng = SplitMix64(7);
        let qs: Vec<[f64; 6]> = (0..4001).map(|_| std::array::from_fn(|_| (rng.unit() * 2.0 - 1.0) * PI)).collect();
        let want: Vec<bool> = qs.iter().map(|q| c.collides(q)).collect();
        let hits = want.iter().filter(|&&h| h).count();
        assert!(hits > 400 && hits < 3600, "{hits} of 4001 touch: not a mix");
        let mut got = vec![false; qs.len()];
        c.collides_many(&qs, &mut got);
        assert_eq!(got, want);
    }
}
