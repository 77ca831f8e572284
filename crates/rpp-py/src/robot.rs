//! `rpp.Robot`: the core `Robot` behind a newtype; FK, IK and the Jacobian over numpy arrays.

use crate::convert::{config_deg, configs_array_deg, configs_deg, pose_array, poses, poses_array, ArrayIn};
use crate::errors::{guard, IntoPyResult};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use rpp_core::plan::clean;
use rpp_core::presets::PAPER_WEIGHTS;
use rpp_core::{DhJoint, Robot};

/// Most closed-form IK branches of a 6R arm with a Pieper structure.
const MAX_BRANCHES: usize = 8;

/// Below this many poses a batch runs on the calling thread: Rayon's hand-off costs more.
const PARALLEL_MIN: usize = 256;

/// The keys of one DH row, in the order of a tuple row.
const DH_KEYS: [&str; 6] = ["alpha_deg", "a", "d", "offset_deg", "min_deg", "max_deg"];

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
    /// with those keys (`offset_deg` may be left out of a dict: 0).
    #[staticmethod]
    #[pyo3(signature = (rows, link_radius = 0.5, weights = None, name = "custom"))]
    fn from_dh(rows: &Bound<'_, PyAny>, link_radius: f64, weights: Option<[f64; 6]>, name: &str) -> PyResult<Self> {
        let rows: Vec<Bound<'_, PyAny>> = rows.try_iter()?.collect::<PyResult<_>>()?;
        if rows.len() != 6 {
            return Err(PyValueError::new_err(format!("from_dh needs exactly 6 rows, got {}", rows.len())));
        }
        let mut joints = [DhJoint::from_deg(0.0, 0.0, 0.0, 0.0, 0.0, 0.0); 6];
        for (i, row) in rows.iter().enumerate() {
            let v = dh_row(row).map_err(|e| PyValueError::new_err(format!("DH row {i}: {e}")))?;
            joints[i] = DhJoint::from_deg(v[0], v[1], v[2], v[3], v[4], v[5]);
        }
        let robot = Robot::new(name, joints, link_radius, weights.unwrap_or(PAPER_WEIGHTS)).py()?;
        Ok(PyRobot { inner: robot })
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
        for j in self.inner.joints() {
            let d = PyDict::new(py);
            let vals = [
                clean(j.alpha.to_degrees()),
                j.a,
                j.d,
                clean(j.offset.to_degrees()),
                clean(j.min.to_degrees()),
                clean(j.max.to_degrees()),
            ];
            for (k, v) in DH_KEYS.iter().zip(vals) {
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
        let (qs, batched) = configs_deg(&q_deg, "q_deg")?;
        let r = &self.inner;
        if batched {
            let ts: Vec<_> = py.detach(|| qs.iter().map(|q| r.fk(q)).collect());
            Ok(poses_array(&ts).into_pyarray(py).into_any())
        } else {
            Ok(pose_array(&r.fk(&qs[0])).into_pyarray(py).into_any())
        }
    }

    /// Frames 0..=6 at a `(6,)` configuration in degrees, `(7, 4, 4)`: frame 0 is the base (world),
    /// frame 6 the flange (before the tool); row i's translation is the origin `O_i`.
    fn frames<'py>(&self, py: Python<'py>, q_deg: ArrayIn<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = config_deg(&q_deg, "q_deg")?;
        Ok(poses_array(&self.inner.frames(&q)).into_pyarray(py))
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
    fn ik_batch<'py>(
        &self,
        py: Python<'py>,
        poses_in: ArrayIn<'py>,
    ) -> PyResult<(Bound<'py, PyArray3<f64>>, Bound<'py, PyArray1<i64>>)> {
        let (ts, batched) = poses(&poses_in, "poses")?;
        if !batched {
            return Err(PyValueError::new_err("ik_batch takes (N, 4, 4) poses; use ik for one (4, 4) pose"));
        }
        let r = &self.inner;
        let solve = |t: &_| -> ([f64; 6 * MAX_BRANCHES], i64) {
            let mut out = [f64::NAN; 6 * MAX_BRANCHES];
            let mut k = 0;
            for s in r.ik_raw(t).iter() {
                if let Ok(q) = r.nearest_equivalent(&s.q, &s.q) {
                    out[k * 6..k * 6 + 6].copy_from_slice(&q.map(f64::to_degrees));
                    k += 1;
                }
            }
            (out, k as i64)
        };
        let rows: Vec<([f64; 6 * MAX_BRANCHES], i64)> = guard(|| {
            Ok(py.detach(|| {
                if ts.len() >= PARALLEL_MIN {
                    ts.par_iter().map(solve).collect()
                } else {
                    ts.iter().map(solve).collect()
                }
            }))
        })?;
        let counts: Vec<i64> = rows.iter().map(|r| r.1).collect();
        let flat: Vec<f64> = rows.iter().flat_map(|r| r.0).collect();
        let sols = Array3::from_shape_vec((ts.len(), MAX_BRANCHES, 6), flat).expect("8x6 per pose");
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

    fn __repr__(&self) -> String {
        format!("Robot(name={:?}, family={:?})", self.inner.name(), self.inner.family())
    }
}

/// One DH row from a sequence of six numbers or a dict with the six keys.
fn dh_row(row: &Bound<'_, PyAny>) -> PyResult<[f64; 6]> {
    if let Ok(d) = row.downcast::<PyDict>() {
        for k in d.keys() {
            let k: String = k.extract()?;
            if !DH_KEYS.contains(&k.as_str()) {
                return Err(PyValueError::new_err(format!("unknown key `{k}` (expected {})", DH_KEYS.join(", "))));
            }
        }
        let mut v = [0.0; 6];
        for (i, k) in DH_KEYS.iter().enumerate() {
            match d.get_item(k)? {
                Some(x) => v[i] = x.extract()?,
                None if *k == "offset_deg" => {}
                None => return Err(PyValueError::new_err(format!("missing key `{k}`"))),
            }
        }
        return Ok(v);
    }
    let v: Vec<f64> = row.extract()?;
    v.try_into().map_err(|v: Vec<f64>| {
        PyValueError::new_err(format!("needs 6 numbers ({}), got {}", DH_KEYS.join(", "), v.len()))
    })
}
