//! A Python callable as a run's plant: `run_experiment(..., plants={"sim":
//! execute})` with `rollout.kind = "sim"` in the config. The callable gets
//! the desired trajectory and returns what the robot or simulator executed;
//! the crossing and the reward are measured on that, as on the arm.

use crate::convert::{matrix, to_array2};
use nalgebra::DMatrix;
use phasemp_core::prelude::*;
use phasemp_experiment::error::Error;
use phasemp_experiment::experiment::AnyParam;
use phasemp_experiment::plant::{Execution, Plant, PlantContext, Plants};
use phasemp_experiment::trajectory::Trajectory;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::sync::Arc;

/// The built-in plants and one per entry of `plants` (kind -> callable).
pub fn plants(plants: Option<&Bound<'_, PyDict>>) -> PyResult<Plants> {
    let mut registry = Plants::builtin();
    for (kind, callback) in plants.into_iter().flat_map(|d| d.iter()) {
        let kind: String =
            kind.extract().map_err(|_| crate::error("plants: keys must be plant kind names"))?;
        if !callback.is_callable() {
            return Err(crate::error(format!(
                "plants[{kind:?}]: expected a callable (positions, dt) -> positions"
            )));
        }
        let callback = Arc::new(callback.unbind());
        let name = kind.clone();
        registry = registry.with(&kind, move |context| build(context, &name, callback.clone()));
    }
    Ok(registry)
}

/// A plant that hands every trajectory to a Python callable.
struct PyPlant {
    kind: String,
    callback: Arc<Py<PyAny>>,
    param: AnyParam,
    targets: Vec<Target>,
    beta: f64,
    names: Vec<String>,
}

fn build(context: &PlantContext, kind: &str, callback: Arc<Py<PyAny>>) -> Result<Box<dyn Plant>, Error> {
    phasemp_experiment::plant::require_velocity_reward(context, kind)?;
    Ok(Box::new(PyPlant {
        kind: kind.to_string(),
        callback,
        param: context.param.clone(),
        targets: context.targets.to_vec(),
        beta: context.loaded.config.reward.beta,
        names: context.demo.names().to_vec(),
    }))
}

impl PyPlant {
    /// The executed positions of `theta`'s trajectory and their step.
    fn run(&self, theta: &[f64]) -> Result<(DMatrix<f64>, f64), String> {
        let desired = self.param.trajectory(theta).map_err(|e| e.to_string())?;
        let dt = self.param.dt();
        let (q, step) = Python::attach(|py| -> PyResult<(DMatrix<f64>, f64)> {
            let result = self.callback.call1(py, (to_array2(py, &desired), dt))?;
            let result = result.bind(py);
            match result.cast::<PyTuple>() {
                Ok(pair) if pair.len() == 2 => {
                    Ok((matrix(&pair.get_item(0)?, "the plant's positions")?, pair.get_item(1)?.extract()?))
                }
                _ => Ok((matrix(result, "the plant's positions")?, dt)),
            }
        })
        .map_err(|e| format!("plant {:?}: {e}", self.kind))?;
        if q.ncols() != desired.ncols() || !(step.is_finite() && step > 0.0) {
            return Err(format!(
                "plant {:?} returned {} joints at a step of {step} s; expected {} joints and a step > 0",
                self.kind,
                q.ncols(),
                desired.ncols()
            ));
        }
        Ok((q, step))
    }

    fn outcome(&self, q: &DMatrix<f64>, dt: f64) -> Outcome {
        if q.iter().any(|x| !x.is_finite()) {
            return Outcome::non_finite();
        }
        let crossings: Result<Vec<_>, _> = self.targets.iter().map(|t| t.crossing_on(q, dt)).collect();
        match crossings {
            Ok(crossings) => Outcome::from_crossings(crossings, &self.targets, self.beta),
            Err(e) => Outcome::failed(e),
        }
    }
}

impl Evaluator for PyPlant {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        match self.run(theta) {
            Ok((q, dt)) => self.outcome(&q, dt),
            Err(e) => Outcome::failed(e),
        }
    }
}

impl Plant for PyPlant {
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let (positions, dt) = self.run(theta).map_err(|e| Error::Usage(format!("executing {what}: {e}")))?;
        let outcome = self.outcome(&positions, dt);
        let times = (0..positions.nrows()).map(|i| i as f64 * dt).collect();
        let trajectory = Trajectory { names: self.names.clone(), times, positions };
        Ok(Execution {
            trajectory,
            dt,
            executed: true,
            channels: Vec::new(),
            outcome,
            energy: None,
            motors: None,
            putt: None,
        })
    }

    fn describe(&self, what: &str) -> String {
        format!("{what} executed by the Python plant {:?}", self.kind)
    }
}
