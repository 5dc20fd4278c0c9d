//! The golf task (docs/arm.md §5): a holed ball earns 1, any other
//! `exp(-beta_distance d)` for its final distance `d` to the hole.

use super::velocity::Velocity;
use super::{Task, TaskContext};
use crate::error::Error;
use crate::plant::Measured;
use biorob_sim::golf::PuttResult;
use phasemp_core::prelude::*;

/// Rewards the ball's final distance to the hole; the status and the
/// crossings are the velocity task's.
#[derive(Debug, Clone)]
pub struct Putt {
    velocity: Velocity,
    beta_distance: f64,
}

impl Putt {
    /// The putt task of `reward.beta_distance`; the plant must report the
    /// ball's roll.
    pub fn build(context: &TaskContext) -> Result<Self, Error> {
        context.require::<PuttResult>("reward.kind", "\"putt\"")?;
        let beta_distance = context.loaded.config.reward.beta_distance;
        Ok(Self { velocity: Velocity::build(context), beta_distance })
    }
}

impl Task for Putt {
    fn score(&self, measured: Measured) -> Outcome {
        let measured_crossings = measured.crossings.is_ok();
        let ball = measured.signals.get::<PuttResult>().map(|b| b.reward(self.beta_distance));
        let mut outcome = self.velocity.score(measured);
        if !measured_crossings || outcome.status == Status::NonFinite {
            return outcome;
        }
        match ball {
            Some(reward) => outcome.reward = reward,
            None => return Outcome::failed("the plant reported no ball"),
        }
        outcome
    }
}
