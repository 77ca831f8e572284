//! `rpp.plan` and `rpp.Plan`: the planner called with the GIL released, its result as numpy arrays,
//! dicts and the exact JSON document of the core (the one `rpp plan` writes).

use crate::convert::{json_to_py, rows6};
use crate::errors::{guard, planning_error};
use crate::scene::PyScene;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rpp_core::plan::{Outcome, Plan};
use rpp_core::planner::{check as check_problem, plan_with, PlanOptions, PlanProgress, Reachability};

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

    /// Per-episode statistics of the last Phase-1 run (the paper's Fig. 6; empty for A*):
    /// `{"steps": (E,) int64, "reached_goal": (E,) bool, "greedy_steps": list of int or None}`.
    #[getter]
    fn learning_curve<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let curve = &self.inner.learning_curve;
        let out = PyDict::new(py);
        out.set_item("steps", Array1::from_iter(curve.iter().map(|e| i64::from(e.steps))).into_pyarray(py))?;
        out.set_item("reached_goal", Array1::from_iter(curve.iter().map(|e| e.reached_goal)).into_pyarray(py))?;
        out.set_item("greedy_steps", curve.iter().map(|e| e.greedy_steps).collect::<Vec<_>>())?;
        Ok(out)
    }

    /// The end-effector (tool point) at every trajectory sample `(m, 3)`, metres.
    fn tool_path<'py>(&self, py: Python<'py>, scene: &PyScene) -> Bound<'py, PyArray2<f64>> {
        let path = self.inner.tool_path(scene.inner.robot());
        let flat: Vec<f64> = path.iter().flatten().copied().collect();
        Array2::from_shape_vec((path.len(), 3), flat).expect("3 per sample").into_pyarray(py)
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
    match result? {
        Outcome::Planned(p) => Ok(PyPlan { inner: p }),
        Outcome::Failed(f) => Err(planning_error(py, &f)),
    }
}

/// What the planner makes of a scene without planning (as `rpp check`): the lattice, the states
/// blocked by obstacles and by pruning, and how many IK solutions at the start and the target pass
/// each test. Returns a dict.
#[pyfunction]
pub fn check<'py>(py: Python<'py>, scene: &PyScene) -> PyResult<Bound<'py, PyDict>> {
    let p = &scene.inner;
    let report = py.detach(|| guard(|| Ok(check_problem(p))))?;
    let reach = |r: &Reachability| -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("position", r.position.to_vec())?;
        d.set_item("orientations", r.orientations)?;
        d.set_item("feasible_orientations", r.feasible_orientations)?;
        d.set_item("ik_solutions", r.ik_solutions)?;
        d.set_item("within_limits", r.within_limits)?;
        d.set_item("non_singular", r.non_singular)?;
        d.set_item("collision_free", r.collision_free)?;
        if !r.on_lattice {
            // SPEC §8.2: the first anchor of an off-lattice end (None: no anchor).
            d.set_item("anchor", r.anchor.map(|a| a.to_vec()))?;
        }
        Ok(d)
    };
    let d = PyDict::new(py);
    d.set_item("scene", &p.scene().name)?;
    d.set_item("lattice_dims", report.lattice_dims.to_vec())?;
    d.set_item("lattice_states", report.lattice_states)?;
    d.set_item("blocked_by_obstacles", report.blocked_by_obstacles)?;
    d.set_item("pruned_unreachable", report.pruned_unreachable)?;
    d.set_item("start", reach(&report.start)?)?;
    d.set_item("target", reach(&report.target)?)?;
    Ok(d)
}
