//! The throwing task (docs/arm.md §6): `exp(-beta_distance d)` of the
//! distance `d` from the ball's landing point to the target; a ball that
//! did not land earns 0.

use super::velocity::Velocity;
use super::{Task, TaskContext};
use crate::error::Error;
use crate::plant::Measured;
use biorob_sim::throw::Flight;
use phasemp_core::prelude::*;
use serde::Deserialize;

/// `[task.options]` of the throw.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThrowTaskOptions {
    /// `beta_distance`, 1/m. Default 2: landing 0.35 m off earns 1/2.
    pub beta_distance: f64,
}

impl Default for ThrowTaskOptions {
    fn default() -> Self {
        Self { beta_distance: 2.0 }
    }
}

/// Rewards the landing point's distance to the target; the status and the
/// crossings are the velocity task's.
#[derive(Debug, Clone)]
pub struct ThrowTask {
    velocity: Velocity,
    beta_distance: f64,
}

/// The throw task of `[task.options]`; the plant must report the ball's
/// flight.
pub fn build(context: &TaskContext) -> Result<Box<dyn Task>, Error> {
    context.require::<Flight>("task.kind", "\"throw\"")?;
    let options: ThrowTaskOptions = context.options()?;
    let beta_distance = options.beta_distance;
    if !(beta_distance.is_finite() && beta_distance > 0.0) {
        let message = format!("is {beta_distance}, expected a finite number > 0");
        return Err(context.loaded.error_at("task.options.beta_distance", message).into());
    }
    Ok(Box::new(ThrowTask { velocity: Velocity::of(context), beta_distance }))
}

impl Task for ThrowTask {
    fn score(&self, measured: Measured) -> Outcome {
        let measured_crossings = measured.crossings.is_ok();
        let flight = measured.signals.get::<Flight>().map(|f| f.reward(self.beta_distance));
        let mut outcome = self.velocity.score(measured);
        if !measured_crossings || outcome.status == Status::NonFinite {
            return outcome;
        }
        match flight {
            Some(reward) => outcome.reward = reward,
            None => return Outcome::failed("the plant reported no flight"),
        }
        outcome
    }
}
