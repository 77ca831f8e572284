//! `rpp.Robot`: the core `Robot` behind a newtype; FK, IK and the Jacobian over numpy arrays.

use crate::batch::{par_rows2, row_major};
use crate::convert::{
    config_deg, configs_array_deg, each, map_configs_deg, pose_array, pose_from_rows, pose_rows, poses, poses_array,
    ArrayIn,
};
use crate::errors::{guard, IntoPyResult};
use numpy::ndarray::{Array1, Array2, Array3, Axis};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rpp_core::batch::{LimitedIk, MAX_BRANCHES};
use rpp_core::collision::{CollisionChecker, CollisionWorld};
use rpp_core::config::CollisionModel;
use rpp_core::robot::presets::PAPER_WEIGHTS;
use rpp_core::robot::DhRowDeg;
use rpp_core::{DhJoint, Robot};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Below this many poses a batch runs on the calling thread: Rayon's hand-off costs more.
const PARALLEL_MIN: usize = 256;

/// Poses per Rayon task in `ik_batch` (~0.1 ms of work: coarse enough that scheduling is noise).
const IK_CHUNK: usize = 256;

/// Configurations per Rayon task in `capsules`.
const CAPSULE_CHUNK: usize = 512;

/// `(solutions, counts)` of `ik_batch`.
type IkBatch<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray1<i64>>);

/// Configurations per Rayon task in a batch `fk`.
const FK_CHUNK: usize = 1024;

/// A 6R arm in modified (Craig) DH. Angles in degrees, lengths in metres.
///
/// >>> robot = rpp.Robot.preset("paper-6dof")
/// >>> robot.fk([0, 0, 0, 0, 0, 0])[:3, 3]
/// array([-6.  ,  0.06, -1.14])
#[pyclass(module = "rpp._rpp", name = "Robot", frozen)]
#[derive(Clone)]
pub struct PyRobot {
    pub(crate) inner: Robot,
}

#[pymethods]
impl PyRobot {
    /// A built-in arm by name (`"paper-6dof"`, ...).
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        Ok(PyRobot { inner: Robot::preset(name).py()? })
    }

    /// An arm from six DH rows, each `(alpha_deg, a, d, offset_deg, min_deg, max_deg)` or a dict
    /// with those keys (`offset_deg` may be left out of a dict: 0). `link_radii` (six capsule
    /// radii, metres), when given, replaces `link_radius` link by link, as a plan JSON's
    /// `robot.link_radii` does.
    #[staticmethod]
    #[pyo3(signature = (rows, link_radius = 0.5, weights = None, name = "custom", link_radii = None))]
    fn from_dh(
        py: Python<'_>,
        rows: &Bound<'_, PyAny>,
        link_radius: f64,
        weights: Option<[f64; 6]>,
        name: &str,
        link_radii: Option<[f64; 6]>,
    ) -> PyResult<Self> {
        let rows: Vec<Bound<'_, PyAny>> = rows.try_iter()?.collect::<PyResult<_>>()?;
        if rows.len() != 6 {
            return Err(PyValueError::new_err(format!("from_dh needs exactly 6 rows, got {}", rows.len())));
        }
        let mut joints = [DhJoint::from_deg(0.0, 0.0, 0.0, 0.0, 0.0, 0.0); 6];
        for (i, row) in rows.iter().enumerate() {
            let msg = |e: String| PyValueError::new_err(format!("DH row {i}: {e}"));
            let row = dh_row(py, row).map_err(msg)?;
            joints[i] = row.to_joint().map_err(|(k, m)| msg(format!("`{k}` {m}")))?;
        }
        let robot = Robot::new(name, joints, link_radius, weights.unwrap_or(PAPER_WEIGHTS))
            .and_then(|r| match link_radii {
                Some(radii) => r.with_link_radii(radii),
                None => Ok(r),
            })
            .py()?;
        Ok(PyRobot { inner: robot })
    }

    /// The chain from `base_link` to `tip_link` of a URDF file (SPEC §8.4: six revolute or
    /// continuous joints, fixed joints folded in, its limits and velocity limits), mounted at `base`
    /// (4×4 world pose of `base_link`, default identity) with `tool` (4×4 `tip_link` → TCP).
    #[staticmethod]
    #[pyo3(signature = (path, base_link, tip_link, base = None, tool = None))]
    fn from_urdf(
        path: std::path::PathBuf,
        base_link: &str,
        tip_link: &str,
        base: Option<Vec<Vec<f64>>>,
        tool: Option<Vec<Vec<f64>>>,
    ) -> PyResult<Self> {
        let frame = |m: Option<Vec<Vec<f64>>>, what: &str| -> PyResult<rpp_core::nalgebra::Isometry3<f64>> {
            let Some(m) = m else { return Ok(rpp_core::nalgebra::Isometry3::identity()) };
            if m.len() != 4 || m.iter().any(|r| r.len() != 4) {
                return Err(PyValueError::new_err(format!("{what} must be a 4x4 matrix")));
            }
            let flat: Vec<f64> = m.into_iter().flatten().collect();
            pose_from_rows(&flat)
                .map_err(|why| PyValueError::new_err(format!("{what} is not a rigid transform: {why}")))
        };
        let (base, tool) = (frame(base, "base")?, frame(tool, "tool")?);
        let robot = guard(|| rpp_core::robot::urdf::robot_from_urdf_mounted(&path, base_link, tip_link, base, tool))?;
        Ok(PyRobot { inner: robot })
    }

    /// World pose of frame 0, `(4, 4)` (SPEC §8.4 `base`; the identity unless mounted).
    #[getter]
    fn base<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        pose_array(self.inner.base()).into_pyarray(py)
    }

    /// Flange (frame 6) → tool centre point, `(4, 4)` (SPEC §8.4 `tool`).
    #[getter]
    fn tool<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        pose_array(self.inner.tool()).into_pyarray(py)
    }

    /// Name of the arm.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// The DH table: six dicts with `alpha_deg, a, d, offset_deg, min_deg, max_deg`.
    #[getter]
    fn dh<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for row in self.inner.dh_deg() {
            let d = PyDict::new(py);
            for (k, v) in DhRowDeg::KEYS.iter().zip(row.to_array()) {
                d.set_item(k, v)?;
            }
            out.append(d)?;
        }
        Ok(out)
    }

    /// Capsule radius of each link, metres.
    #[getter]
    fn link_radii(&self) -> [f64; 6] {
        *self.inner.link_radii()
    }

    /// The eq. 11 weights Ω.
    #[getter]
    fn weights(&self) -> [f64; 6] {
        *self.inner.weights()
    }

    /// End-effector pose: `(6,)` degrees → `(4, 4)`; `(N, 6)` → `(N, 4, 4)`.
    fn fk<'py>(&self, py: Python<'py>, q_deg: ArrayIn<'py>) -> PyResult<Bound<'py, PyAny>> {
        let r = &self.inner;
        let fill = |q: &[f64; 6], out: &mut [f64]| out.copy_from_slice(&pose_rows(&r.fk(q)));
        let (flat, n, batched) = map_configs_deg(py, &q_deg, "q_deg", 16, FK_CHUNK, PARALLEL_MIN, 0.0, each(16, fill))?;
        if batched {
            Ok(Array3::from_shape_vec((n, 4, 4), flat).expect("4x4 per pose").into_pyarray(py).into_any())
        } else {
            Ok(Array2::from_shape_vec((4, 4), flat).expect("4x4").into_pyarray(py).into_any())
        }
    }

    /// Frames 0..=6 at a `(6,)` configuration in degrees, `(7, 4, 4)`: frame 0 is the base (world),
    /// frame 6 the flange (before the tool); row i's translation is the origin `O_i`.
    fn frames<'py>(&self, py: Python<'py>, q_deg: ArrayIn<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = config_deg(&q_deg, "q_deg")?;
        Ok(poses_array(&self.inner.frames(&q)).into_pyarray(py))
    }

    /// The arm's collision capsules (SPEC §4) as the planner builds them, at a `(6,)` configuration
    /// in degrees or at each row of `(N, 6)`: `collision_model` is `"full"` or `"paper"` and
    /// `safety_factor` the paper's k >= 1 (a plan JSON's `robot.collision_model` and
    /// `robot.safety_factor`). Returns a dict: `a` and `b`, the ends of each centre segment
    /// (`(k, 3)`, or `(N, k, 3)` for a batch; metres, world frame, k applied); `radius` `(k,)`
    /// metres; `link` `(k,)` the DH link (1-based) each envelops; `label` the k segment names
    /// (`"O2->M2"`). Zero-length segments are left out, so k <= 7 and depends only on the DH table.
    #[pyo3(signature = (q_deg, collision_model = "full", safety_factor = 1.0))]
    fn capsules<'py>(
        &self,
        py: Python<'py>,
        q_deg: ArrayIn<'py>,
        collision_model: &str,
        safety_factor: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        // The core's own spelling of the model names (serde), so no list of names lives here.
        let model: CollisionModel =
            serde_json::from_value(serde_json::Value::String(collision_model.into())).map_err(|_| {
                PyValueError::new_err(format!("collision_model must be \"full\" or \"paper\", got {collision_model:?}"))
            })?;
        let world = CollisionWorld::new(Vec::new()).py()?;
        let checker = CollisionChecker::new(self.inner.clone(), world, model, safety_factor).py()?;
        let at_zero = checker.capsules(&[0.0; 6]);
        let k = at_zero.len();
        let fill = |q: &[f64; 6], out: &mut [f64]| {
            for (c, o) in checker.capsules(q).iter().zip(out.chunks_exact_mut(6)) {
                o[..3].copy_from_slice(c.a.coords.as_slice());
                o[3..].copy_from_slice(c.b.coords.as_slice());
            }
        };
        // A degenerate arm has no capsule; one ignored slot per row keeps the rows' shape checks.
        let width = (6 * k).max(1);
        let (mut flat, n, batched) =
            map_configs_deg(py, &q_deg, "q_deg", width, CAPSULE_CHUNK, PARALLEL_MIN, f64::NAN, each(width, fill))?;
        flat.truncate(n * 6 * k);
        let ends = Array3::from_shape_vec((n * k, 2, 3), flat).expect("two ends per capsule");
        let (a, b) = (ends.index_axis(Axis(1), 0).to_owned(), ends.index_axis(Axis(1), 1).to_owned());
        let d = PyDict::new(py);
        if batched {
            d.set_item("a", a.into_shape_with_order((n, k, 3)).expect("k per row").into_pyarray(py))?;
            d.set_item("b", b.into_shape_with_order((n, k, 3)).expect("k per row").into_pyarray(py))?;
        } else {
            d.set_item("a", a.into_pyarray(py))?;
            d.set_item("b", b.into_pyarray(py))?;
        }
        d.set_item("radius", Array1::from_iter(at_zero.iter().map(|c| c.radius)).into_pyarray(py))?;
        d.set_item("link", Array1::from_iter(at_zero.iter().map(|c| c.link as i64)).into_pyarray(py))?;
        d.set_item("label", at_zero.iter().map(|c| c.label).collect::<Vec<_>>())?;
        Ok(d)
    }

    /// Every IK solution of a `(4, 4)` pose within the joint limits, `(k, 6)` degrees, in the
    /// core's order (by branch, then by 2π-equivalent: a joint wider than 360° lists each
    /// equivalent inside its limits, so k can exceed 8). Out of reach: `(0, 6)`.
    fn ik<'py>(&self, py: Python<'py>, pose: ArrayIn<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (ts, batched) = poses(&pose, "pose")?;
        if batched {
            return Err(PyValueError::new_err("ik takes one (4, 4) pose; use ik_batch for (N, 4, 4)"));
        }
        let r = &self.inner;
        let sols = guard(|| Ok(r.ik(&ts[0])))?;
        let qs: Vec<[f64; 6]> = sols.iter().map(|s| s.q).collect();
        Ok(configs_array_deg(&qs).into_pyarray(py))
    }

    /// IK of `(N, 4, 4)` poses, with the GIL released and the poses spread over threads.
    ///
    /// Returns `(solutions, counts)`: `solutions` is `(N, 8, 6)` degrees, NaN-padded, holding for
    /// each closed-form branch with a solution inside the limits that one solution (the branch's
    /// angle wrapped to (-180, 180], or its nearest 2π-equivalent inside the limits); `counts` is
    /// `(N,)` int64. Unlike `ik`, the extra 2π-equivalents of a joint wider than 360° are not
    /// listed, so the shape is fixed; every row of `ik(T)` equals one of them modulo 360.
    fn ik_batch<'py>(&self, py: Python<'py>, poses_in: ArrayIn<'py>) -> PyResult<IkBatch<'py>> {
        let a = poses_in.as_array();
        let n = match a.shape() {
            [n, 4, 4] => *n,
            [4, 4] => return Err(PyValueError::new_err("ik_batch takes (N, 4, 4) poses; use ik for one (4, 4) pose")),
            s => return Err(PyValueError::new_err(format!("poses must have shape (4, 4) or (N, 4, 4), got {s:?}"))),
        };
        let flat = row_major(&a)?;
        let flat: &[f64] = &flat;
        let solver = LimitedIk::new(&self.inner);
        // Index of the first pose that is not a rigid transform (usize::MAX: none).
        let first_bad = AtomicUsize::new(usize::MAX);
        let fill = |first: usize, sols: &mut [f64], counts: &mut [i64]| {
            let mut qs = [[f64::NAN; 6]; MAX_BRANCHES];
            for (r, (out, count)) in sols.chunks_exact_mut(6 * MAX_BRANCHES).zip(counts.iter_mut()).enumerate() {
                let i = first + r;
                let Ok(t) = pose_from_rows(&flat[i * 16..i * 16 + 16]) else {
                    first_bad.fetch_min(i, Ordering::Relaxed);
                    continue;
                };
                let k = solver.solve(&t, &mut qs);
                for (dst, q) in out.chunks_exact_mut(6).zip(&qs[..k]) {
                    for (d, v) in dst.iter_mut().zip(q) {
                        *d = v.to_degrees();
                    }
                }
                *count = k as i64;
            }
        };
        let work = || guard(|| Ok(par_rows2(n, (6 * MAX_BRANCHES, 1), IK_CHUNK, PARALLEL_MIN, (f64::NAN, 0i64), fill)));
        let (sols, counts) = if n >= PARALLEL_MIN { py.detach(work) } else { work() }??;
        let bad = first_bad.into_inner();
        if bad != usize::MAX {
            let why = pose_from_rows(&flat[bad * 16..bad * 16 + 16]).expect_err("pose was rejected");
            return Err(PyValueError::new_err(format!("poses[{bad}] is not a rigid transform: {why}")));
        }
        let sols = Array3::from_shape_vec((n, MAX_BRANCHES, 6), sols).expect("8x6 per pose");
        Ok((sols.into_pyarray(py), Array1::from_vec(counts).into_pyarray(py)))
    }

    /// Geometric Jacobian `(6, 6)` at a `(6,)` configuration in degrees: rows 0..3 linear velocity
    /// (m/rad), rows 3..6 angular velocity, world frame, at the end-effector point.
    fn jacobian<'py>(&self, py: Python<'py>, q_deg: ArrayIn<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = config_deg(&q_deg, "q_deg")?;
        let j = guard(|| Ok(self.inner.jacobian(&q)))?;
        let a = Array2::from_shape_fn((6, 6), |(r, c)| j[(r, c)]);
        Ok(a.into_pyarray(py))
    }

    /// The arm rebuilt from the state of `__reduce__` (pickle's and `copy`'s way back).
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn _from_state(
        name: &str,
        joints_json: &str,
        radii: [f64; 6],
        weights: [f64; 6],
        tool: [f64; 7],
        base: [f64; 7],
        geometry_json: &str,
        limits: ([f64; 6], [f64; 6]),
    ) -> PyResult<Self> {
        let joints: [DhJoint; 6] = serde_json::from_str(joints_json)
            .map_err(|e| PyValueError::new_err(format!("bad pickled robot joints: {e}")))?;
        let (tool_radius, capsules): (f64, Vec<rpp_core::robot::ToolCapsule>) = serde_json::from_str(geometry_json)
            .map_err(|e| PyValueError::new_err(format!("bad pickled tool geometry: {e}")))?;
        let robot = Robot::new(name, joints, 0.0, weights)
            .and_then(|r| r.with_link_radii(radii))
            .and_then(|r| r.with_tool(isometry_from_state(tool)))
            .and_then(|r| r.with_base(isometry_from_state(base)))
            .and_then(|r| r.with_tool_geometry(tool_radius, capsules))
            .and_then(|r| r.with_speed_limits(limits.0, limits.1))
            .py()?;
        Ok(PyRobot { inner: robot })
    }

    /// Pickle and `copy`: name, the DH joints in radians (as JSON, exact), radii, weights, the tool
    /// and the base (translation and quaternion `i, j, k, w`), the tool capsules and the speed
    /// limits. (A URDF arm's record of its file is not kept: the copy is the same arm.)
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, RobotState)> {
        let r = &self.inner;
        let joints = serde_json::to_string(r.joints())
            .map_err(|e| PyValueError::new_err(format!("robot joints do not serialise: {e}")))?;
        let geometry = serde_json::to_string(&(r.tool_radius(), r.tool_capsules()))
            .map_err(|e| PyValueError::new_err(format!("tool geometry does not serialise: {e}")))?;
        let rebuild = py.get_type::<PyRobot>().getattr("_from_state")?;
        let state = (
            r.name().to_string(),
            joints,
            *r.link_radii(),
            *r.weights(),
            isometry_state(r.tool()),
            isometry_state(r.base()),
            geometry,
            (r.max_velocity(), r.max_acceleration()),
        );
        Ok((rebuild, state))
    }

    fn __repr__(&self) -> String {
        format!("Robot(name={:?}, family={:?})", self.inner.name(), self.inner.family())
    }
}

/// What `Robot.__reduce__` pickles (see there).
type RobotState = (String, String, [f64; 6], [f64; 6], [f64; 7], [f64; 7], String, ([f64; 6], [f64; 6]));

/// A rigid transform as pickled: translation, then quaternion `i, j, k, w`.
fn isometry_state(t: &rpp_core::nalgebra::Isometry3<f64>) -> [f64; 7] {
    let (v, q) = (t.translation.vector, t.rotation.coords);
    [v.x, v.y, v.z, q.x, q.y, q.z, q.w]
}

/// The inverse of [`isometry_state`].
fn isometry_from_state(s: [f64; 7]) -> rpp_core::nalgebra::Isometry3<f64> {
    let [x, y, z, qi, qj, qk, qw] = s;
    let rot = rpp_core::nalgebra::UnitQuaternion::from_quaternion(rpp_core::nalgebra::Quaternion::new(qw, qi, qj, qk));
    rpp_core::nalgebra::Isometry3::from_parts(rpp_core::nalgebra::Translation3::new(x, y, z), rot)
}

/// One DH row from a sequence of six numbers or a dict of the scene file's keys (parsed by the core's
/// schema, `DhRowDeg`); the error is the message alone.
fn dh_row(py: Python<'_>, row: &Bound<'_, PyAny>) -> Result<DhRowDeg, String> {
    if row.downcast::<PyDict>().is_ok() {
        let dumped = py.import("json").and_then(|json| json.call_method1("dumps", (row,)));
        let text: String = dumped.and_then(|t| t.extract()).map_err(|e| e.to_string())?;
        let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
        return serde_json::from_value(value).map_err(|e| e.to_string());
    }
    let v: Vec<f64> = row.extract().map_err(|e| e.to_string())?;
    let v: [f64; 6] = v
        .try_into()
        .map_err(|v: Vec<f64>| format!("needs 6 numbers ({}), got {}", DhRowDeg::KEYS.join(", "), v.len()))?;
    Ok(DhRowDeg::from_array(v))
}
