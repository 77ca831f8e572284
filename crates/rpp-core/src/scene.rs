//! Scenes (SPEC §6): the schema of a scene file and its strict parsing (TOML, or the same document
//! as JSON from a Python dict), with errors that name the key and the file.
//!
//! A [`Scene`] holds what the file says, each value checked on its own (type, finite). Relations
//! between values (start inside the box, on the lattice, outside every obstacle...) are checked once,
//! when a [`crate::problem::Problem`] is built from it; that is also where the lattice and the
//! collision world are built, once.

use crate::collision::Obstacle;
use crate::config::{
    CollisionModel, Interpolation, Mode, MotionCheck, Phase2Kind, PlannerConfig, Reward, SearchKind, Selection,
    Smoothing,
};
use crate::error::{Result, RppError};
use crate::robot::presets::{paper_6dof, PAPER_WEIGHTS};
use crate::robot::{DhJoint, DhRowDeg, Robot, ToolCapsule, UrdfSource};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use serde::Deserialize;
use std::path::Path;

/// The `[workspace]` box and lattice spacing.
#[derive(Clone, Debug, PartialEq)]
pub struct Workspace {
    /// Lower corner, metres.
    pub min: [f64; 3],
    /// Upper corner, metres.
    pub max: [f64; 3],
    /// Lattice spacing, metres.
    pub step: f64,
}

/// A parsed scene: what the file says, each value checked on its own. Build a
/// [`crate::problem::Problem`] from it to validate the whole and plan.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The document as given (TOML table), so overrides re-parse it exactly as if the file had said them.
    raw: toml::Table,
    /// The name a scene without `name` gets (the file stem, or `scene`).
    default_name: String,
    /// The scene's `name`, else the file stem (`scene` for a string or dict).
    pub name: String,
    /// Where it came from (file path, `<dict>`, `<string>`), for error messages.
    pub source: String,
    /// RPP or FP.
    pub mode: Mode,
    /// RNG seed.
    pub seed: u64,
    /// The arm (with the scene's radii and weights).
    pub robot: Robot,
    /// Box and lattice.
    pub workspace: Workspace,
    /// Start position, metres.
    pub start: [f64; 3],
    /// Start orientation, degrees (FP mode only; default [0, 0, 0]).
    pub start_rpy_deg: [f64; 3],
    /// Target position, metres.
    pub target: [f64; 3],
    /// Target orientation, degrees.
    pub target_rpy_deg: [f64; 3],
    /// Obstacles, in file order (a `spheres` entry expands to one sphere per centre).
    pub obstacles: Vec<Obstacle>,
    /// The `[planner]` table.
    pub planner: PlannerConfig,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    name: Option<String>,
    mode: Option<Mode>,
    seed: Option<u64>,
    robot: Option<RawRobot>,
    workspace: Option<RawWorkspace>,
    start: RawStart,
    target: RawTarget,
    #[serde(default)]
    obstacles: Vec<RawObstacle>,
    planner: Option<RawPlanner>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    preset: Option<String>,
    name: Option<String>,
    joints: Option<Vec<DhRowDeg>>,
    link_radius: Option<f64>,
    link_radii: Option<[f64; 6]>,
    weights: Option<[f64; 6]>,
    base: Option<RawFrame>,
    tool: Option<RawFrame>,
    tool_radius: Option<f64>,
    tool_capsules: Option<Vec<ToolCapsule>>,
    min_deg: Option<[f64; 6]>,
    max_deg: Option<[f64; 6]>,
    offset_deg: Option<[f64; 6]>,
    urdf: Option<String>,
    base_link: Option<String>,
    tip_link: Option<String>,
    max_velocity_deg_s: Option<[f64; 6]>,
    max_acceleration_deg_s2: Option<[f64; 6]>,
}

/// `[robot] base` / `tool` (SPEC §8.4): a position (m) and an orientation (SPEC §2 RPY, degrees),
/// each zero when left out.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFrame {
    position: Option<[f64; 3]>,
    rpy_deg: Option<[f64; 3]>,
}

impl RawFrame {
    fn pose(&self, src: &str, key: &str) -> Result<Isometry3<f64>> {
        let p = self.position.unwrap_or([0.0; 3]);
        let r = self.rpy_deg.unwrap_or([0.0; 3]);
        finite_all(src, &format!("{key}.position"), &p)?;
        finite_all(src, &format!("{key}.rpy_deg"), &r)?;
        Ok(crate::pose::pose_from_xyz_rpy(p, r.map(f64::to_radians)))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorkspace {
    step: Option<f64>,
    min: Option<[f64; 3]>,
    max: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStart {
    position: [f64; 3],
    rpy_deg: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    position: [f64; 3],
    rpy_deg: [f64; 3],
}

/// One `[[obstacles]]` entry (SPEC §6, §8.3). Orientations: `rpy_deg` (SPEC §2) or `quat_xyzw`.
#[derive(Deserialize)]
#[serde(tag = "kind", deny_unknown_fields)]
enum RawObstacle {
    #[serde(rename = "spheres")]
    Spheres { radius: f64, centers: Vec<[f64; 3]>, name: Option<String> },
    #[serde(rename = "sphere")]
    Sphere { center: [f64; 3], radius: f64, name: Option<String> },
    #[serde(rename = "box")]
    Box {
        center: [f64; 3],
        half_extents: [f64; 3],
        rpy_deg: Option<[f64; 3]>,
        quat_xyzw: Option<[f64; 4]>,
        name: Option<String>,
    },
    #[serde(rename = "cylinder")]
    Cylinder {
        center: [f64; 3],
        radius: f64,
        length: f64,
        rpy_deg: Option<[f64; 3]>,
        quat_xyzw: Option<[f64; 4]>,
        name: Option<String>,
    },
    #[serde(rename = "capsule")]
    Capsule { a: [f64; 3], b: [f64; 3], radius: f64, name: Option<String> },
    /// `world.collision_objects` of a MoveIt planning-scene YAML; each primitive is named by its
    /// object's `id`, so the entry itself takes no `name`.
    #[serde(rename = "moveit-scene")]
    MoveitScene { file: String },
}

/// The orientation of obstacle entry `i` from `rpy_deg` or `quat_xyzw` (identity when neither is
/// given). A quaternion is normalised when its norm is within 1e-6 of 1, else refused.
fn raw_orientation(
    src: &str,
    i: usize,
    rpy_deg: Option<[f64; 3]>,
    quat_xyzw: Option<[f64; 4]>,
) -> Result<UnitQuaternion<f64>> {
    match (rpy_deg, quat_xyzw) {
        (Some(_), Some(_)) => Err(RppError::scene(
            src,
            format!("obstacles[{i}].quat_xyzw"),
            "give either `rpy_deg` or `quat_xyzw`, not both",
        )),
        (Some(r), None) => {
            finite_all(src, &format!("obstacles[{i}].rpy_deg"), &r)?;
            let rad = r.map(f64::to_radians);
            Ok(UnitQuaternion::from_rotation_matrix(&crate::pose::rpy_to_rotation(rad)))
        }
        (None, Some(q)) => {
            let key = format!("obstacles[{i}].quat_xyzw");
            finite_all(src, &key, &q)?;
            crate::moveit::unit_quaternion_xyzw(q).map_err(|m| RppError::scene(src, key, m))
        }
        (None, None) => Ok(UnitQuaternion::identity()),
    }
}

/// Folder that a `moveit-scene` entry's `file` is relative to: the scene file's folder when `src`
/// names an existing file (scenes loaded with [`Scene::from_toml_file`]; a string or dict whose
/// source name is a file path too), else the current directory.
fn obstacle_base_dir(src: &str) -> std::path::PathBuf {
    let p = Path::new(src);
    match p.parent() {
        Some(dir) if p.is_file() => dir.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    }
}

/// The obstacles of the `[[obstacles]]` entries, in file order (a `spheres` entry expands to one
/// sphere per centre, a `moveit-scene` to its primitives). Errors name the key with the entry's
/// index as the file has it (`obstacles[3].radius`).
fn raw_obstacles(src: &str, raw: &[RawObstacle]) -> Result<Vec<Obstacle>> {
    let mut obstacles = Vec::new();
    for (i, o) in raw.iter().enumerate() {
        let check = |o: Obstacle| -> Result<Obstacle> {
            match o.shape.check() {
                Ok(()) => Ok(o),
                Err((field, msg)) => Err(RppError::scene(src, format!("obstacles[{i}].{field}"), msg)),
            }
        };
        let named = |o: Obstacle, name: &Option<String>| match name {
            Some(n) => o.named(n.clone()),
            None => o,
        };
        match o {
            RawObstacle::Spheres { radius, centers, name } => {
                finite(src, &format!("obstacles[{i}].radius"), *radius)?;
                for (k, c) in centers.iter().enumerate() {
                    finite_all(src, &format!("obstacles[{i}].centers[{k}]"), c)?;
                    obstacles.push(check(named(Obstacle::sphere(Point3::from(*c), *radius), name))?);
                }
            }
            RawObstacle::Sphere { center, radius, name } => {
                finite_all(src, &format!("obstacles[{i}].center"), center)?;
                finite(src, &format!("obstacles[{i}].radius"), *radius)?;
                obstacles.push(check(named(Obstacle::sphere(Point3::from(*center), *radius), name))?);
            }
            RawObstacle::Box { center, half_extents, rpy_deg, quat_xyzw, name } => {
                finite_all(src, &format!("obstacles[{i}].center"), center)?;
                finite_all(src, &format!("obstacles[{i}].half_extents"), half_extents)?;
                let rotation = raw_orientation(src, i, *rpy_deg, *quat_xyzw)?;
                let o = Obstacle::oriented_box(Point3::from(*center), Vector3::from(*half_extents), rotation);
                obstacles.push(check(named(o, name))?);
            }
            RawObstacle::Cylinder { center, radius, length, rpy_deg, quat_xyzw, name } => {
                finite_all(src, &format!("obstacles[{i}].center"), center)?;
                finite(src, &format!("obstacles[{i}].radius"), *radius)?;
                finite(src, &format!("obstacles[{i}].length"), *length)?;
                let rotation = raw_orientation(src, i, *rpy_deg, *quat_xyzw)?;
                let o = Obstacle::cylinder(Point3::from(*center), *radius, *length, rotation);
                obstacles.push(check(named(o, name))?);
            }
            RawObstacle::Capsule { a, b, radius, name } => {
                finite_all(src, &format!("obstacles[{i}].a"), a)?;
                finite_all(src, &format!("obstacles[{i}].b"), b)?;
                finite(src, &format!("obstacles[{i}].radius"), *radius)?;
                let o = Obstacle::capsule(Point3::from(*a), Point3::from(*b), *radius);
                obstacles.push(check(named(o, name))?);
            }
            RawObstacle::MoveitScene { file } => {
                let path = obstacle_base_dir(src).join(file);
                let loaded = crate::moveit::load_moveit_scene(&path)
                    .map_err(|e| RppError::scene(src, format!("obstacles[{i}].file"), e.to_string()))?;
                obstacles.extend(loaded);
            }
        }
    }
    Ok(obstacles)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlanner {
    search: Option<SearchKind>,
    reward: Option<Reward>,
    episodes: Option<usize>,
    planning_steps: Option<usize>,
    alpha: Option<f64>,
    gamma: Option<f64>,
    posture_step_deg: Option<f64>,
    singularity_eps: Option<f64>,
    collision_model: Option<CollisionModel>,
    safety_factor: Option<f64>,
    interpolation: Option<Interpolation>,
    selection: Option<Selection>,
    motion_step_m: Option<f64>,
    max_joint_step_deg: Option<f64>,
    prune_unreachable: Option<bool>,
    episode_step_limit: Option<usize>,
    early_stop: Option<bool>,
    max_alternations: Option<usize>,
    smoothing: Option<Smoothing>,
    blend_radius_m: Option<f64>,

    motion_check: Option<MotionCheck>,
    certify_depth: Option<u32>,
    self_collision: Option<bool>,

    phase2: Option<Phase2Kind>,
    posture_weight_deg: Option<f64>,
}

/// Values that override a loaded scene, as a caller gives them (`--set planner.episodes=100` on the
/// command line, `episodes=100` from Python): dotted keys of the scene file with TOML values.
/// [`Scene::with_overrides`] sets them in the document and parses it again, so every key of the
/// schema can be overridden, spelled and checked exactly as in the file, and the list of keys is
/// declared once (the schema).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    entries: Vec<(String, toml::Value)>,
}

/// Range of every `robot.max_velocity_deg_s` (deg/s) and `robot.max_acceleration_deg_s2` (deg/s²)
/// value: wider than any arm's, narrow enough that the timing stays finite (1e-300 gave infinite
/// times, 1e300 limits the JSON could not write: `null`).
pub const SPEED_LIMIT_RANGE: (f64, f64) = (1e-3, 1e9);

/// Top-level keys a bare override name refers to; every other bare name is a `[planner]` key.
const TOP_LEVEL_KEYS: &[&str] = &["name", "mode", "seed"];

impl Overrides {
    /// An empty set: the scene as loaded.
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether there is nothing to override.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Adds `key = value`. `key` is a dotted path of the scene file (`planner.episodes`,
    /// `workspace.step`); a bare name is `seed`, `mode` or `name` at the top level, else a `[planner]`
    /// key (`episodes` means `planner.episodes`).
    pub fn set(&mut self, key: &str, value: toml::Value) -> &mut Self {
        let key =
            if key.contains('.') || TOP_LEVEL_KEYS.contains(&key) { key.to_string() } else { format!("planner.{key}") };
        self.entries.push((key, value));
        self
    }

    /// Parses `KEY=VALUE` (the CLI's `--set`). VALUE is a TOML value (`100`, `true`, `[1, 2, 3]`,
    /// `"astar"`); a bare word that is not one (`astar`) is taken as a string.
    pub fn parse_assignment(text: &str) -> Result<Overrides> {
        let mut o = Overrides::new();
        o.add_assignment(text)?;
        Ok(o)
    }

    /// Adds one `KEY=VALUE` assignment (see [`Overrides::parse_assignment`]).
    pub fn add_assignment(&mut self, text: &str) -> Result<&mut Self> {
        let Some((key, value)) = text.split_once('=') else {
            return Err(RppError::InvalidInput(format!("`{text}`: expected KEY=VALUE, such as planner.episodes=100")));
        };
        let (key, value) = (key.trim(), value.trim());
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(RppError::InvalidInput(format!("`{text}`: the key is empty")));
        }
        let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        Ok(self.set(key, parsed))
    }

    /// Overrides from a JSON object of names to values (Python's `**overrides`); names follow
    /// [`Overrides::set`].
    pub fn from_json(value: serde_json::Value, source_name: &str) -> Result<Overrides> {
        let serde_json::Value::Object(map) = value else {
            return Err(RppError::Scene {
                source_name: source_name.into(),
                key: None,
                message: "overrides must be a mapping of names to values".into(),
            });
        };
        let mut o = Overrides::new();
        for (k, v) in map {
            let v = toml::Value::try_from(&v).map_err(|e| RppError::scene(source_name, k.clone(), e.to_string()))?;
            o.set(&k, v);
        }
        Ok(o)
    }
}

impl Scene {
    /// The scene with `overrides` set, parsed again from the document: errors name the key as the
    /// scene file would.
    pub fn with_overrides(&self, overrides: &Overrides) -> Result<Scene> {
        if overrides.is_empty() {
            return Ok(self.clone());
        }
        let mut raw = self.raw.clone();
        for (key, value) in &overrides.entries {
            let parts: Vec<&str> = key.split('.').collect();
            let mut table = &mut raw;
            for (depth, part) in parts[..parts.len() - 1].iter().enumerate() {
                let entry = table.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
                table = match entry {
                    toml::Value::Table(t) => t,
                    _ => {
                        return Err(RppError::scene(
                            &self.source,
                            parts[..=depth].join("."),
                            "is not a table, so it has no keys to override",
                        ))
                    }
                };
            }
            table.insert(parts[parts.len() - 1].to_string(), value.clone());
        }
        Self::from_table(raw, &self.source, &self.default_name)
    }

    /// Loads a scene file. A missing file is `RppError::Io`; anything malformed is `RppError::Scene`
    /// naming the file and the key.
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Scene> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| RppError::Io { path: path.display().to_string(), source })?;
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
        Self::parse_toml(&text, &path.display().to_string(), &stem)
    }

    /// Parses TOML text; `source_name` names it in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Scene> {
        Self::parse_toml(text, source_name, "scene")
    }

    /// Parses a JSON document of the same schema (how Python's `Scene.from_dict` arrives).
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Scene> {
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| RppError::Scene {
            source_name: source_name.into(),
            key: None,
            message: e.to_string(),
        })?;
        let table = match toml::Value::try_from(&value) {
            Ok(toml::Value::Table(t)) => t,
            Ok(_) => {
                return Err(RppError::Scene {
                    source_name: source_name.into(),
                    key: None,
                    message: "a scene must be a mapping of keys to values".into(),
                })
            }
            Err(e) => {
                return Err(RppError::Scene { source_name: source_name.into(), key: None, message: e.to_string() })
            }
        };
        Self::from_table(table, source_name, "scene")
    }

    /// The scene document as TOML text (what was loaded, with any overrides set).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.raw).unwrap_or_default()
    }

    fn parse_toml(text: &str, source_name: &str, default_name: &str) -> Result<Scene> {
        let table: toml::Table = toml::from_str(text).map_err(|e| RppError::Scene {
            source_name: source_name.into(),
            key: None,
            message: format!("not valid TOML: {}", e.to_string().trim_end()),
        })?;
        Self::from_table(table, source_name, default_name)
    }

    fn from_table(table: toml::Table, source_name: &str, default_name: &str) -> Result<Scene> {
        let raw: RawScene = serde_path_to_error::deserialize(toml::Value::Table(table.clone()))
            .map_err(|e| path_error(source_name, e))?;
        let mut scene = Self::from_raw(raw, source_name, default_name)?;
        // The default Phase 2 is global (SPEC §8.1), which tabulates the posture grid's M and so
        // needs posture_step_deg >= 30; an unset phase2 with a finer step is greedy instead of an
        // error (a step given explicitly with phase2 = "global" is still refused).
        let phase2_given = table.get("planner").and_then(|p| p.get("phase2")).is_some();
        if !phase2_given && scene.planner.posture_step_deg < crate::config::GLOBAL_MIN_POSTURE_STEP_DEG {
            scene.planner.phase2 = crate::config::Phase2Kind::Greedy;
        }
        scene.raw = table;
        Ok(scene)
    }

    fn from_raw(raw: RawScene, src: &str, default_name: &str) -> Result<Scene> {
        // SPEC §8.5: self-collision's default depends on the preset (no robot table: the paper's arm).
        let preset: Option<String> = match &raw.robot {
            Some(rr) if rr.preset.is_some() => rr.preset.clone(),
            Some(rr) if rr.joints.is_some() || rr.urdf.is_some() => None,
            _ => Some("paper-6dof".into()),
        };
        let robot = match raw.robot {
            Some(rr) => raw_robot(src, rr)?,
            None => paper_6dof(),
        };

        let ws = raw.workspace.unwrap_or(RawWorkspace { step: None, min: None, max: None });
        let workspace = Workspace {
            min: ws.min.unwrap_or([-5.0; 3]),
            max: ws.max.unwrap_or([5.0; 3]),
            step: ws.step.unwrap_or(1.0),
        };
        finite_all(src, "workspace.min", &workspace.min)?;
        finite_all(src, "workspace.max", &workspace.max)?;
        finite(src, "workspace.step", workspace.step)?;

        finite_all(src, "start.position", &raw.start.position)?;
        if let Some(r) = raw.start.rpy_deg {
            finite_all(src, "start.rpy_deg", &r)?;
        }
        finite_all(src, "target.position", &raw.target.position)?;
        finite_all(src, "target.rpy_deg", &raw.target.rpy_deg)?;

        let obstacles = raw_obstacles(src, &raw.obstacles)?;

        let mut planner = PlannerConfig::default();
        let raw_singularity_eps = raw.planner.as_ref().and_then(|p| p.singularity_eps);
        if let Some(p) = raw.planner {
            macro_rules! set {
                ($f:ident) => {
                    if let Some(v) = p.$f {
                        planner.$f = v;
                    }
                };
            }
            set!(search);
            set!(reward);
            set!(episodes);
            set!(planning_steps);
            set!(alpha);
            set!(posture_step_deg);
            set!(collision_model);
            set!(safety_factor);
            set!(interpolation);
            set!(selection);
            set!(motion_step_m);
            set!(max_joint_step_deg);
            set!(prune_unreachable);
            set!(episode_step_limit);
            set!(early_stop);
            set!(max_alternations);
            set!(smoothing);
            set!(blend_radius_m);

            set!(motion_check);
            set!(certify_depth);

            set!(phase2);
            set!(posture_weight_deg);
            planner.gamma = p.gamma;
            planner.self_collision = p.self_collision;
        }
        // SPEC §8.4: the default scales with the arm (1e-3 exactly for the paper arm).
        planner.singularity_eps = raw_singularity_eps.unwrap_or_else(|| robot.default_singularity_eps());
        planner.self_collision = Some(planner.self_collision_for(preset.as_deref()));

        check_obstacles(src, &obstacles)?;
        Ok(Scene {
            raw: toml::Table::new(),
            default_name: default_name.to_string(),
            name: raw.name.unwrap_or_else(|| default_name.to_string()),
            source: src.to_string(),
            mode: raw.mode.unwrap_or_default(),
            seed: raw.seed.unwrap_or(1),
            robot,
            workspace,
            start: raw.start.position,
            start_rpy_deg: raw.start.rpy_deg.unwrap_or([0.0; 3]),
            target: raw.target.position,
            target_rpy_deg: raw.target.rpy_deg,
            obstacles,
            planner,
        })
    }
}

/// The `[robot]` table (SPEC §6, §8.4): a preset, an inline DH table or a URDF chain (else the paper
/// arm), then the overrides in this order: limits and offsets, radii, weights, base, tool and tool
/// geometry, velocity and acceleration limits. Errors name the key (a URDF's own errors name its
/// link or joint too).
fn raw_robot(src: &str, rr: RawRobot) -> Result<Robot> {
    let err = |key: &str, msg: String| RppError::scene(src, key, msg);
    let sources = [rr.preset.is_some(), rr.joints.is_some(), rr.urdf.is_some()];
    if sources.iter().filter(|s| **s).count() > 1 {
        return Err(err("robot", "give one of `preset`, `joints` or `urdf`, not several".into()));
    }
    if rr.urdf.is_none() {
        for (k, v) in [("robot.base_link", &rr.base_link), ("robot.tip_link", &rr.tip_link)] {
            if v.is_some() {
                return Err(err(k, "only goes with `urdf`".into()));
            }
        }
    }
    // For a URDF: the conversion's frame 0 in `base_link` and `tip_link` in frame 6 (SPEC §8.4: the
    // scene's base places `base_link`, the scene's tool follows `tip_link`).
    let mut dh_base = Isometry3::identity();
    let mut dh_flange = Isometry3::identity();
    let mut urdf_velocity = [None; 6];
    let mut urdf_source = None;
    let mut robot = match (&rr.preset, &rr.joints, &rr.urdf) {
        (Some(p), _, _) => Robot::preset(p).map_err(|e| err("robot.preset", e.to_string()))?,
        (_, Some(rows), _) => {
            if rows.len() != 6 {
                return Err(err("robot.joints", format!("needs exactly 6 rows, got {}", rows.len())));
            }
            let mut j = [DhJoint::from_deg(0.0, 0.0, 0.0, 0.0, 0.0, 0.0); 6];
            for (i, r) in rows.iter().enumerate() {
                j[i] = r.to_joint().map_err(|(k, m)| err(&format!("robot.joints[{i}].{k}"), m))?;
            }
            let name = rr.name.clone().unwrap_or_else(|| "custom".into());
            Robot::new(name, j, 0.5, PAPER_WEIGHTS).map_err(|e| err("robot.joints", e.to_string()))?
        }
        (_, _, Some(file)) => {
            let (Some(base_link), Some(tip_link)) = (&rr.base_link, &rr.tip_link) else {
                let missing = if rr.base_link.is_none() { "robot.base_link" } else { "robot.tip_link" };
                return Err(err(missing, "`urdf` needs both `base_link` and `tip_link`".into()));
            };
            let path = obstacle_base_dir(src).join(file);
            let chain = crate::robot::urdf::load_chain(&path, base_link, tip_link)
                .map_err(|e| err("robot.urdf", e.to_string()))?;
            let (robot, dh) = crate::robot::urdf::robot_from_urdf(&chain, URDF_LINK_RADIUS, PAPER_WEIGHTS)
                .map_err(|e| err("robot.urdf", e.to_string()))?;
            dh_base = dh.base;
            dh_flange = dh.flange;
            urdf_velocity = chain.max_velocities();
            urdf_source = Some(UrdfSource {
                file: file.clone(),
                base_link: base_link.clone(),
                tip_link: tip_link.clone(),
                chain,
                dh_base,
                dh_flange,
            });
            robot
        }
        (None, None, None) => paper_6dof(),
    };
    // (A preset keeps its own name, as before §8.4; a URDF arm takes the scene's.)
    if let Some(n) = &rr.name {
        if rr.urdf.is_some() {
            robot = robot.with_name(n.clone());
        }
    }
    if rr.min_deg.is_some() || rr.max_deg.is_some() || rr.offset_deg.is_some() {
        let mut j = *robot.joints();
        for (key, vals) in
            [("robot.min_deg", rr.min_deg), ("robot.max_deg", rr.max_deg), ("robot.offset_deg", rr.offset_deg)]
        {
            let Some(v) = vals else { continue };
            finite_all(src, key, &v)?;
            for i in 0..6 {
                let r = v[i].to_radians();
                match key {
                    "robot.min_deg" => j[i].min = r,
                    "robot.max_deg" => j[i].max = r,
                    _ => j[i].offset = r,
                }
            }
        }
        let key = if rr.min_deg.is_some() {
            "robot.min_deg"
        } else if rr.max_deg.is_some() {
            "robot.max_deg"
        } else {
            "robot.offset_deg"
        };
        robot = robot.with_joints(j).map_err(|e| err(key, e.to_string()))?;
    }
    if let Some(r) = rr.link_radius {
        finite(src, "robot.link_radius", r)?;
        robot = robot.with_link_radius(r).map_err(|e| err("robot.link_radius", e.to_string()))?;
    }
    if let Some(r) = rr.link_radii {
        finite_all(src, "robot.link_radii", &r)?;
        robot = robot.with_link_radii(r).map_err(|e| err("robot.link_radii", e.to_string()))?;
    }
    if let Some(w) = rr.weights {
        finite_all(src, "robot.weights", &w)?;
        robot = robot.with_weights(w).map_err(|e| err("robot.weights", e.to_string()))?;
    }
    let base = match &rr.base {
        Some(b) => b.pose(src, "robot.base")?,
        None => Isometry3::identity(),
    };
    let tool = match &rr.tool {
        Some(t) => t.pose(src, "robot.tool")?,
        None => Isometry3::identity(),
    };
    let world_base = if dh_base == Isometry3::identity() { base } else { base * dh_base };
    if world_base != Isometry3::identity() {
        robot = robot.with_base(world_base).map_err(|e| err("robot.base", e.to_string()))?;
    }
    // A preset's own tool (none of the bundled ones has one) comes before the flange conversion.
    let full_tool = robot.tool() * dh_flange * tool;
    if full_tool != *robot.tool() {
        robot = robot.with_tool(full_tool).map_err(|e| err("robot.tool", e.to_string()))?;
    }
    if let Some(r) = rr.tool_radius {
        finite(src, "robot.tool_radius", r)?;
    }
    let caps = rr.tool_capsules.clone().unwrap_or_default();
    for (i, c) in caps.iter().enumerate() {
        finite_all(src, &format!("robot.tool_capsules[{i}].a"), &c.a)?;
        finite_all(src, &format!("robot.tool_capsules[{i}].b"), &c.b)?;
        finite(src, &format!("robot.tool_capsules[{i}].radius"), c.radius)?;
    }
    if rr.tool_radius.is_some() || !caps.is_empty() {
        let key = if caps.is_empty() { "robot.tool_radius" } else { "robot.tool_capsules" };
        robot = robot.with_tool_geometry(rr.tool_radius.unwrap_or(0.0), caps).map_err(|e| err(key, e.to_string()))?;
    }
    for (key, given) in [
        ("robot.max_velocity_deg_s", &rr.max_velocity_deg_s),
        ("robot.max_acceleration_deg_s2", &rr.max_acceleration_deg_s2),
    ] {
        if let Some(v) = given {
            finite_all(src, key, v)?;
            if let Some(j) = v.iter().position(|x| *x <= 0.0) {
                return Err(err(key, format!("joint {} must be > 0, got {}", j + 1, v[j])));
            }
            // Beyond these the plan's times (t_s, duration_s) and the limits it writes overflow.
            if let Some(j) = v.iter().position(|x| !(SPEED_LIMIT_RANGE.0..=SPEED_LIMIT_RANGE.1).contains(x)) {
                return Err(err(
                    key,
                    format!(
                        "joint {} must lie in [{:e}, {:e}], got {:e}",
                        j + 1,
                        SPEED_LIMIT_RANGE.0,
                        SPEED_LIMIT_RANGE.1,
                        v[j]
                    ),
                ));
            }
        }
    }
    let mut velocity = urdf_velocity;
    // Both checked (finite, positive, in range) by the loop above.
    if let Some(v) = rr.max_velocity_deg_s {
        velocity = v.map(|x| Some(x.to_radians()));
    }
    let mut acceleration = [None; 6];
    if let Some(a) = rr.max_acceleration_deg_s2 {
        acceleration = a.map(|x| Some(x.to_radians()));
    }
    if velocity.iter().chain(&acceleration).any(Option::is_some) {
        let key = if rr.max_acceleration_deg_s2.is_some() {
            "robot.max_acceleration_deg_s2"
        } else {
            "robot.max_velocity_deg_s"
        };
        robot = robot.with_dynamic_limits(velocity, acceleration).map_err(|e| err(key, e.to_string()))?;
    }
    if let Some(s) = urdf_source {
        robot = robot.with_urdf_source(s);
    }
    Ok(robot)
}

/// Capsule radius of a URDF-loaded arm unless the scene gives `link_radius`/`link_radii`, metres (the
/// bundled industrial presets' value).
pub const URDF_LINK_RADIUS: f64 = 0.06;

/// Each obstacle's values ([`crate::collision::Shape::check`]). Obstacles loaded from a file were
/// checked entry by entry, with the file's index; this catches ones set in code (expanded-list index).
fn check_obstacles(src: &str, obstacles: &[Obstacle]) -> Result<()> {
    for (i, o) in obstacles.iter().enumerate() {
        if let Err((field, msg)) = o.shape.check() {
            return Err(RppError::scene(src, format!("obstacles[{i}].{field}"), msg));
        }
    }
    Ok(())
}

/// One line naming an obstacle, for error messages.
pub(crate) fn describe(o: &Obstacle) -> String {
    match &o.name {
        Some(n) => format!("`{n}`: {}", o.shape.describe()),
        None => o.shape.describe(),
    }
}

pub(crate) fn finite(src: &str, key: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(RppError::scene(src, key, format!("must be a finite number, got {v}")))
    }
}

fn finite_all(src: &str, key: &str, v: &[f64]) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        finite(src, &format!("{key}[{i}]"), *x)?;
    }
    Ok(())
}

fn path_error<E: std::fmt::Display>(src: &str, e: serde_path_to_error::Error<E>) -> RppError {
    let path = e.path().to_string();
    let key = if path == "." || path.is_empty() { None } else { Some(path) };
    RppError::Scene { source_name: src.into(), key, message: e.inner().to_string() }
}
