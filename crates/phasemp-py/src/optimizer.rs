//! Reward-weighted regression with ask/tell, for rollouts anywhere.

use crate::convert::{to_array1, to_array2, vector};
use crate::error;
use numpy::{PyArray1, PyArray2};
use phasemp_core::rwr::{self, Bounds, RwrSettings};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Reward-weighted regression over a Gaussian policy N(mean, cov).
///
/// ask() gives the projected samples of an iteration, (samples, P); run
/// them anywhere and tell(rewards) updates the policy. state() /
/// Rwr.from_state() checkpoint it; a resumed run is bit-identical.
#[pyclass(module = "phasemp_rs")]
pub struct Rwr {
    inner: rwr::Rwr,
}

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
    ) -> PyResult<Self> {
        let mean = vector(mean, "mean")?;
        let p = mean.len();
        let mut settings = RwrSettings::new(mean, vector(cov_diag, "cov_diag")?, samples, seed);
        settings.min_variance = min_variance;
        if lower.is_some() || upper.is_some() || integer.is_some() {
            let unbounded = Bounds::unbounded(p);
            settings.bounds = Some(Bounds {
                lower: lower.map(|l| vector(l, "lower")).transpose()?.unwrap_or(unbounded.lower),
                upper: upper.map(|u| vector(u, "upper")).transpose()?.unwrap_or(unbounded.upper),
                integer: integer.unwrap_or(unbounded.integer),
            });
        }
        Ok(Self { inner: settings.check().map_err(error)? })
    }

    /// The projected samples of this iteration, (samples, P). Asking again
    /// before tell() returns the same samples.
    fn ask<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(to_array2(py, &self.inner.ask().map_err(error)?))
    }

    /// Updates the policy with one reward per asked sample (finite, >= 0);
    /// mean_reward, if given, is the reward of projected_mean() and only
    /// reported. Returns the iteration's statistics.
    #[pyo3(signature = (rewards, mean_reward = None))]
    fn tell<'py>(
        &mut self,
        py: Python<'py>,
        rewards: &Bound<'py, PyAny>,
        mean_reward: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let rewards = vector(rewards, "rewards")?;
        let s = self.inner.tell(&rewards, mean_reward).map_err(error)?;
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
        Ok(d)
    }

    /// The policy mean.
    #[getter]
    fn mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_array1(py, self.inner.mean().as_slice().to_vec())
    }

    /// The policy covariance, (P, P).
    #[getter]
    fn cov<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array2(py, self.inner.cov())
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

    /// The policy mean projected onto the feasible set.
    fn projected_mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_array1(py, self.inner.projected_mean())
    }

    /// The whole optimizer state as a JSON string.
    fn state(&self) -> String {
        self.inner.to_json()
    }

    /// The optimizer saved by state().
    #[staticmethod]
    fn from_state(state: &str) -> PyResult<Self> {
        Ok(Self { inner: rwr::Rwr::from_json(state).map_err(error)? })
    }

    fn __repr__(&self) -> String {
        format!(
            "Rwr(parameters={}, samples={}, iteration={})",
            self.inner.mean().len(),
            self.inner.samples(),
            self.inner.iteration()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Rwr>()
}
