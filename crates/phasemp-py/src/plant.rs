//! A Python callable as a run's plant: `run_experiment(..., plants={"sim":
//! execute})` with `rollout.kind = "sim"` in the config. The callable gets
//! the desired trajectory and returns what the robot or simulator executed;
//! the crossing of every target is measured on that, and the run's task
//! rewards it (several targets and later crossings included).

use crate::convert::{matrix, to_array2};
use nalgebra::DMatrix;
use phasemp_core::prelude::*;
use phasemp_experiment::error::Error;
use phasemp_experiment::mode::AnyParam;
use phasemp_experiment::plant::{Execution, Failure, Measured, Plant, PlantContext};
use phasemp_experiment::registry::Registry;
use phasemp_experiment::trajectory::Trajectory;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::sync::Arc;

/// The built-in plants and one per entry of `plants` (kind -> callable).
pub fn registry(plants: Option<&Bound<'_, PyDict>>) -> PyResult<Registry> {
    let mut registry = Registry::builtin();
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
        registry = registry.with_plant(&kind, move |context| build(context, &name, callback.clone()));
    }
    Ok(registry)
}

/// A plant that hands every trajectory to a Python callable.
struct PyPlant {
    kind: String,
    callback: Arc<Py<PyAny>>,
    param: AnyParam,
    targets: Vec<Target>,
    names: Vec<String>,
}

fn build(context: &PlantContext, kind: &str, callback: Arc<Py<PyAny>>) -> Result<Box<dyn Plant>, Error> {
    Ok(Box::new(PyPlant {
        kind: kind.to_string(),
        callback,
        param: context.param.clone(),
        targets: context.targets.to_vec(),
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
}

/// The callable executes; the run's task measures the reward on what it
/// returned.
impl Plant for PyPlant {
    fn rollout(&self, theta: &[f64]) -> Measured {
        match self.run(theta) {
            Ok((q, dt)) => Measured::on(&q, dt, &self.targets),
            Err(e) => Measured::failed(Failure::Failed(e)),
        }
    }

    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let (positions, dt) =
            self.run(theta).map_err(|message| Error::Plant { what: format!("executing {what}"), message })?;
        let times = (0..positions.nrows()).map(|i| i as f64 * dt).collect();
        let trajectory = Trajectory { names: self.names.clone(), times, positions };
        Ok(Execution::recorded(trajectory, dt, &self.targets))
    }

    fn describe(&self, what: &str) -> String {
        format!("{what} executed by the Python plant {:?}", self.kind)
    }
}
