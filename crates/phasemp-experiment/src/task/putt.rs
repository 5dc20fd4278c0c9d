//! The golf task (docs/arm.md §5): a holed ball earns 1, any other
//! `exp(-beta_distance d)` for its final distance `d` to the hole.

use super::velocity::Velocity;
use super::{Task, TaskContext};
use crate::error::Error;
use crate::plant::Measured;
use biorob_sim::golf::PuttResult;
use phasemp_core::prelude::*;
use serde::Deserialize;

/// `[task.options]` of the putt.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PuttOptions {
    /// `beta_distance`, 1/m. Default 2: a putt 0.35 m short earns 1/2.
    pub beta_distance: f64,
}

impl Default for PuttOptions {
    fn default() -> Self {
        Self { beta_distance: 2.0 }
    }
}

/// Rewards the ball's final distance to the hole; the status and the
/// crossings are the velocity task's.
#[derive(Debug, Clone)]
pub struct Putt {
    velocity: Velocity,
    beta_distance: f64,
}

/// The putt task of `[task.options]`; the plant must report the ball's
/// roll.
pub fn build(context: &TaskContext) -> Result<Box<dyn Task>, Error> {
    context.require::<PuttResult>("task.kind", "\"putt\"")?;
    let options: PuttOptions = context.options()?;
    let beta_distance = options.beta_distance;
    if !(beta_distance.is_finite() && beta_distance > 0.0) {
        let message = format!("is {beta_distance}, expected a finite number > 0");
        return Err(context.loaded.error_at("task.options.beta_distance", message).into());
    }
    Ok(Box::new(Putt { velocity: Velocity::of(context), beta_distance }))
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

    fn succeeded(&self, measured: &Measured) -> bool {
        measured.signals.get::<PuttResult>().is_some_and(PuttResult::holed)
    }

    fn success(&self) -> Option<String> {
        Some("the ball holed".into())
    }
}
