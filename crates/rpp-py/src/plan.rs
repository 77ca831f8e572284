//! `rpp.plan` and `rpp.Plan`: the planner called with the GIL released, its result as numpy arrays,
//! dicts and the exact JSON document of the core (the one `rpp plan` writes).

use crate::convert::{json_to_py, rows6};
use crate::errors::guard;
use crate::scene::PyScene;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rpp_core::plan::Plan;
use rpp_core::planner::{plan_with, PlanOptions, PlanProgress};

/// A successful plan: nodes from start to target, the sampled joint trajectory and the metrics.
#[pyclass(module = "rpp._rpp", name = "Plan", frozen)]
pub struct PyPlan {
    inner: Plan,
}

#[pymethods]
impl PyPlan {
    /// Always `"ok"` (a failed plan raises `PlanningError`).
    #[getter]
    fn status(&self) -> &'static str {
        "ok"
    }

    /// Name of the scene planned.
    #[getter]
    fn scene(&self) -> &str {
        &self.inner.header.scene
    }

    /// The nodes in execution order (start first): dicts with `position`, `rpy_deg`, `joints_deg`.
    #[getter]
    fn nodes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for n in &self.inner.nodes {
            let d = PyDict::new(py);
            d.set_item("position", n.position.to_vec())?;
            d.set_item("rpy_deg", n.rpy_deg.to_vec())?;
            d.set_item("joints_deg", n.joints_deg.to_vec())?;
            out.append(d)?;
        }
        Ok(out)
    }

    /// Node positions `(n, 3)`, metres.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> = self.inner.nodes.iter().flat_map(|n| n.position).collect();
        Array2::from_shape_vec((self.inner.nodes.len(), 3), flat).expect("3 per node").into_pyarray(py)
    }

    /// Node configurations `(n, 6)`, degrees.
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let qs: Vec<[f64; 6]> = self.inner.nodes.iter().map(|n| n.joints_deg).collect();
        rows6(&qs).into_pyarray(py)
    }

    /// Every trajectory sample `(m, 6)`, degrees; segment k runs from node k to node k+1.
    #[getter]
    fn trajectory<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let qs: Vec<[f64; 6]> = self.inner.trajectory.iter().map(|s| s.joints_deg).collect();
        rows6(&qs).into_pyarray(py)
    }

    /// Segment index of each trajectory sample, `(m,)` int64.
    #[getter]
    fn segments<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let s: Vec<i64> = self.inner.trajectory.iter().map(|s| s.segment as i64).collect();
        Array1::from_vec(s).into_pyarray(py)
    }

    /// The metrics block of the plan JSON (SPEC §7) as a dict.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(&self.inner.metrics)
            .map_err(|e| crate::errors::RppError::new_err(format!("metrics do not serialise: {e}")))?;
        json_to_py(py, &v)
    }

    /// The plan document `rpp-plan/1`, exactly as the core (and `rpp plan`) writes it.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    fn __repr__(&self) -> String {
        let m = &self.inner.metrics;
        format!(
            "Plan(scene={:?}, nodes={}, samples={}, path_length_m={:.3}, alternations={})",
            self.inner.header.scene,
            self.inner.nodes.len(),
            self.inner.trajectory.len(),
            m.path_length_m,
            m.alternations
        )
    }
}

/// Plans a scene (SPEC §5) with the GIL released.
///
/// `progress`, when given, is called every few Phase-1 episodes with a dict
/// `{"run", "episode", "episodes", "greedy_steps"}` (the GIL re-acquired for the call). If it
/// raises, it is not called again and its exception is raised once planning returns.
/// `threads` sets the Rayon threads (the plan does not depend on it). A failed plan raises
/// `PlanningError`.
#[pyfunction]
#[pyo3(signature = (scene, progress = None, threads = None))]
pub fn plan(py: Python<'_>, scene: &PyScene, progress: Option<Py<PyAny>>, threads: Option<usize>) -> PyResult<PyPlan> {
    if threads == Some(0) {
        return Err(pyo3::exceptions::PyValueError::new_err("threads must be at least 1"));
    }
    let s = &scene.inner;
    let mut callback_error: Option<PyErr> = None;
    let result = py.detach(|| {
        let mut report = |p: PlanProgress| {
            let (Some(cb), None) = (&progress, &callback_error) else { return };
            let outcome = Python::attach(|py| -> PyResult<()> {
                let d = PyDict::new(py);
                d.set_item("run", p.run)?;
                d.set_item("episode", p.episode)?;
                d.set_item("episodes", p.episodes)?;
                d.set_item("greedy_steps", p.greedy_steps)?;
                cb.call1(py, (d,))?;
                Ok(())
            });
            if let Err(e) = outcome {
                callback_error = Some(e);
            }
        };
        let options = PlanOptions { threads, progress: if progress.is_some() { Some(&mut report) } else { None } };
        guard(|| plan_with(s, options))
    });
    if let Some(e) = callback_error {
        return Err(e);
    }
    Ok(PyPlan { inner: result? })
}
