//! Ideal tracking (the paper's Sec. V-A): the robot executes the desired
//! trajectory exactly, at the primitive's step.

use super::{Execution, Plant, PlantContext};
use crate::error::{Error, core};
use crate::experiment::AnyParam;
use crate::trajectory::Trajectory;
use phasemp_core::prelude::*;

/// Ideal tracking: `theta`'s trajectory is the execution.
pub struct Ideal {
    rollout: IdealRollout<AnyParam>,
    names: Vec<String>,
}

/// Builds the `ideal` plant.
pub fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    super::require_velocity_reward(context, "ideal")?;
    let beta = context.loaded.config.reward.beta;
    let rollout = IdealRollout::with_targets(context.param.clone(), context.targets.to_vec(), beta)
        .map_err(core("building the rollouts"))?;
    Ok(Box::new(Ideal { rollout, names: context.demo.names().to_vec() }))
}

impl Evaluator for Ideal {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        self.rollout.evaluate(theta)
    }
}

impl Plant for Ideal {
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let param = self.rollout.param();
        let positions = param.trajectory(theta).map_err(core(&format!("the trajectory of {what}")))?;
        let dt = param.dt();
        let times = (0..positions.nrows()).map(|i| i as f64 * dt).collect();
        let trajectory = Trajectory { names: self.names.clone(), times, positions };
        Ok(Execution {
            trajectory,
            dt,
            executed: false,
            channels: Vec::new(),
            outcome: self.evaluate(theta),
            energy: None,
            motors: None,
            putt: None,
        })
    }

    fn describe(&self, what: &str) -> String {
        format!("{what}'s trajectory (ideal tracking) at the primitive's step")
    }
}
