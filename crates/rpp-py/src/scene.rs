//! `rpp.Scene`: a loaded, validated core `Scene` (SPEC §6) and its collision checker.

use crate::convert::{map_configs_deg, ArrayIn};
use crate::errors::{guard, IntoPyResult};
use crate::robot::PyRobot;
use numpy::ndarray::Array1;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rpp_core::collision::CollisionChecker;
use rpp_core::scene::{Overrides as CoreOverrides, Scene};
use rpp_core::RppError as CoreError;
use std::path::PathBuf;

/// Below this many configurations a batch runs on the calling thread.
const PARALLEL_MIN: usize = 1024;

/// Configurations per Rayon task (~0.3 ms of collision checks).
const CHUNK: usize = 2048;

/// The keyword overrides, handed to the core as a JSON object of the scene file's names
/// (`rpp_core::scene::Overrides` parses and applies them).
#[derive(serde::Serialize)]
pub struct Overrides {
    #[serde(skip_serializing_if = "Option::is_none")]
    seed: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mode: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    search: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reward: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    episodes: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    planning_steps: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    early_stop: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_alternations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    selection: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    interpolation: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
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
        let overrides = serde_json::to_value(&o).map_err(|e| CoreError::InvalidInput(e.to_string())).py()?;
        guard(|| scene.apply(&CoreOverrides::from_json(overrides, &scene.source)?))?;
        let checker = guard(|| scene.collision_checker())?;
        Ok(PyScene { inner: scene, checker })
    }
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
