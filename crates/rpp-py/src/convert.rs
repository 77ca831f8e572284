//! Argument and result conversion: numpy arrays in (shape and value checks), fresh float64 arrays
//! and plain Python objects out. Degrees at this edge, radians in the core (SPEC §2).

use crate::batch::{par_rows, row_major};
use crate::errors::guard;
use numpy::ndarray::{Array2, Array3, ArrayViewD};
use numpy::{AllowTypeChange, PyArrayLikeDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rpp_core::nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::sync::atomic::{AtomicBool, Ordering};

/// Any array-like of numbers (lists, tuples, int arrays...), converted to float64.
pub type ArrayIn<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// Tolerance on `RᵀR = I` and `det R = 1` for a pose's rotation block.
const ROTATION_TOL: f64 = 1e-6;

/// Joint configurations from a `(6,)` or `(N, 6)` array in degrees; radians out.
/// The flag says whether the input was a batch.
pub fn configs_deg(arr: &ArrayIn<'_>, name: &str) -> PyResult<(Vec<[f64; 6]>, bool)> {
    let a = arr.as_array();
    let (rows, batched) = match a.shape() {
        [6] => (1, false),
        [n, 6] => (*n, true),
        s => {
            return Err(PyValueError::new_err(format!("{name} must have shape (6,) or (N, 6), got {s:?}")));
        }
    };
    let flat = row_major(&a)?;
    if let Some(i) = flat.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name} must be finite, got {} at {}",
            flat[i],
            index_text(i, 6, batched)
        )));
    }
    let qs = (0..rows).map(|r| std::array::from_fn(|j| flat[r * 6 + j].to_radians())).collect();
    Ok((qs, batched))
}

/// A per-configuration function `f(q, out)` (each writing its `width` items) as the block function
/// [`map_configs_deg`] calls.
pub fn each<T>(
    width: usize,
    f: impl Fn(&[f64; 6], &mut [T]) + Sync + Send,
) -> impl Fn(&[[f64; 6]], &mut [T]) + Sync + Send {
    move |qs, out| {
        for (q, o) in qs.iter().zip(out.chunks_exact_mut(width)) {
            f(q, o);
        }
    }
}

/// Rows converted per call of a block function: a stack buffer, and a multiple of the four
/// configurations the core checks per register.
const BLOCK: usize = 64;

/// Runs `f` on the configurations of a `(6,)` or `(N, 6)` array in degrees (radians passed on), in
/// blocks of up to [`BLOCK`] consecutive ones with their `width` items each of one fresh output
/// (preset to `init`), so a core function can check several at once ([`each`] makes one from a
/// per-configuration function). Batches of `parallel_min` or more run with the GIL released,
/// `chunk` rows per Rayon task. Same checks and messages as [`configs_deg`]: a non-finite entry is
/// reported (the first one) and `f` never sees it.
///
/// Returns the output, the row count and whether the input was a batch.
#[allow(clippy::too_many_arguments)]
pub fn map_configs_deg<T, F>(
    py: Python<'_>,
    arr: &ArrayIn<'_>,
    name: &str,
    width: usize,
    chunk: usize,
    parallel_min: usize,
    init: T,
    f: F,
) -> PyResult<(Vec<T>, usize, bool)>
where
    T: Copy + Send + Sync,
    F: Fn(&[[f64; 6]], &mut [T]) + Sync + Send,
{
    let a = arr.as_array();
    let (n, batched) = match a.shape() {
        [6] => (1, false),
        [n, 6] => (*n, true),
        s => {
            return Err(PyValueError::new_err(format!("{name} must have shape (6,) or (N, 6), got {s:?}")));
        }
    };
    let flat = row_major(&a)?;
    let flat: &[f64] = &flat;
    let bad = AtomicBool::new(false);
    let work = || {
        guard(|| {
            Ok(par_rows(n, width, chunk, parallel_min, init, |first, out| {
                let mut qs = [[0.0; 6]; BLOCK];
                for (b, o) in out.chunks_mut(BLOCK * width).enumerate() {
                    let rows = o.len() / width;
                    let start = (first + b * BLOCK) * 6;
                    let src = &flat[start..start + rows * 6];
                    // A non-finite entry fails the whole call; its block is skipped. (A fold, not
                    // `all`: without the early exit the test vectorises.)
                    if !src.iter().fold(true, |ok, v| ok & v.is_finite()) {
                        bad.store(true, Ordering::Relaxed);
                        continue;
                    }
                    // Flat, so the conversion vectorises (`to_radians` is one product either way).
                    for (q, v) in qs.as_flattened_mut().iter_mut().zip(src) {
                        *q = v.to_radians();
                    }
                    f(&qs[..rows], o);
                }
            }))
        })
    };
    let out = if n >= parallel_min { py.detach(work) } else { work() }??;
    if bad.load(Ordering::Relaxed) {
        let i = flat.iter().position(|v| !v.is_finite()).expect("a non-finite entry was seen");
        return Err(PyValueError::new_err(format!(
            "{name} must be finite, got {} at {}",
            flat[i],
            index_text(i, 6, batched)
        )));
    }
    Ok((out, n, batched))
}

/// One `(6,)` configuration in degrees; radians out.
pub fn config_deg(arr: &ArrayIn<'_>, name: &str) -> PyResult<[f64; 6]> {
    let (qs, batched) = configs_deg(arr, name)?;
    if batched {
        return Err(PyValueError::new_err(format!("{name} must have shape (6,), got a batch of {}", qs.len())));
    }
    Ok(qs[0])
}

/// Homogeneous transforms from a `(4, 4)` or `(N, 4, 4)` array (metres). Each must be rigid:
/// finite, last row `[0, 0, 0, 1]`, a proper rotation within 1e-6.
pub fn poses(arr: &ArrayIn<'_>, name: &str) -> PyResult<(Vec<Isometry3<f64>>, bool)> {
    let a: ArrayViewD<'_, f64> = arr.as_array();
    let (n, batched) = match a.shape() {
        [4, 4] => (1, false),
        [n, 4, 4] => (*n, true),
        s => return Err(PyValueError::new_err(format!("{name} must have shape (4, 4) or (N, 4, 4), got {s:?}"))),
    };
    let flat = row_major(&a)?;
    (0..n)
        .map(|k| {
            let m = &flat[k * 16..k * 16 + 16];
            pose_from_rows(m).map_err(|why| {
                let at = if batched { format!("{name}[{k}]") } else { name.to_string() };
                PyValueError::new_err(format!("{at} is not a rigid transform: {why}"))
            })
        })
        .collect::<PyResult<Vec<_>>>()
        .map(|v| (v, batched))
}

/// The pose of one row-major 4×4 (16 values), or why it is not a rigid transform.
pub fn pose_from_rows(m: &[f64]) -> Result<Isometry3<f64>, String> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err("it has a non-finite entry".into());
    }
    let last = [m[12], m[13], m[14], m[15]];
    if last != [0.0, 0.0, 0.0, 1.0] {
        return Err(format!("the last row must be [0, 0, 0, 1], got {last:?}"));
    }
    let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    let ortho = (r.transpose() * r - Matrix3::identity()).abs().max();
    let det = r.determinant();
    if ortho > ROTATION_TOL || (det - 1.0).abs() > ROTATION_TOL {
        return Err(format!("the 3x3 block is not a rotation (|RᵀR - I| = {ortho:.2e}, det = {det:.6})"));
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(Translation3::from(Vector3::new(m[3], m[7], m[11])), rot))
}

/// `(4, 4)` row-major homogeneous matrix of a pose.
pub fn pose_rows(t: &Isometry3<f64>) -> [f64; 16] {
    let h = t.to_homogeneous();
    std::array::from_fn(|k| h[(k / 4, k % 4)])
}

/// `(4, 4)` array of one pose.
pub fn pose_array(t: &Isometry3<f64>) -> Array2<f64> {
    Array2::from_shape_vec((4, 4), pose_rows(t).to_vec()).expect("4x4")
}

/// `(N, 4, 4)` array of poses.
pub fn poses_array(ts: &[Isometry3<f64>]) -> Array3<f64> {
    let flat: Vec<f64> = ts.iter().flat_map(pose_rows).collect();
    Array3::from_shape_vec((ts.len(), 4, 4), flat).expect("4x4 per pose")
}

/// `(N, 6)` array in degrees of configurations in radians.
pub fn configs_array_deg(qs: &[[f64; 6]]) -> Array2<f64> {
    let flat: Vec<f64> = qs.iter().flat_map(|q| q.map(f64::to_degrees)).collect();
    Array2::from_shape_vec((qs.len(), 6), flat).expect("6 per row")
}

/// `(N, 6)` array of configurations already in degrees.
pub fn rows6(qs: &[[f64; 6]]) -> Array2<f64> {
    Array2::from_shape_vec((qs.len(), 6), qs.iter().flatten().copied().collect()).expect("6 per row")
}

/// A serde value as plain Python objects (dict, list, float, int, str, bool, None).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn index_text(i: usize, width: usize, batched: bool) -> String {
    if batched {
        format!("[{}, {}]", i / width, i % width)
    } else {
        format!("[{i}]")
    }
}

/// A Python value of a scene dict (dicts, lists, tuples, str, bool, int, float, None, and numpy
/// arrays and scalars) as JSON; `path` is the dotted key it sits at, named in the error for a
/// NaN or infinity (which JSON cannot hold) or a value of another type.
/// The error is the `SceneError` of `source` at that key.
pub fn py_to_json(v: &Bound<'_, PyAny>, path: &str, source: &str) -> PyResult<serde_json::Value> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyString, PyTuple};
    use serde_json::Value;
    let at = |what: String| crate::errors::to_py_err(rpp_core::RppError::scene(source, path, what));
    if v.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = v.downcast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if let Ok(s) = v.downcast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = v.downcast::<PyDict>() {
        let mut m = serde_json::Map::new();
        for (k, x) in d.iter() {
            let k: String = k.extract().map_err(|_| at(format!("key {k} is not a string")))?;
            let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
            m.insert(k, py_to_json(&x, &sub, source)?);
        }
        return Ok(Value::Object(m));
    }
    if v.downcast::<PyList>().is_ok() || v.downcast::<PyTuple>().is_ok() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        let out = items.iter().enumerate().map(|(i, x)| py_to_json(x, &format!("{path}[{i}]"), source));
        return Ok(Value::Array(out.collect::<PyResult<_>>()?));
    }
    if v.downcast::<PyInt>().is_ok() {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(Value::from(i));
        }
        if let Ok(u) = v.extract::<u64>() {
            return Ok(Value::from(u));
        }
        return Err(at(format!("{v} does not fit in 64 bits")));
    }
    if v.downcast::<PyFloat>().is_ok() {
        let x: f64 = v.extract()?;
        return serde_json::Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| at(format!("must be a finite number, got {x}")));
    }
    // numpy arrays and scalars (np.int64, np.float64, ...) become Python values through `tolist`
    // (a scalar's `tolist` is its Python number).
    if v.hasattr("tolist")? && v.hasattr("dtype")? {
        return py_to_json(&v.call_method0("tolist")?, path, source);
    }
    Err(at(format!("cannot be a scene value: {} of type {}", v.repr()?, v.get_type().name()?)))
}
