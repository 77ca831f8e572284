//! `rpp.plan` and `rpp.Plan`: the planner called with the GIL released, its result as numpy arrays,
//! dicts and the exact JSON document of the core (the one `rpp plan` writes).

use crate::convert::{json_to_py, rows6};
use crate::errors::{guard, planning_error, CallError, IntoPyResult};
use crate::scene::PyScene;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rpp_core::plan::{Outcome, Plan};
use rpp_core::planner::{
    check as check_problem, plan_many_with, plan_with, with_threads, work_budget, PlanOptions, PlanProgress,
    Reachability,
};
use rpp_core::search::dyna_q::EpisodeStats;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Mutex;
use std::time::Duration;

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

    /// Whether each trajectory sample lies on a corner blend (SPEC §8.6, `blend_radius_m > 0`;
    /// JSON `trajectory[k].blend`), `(m,)` bool; all false without blends.
    #[getter]
    fn on_blend<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let b: Vec<bool> = self.inner.trajectory.iter().map(|s| s.blend).collect();
        Array1::from_vec(b).into_pyarray(py)
    }

    /// Time of each trajectory sample from the start, `(m,)` seconds (SPEC §8.6: time-optimal
    /// within the robot's speed limits, at rest at both ends); NaN if the plan is untimed.
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let t: Vec<f64> = self.inner.trajectory.iter().map(|s| s.t_s.unwrap_or(f64::NAN)).collect();
        Array1::from_vec(t).into_pyarray(py)
    }

    /// Joint velocities at each trajectory sample `(m, 6)`, deg/s, from the core's timing
    /// (`velocity_deg_s` of the plan JSON); NaN if the plan is untimed.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v: Vec<[f64; 6]> =
            self.inner.trajectory.iter().map(|s| s.velocity_deg_s.unwrap_or([f64::NAN; 6])).collect();
        rows6(&v).into_pyarray(py)
    }

    /// Joint accelerations at each trajectory sample `(m, 6)`, deg/s², from the core's timing
    /// (`acceleration_deg_s2` of the plan JSON); NaN if the plan is untimed.
    #[getter]
    fn accelerations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let a: Vec<[f64; 6]> =
            self.inner.trajectory.iter().map(|s| s.acceleration_deg_s2.unwrap_or([f64::NAN; 6])).collect();
        rows6(&a).into_pyarray(py)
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

    /// The plan rebuilt from `to_json()` and its learning curve as `(steps, reached_goal,
    /// greedy_steps)` rows (pickle's and `copy`'s way back).
    #[staticmethod]
    fn _from_json(text: &str, curve: Vec<(u32, bool, Option<u32>)>) -> PyResult<Self> {
        let mut inner = Plan::from_json(text).py()?;
        inner.learning_curve = curve
            .into_iter()
            .map(|(steps, reached_goal, greedy_steps)| EpisodeStats { steps, reached_goal, greedy_steps })
            .collect();
        Ok(PyPlan { inner })
    }

    /// Pickle and `copy`: the plan travels as its JSON document and learning curve.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (String, Vec<(u32, bool, Option<u32>)>))> {
        let rebuild = py.get_type::<PyPlan>().getattr("_from_json")?;
        let curve = self.inner.learning_curve.iter().map(|e| (e.steps, e.reached_goal, e.greedy_steps)).collect();
        Ok((rebuild, (self.inner.to_json(), curve)))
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
/// `progress`, when given, must be callable (else `TypeError`, whatever the search). It is called
/// with a dict `{"stage", "done", "total", "run", "episode", "episodes", "greedy_steps"}` (the GIL
/// re-acquired for the call): `stage` `"phase1"` every few Dyna-Q / Q-learning episodes (A*
/// reports no episodes: it takes milliseconds), `"prune"` by lattice state and `"phase2"` by node
/// with every search; `done` of `total` counts episodes, states or nodes. If it raises, the plan
/// is cancelled and its exception raised. A plan whose estimated work exceeds the soft budget
/// (README, "Work budget") issues a `UserWarning` first; above the hard budget it raises
/// `SceneError` naming the key. Ctrl-C (any signal whose Python
/// handler raises) cancels the plan too, within about one Dyna-Q episode or Phase-2 node.
/// `threads` sets the Rayon threads, 1..=1024 (the plan does not depend on it). A failed plan
/// raises `PlanningError`.
#[pyfunction]
#[pyo3(signature = (scene, progress = None, threads = None))]
pub fn plan(py: Python<'_>, scene: &PyScene, progress: Option<Py<PyAny>>, threads: Option<usize>) -> PyResult<PyPlan> {
    let s = &scene.inner;
    if let Some(cb) = &progress {
        let cb = cb.bind(py);
        if !cb.is_callable() {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "progress must be a callable taking one dict, got {}",
                cb.get_type().name()?
            )));
        }
    }
    // The core's work estimate; above the hard budget `plan_with` refuses (a SceneError) below.
    warn_work_budget(py, s)?;
    let stop = Interrupt::default();
    let result = py.detach(|| {
        beside_signal_handlers(&stop, || {
            let mut report = |p: PlanProgress| {
                let Some(cb) = &progress else { return };
                if stop.cancel.load(Ordering::Relaxed) {
                    return;
                }
                let outcome = Python::attach(|py| -> PyResult<()> {
                    let d = PyDict::new(py);
                    d.set_item("stage", p.stage.as_str())?;
                    d.set_item("done", p.done)?;
                    d.set_item("total", p.total)?;
                    d.set_item("run", p.run)?;
                    d.set_item("episode", p.episode)?;
                    d.set_item("episodes", p.episodes)?;
                    d.set_item("greedy_steps", p.greedy_steps)?;
                    cb.call1(py, (d,))?;
                    Ok(())
                });
                if let Err(e) = outcome {
                    stop.raise(e);
                }
            };
            let options = PlanOptions {
                threads,
                progress: if progress.is_some() { Some(&mut report) } else { None },
                cancel: Some(&stop.cancel),
            };
            guard(|| plan_with(s, options))
        })
    });
    if let Some(e) = stop.take() {
        return Err(e);
    }
    match result? {
        Outcome::Planned(p) => Ok(PyPlan { inner: p }),
        Outcome::Failed(f) => Err(planning_error(py, &f)),
    }
}

/// How often a waiting `plan` runs Python's signal handlers: well inside the 0.2 s a Ctrl-C may take.
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// What stops a plan from Python: the first Python exception (from `progress` or a signal
/// handler), which also sets the core's cancel flag.
#[derive(Default)]
struct Interrupt {
    cancel: AtomicBool,
    raised: Mutex<Option<PyErr>>,
}

impl Interrupt {
    /// Keeps `e` (unless one came first) and cancels the work.
    fn raise(&self, e: PyErr) {
        self.raised.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(e);
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// The exception that stopped the work, if any.
    fn take(self) -> Option<PyErr> {
        self.raised.into_inner().unwrap_or_else(|p| p.into_inner())
    }
}

/// Runs `work` (with the GIL released) on a thread of its own, so that this thread, Python's main
/// one, runs Python's signal handlers while it waits: they only ever run there, so Ctrl-C reaches
/// the work only this way (a handler's exception goes to `stop`). The worker says when it is done,
/// so the wait ends then (a plain sleep between polls rounded every plan up to a multiple of the
/// poll interval: exp1's 6 ms took 20 ms from Python).
fn beside_signal_handlers<T: Send>(
    stop: &Interrupt,
    work: impl FnOnce() -> Result<T, CallError> + Send,
) -> Result<T, CallError> {
    std::thread::scope(|scope| {
        let (done_tx, done_rx) = mpsc::channel::<()>();
        let worker = scope.spawn(|| {
            // Moved in, so that it drops with this thread, also on a panic.
            let done_tx = done_tx;
            let result = work();
            let _ = done_tx.send(());
            result
        });
        // (A worker that panicked dropped the sender: the wait ends on the disconnect.)
        while let Err(RecvTimeoutError::Timeout) = done_rx.recv_timeout(SIGNAL_POLL) {
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                stop.raise(e);
            }
        }
        worker.join().unwrap_or_else(|_| Err(CallError::Panic("the planning thread panicked".into())))
    })
}

/// What the planner makes of a scene without planning (as `rpp check`): the lattice, the states
/// blocked by obstacles and by pruning, and how many IK solutions at the start and the target pass
/// each test. Returns a dict.
#[pyfunction]
pub fn check<'py>(py: Python<'py>, scene: &PyScene) -> PyResult<Bound<'py, PyDict>> {
    let p = &scene.inner;
    // On the process's pool: Rayon's global one hangs in a forked child.
    let report = py.detach(|| guard(|| with_threads(None, || Ok(check_problem(p)))))?;
    let reach = |r: &Reachability| -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("position", r.position.to_vec())?;
        d.set_item("orientations", r.orientations)?;
        d.set_item("feasible_orientations", r.feasible_orientations)?;
        d.set_item("ik_solutions", r.ik_solutions)?;
        d.set_item("within_limits", r.within_limits)?;
        d.set_item("non_singular", r.non_singular)?;
        d.set_item("collision_free", r.collision_free)?;
        if let Some(anchor) = r.off_lattice_anchor() {
            // SPEC §8.2: the first anchor of an off-lattice end (None: no anchor).
            d.set_item("anchor", anchor.map(|a| a.to_vec()))?;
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
    d.set_item("self_collision", report.self_collision)?;
    let exempt: Vec<(String, String)> = report.self_collision_exempt.clone();
    d.set_item("self_collision_exempt", exempt)?;
    Ok(d)
}

/// Plans many scenes at once (SPEC §8.7) with the GIL released: a list in input order holding, for
/// each scene, its `Plan` or the `PlanningError` (returned, not raised) — each the same as
/// `rpp.plan(scene)` alone. `threads` sets the Rayon threads shared by all scenes. Work budget as
/// `plan`: a `UserWarning` per scene above the soft one, `SceneError` if any is above the hard one.
/// Ctrl-C stops the plans under way and those not started (`KeyboardInterrupt`), as in `plan`.
#[pyfunction]
#[pyo3(signature = (scenes, threads = None))]
pub fn plan_many(py: Python<'_>, scenes: Vec<PyRef<'_, PyScene>>, threads: Option<usize>) -> PyResult<Vec<Py<PyAny>>> {
    let problems: Vec<rpp_core::Problem> = scenes.iter().map(|s| s.inner.clone()).collect();
    // As `plan`: a warning per scene above the soft budget; above the hard one the core refuses.
    for p in &problems {
        warn_work_budget(py, p)?;
    }
    let stop = Interrupt::default();
    let outcomes = py.detach(|| {
        beside_signal_handlers(&stop, || guard(|| plan_many_with(&problems, threads, None, Some(&stop.cancel))))
    });
    if let Some(e) = stop.take() {
        return Err(e);
    }
    outcomes?
        .into_iter()
        .map(|o| match o {
            Outcome::Planned(p) => Ok(Py::new(py, PyPlan { inner: p })?.into_any()),
            Outcome::Failed(f) => Ok(planning_error(py, &f).value(py).clone().into_any().unbind()),
        })
        .collect()
}

/// Random scenes (SPEC §8.7, as `rpp generate`): `count` scenes for the preset `robot`, each with
/// obstacles and a start and target the arm reaches without collision, deterministic in `seed`
/// (the same list on any `threads`): the scenes of the files `rpp generate` writes.
#[pyfunction]
#[pyo3(signature = (count, seed, robot = "paper-6dof", threads = None))]
pub fn generate(
    py: Python<'_>,
    count: usize,
    seed: u64,
    robot: &str,
    threads: Option<usize>,
) -> PyResult<Vec<PyScene>> {
    let scenes = py.detach(|| guard(|| rpp_core::generate::generate(robot, count, seed, threads)))?;
    Ok(scenes.into_iter().map(|g| PyScene { inner: g.problem }).collect())
}

/// The core's soft work-budget warnings as Python `UserWarning`s (above the hard budget the core
/// refuses the plan itself).
fn warn_work_budget(py: Python<'_>, p: &rpp_core::Problem) -> PyResult<()> {
    for w in work_budget(p).unwrap_or_default() {
        let text = std::ffi::CString::new(w.message).unwrap_or_default();
        PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyUserWarning>(), &text, 1)?;
    }
    Ok(())
}
