//! `rpp.Scene`: a loaded, validated core `Scene` (SPEC §6) and its collision checker.

use crate::convert::{map_configs_deg, ArrayIn};
use crate::errors::{guard, IntoPyResult};
use crate::robot::PyRobot;
use numpy::ndarray::Array1;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rpp_core::collision::CollisionChecker;
use rpp_core::scene::Scene;
use rpp_core::RppError as CoreError;
use serde::de::DeserializeOwned;
use std::path::PathBuf;

/// Below this many configurations a batch runs on the calling thread.
const PARALLEL_MIN: usize = 1024;

/// Configurations per Rayon task (~0.3 ms of collision checks).
const CHUNK: usize = 2048;

/// Planner settings a caller may override when loading a scene; each is copied into the core
/// `Scene` and checked by `Scene::validate`, exactly as if the file had said it.
pub struct Overrides {
    seed: Option<u64>,
    mode: Option<String>,
    search: Option<String>,
    reward: Option<String>,
    episodes: Option<usize>,
    planning_steps: Option<usize>,
    early_stop: Option<bool>,
    max_alternations: Option<usize>,
    selection: Option<String>,
    interpolation: Option<String>,
    prune_unreachable: Option<bool>,
}

/// A scene: robot, workspace box and lattice, start, target, obstacles and planner settings.
///
/// >>> scene = rpp.Scene.from_toml("scenes/exp3.toml", search="astar")
/// >>> scene.collides([0, 0, 0, 0, 0, 0])
/// False
#[pyclass(module = "rpp._rpp", name = "Scene", frozen)]
pub struct PyScene {
    pub(crate) inner: Scene,
    checker: CollisionChecker,
}

impl PyScene {
    fn build(mut scene: Scene, o: Overrides) -> PyResult<Self> {
        let src = scene.source.clone();
        if let Some(v) = o.seed {
            scene.seed = v;
        }
        if let Some(v) = o.mode {
            scene.mode = parse_choice(&src, "mode", v)?;
        }
        let p = &mut scene.planner;
        if let Some(v) = o.episodes {
            p.episodes = v;
        }
        if let Some(v) = o.planning_steps {
            p.planning_steps = v;
        }
        if let Some(v) = o.early_stop {
            p.early_stop = v;
        }
        if let Some(v) = o.max_alternations {
            p.max_alternations = v;
        }
        if let Some(v) = o.prune_unreachable {
            p.prune_unreachable = v;
        }
        if let Some(v) = o.search {
            p.search = parse_choice(&src, "planner.search", v)?;
        }
        if let Some(v) = o.reward {
            p.reward = parse_choice(&src, "planner.reward", v)?;
        }
        if let Some(v) = o.selection {
            p.selection = parse_choice(&src, "planner.selection", v)?;
        }
        if let Some(v) = o.interpolation {
            p.interpolation = parse_choice(&src, "planner.interpolation", v)?;
        }
        scene.validate().py()?;
        let checker = guard(|| {
            let world = scene.world()?;
            CollisionChecker::new(
                scene.robot.clone(),
                world,
                scene.planner.collision_model,
                scene.planner.safety_factor,
            )
        })?;
        Ok(PyScene { inner: scene, checker })
    }
}

/// A choice (`"astar"`, `"length"`...) parsed by the core's own serde names, so the spellings are
/// the scene file's.
fn parse_choice<T: DeserializeOwned>(src: &str, key: &str, v: String) -> PyResult<T> {
    serde_json::from_value(serde_json::Value::String(v)).map_err(|e| CoreError::scene(src, key, e.to_string())).py()
}

#[pymethods]
impl PyScene {
    /// Loads a TOML scene file; keyword arguments override planner settings (`seed`, `mode`,
    /// `search`, `reward`, `episodes`, `planning_steps`, `early_stop`, `max_alternations`,
    /// `selection`, `interpolation`, `prune_unreachable`).
    #[staticmethod]
    #[pyo3(signature = (path, *, seed = None, mode = None, search = None, reward = None, episodes = None, planning_steps = None, early_stop = None, max_alternations = None, selection = None, interpolation = None, prune_unreachable = None))]
    #[allow(clippy::too_many_arguments)]
    fn from_toml(
        path: PathBuf,
        seed: Option<u64>,
        mode: Option<String>,
        search: Option<String>,
        reward: Option<String>,
        episodes: Option<usize>,
        planning_steps: Option<usize>,
        early_stop: Option<bool>,
        max_alternations: Option<usize>,
        selection: Option<String>,
        interpolation: Option<String>,
        prune_unreachable: Option<bool>,
    ) -> PyResult<Self> {
        let scene = Scene::from_toml_file(&path).py()?;
        Self::build(
            scene,
            Overrides {
                seed,
                mode,
                search,
                reward,
                episodes,
                planning_steps,
                early_stop,
                max_alternations,
                selection,
                interpolation,
                prune_unreachable,
            },
        )
    }

    /// A scene from a dict of the TOML schema (as `tomllib.load` would give); keyword arguments
    /// as `from_toml`. The dict is serialised by Python's `json` module and parsed by the core.
    #[staticmethod]
    #[pyo3(signature = (d, *, seed = None, mode = None, search = None, reward = None, episodes = None, planning_steps = None, early_stop = None, max_alternations = None, selection = None, interpolation = None, prune_unreachable = None))]
    #[allow(clippy::too_many_arguments)]
    fn from_dict(
        py: Python<'_>,
        d: &Bound<'_, PyDict>,
        seed: Option<u64>,
        mode: Option<String>,
        search: Option<String>,
        reward: Option<String>,
        episodes: Option<usize>,
        planning_steps: Option<usize>,
        early_stop: Option<bool>,
        max_alternations: Option<usize>,
        selection: Option<String>,
        interpolation: Option<String>,
        prune_unreachable: Option<bool>,
    ) -> PyResult<Self> {
        let o = Overrides {
            seed,
            mode,
            search,
            reward,
            episodes,
            planning_steps,
            early_stop,
            max_alternations,
            selection,
            interpolation,
            prune_unreachable,
        };
        let text: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
        let scene = Scene::from_json_str(&text, "<dict>").py()?;
        Self::build(scene, o)
    }

    /// Scene name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Where the scene came from (file path or `<dict>`).
    #[getter]
    fn source(&self) -> &str {
        &self.inner.source
    }

    /// RNG seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// Phase-1 search (`"dyna-q"`, `"q-learning"`, `"astar"`).
    #[getter]
    fn search(&self) -> &'static str {
        self.inner.planner.search.as_str()
    }

    /// The arm, with the scene's radii and weights.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot { inner: self.inner.robot.clone() }
    }

    /// Start position, metres.
    #[getter]
    fn start(&self) -> [f64; 3] {
        self.inner.start
    }

    /// Target position, metres.
    #[getter]
    fn target(&self) -> [f64; 3] {
        self.inner.target
    }

    /// Target orientation `[rx, ry, rz]`, degrees.
    #[getter]
    fn target_rpy_deg(&self) -> [f64; 3] {
        self.inner.target_rpy_deg
    }

    /// Number of obstacles (a `spheres` entry counts one per centre).
    #[getter]
    fn n_obstacles(&self) -> usize {
        self.inner.obstacles.len()
    }

    /// Whether the arm touches an obstacle (SPEC §4): `(6,)` degrees → bool, `(N, 6)` → `(N,)` bool
    /// array (GIL released, spread over threads).
    fn collides<'py>(&self, py: Python<'py>, q_deg: ArrayIn<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = &self.checker;
        let fill = |q: &[f64; 6], out: &mut [bool]| out[0] = c.collides(q);
        let (out, _, batched) = map_configs_deg(py, &q_deg, "q_deg", 1, CHUNK, PARALLEL_MIN, false, fill)?;
        if batched {
            Ok(Array1::from_vec(out).into_pyarray(py).into_any())
        } else {
            Ok(out[0].into_pyobject(py)?.to_owned().into_any())
        }
    }

    /// Least surface distance between any link capsule and any obstacle, metres (negative when
    /// they overlap; inf with no obstacles): `(6,)` → float, `(N, 6)` → `(N,)` array.
    fn clearance<'py>(&self, py: Python<'py>, q_deg: ArrayIn<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = &self.checker;
        let fill = |q: &[f64; 6], out: &mut [f64]| {
            out[0] = c.clearance(q).iter().map(|l| l.clearance_m).fold(f64::INFINITY, f64::min);
        };
        let (out, _, batched) = map_configs_deg(py, &q_deg, "q_deg", 1, CHUNK, PARALLEL_MIN, f64::NAN, fill)?;
        if batched {
            Ok(Array1::from_vec(out).into_pyarray(py).into_any())
        } else {
            Ok(out[0].into_pyobject(py)?.into_any())
        }
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "Scene(name={:?}, mode={:?}, robot={:?}, search={:?}, start={:?}, target={:?}, obstacles={})",
            s.name,
            s.mode,
            s.robot.name(),
            s.planner.search.as_str(),
            s.start,
            s.target,
            s.obstacles.len()
        )
    }
}
