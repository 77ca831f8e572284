//! Python bindings of rpp: a thin layer that converts arguments, calls `rpp-core` and converts
//! results. Argument checks that guard the core live in `convert.rs`, error mapping in `errors.rs`.

mod batch;
mod convert;
mod errors;
mod plan;
mod robot;
mod scene;

use pyo3::prelude::*;

/// The extension module `rpp._rpp`; `python/rpp/__init__.py` re-exports it.
#[pymodule]
fn _rpp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<plan::PyPlan>()?;
    m.add_class::<errors::FailedPlanJson>()?;
    m.add_function(wrap_pyfunction!(plan::plan, m)?)?;
    m.add_function(wrap_pyfunction!(plan::check, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan_many, m)?)?;
    m.add_function(wrap_pyfunction!(plan::generate, m)?)?;
    m.add("RppError", py.get_type::<errors::RppError>())?;
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    m.add("PlanningError", py.get_type::<errors::PlanningError>())?;
    m.add("UnknownPresetError", py.get_type::<errors::UnknownPresetError>())?;
    m.add("UnsupportedRobotError", py.get_type::<errors::UnsupportedRobotError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
