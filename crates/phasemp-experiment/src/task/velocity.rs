//! The paper's task: the crossing velocity of every target, rewarded by
//! eq. (7) over all of them (docs/method.md §2.5).

use super::{Task, TaskContext};
use crate::plant::Measured;
use phasemp_core::prelude::*;

/// Rewards the crossing velocities against the targets.
#[derive(Debug, Clone)]
pub struct Velocity {
    targets: Vec<Target>,
    beta: f64,
}

impl Velocity {
    /// The velocity task of the run's targets and `reward.beta`.
    pub fn build(context: &TaskContext) -> Self {
        Self { targets: context.targets.to_vec(), beta: context.loaded.config.reward.beta }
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
