//! A reward measured outside (the paper's camera; docs/robot.md §6): each
//! rollout's reward, or a distance turned into the reward as the putt's
//! `exp(-beta_distance d)`, comes from outside the plant: from the plant's
//! [`Measurement`] signal (the ROS 2 plant's `measure_topic`), or from a
//! [`Prompt`] (`phasemp optimize --interactive`: a person types it in).
//! The status and the crossings are the velocity task's.

use super::velocity::Velocity;
use super::{Task, TaskContext};
use crate::error::Error;
use crate::plant::{Measured, Signal, Signals};
use phasemp_core::prelude::*;
use serde::Deserialize;
use std::sync::Mutex;

/// The task's kind, `task.kind = "measured"`.
pub const KIND: &str = "measured";

/// A value measured outside the plant after one execution (a camera's
/// distance of the ball to the hole), in the units of `task.options.what`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement(pub f64);

impl Signal for Measurement {
    const NAME: &'static str = "measurement";
    const DESCRIPTION: &'static str = "a value measured outside after each execution";
}

/// What the measured value is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum What {
    /// The reward itself, in `[0, 1]`.
    Reward,
    /// A distance `d >= 0` (m), rewarded `exp(-beta_distance d)`.
    Distance,
}

impl What {
    /// How the value is described to the person typing it in.
    fn describe(self) -> &'static str {
        match self {
            What::Reward => "the reward, 0 to 1",
            What::Distance => "the distance, m (0 or more)",
        }
    }
}

/// `[task.options]` of `task.kind = "measured"`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasuredOptions {
    /// What the value is.
    pub what: What,
    /// `beta_distance` of a distance, 1/m.
    pub beta_distance: f64,
    /// Seconds the prompt waits for a value (`--interactive`).
    pub timeout: f64,
}

impl Default for MeasuredOptions {
    fn default() -> Self {
        Self { what: What::Distance, beta_distance: 2.0, timeout: 600.0 }
    }
}

impl MeasuredOptions {
    /// The first bad option, naming its key.
    fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.beta_distance.is_finite() && self.beta_distance > 0.0) {
            return Err((
                "beta_distance",
                format!("is {}, expected a finite number > 0", self.beta_distance),
            ));
        }
        if !(self.timeout.is_finite() && self.timeout > 0.0) {
            return Err(("timeout", format!("is {}, expected a number of seconds > 0", self.timeout)));
        }
        Ok(())
    }

    /// `value` as a reward, or why it cannot be one.
    pub fn reward(&self, value: f64) -> Result<f64, String> {
        match self.what {
            What::Reward if (0.0..=1.0).contains(&value) => Ok(value),
            What::Reward => Err(format!("{value} is not a reward: expected a number from 0 to 1")),
            What::Distance if value >= 0.0 && value.is_finite() => Ok((-self.beta_distance * value).exp()),
            What::Distance => Err(format!("{value} is not a distance: expected a finite number >= 0")),
        }
    }
}

/// Where a person types in the value of each rollout.
pub trait Prompt: Send + Sync {
    /// Asks for the value of the execution just finished, described as
    /// `what`, for at most `timeout` s; `accept` checks a typed value (an
    /// error message makes the prompt ask again). `Err`: no value came
    /// (end of input, the timeout), with why.
    fn ask(
        &self,
        what: &str,
        timeout: f64,
        accept: &dyn Fn(f64) -> Result<(), String>,
    ) -> Result<f64, String>;
}

/// Where the values come from.
enum Source {
    /// The plant's [`Measurement`] signal.
    Signal,
    /// A person at the prompt.
    Prompt(Box<dyn Prompt>),
}

/// Rewards the value measured outside for each rollout.
pub struct MeasuredTask {
    velocity: Velocity,
    options: MeasuredOptions,
    source: Source,
    /// Why the values stopped coming (the prompt's end of input or
    /// timeout), once they did: the run then stops.
    fault: Mutex<Option<String>>,
}

/// The task with values from the plant's [`Measurement`] signal.
pub fn build(context: &TaskContext) -> Result<Box<dyn Task>, Error> {
    context.require::<Measurement>("task.kind", format!("{KIND:?} without --interactive"))?;
    build_with(context, Source::Signal)
}

/// The task with values typed in at `prompt` (`--interactive`).
pub fn build_with_prompt(context: &TaskContext, prompt: Box<dyn Prompt>) -> Result<Box<dyn Task>, Error> {
    build_with(context, Source::Prompt(prompt))
}

fn build_with(context: &TaskContext, source: Source) -> Result<Box<dyn Task>, Error> {
    let options: MeasuredOptions = context.options()?;
    if let Err((key, message)) = options.check() {
        return Err(context.loaded.error_at(&format!("task.options.{key}"), message).into());
    }
    let task = MeasuredTask { velocity: Velocity::of(context), options, source, fault: Mutex::new(None) };
    Ok(Box::new(task))
}

impl MeasuredTask {
    /// The reward of the value measured for the execution of `signals`,
    /// or why there is none.
    fn measured_reward(&self, signals: &Signals) -> Result<f64, String> {
        match &self.source {
            Source::Signal => match signals.get::<Measurement>() {
                Some(m) => self.options.reward(m.0),
                None => Err("the plant reported no measurement".into()),
            },
            Source::Prompt(prompt) => {
                if let Some(fault) = self.fault() {
                    return Err(format!("not asked: {fault}"));
                }
                let what = self.options.what.describe();
                let accept = |v: f64| self.options.reward(v).map(|_| ());
                match prompt.ask(what, self.options.timeout, &accept) {
                    Ok(value) => self.options.reward(value),
                    Err(why) => {
                        self.fault.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(why.clone());
                        Err(why)
                    }
                }
            }
        }
    }
}

impl Task for MeasuredTask {
    /// A rollout that executed (crossed or not) is rewarded by its value;
    /// one that failed or went non-finite is the velocity task's, and no
    /// value is asked for it.
    fn score(&self, measured: Measured) -> Outcome {
        let executed = measured.crossings.is_ok();
        let signals = measured.signals.clone();
        let mut outcome = self.velocity.score(measured);
        if !executed || outcome.status == Status::NonFinite {
            return outcome;
        }
        match self.measured_reward(&signals) {
            Ok(reward) => outcome.reward = reward,
            Err(why) => return Outcome::failed(why),
        }
        outcome
    }

    fn parallel(&self) -> bool {
        matches!(self.source, Source::Signal)
    }

    fn fault(&self) -> Option<String> {
        self.fault.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_distance_is_rewarded_by_its_exponential_and_a_reward_is_itself() {
        let distance = MeasuredOptions { what: What::Distance, beta_distance: 2.0, timeout: 1.0 };
        assert_eq!(distance.reward(0.0), Ok(1.0));
        assert_eq!(distance.reward(0.35), Ok((-0.7f64).exp()));
        assert!(distance.reward(-0.1).unwrap_err().contains("not a distance"));
        assert!(distance.reward(f64::INFINITY).is_err());
        let reward = MeasuredOptions { what: What::Reward, ..distance };
        assert_eq!(reward.reward(0.25), Ok(0.25));
        assert!(reward.reward(1.5).unwrap_err().contains("expected a number from 0 to 1"));
        assert!(reward.reward(f64::NAN).is_err());
        let bad = MeasuredOptions { beta_distance: 0.0, ..distance };
        assert_eq!(bad.check().unwrap_err().0, "beta_distance");
        let bad = MeasuredOptions { timeout: f64::NAN, ..distance };
        assert_eq!(bad.check().unwrap_err().0, "timeout");
    }
}
