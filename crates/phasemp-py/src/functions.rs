//! Free functions: bases, phases, fit, crossing, reward, resampling.

use crate::convert::{PyCrossing, crossing_to_py, matrix, settings_from, to_array1, to_array2, vector};
use crate::error;
use numpy::{PyArray1, PyArray2};
use phasemp_core::phase as core_phase;
use phasemp_core::reward as core_reward;
use phasemp_core::{basis, crossing, primitive, spline};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The multi-parameter phase z_1..z_T (0 to 100) for weights alpha.
#[pyfunction]
#[pyo3(signature = (alpha, T, dt, k_phi = 1.0))]
#[allow(non_snake_case)]
fn phase<'py>(
    py: Python<'py>,
    alpha: &Bound<'py, PyAny>,
    T: usize,
    dt: f64,
    k_phi: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let alpha = vector(alpha, "alpha")?;
    Ok(to_array1(py, core_phase::phase(&alpha, T, dt, k_phi).map_err(error)?))
}

/// The uniform phase 100 (t-1)/(T-1), t = 1..T.
#[pyfunction]
#[pyo3(signature = (T))]
#[allow(non_snake_case)]
fn uniform_phase(py: Python<'_>, T: usize) -> PyResult<Bound<'_, PyArray1<f64>>> {
    Ok(to_array1(py, core_phase::uniform_phase(T).map_err(error)?))
}

/// The shape basis Psi at phases z: (len(z), n).
#[pyfunction]
#[pyo3(signature = (z, n = 20, variance = 100.0))]
fn shape_basis<'py>(
    py: Python<'py>,
    z: &Bound<'py, PyAny>,
    n: usize,
    variance: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let z = vector(z, "z")?;
    Ok(to_array2(py, &basis::shape_basis(&z, n, variance).map_err(error)?))
}

/// The phase-rate basis Phi at time steps 1..T-1: (T-1, m).
#[pyfunction]
#[pyo3(signature = (T, m = 9, k_phi = 1.0))]
#[allow(non_snake_case)]
fn phase_rate_basis(py: Python<'_>, T: usize, m: usize, k_phi: f64) -> PyResult<Bound<'_, PyArray2<f64>>> {
    Ok(to_array2(py, &basis::phase_rate_basis(T, m, k_phi).map_err(error)?))
}

/// A fitted movement primitive: shape weights over the shape basis.
#[pyclass(module = "phasemp_rs", frozen)]
#[derive(Clone)]
pub struct Primitive {
    pub(crate) inner: primitive::Primitive,
    /// Samples of the demonstration it was fitted to (T0).
    #[pyo3(get)]
    pub(crate) samples: usize,
    /// Numerical rank of the fit.
    #[pyo3(get)]
    rank: usize,
    /// RMS residual of the fit.
    #[pyo3(get)]
    rms_residual: f64,
}

#[pymethods]
impl Primitive {
    /// The shape weights, (n, D).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array2(py, self.inner.weights())
    }

    /// Number of joints D.
    #[getter]
    fn joints(&self) -> usize {
        self.inner.joints()
    }

    /// lam * Psi(z) w: (len(z), D).
    #[pyo3(signature = (z, lam = 1.0))]
    fn trajectory<'py>(
        &self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
        lam: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let z = vector(z, "z")?;
        Ok(to_array2(py, &self.inner.trajectory(&z, lam).map_err(error)?))
    }

    fn __repr__(&self) -> String {
        let (n, d) = self.inner.weights().shape();
        format!("Primitive(n={n}, joints={d}, samples={}, rank={})", self.samples, self.rank)
    }
}

impl Primitive {
    /// The primitive with the step `dt` of the demonstration it was fitted
    /// to (whose `T0` it keeps): what the modes, the plan and the warm start
    /// take. A bad `dt` raises PhasempError.
    pub(crate) fn fitted(&self, dt: f64) -> PyResult<primitive::FittedDemo> {
        primitive::FittedDemo::new(self.inner.clone(), dt, self.samples).map_err(error)
    }
}

/// Fits shape weights to a trajectory (T, D) on its uniform phase.
///
/// The fit's settings are the keys of a config's [primitive] section (n =
/// 20, variance = 100, ridge = 0 by default), as a dict `settings` or as
/// keyword arguments; an unknown key raises PhasempError naming it.
#[pyfunction]
#[pyo3(signature = (trajectory, settings = None, **kwargs))]
fn fit<'py>(
    py: Python<'py>,
    trajectory: &Bound<'py, PyAny>,
    settings: Option<&Bound<'py, PyDict>>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Primitive> {
    let demo = matrix(trajectory, "trajectory")?;
    let settings: primitive::FitSettings =
        settings_from(py, settings, kwargs, "fit settings", serde_json::from_value)?;
    let fit = py.detach(|| primitive::Primitive::fit(&demo, &settings)).map_err(error)?;
    Ok(Primitive {
        inner: fit.primitive,
        samples: demo.nrows(),
        rank: fit.rank,
        rms_residual: fit.rms_residual,
    })
}

/// The first crossing of `joint` through `position`: None, or
/// (index, time, velocity of every joint), index 0-based, time = index * dt.
#[pyfunction]
#[pyo3(signature = (trajectory, dt, joint = 0, position = 0.1))]
fn first_crossing<'py>(
    py: Python<'py>,
    trajectory: &Bound<'py, PyAny>,
    dt: f64,
    joint: usize,
    position: f64,
) -> PyResult<PyCrossing<'py>> {
    let q = matrix(trajectory, "trajectory")?;
    let c = crossing::first_crossing(&q, dt, joint, position).map_err(error)?;
    Ok(crossing_to_py(py, c))
}

/// The n-th crossing (from 1) of `joint` through `position`: None, or
/// (index, time, velocity of every joint). After a crossing the count
/// resumes at the first sample not exactly at the position.
#[pyfunction]
#[pyo3(signature = (trajectory, dt, joint = 0, position = 0.1, n = 1))]
fn nth_crossing<'py>(
    py: Python<'py>,
    trajectory: &Bound<'py, PyAny>,
    dt: f64,
    joint: usize,
    position: f64,
    n: usize,
) -> PyResult<PyCrossing<'py>> {
    let q = matrix(trajectory, "trajectory")?;
    let c = crossing::nth_crossing(&q, dt, joint, position, n).map_err(error)?;
    Ok(crossing_to_py(py, c))
}

/// The reward exp(-beta ||velocity - target||).
#[pyfunction]
#[pyo3(signature = (velocity, target, beta = 10.0))]
fn reward(velocity: &Bound<'_, PyAny>, target: &Bound<'_, PyAny>, beta: f64) -> PyResult<f64> {
    let (v, t) = (vector(velocity, "velocity")?, vector(target, "target")?);
    core_reward::reward(&v, &t, beta).map_err(error)
}

/// The paper's target velocity vector: `joint` at `ratio` times its original
/// crossing velocity, the other joints at theirs, at the `crossing`-th
/// crossing (from 1).
#[pyfunction]
#[pyo3(signature = (trajectory, dt, joint = 0, position = 0.1, ratio = 2.0, *, crossing = 1))]
#[allow(clippy::too_many_arguments)]
fn target_velocity<'py>(
    py: Python<'py>,
    trajectory: &Bound<'py, PyAny>,
    dt: f64,
    joint: usize,
    position: f64,
    ratio: f64,
    crossing: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = matrix(trajectory, "trajectory")?;
    let unset = core_reward::Target::new(joint, position, nalgebra::DVector::zeros(0)).at_crossing(crossing);
    let t = unset.with_ratio_of(&q, dt, ratio).map_err(error)?;
    Ok(to_array1(py, t.velocity.as_slice().to_vec()))
}

/// Natural cubic spline through (times, values) evaluated at new_times;
/// values (n,) or (n, D).
#[pyfunction]
fn resample<'py>(
    py: Python<'py>,
    times: &Bound<'py, PyAny>,
    values: &Bound<'py, PyAny>,
    new_times: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let one_d = vector(values, "values").is_ok();
    let (x, y, t) = (vector(times, "times")?, matrix(values, "values")?, vector(new_times, "new_times")?);
    let out =
        py.detach(|| spline::NaturalCubicSpline::new(&x, &y).and_then(|s| s.eval(&t))).map_err(error)?;
    Ok(if one_d { to_array1(py, out.as_slice().to_vec()).into_any() } else { to_array2(py, &out).into_any() })
}

/// Compresses a recording (n, D) at `rate` Hz to T0 samples: (dt, positions).
#[pyfunction]
#[pyo3(signature = (recording, rate, T0 = 500))]
#[allow(non_snake_case)]
fn compress<'py>(
    py: Python<'py>,
    recording: &Bound<'py, PyAny>,
    rate: f64,
    T0: usize,
) -> PyResult<(f64, Bound<'py, PyArray2<f64>>)> {
    let rec = matrix(recording, "recording")?;
    let s = py.detach(|| spline::compress(&rec, rate, T0)).map_err(error)?;
    Ok((s.dt, to_array2(py, &s.positions)))
}

/// Decompresses T samples at step dt to `rate` Hz.
#[pyfunction]
fn decompress<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    dt: f64,
    rate: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let positions = matrix(positions, "positions")?;
    let out = py.detach(|| spline::decompress(&spline::Sampled { dt, positions }, rate)).map_err(error)?;
    Ok(to_array2(py, &out))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Primitive>()?;
    m.add_function(wrap_pyfunction!(phase, m)?)?;
    m.add_function(wrap_pyfunction!(uniform_phase, m)?)?;
    m.add_function(wrap_pyfunction!(shape_basis, m)?)?;
    m.add_function(wrap_pyfunction!(phase_rate_basis, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(first_crossing, m)?)?;
    m.add_function(wrap_pyfunction!(nth_crossing, m)?)?;
    m.add_function(wrap_pyfunction!(reward, m)?)?;
    m.add_function(wrap_pyfunction!(target_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(resample, m)?)?;
    m.add_function(wrap_pyfunction!(compress, m)?)?;
    m.add_function(wrap_pyfunction!(decompress, m)?)?;
    Ok(())
}
