//! The one place where core errors become Python exceptions.
//!
//! Hierarchy: `rpp.RppError(Exception)`, with `rpp.SceneError` (attributes `key`, `source`) and
//! `rpp.PlanningError` (attributes `kind`, `blocked`, method `to_json()`), `rpp.UnknownPresetError` and
//! `rpp.UnsupportedRobotError`. A missing file is
//! `FileNotFoundError` (other I/O failures the matching `OSError` subclass), a bad array or value
//! passed by the caller is `ValueError`. abi3 does not let a pyclass extend `Exception`, so the
//! data rides on the exception instance as attributes.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rpp_core::plan::PlanFailure;
use rpp_core::RppError as CoreError;

create_exception!(
    rpp,
    RppError,
    PyException,
    "Base class of every error rpp raises (besides FileNotFoundError and ValueError)."
);
create_exception!(
    rpp,
    SceneError,
    RppError,
    "A scene is malformed. `key` is the dotted key path (`planner.episodes`) or None; `source` the file."
);
create_exception!(
    rpp,
    PlanningError,
    RppError,
    "Planning ran and failed. `kind` is the failure kind of the plan JSON, `blocked` the blocked nodes, \
     `to_json()` the failed-plan document."
);

create_exception!(
    rpp,
    UnknownPresetError,
    RppError,
    "No built-in robot of that name; the message lists the known ones."
);
create_exception!(
    rpp,
    UnsupportedRobotError,
    RppError,
    "The arm is not one the closed-form IK solves; the message says which structure was found."
);

/// `to_json()` of a `PlanningError`: a callable holding the failed-plan document.
///
/// It is stored on the exception instance, since exception classes made under abi3 cannot carry
/// Rust methods.
#[pyclass(module = "rpp._rpp", name = "_FailedPlanJson", frozen)]
pub struct FailedPlanJson {
    json: String,
}

#[pymethods]
impl FailedPlanJson {
    /// From the document (so that a pickled `PlanningError` keeps its `to_json`).
    #[new]
    fn new(json: String) -> Self {
        FailedPlanJson { json }
    }
    fn __getnewargs__(&self) -> (String,) {
        (self.json.clone(),)
    }
    fn __call__(&self) -> &str {
        &self.json
    }
    fn __repr__(&self) -> String {
        format!("<to_json of a failed plan ({} bytes)>", self.json.len())
    }
}

/// Converts a core error into the Python exception of the hierarchy above.
pub fn to_py_err(e: CoreError) -> PyErr {
    Python::attach(|py| match e {
        CoreError::Io { path, source } => {
            let msg = source.to_string();
            match (source.kind(), source.raw_os_error()) {
                (std::io::ErrorKind::NotFound, errno) => PyFileNotFoundError::new_err((errno.unwrap_or(2), msg, path)),
                // OSError(errno, strerror, filename) picks the matching subclass itself.
                (_, Some(errno)) => PyOSError::new_err((errno, msg, path)),
                (_, None) => PyOSError::new_err(format!("{path}: {msg}")),
            }
        }
        CoreError::Scene { source_name, key, message } => {
            let text = CoreError::Scene { source_name: source_name.clone(), key: key.clone(), message }.to_string();
            with_attrs(py, SceneError::new_err(text), |v| {
                v.setattr("key", key)?;
                v.setattr("source", source_name)
            })
        }
        // Bad arguments: the caller's values, not the scene file.
        CoreError::InvalidInput(m) => PyValueError::new_err(m),
        e @ CoreError::UnknownPreset { .. } => UnknownPresetError::new_err(e.to_string()),
        e @ CoreError::UnsupportedRobot(_) => UnsupportedRobotError::new_err(e.to_string()),
        other => RppError::new_err(other.to_string()),
    })
}

/// `PlanningError` with `kind`, `blocked` and `to_json()`: the one mapping of a failed plan.
pub fn planning_error(py: Python<'_>, f: &PlanFailure) -> PyErr {
    let err = PlanningError::new_err(f.to_string());
    with_attrs(py, err, |v| {
        v.setattr("kind", f.kind.as_str())?;
        let blocked = PyList::empty(py);
        for b in &f.blocked {
            let d = PyDict::new(py);
            d.set_item("position", b.position.to_vec())?;
            let reasons = PyDict::new(py);
            for (k, n) in &b.reasons {
                reasons.set_item(k, n)?;
            }
            d.set_item("reasons", reasons)?;
            // As the JSON: present only when the failing node (the Phase-1 goal) was not the one blocked.
            if let Some(p) = b.failed_at {
                d.set_item("failed_at", p.to_vec())?;
            }
            blocked.append(d)?;
        }
        v.setattr("blocked", blocked)?;
        v.setattr("to_json", Py::new(py, FailedPlanJson { json: f.to_json() })?)
    })
}

/// Sets attributes on the exception instance; a failure to do so replaces the error (never happens
/// for plain exception instances, which have a `__dict__`).
fn with_attrs(py: Python<'_>, err: PyErr, f: impl FnOnce(&Bound<'_, PyAny>) -> PyResult<()>) -> PyErr {
    let value = err.value(py).clone().into_any();
    match f(&value) {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// Extension for `rpp_core::Result`: `.py()?` in the binding.
pub trait IntoPyResult<T> {
    /// Maps the core error to its Python exception.
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for rpp_core::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(to_py_err)
    }
}

/// A core call that returned an error or panicked.
pub enum CallError {
    /// The core's own error.
    Core(CoreError),
    /// A panic: a bug in the core (validation runs first so bad input never gets there).
    Panic(String),
}

impl From<CallError> for PyErr {
    fn from(e: CallError) -> PyErr {
        match e {
            CallError::Core(e) => to_py_err(e),
            CallError::Panic(m) => RppError::new_err(format!("internal error in rpp-core (please report it): {m}")),
        }
    }
}

/// Runs a core call, catching a panic so that Python sees `RppError` (which `except Exception`
/// catches) instead of pyo3's `PanicException` (which derives from `BaseException`).
pub fn guard<T>(f: impl FnOnce() -> rpp_core::Result<T>) -> Result<T, CallError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(CallError::Core),
        Err(p) => Err(CallError::Panic(
            p.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into()),
        )),
    }
}
