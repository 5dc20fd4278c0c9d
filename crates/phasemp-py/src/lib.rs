//! `phasemp_rs`: the phasemp library for Python, numpy in and out.
//!
//! Conventions: joint indices are 0-based; arrays are float64 with time
//! along axis 0; every error of the library raises `PhasempError` (a
//! `ValueError`) with the core's message. Calls that take long release the GIL.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

mod arm;
mod convert;
mod experiment;
mod files;
mod functions;
mod modes;
mod optimizer;
mod plan;
mod plant;
mod presets;
mod putt;
mod sweep;
mod throw;
mod warm;

create_exception!(
    phasemp_rs,
    PhasempError,
    PyValueError,
    "An error reported by phasemp (bad input or a failed run)."
);

/// Any displayable error as a `PhasempError`.
pub(crate) fn error(e: impl std::fmt::Display) -> PyErr {
    PhasempError::new_err(e.to_string())
}

/// An error as a `PhasempError` with the causes its message does not
/// already include, as the command prints it (for errors that wrap another
/// as their source, such as a failed plan inside a warm start).
pub(crate) fn error_with_causes(e: impl std::error::Error) -> PyErr {
    PhasempError::new_err(phasemp_experiment::error::chain(&e))
}

#[pymodule]
#[pyo3(name = "_native")]
fn phasemp_rs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("PhasempError", m.py().get_type::<PhasempError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    arm::register(m)?;
    functions::register(m)?;
    files::register(m)?;
    experiment::register(m)?;
    modes::register(m)?;
    optimizer::register(m)?;
    plan::register(m)?;
    presets::register(m)?;
    warm::register(m)?;
    putt::register(m)?;
    sweep::register(m)?;
    throw::register(m)?;
    Ok(())
}
