//! Python bindings of rpp.
use pyo3::prelude::*;

#[pymodule]
fn _rpp(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
