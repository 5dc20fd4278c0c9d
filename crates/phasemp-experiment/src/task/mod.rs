//! Tasks: what a run rewards. A plant executes a trajectory and reports
//! what it measured ([`Measured`]: the crossings of the run's targets and
//! its signals); the task turns that into the reward (docs/method.md §2.5).
//! The tasks are the velocity targets ([`velocity`]: one or several, any
//! crossing), the putt ([`putt`]: the ball's final distance to the hole),
//! the throw ([`throw`]: the landing point's distance to the target), a
//! value measured outside ([`measured`]: a camera's topic, or typed in at a
//! prompt), and the energy term ([`energy`]), which multiplies any task's
//! reward.
//!
//! Every plant gets every task: a task needs the crossings every plant
//! measures, and names the signal it needs beyond them, so that a plant
//! that does not report it is a config error naming the key.
//!
//! `task.kind` chooses the task from [`crate::registry::Registry`]; a new
//! kind is one file with a type implementing [`Task`] and a [`BuildTask`]
//! function, plus one registration line. Its own settings are the
//! `[task.options]` table, read with [`TaskContext::options`].

pub mod energy;
pub mod measured;
pub mod putt;
pub mod throw;
pub mod velocity;

use crate::config::{Config, ConfigError, LoadedConfig, NoOptions};
use crate::error::Error;
use crate::mode::AnyParam;
use crate::plant::{Extension, Measured, Plant, Signal};
use phasemp_core::prelude::*;

/// What turns a rollout's measurements into its reward.
pub trait Task: Send + Sync {
    /// The outcome (reward, status, crossings) of a rollout that measured
    /// `measured` (taken whole: the crossings move into the outcome); a
    /// failed measurement scores 0.
    fn score(&self, measured: Measured) -> Outcome;

    /// Whether `measured` is a success by the task's own test, the one
    /// `optimizer.stop` counts (default: never).
    fn succeeded(&self, _measured: &Measured) -> bool {
        false
    }

    /// What success means, for the summary; `None` for a task that never
    /// succeeds (the default).
    fn success(&self) -> Option<String> {
        None
    }

    /// `measured` scored, with [`Task::succeeded`] in the outcome.
    fn outcome(&self, measured: Measured) -> Outcome {
        let succeeded = self.succeeded(&measured);
        Outcome { succeeded, ..self.score(measured) }
    }

    /// What the task adds to a run's outputs.
    fn extension(&self) -> Option<&dyn Extension> {
        None
    }

    /// False for a task that scores rollouts one at a time (a person
    /// typing in each reward): the run then evaluates them on one thread,
    /// in order, and saves each in its checkpoint.
    fn parallel(&self) -> bool {
        true
    }

    /// Why the task cannot score any more rollouts (no value came at its
    /// prompt), once it cannot: the run then stops with its checkpoint
    /// before saving the rollout.
    fn fault(&self) -> Option<String> {
        None
    }
}

/// What a task is built from: the config, the targets and the plant the
/// run executes on.
pub struct TaskContext<'a> {
    /// The config.
    pub loaded: &'a LoadedConfig,
    /// Every target, the first one first.
    pub targets: &'a [Target],
    /// The mode (its initial mean is the original movement).
    pub param: &'a AnyParam,
    /// The run's plant.
    pub plant: &'a dyn Plant,
}

/// Builds a task of one kind.
pub type BuildTask = fn(&TaskContext) -> Result<Box<dyn Task>, Error>;

impl TaskContext<'_> {
    /// The `[task.options]` table as the task's settings `T` (unknown keys
    /// rejected where `T` says so, missing ones from its `Default`); errors
    /// name the key and its place in the config.
    pub fn options<T: serde::de::DeserializeOwned>(&self) -> Result<T, ConfigError> {
        self.loaded.options_at("task.options", &self.loaded.config.task.options)
    }

    /// An error naming the first key of `[task.options]`, for a task that
    /// has no settings of its own.
    pub fn no_options(&self) -> Result<(), ConfigError> {
        self.options::<NoOptions>().map(|_| ())
    }

    /// An error at `key` unless the plant reports the signal `S`.
    pub fn require<S: Signal>(&self, key: &str, value: impl std::fmt::Display) -> Result<(), Error> {
        let reports = self.plant.signals();
        if reports.contains(&S::NAME) {
            return Ok(());
        }
        let kind = &self.loaded.config.rollout.kind;
        let has = if reports.is_empty() { "none".to_string() } else { reports.join(", ") };
        let message = format!(
            "is {value}, which needs {} (signal \"{}\"); rollout.kind = \"{kind}\" reports {has}",
            S::DESCRIPTION,
            S::NAME
        );
        Err(self.loaded.error_at(key, message).into())
    }
}

/// True when the config's task rewards the whole movement, so that
/// rollouts must not stop after the crossings (the energy term).
pub fn rewards_whole_movement(config: &Config) -> bool {
    config.task.energy_weight > 0.0
}

/// `task` with the energy term when `task.energy_weight > 0`.
pub fn with_energy(context: &TaskContext, task: Box<dyn Task>) -> Result<Box<dyn Task>, Error> {
    if context.loaded.config.task.energy_weight > 0.0 {
        return Ok(Box::new(energy::Energy::build(context, task)?));
    }
    Ok(task)
}
