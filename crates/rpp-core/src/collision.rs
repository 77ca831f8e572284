//! Collision model of SPEC §4 (paper §3.3.1, eq. 9): links as capsules around segments of the DH
//! chain, obstacles as spheres (fast path) or boxes (through parry).
//! STUB: signatures are the contract; bodies are being written.

use crate::error::Result;
use crate::robot::Robot;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Which centre segments envelop the arm.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CollisionModel {
    /// Every offset of the chain: `O1→O2, O2→M2, M2→O3, O3→M3, M3→O4, O4→O5, O5→O6`.
    #[default]
    Full,
    /// The paper's five blocks: `O1→O2, O2→M2, O3→M3, O4→O5, O5→O6`.
    Paper,
}

/// An obstacle in world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub enum Obstacle {
    /// A ball.
    Sphere {
        /// Centre `P_j`.
        center: Point3<f64>,
        /// Radius `R_j`.
        radius: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Centre.
        center: Point3<f64>,
        /// Half the edge lengths along x, y, z.
        half_extents: Vector3<f64>,
    },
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
    /// Surface distance, metres.
    pub clearance_m: f64,
    /// Obstacle attaining it (`None` when the world is empty).
    pub obstacle: Option<usize>,
}

/// All obstacles of a scene.
#[derive(Clone, Debug, Default)]
pub struct CollisionWorld {
    obstacles: Vec<Obstacle>,
}

impl CollisionWorld {
    /// Validates (finite, radii and half extents > 0) and builds the world.
    pub fn new(obstacles: Vec<Obstacle>) -> Result<Self> {
        Ok(CollisionWorld { obstacles })
    }
    /// The obstacles, in scene order.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }
    /// The first obstacle containing point `p` (boundary included), if any.
    pub fn point_obstacle(&self, _p: &Point3<f64>) -> Option<usize> {
        todo!("point_obstacle")
    }
}

/// The arm's envelope against a world: thread-safe (`&self`), built once.
#[derive(Clone, Debug)]
pub struct CollisionChecker {
    robot: Robot,
    world: CollisionWorld,
    model: CollisionModel,
    safety_factor: f64,
}

impl CollisionChecker {
    /// `safety_factor` is the paper's k >= 1 (lengthens each centre segment about its start).
    pub fn new(robot: Robot, world: CollisionWorld, model: CollisionModel, safety_factor: f64) -> Result<Self> {
        Ok(CollisionChecker { robot, world, model, safety_factor })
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
    /// The capsules at `q` (zero-length segments dropped).
    pub fn capsules(&self, _q: &[f64; 6]) -> Vec<Capsule> {
        todo!("capsules")
    }
    /// Whether any capsule touches any obstacle (distance <= r_i + R_j), with early exit.
    pub fn collides(&self, q: &[f64; 6]) -> bool {
        self.first_contact(q).is_some()
    }
    /// The first touching (capsule, obstacle) pair in chain order, then obstacle order.
    pub fn first_contact(&self, _q: &[f64; 6]) -> Option<Contact> {
        todo!("first_contact")
    }
    /// Clearance of every capsule, in chain order.
    pub fn clearance(&self, _q: &[f64; 6]) -> Vec<LinkClearance> {
        todo!("clearance")
    }
}
