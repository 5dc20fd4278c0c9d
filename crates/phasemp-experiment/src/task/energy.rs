//! The energy term (docs/arm.md §5): any task's reward times
//! `exp(-energy_weight W / W_0)`, `W` the motors' positive work over the
//! whole movement, `W_0` the original movement's.

use super::{Task, TaskContext};
use crate::error::Error;
use crate::plant::Measured;
use crate::plant::signal::MotorEnergy;
use phasemp_core::prelude::*;

/// A task whose reward is scaled by the energy the motors spent.
pub struct Energy {
    task: Box<dyn Task>,
    weight: f64,
    /// The original movement's positive work `W_0`, J.
    baseline: f64,
}

impl Energy {
    /// `task` with the energy term of `task.energy_weight`; the plant
    /// must report the motors' energy, and `W_0` is measured on its
    /// execution of the original movement (`mu_0`).
    pub fn build(context: &TaskContext, task: Box<dyn Task>) -> Result<Self, Error> {
        let weight = context.loaded.config.task.energy_weight;
        context.require::<MotorEnergy>("task.energy_weight", weight)?;
        let what = "the original movement (mu_0)";
        let original = context.plant.execute(&context.param.initial_mean(), what)?;
        let baseline = original.measured.signals.get::<MotorEnergy>().map(MotorEnergy::total_positive_work);
        match baseline {
            Some(w) if w.is_finite() && w > 0.0 => Ok(Self { task, weight, baseline: w }),
            w => Err(Error::Plant {
                what: "measuring the energy term's baseline".into(),
                message: format!(
                    "the original movement's positive work is {} J, expected > 0",
                    w.map_or("not reported".to_string(), |w| w.to_string())
                ),
            }),
        }
    }

    /// The factor of an execution that spent `energy`.
    pub fn factor(&self, energy: &MotorEnergy) -> f64 {
        (-self.weight * energy.total_positive_work() / self.baseline).exp()
    }
}

impl Task for Energy {
    fn score(&self, measured: Measured) -> Outcome {
        let factor = measured.signals.get::<MotorEnergy>().map(|e| self.factor(e));
        let mut outcome = self.task.score(measured);
        if let Some(factor) = factor {
            outcome.reward *= factor;
        }
        outcome
    }

    fn succeeded(&self, measured: &Measured) -> bool {
        self.task.succeeded(measured)
    }

    fn success(&self) -> Option<String> {
        self.task.success()
    }
}
