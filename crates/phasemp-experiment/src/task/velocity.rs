//! The paper's task: the crossing velocity of every target, rewarded by
//! eq. (7) over all of them (docs/method.md §2.5).

use super::{Task, TaskContext};
use crate::error::Error;
use crate::plant::Measured;
use phasemp_core::prelude::*;

/// Rewards the crossing velocities against the targets.
#[derive(Debug, Clone)]
pub struct Velocity {
    targets: Vec<Target>,
    beta: f64,
    /// `optimizer.stop.target_error`.
    tolerance: f64,
}

/// The velocity task of the run; it has no options.
pub fn build(context: &TaskContext) -> Result<Box<dyn Task>, Error> {
    context.no_options()?;
    Ok(Box::new(Velocity::of(context)))
}

impl Velocity {
    /// The velocity task of the run's targets and `task.beta`.
    pub fn of(context: &TaskContext) -> Self {
        let c = &context.loaded.config;
        Self {
            targets: context.targets.to_vec(),
            beta: c.task.beta,
            tolerance: c.optimizer.stop.target_error,
        }
    }
}

impl Task for Velocity {
    fn score(&self, measured: Measured) -> Outcome {
        match measured.crossings {
            Ok(crossings) => Outcome::from_crossings(crossings, &self.targets, self.beta),
            Err(failure) => failure.outcome(),
        }
    }

    /// Every target crossed, each within the tolerance at its joint.
    fn succeeded(&self, measured: &Measured) -> bool {
        let Ok(crossings) = &measured.crossings else { return false };
        crossings.len() == self.targets.len()
            && crossings.iter().zip(&self.targets).all(|(c, t)| {
                c.as_ref().is_some_and(|c| t.joint_error(c.velocity.as_slice()) < self.tolerance)
            })
    }

    fn success(&self) -> Option<String> {
        Some(format!(
            "every target's crossing velocity within {} of it (relative, at the target's joint)",
            self.tolerance
        ))
    }
}
