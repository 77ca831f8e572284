//! `rpp.Scene`: a loaded, validated core `Scene` (SPEC §6) and its collision checker.

use crate::convert::{each, map_configs_deg, py_to_json, ArrayIn};
use crate::errors::{guard, IntoPyResult};
use crate::robot::PyRobot;
use numpy::ndarray::Array1;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rpp_core::scene::{Overrides, Scene};
use rpp_core::Problem;
use std::path::PathBuf;

/// Below this many configurations a batch runs on the calling thread.
const PARALLEL_MIN: usize = 1024;

/// Configurations per Rayon task (~0.3 ms of collision checks).
const CHUNK: usize = 2048;

/// A scene: robot, workspace box and lattice, start, target, obstacles and planner settings.
///
/// >>> scene = rpp.Scene.from_toml("scenes/exp3.toml", search="astar")
/// >>> scene.collides([0, 0, 0, 0, 0, 0])
/// False
#[pyclass(module = "rpp._rpp", name = "Scene", frozen)]
pub struct PyScene {
    pub(crate) inner: Problem,
}

impl PyScene {
    /// The scene with the keyword overrides (a dict of scene keys, see `rpp_core::scene::Overrides`)
    /// set and the whole validated by the core.
    fn build(scene: Scene, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let o = match overrides {
            Some(d) if !d.is_empty() => {
                Overrides::from_json(py_to_json(d.as_any(), "", &scene.source)?, &scene.source).py()?
            }
            _ => Overrides::new(),
        };
        let problem = guard(|| Problem::new(scene.with_overrides(&o)?))?;
        Ok(PyScene { inner: problem })
    }

    pub(crate) fn scene(&self) -> &Scene {
        self.inner.scene()
    }
}

#[pymethods]
impl PyScene {
    /// Loads a TOML scene file; keyword arguments override any scene key as the file spells it
    /// (`search="astar"`, `episodes=2000`, `seed=3`; a bare name is a `[planner]` key, except
    /// `seed`, `mode` and `name`).
    #[staticmethod]
    #[pyo3(signature = (path, **overrides))]
    fn from_toml(path: PathBuf, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let scene = Scene::from_toml_file(&path).py()?;
        Self::build(scene, overrides)
    }

    /// A scene from a dict of the TOML schema (as `tomllib.load` would give); keyword arguments
    /// as `from_toml`. The dict is serialised by Python's `json` module and parsed by the core.
    #[staticmethod]
    #[pyo3(signature = (d, **overrides))]
    fn from_dict(d: &Bound<'_, PyDict>, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        // Converted here, not by `json.dumps`: numpy values are accepted and a NaN is named by its key.
        let text = py_to_json(d.as_any(), "", "<dict>")?.to_string();
        let scene = Scene::from_json_str(&text, "<dict>").py()?;
        Self::build(scene, overrides)
    }

    /// The scene rebuilt from `to_toml()` text and its source (pickle's and `copy`'s way back).
    #[staticmethod]
    fn _from_toml_text(text: &str, source: &str) -> PyResult<Self> {
        let problem = guard(|| Problem::new(Scene::from_toml_str(text, source)?))?;
        Ok(PyScene { inner: problem })
    }

    /// Pickle and `copy`: the scene travels as its TOML document (`to_toml`) and source.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String, String))> {
        let rebuild = py.get_type::<PyScene>().getattr("_from_toml_text")?;
        Ok((rebuild, (self.scene().to_toml(), self.scene().source.clone())))
    }

    /// The scene document as TOML text (with any overrides set): what `from_toml` reads back.
    fn to_toml(&self) -> String {
        self.scene().to_toml()
    }

    /// Scene name.
    #[getter]
    fn name(&self) -> &str {
        &self.scene().name
    }

    /// Where the scene came from (file path or `<dict>`).
    #[getter]
    fn source(&self) -> &str {
        &self.scene().source
    }

    /// RNG seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.scene().seed
    }

    /// Phase-1 search (`"dyna-q"`, `"q-learning"`, `"astar"`).
    #[getter]
    fn search(&self) -> &'static str {
        self.scene().planner.search.as_str()
    }

    /// The arm, with the scene's radii and weights.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot { inner: self.inner.robot().clone() }
    }

    /// Start position, metres.
    #[getter]
    fn start(&self) -> [f64; 3] {
        self.scene().start
    }

    /// Target position, metres.
    #[getter]
    fn target(&self) -> [f64; 3] {
        self.scene().target
    }

    /// Target orientation `[rx, ry, rz]`, degrees.
    #[getter]
    fn target_rpy_deg(&self) -> [f64; 3] {
        self.scene().target_rpy_deg
    }

    /// Number of obstacles (a `spheres` entry counts one per centre).
    #[getter]
    fn n_obstacles(&self) -> usize {
        self.scene().obstacles.len()
    }

    /// Whether the arm touches an obstacle (SPEC §4): `(6,)` degrees → bool, `(N, 6)` → `(N,)` bool
    /// array (GIL released, spread over threads).
    fn collides<'py>(&self, py: Python<'py>, q_deg: ArrayIn<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = self.inner.checker();
        let fill = |qs: &[[f64; 6]], out: &mut [bool]| c.collides_many(qs, out);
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
        let p = &self.inner;
        let fill = |q: &[f64; 6], out: &mut [f64]| {
            out[0] = p.min_clearance(q).map_or(f64::INFINITY, |l| l.clearance_m);
        };
        let (out, _, batched) = map_configs_deg(py, &q_deg, "q_deg", 1, CHUNK, PARALLEL_MIN, f64::NAN, each(1, fill))?;
        if batched {
            Ok(Array1::from_vec(out).into_pyarray(py).into_any())
        } else {
            Ok(out[0].into_pyobject(py)?.into_any())
        }
    }

    fn __repr__(&self) -> String {
        let s = self.scene();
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
