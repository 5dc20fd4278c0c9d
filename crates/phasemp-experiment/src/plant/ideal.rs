//! Ideal tracking (the paper's Sec. V-A): the robot executes the desired
//! trajectory exactly, at the primitive's step.

use super::{Execution, Failure, Measured, Plant, PlantContext};
use crate::error::{Error, core};
use crate::mode::AnyParam;
use crate::trajectory::Trajectory;
use phasemp_core::prelude::*;

/// Ideal tracking: `theta`'s trajectory is the execution.
pub struct Ideal {
    param: AnyParam,
    targets: Vec<Target>,
    names: Vec<String>,
}

/// Builds the `ideal` plant.
pub fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    context.no_options()?;
    let param = context.param.clone();
    for target in context.targets {
        target.check(param.joints()).map_err(core("building the rollouts"))?;
    }
    Ok(Box::new(Ideal { param, targets: context.targets.to_vec(), names: context.demo.names().to_vec() }))
}

impl Plant for Ideal {
    /// The crossings of `theta`'s trajectory, which the mode may find
    /// without computing the whole trajectory.
    fn rollout(&self, theta: &[f64]) -> Measured {
        let crossings: Result<Vec<_>, _> =
            self.targets.iter().map(|t| self.param.target_crossing(theta, t)).collect();
        let crossings =
            crossings.map_err(|e| if e.is_non_finite() { Failure::NonFinite } else { Failure::failed(e) });
        Measured { crossings, signals: Default::default() }
    }

    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let positions = self.param.trajectory(theta).map_err(core(&format!("the trajectory of {what}")))?;
        let dt = self.param.dt();
        let times = (0..positions.nrows()).map(|i| i as f64 * dt).collect();
        let trajectory = Trajectory { names: self.names.clone(), times, positions };
        let measured = self.rollout(theta);
        Ok(Execution { trajectory, dt, executed: false, channels: Vec::new(), measured })
    }

    fn describe(&self, what: &str) -> String {
        format!("{what}'s trajectory (ideal tracking) at the primitive's step")
    }
}
