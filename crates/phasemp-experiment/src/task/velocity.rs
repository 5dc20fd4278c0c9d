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
}

/// The velocity task of the run; it has no options.
pub fn build(context: &TaskContext) -> Result<Box<dyn Task>, Error> {
    context.no_options()?;
    Ok(Box::new(Velocity::of(context)))
}

impl Velocity {
    /// The velocity task of the run's targets and `task.beta`.
    pub fn of(context: &TaskContext) -> Self {
        Self { targets: context.targets.to_vec(), beta: context.loaded.config.task.beta }
    }
}

impl Task for Velocity {
    fn score(&self, measured: Measured) -> Outcome {
        match measured.crossings {
            Ok(crossings) => Outcome::from_crossings(crossings, &self.targets, self.beta),
            Err(failure) => failure.outcome(),
        }
    }
}
