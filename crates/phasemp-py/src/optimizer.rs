//! Reward-weighted regression and CMA-ES with ask/tell, for rollouts anywhere.

use crate::convert::{to_array1, to_array2, vector};
use crate::error;
use numpy::{PyArray1, PyArray2};
use phasemp_core::cmaes::{self, CmaesSettings};
use phasemp_core::optimizer::{AskTell, Optimizer as Inner};
use phasemp_core::rwr::{self, Bounds, IterationStats, RwrSettings};
use pyo3::PyClass;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The feasible set from the optional Python arguments; `None` when none is given.
fn bounds(
    p: usize,
    lower: Option<&Bound<'_, PyAny>>,
    upper: Option<&Bound<'_, PyAny>>,
    integer: Option<Vec<bool>>,
) -> PyResult<Option<Bounds>> {
    if lower.is_none() && upper.is_none() && integer.is_none() {
        return Ok(None);
    }
    let unbounded = Bounds::unbounded(p);
    Ok(Some(Bounds {
        lower: lower.map(|l| vector(l, "lower")).transpose()?.unwrap_or(unbounded.lower),
        upper: upper.map(|u| vector(u, "upper")).transpose()?.unwrap_or(unbounded.upper),
        integer: integer.unwrap_or(unbounded.integer),
    }))
}

/// An iteration's statistics as a dict (`step_size` for CMA-ES only).
fn stats_dict<'py>(py: Python<'py>, s: &IterationStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("iteration", s.iteration)?;
    d.set_item("mean_reward", s.mean_reward)?;
    d.set_item("std_reward", s.std_reward)?;
    d.set_item("max_reward", s.max_reward)?;
    d.set_item("zero_rewards", s.zero_rewards)?;
    d.set_item("policy_mean_reward", s.policy_mean_reward)?;
    d.set_item("updated", s.updated)?;
    d.set_item("jitter", s.jitter)?;
    d.set_item("best_reward", s.best_reward)?;
    if let Some(sigma) = s.step_size {
        d.set_item("step_size", sigma)?;
    }
    Ok(d)
}

/// What Rwr and Cmaes share: ask/tell, the mean and the samples'
/// covariance, the best sample, the state. Their base class.
#[pyclass(module = "phasemp_rs", subclass)]
pub struct Optimizer {
    inner: Inner,
}

#[pymethods]
impl Optimizer {
    /// The projected samples of this iteration, (samples, P). Asking again
    /// before tell() returns the same samples.
    fn ask<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(to_array2(py, &self.inner.ask().map_err(error)?))
    }

    /// Updates the search distribution with one reward per asked sample
    /// (finite, >= 0; higher is better); mean_reward, if given, is the
    /// reward of projected_mean() and only reported. Returns the
    /// iteration's statistics (step_size: CMA-ES's new sigma).
    #[pyo3(signature = (rewards, mean_reward = None))]
    fn tell<'py>(
        &mut self,
        py: Python<'py>,
        rewards: &Bound<'py, PyAny>,
        mean_reward: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let rewards = vector(rewards, "rewards")?;
        let s = self.inner.tell(&rewards, mean_reward).map_err(error)?;
        stats_dict(py, &s)
    }

    /// The mean of the search distribution.
    #[getter]
    fn mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_array1(py, self.inner.mean().as_slice().to_vec())
    }

    /// The samples' covariance, (P, P): RWR's Sigma, CMA-ES's sigma^2 C.
    #[getter]
    fn cov<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array2(py, &self.inner.sample_cov())
    }

    /// Completed iterations.
    #[getter]
    fn iteration(&self) -> usize {
        self.inner.iteration()
    }

    /// The best sample so far: None or (theta, reward, iteration).
    #[getter]
    fn best<'py>(&self, py: Python<'py>) -> Option<(Bound<'py, PyArray1<f64>>, f64, usize)> {
        self.inner.best().map(|b| (to_array1(py, b.theta.clone()), b.reward, b.iteration))
    }

    /// The mean projected onto the feasible set.
    fn projected_mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_array1(py, self.inner.projected_mean())
    }

    /// The whole optimizer state as a JSON string (Rwr.from_state or
    /// Cmaes.from_state reads it back).
    fn state(&self) -> String {
        match &self.inner {
            Inner::Rwr(o) => o.to_json(),
            Inner::Cmaes(o) => o.to_json(),
        }
    }

    fn __repr__(&self) -> String {
        let o = &self.inner;
        let (p, samples, iteration) = (o.mean().len(), o.samples(), o.iteration());
        match o {
            Inner::Rwr(_) => format!("Rwr(parameters={p}, samples={samples}, iteration={iteration})"),
            Inner::Cmaes(c) => {
                format!(
                    "Cmaes(parameters={p}, samples={samples}, iteration={iteration}, sigma={})",
                    c.sigma()
                )
            }
        }
    }
}

/// `inner` as an instance of the subclass `T` of Optimizer.
fn instance<T: PyClass<BaseType = Optimizer>>(inner: Inner, subclass: T) -> PyClassInitializer<T> {
    PyClassInitializer::from(Optimizer { inner }).add_subclass(subclass)
}

/// Reward-weighted regression over a Gaussian policy N(mean, cov).
///
/// ask() gives the projected samples of an iteration, (samples, P); run
/// them anywhere and tell(rewards) updates the policy. state() /
/// Rwr.from_state() checkpoint it; a resumed run is bit-identical.
#[pyclass(module = "phasemp_rs", extends = Optimizer)]
pub struct Rwr;

#[pymethods]
impl Rwr {
    #[new]
    #[pyo3(signature = (mean, cov_diag, samples, seed, lower = None, upper = None, integer = None, min_variance = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        mean: &Bound<'_, PyAny>,
        cov_diag: &Bound<'_, PyAny>,
        samples: usize,
        seed: u64,
        lower: Option<&Bound<'_, PyAny>>,
        upper: Option<&Bound<'_, PyAny>>,
        integer: Option<Vec<bool>>,
        min_variance: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        let mean = vector(mean, "mean")?;
        let p = mean.len();
        let mut settings = RwrSettings::new(mean, vector(cov_diag, "cov_diag")?, samples, seed);
        settings.min_variance = min_variance;
        settings.bounds = bounds(p, lower, upper, integer)?;
        Ok(instance(Inner::Rwr(settings.check().map_err(error)?), Self))
    }

    /// The optimizer saved by state().
    #[staticmethod]
    fn from_state(py: Python<'_>, state: &str) -> PyResult<Py<Self>> {
        Py::new(py, instance(Inner::Rwr(rwr::Rwr::from_json(state).map_err(error)?), Self))
    }
}

/// CMA-ES over N(mean, sigma^2 C), ranked by reward (highest first).
///
/// The same ask/tell, bounds and state() / Cmaes.from_state() as Rwr;
/// cov_diag is the diagonal of the initial C and sigma the initial step
/// size (the first samples have covariance sigma^2 diag(cov_diag)).
#[pyclass(module = "phasemp_rs", extends = Optimizer)]
pub struct Cmaes;

#[pymethods]
impl Cmaes {
    #[new]
    #[pyo3(signature = (mean, cov_diag, samples, seed, lower = None, upper = None, integer = None, sigma = 1.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        mean: &Bound<'_, PyAny>,
        cov_diag: &Bound<'_, PyAny>,
        samples: usize,
        seed: u64,
        lower: Option<&Bound<'_, PyAny>>,
        upper: Option<&Bound<'_, PyAny>>,
        integer: Option<Vec<bool>>,
        sigma: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        let mean = vector(mean, "mean")?;
        let p = mean.len();
        let mut settings = CmaesSettings::new(mean, vector(cov_diag, "cov_diag")?, samples, seed);
        settings.sigma = sigma;
        settings.bounds = bounds(p, lower, upper, integer)?;
        Ok(instance(Inner::Cmaes(settings.check().map_err(error)?), Self))
    }

    /// The covariance matrix C, (P, P).
    #[getter]
    fn cov_matrix<'py>(slf: PyRef<'_, Self>, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array2(py, cmaes_of(&slf).cov())
    }

    /// The step size sigma.
    #[getter]
    fn sigma(slf: PyRef<'_, Self>) -> f64 {
        cmaes_of(&slf).sigma()
    }

    /// The evolution paths (p_sigma, p_c).
    #[getter]
    fn paths<'py>(
        slf: PyRef<'_, Self>,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (ps, pc) = cmaes_of(&slf).paths();
        (to_array1(py, ps.as_slice().to_vec()), to_array1(py, pc.as_slice().to_vec()))
    }

    /// The optimizer saved by state().
    #[staticmethod]
    fn from_state(py: Python<'_>, state: &str) -> PyResult<Py<Self>> {
        Py::new(py, instance(Inner::Cmaes(cmaes::Cmaes::from_json(state).map_err(error)?), Self))
    }
}

/// The CMA-ES inside a Cmaes (which only CMA-ES constructors make).
fn cmaes_of<'a>(slf: &'a PyRef<'_, Cmaes>) -> &'a cmaes::Cmaes {
    match &slf.as_ref().inner {
        Inner::Cmaes(c) => c,
        Inner::Rwr(_) => unreachable!("a Cmaes is made only with a CMA-ES inside"),
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Optimizer>()?;
    m.add_class::<Rwr>()?;
    m.add_class::<Cmaes>()
}
