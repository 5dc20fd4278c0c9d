//! The paper's experiments as presets (`phasemp_core::presets`): their
//! exploration and budget, so that a script takes them from the library
//! instead of retyping them.

use crate::convert::to_array1;
use crate::error;
use numpy::PyArray1;
use phasemp_core::{limits, presets};
use pyo3::prelude::*;

/// One experiment of the paper: the initial variances of the multi-phase
/// mode (alpha_variance, t_variance in steps^2, lambda_variance) and its
/// budget (iterations x samples).
#[pyclass(module = "phasemp_rs", frozen)]
pub struct Preset {
    inner: presets::Preset,
    name: &'static str,
}

#[pymethods]
impl Preset {
    /// Initial variance of each alpha_m.
    #[getter]
    fn alpha_variance(&self) -> f64 {
        self.inner.alpha_variance
    }

    /// Initial variance of T, in steps^2.
    #[getter]
    fn t_variance(&self) -> f64 {
        self.inner.t_variance
    }

    /// Initial variance of lambda.
    #[getter]
    fn lambda_variance(&self) -> f64 {
        self.inner.lambda_variance
    }

    /// RWR iterations.
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// Samples per iteration.
    #[getter]
    fn samples(&self) -> usize {
        self.inner.samples
    }

    /// The initial covariance diagonal of the multi-phase mode with m phase
    /// basis functions: [alpha_2..alpha_m, T, lambda].
    #[pyo3(signature = (m = 9))]
    fn variance<'py>(&self, py: Python<'py>, m: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        limits::check("the variances", &[("m", m)]).map_err(error)?;
        Ok(to_array1(py, self.inner.variance(m)))
    }

    fn __repr__(&self) -> String {
        let p = &self.inner;
        format!(
            "{}(alpha_variance={}, t_variance={}, lambda_variance={}, iterations={}, samples={})",
            self.name, p.alpha_variance, p.t_variance, p.lambda_variance, p.iterations, p.samples
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Preset>()?;
    m.add("SEC_V_A", Preset { inner: presets::SEC_V_A, name: "SEC_V_A" })?;
    m.add("SEC_V_B", Preset { inner: presets::SEC_V_B, name: "SEC_V_B" })
}
