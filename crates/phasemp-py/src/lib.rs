//! Python bindings (issue 5). Placeholder.
use pyo3::prelude::*;

#[pymodule]
fn phasemp_rs(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
