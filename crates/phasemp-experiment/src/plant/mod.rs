//! Plants: what executes the trajectories of a run and reports what it
//! measured.
//!
//! A run's rollouts are `theta` -> trajectory (the mode) -> execution and
//! measurement (the plant: the crossing of every target, named signals
//! such as the motors' energy) -> reward (the task, [`crate::task`];
//! docs/method.md §2.5). The plant is chosen by `rollout.kind` from a
//! registry, [`crate::registry::Registry`]: ideal tracking ([`ideal`]), the simulated elastic
//! arm ([`arm`]), the arm putting a ball ([`putt`]) and the arm throwing
//! one ([`throw`]) are built in. The
//! run, its checkpoints, the summary, the sweep and the figures never ask
//! which kind they have: what a plant adds to a run's outputs goes through
//! its [`Extension`].
//!
//! A new plant kind is one file with a type implementing [`Plant`] and a
//! [`BuildPlant`] function, plus its [`crate::registry::PlantKind`] (the
//! builder, its `sweep.csv` columns and its figures) in
//! [`crate::registry::BUILTIN_PLANTS`] (or one
//! [`crate::registry::Registry::with_kind`] line from outside this crate,
//! as the tests do; the Python package's callables register with
//! [`crate::registry::Registry::with_plant`]). Its own settings are the `[rollout.options]` table of the
//! config, read with [`PlantContext::options`].
//!
//! A plant may give the warm start a goal beyond the crossing velocity
//! ([`WarmGoal`]: the putt's launch speed).
//!
//! A robot that cannot be called from Rust drives the optimizer from the
//! outside instead, through the ask/tell interface of
//! `phasemp_core::rwr::Rwr` (see `examples/python/ask_tell.py`).

pub mod arm;
pub mod execution;
pub mod extension;
pub mod ideal;
pub mod putt;
pub mod putt_goal;
pub mod signal;
pub mod throw;

use crate::config::{ConfigError, LoadedConfig};
use crate::demonstration::Demonstration;
use crate::error::Error;
use crate::mode::AnyParam;
pub use execution::{Channel, Execution, Failure, Flags, Measured};
pub use extension::{Extension, Figure, SectionFigure, SweepColumn};
use phasemp_core::prelude::*;
use serde::de::DeserializeOwned;
pub use signal::{Signal, Signals};
use std::path::PathBuf;

/// What executes a run's trajectories and measures them. A plant reports
/// what it measured (the crossings of the run's targets, its signals); the
/// run's task ([`crate::task`]) turns that into the reward.
pub trait Plant: Send + Sync {
    /// One rollout of `theta`: its trajectory executed, the crossing of
    /// every target measured on what was executed, and the plant's
    /// signals. The plant may stop once every target has crossed, unless
    /// [`PlantContext::whole`] asked for the whole movement. Pure and
    /// callable from several threads at once.
    fn rollout(&self, theta: &[f64]) -> Measured;

    /// Executes `theta`'s whole trajectory, for the run's outputs and the
    /// summary (no early stop); errors name it `what`.
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error>;

    /// How an execution of `what` (e.g. "the final policy mean") is
    /// described in `summary.json`'s `measured_on`.
    fn describe(&self, what: &str) -> String;

    /// The names of the signals ([`signal::Signal::NAME`]) its rollouts
    /// and executions report.
    fn signals(&self) -> Vec<&'static str> {
        Vec::new()
    }

    /// Rollouts the plant flagged since the last call, by cause, resetting
    /// the counts; `None` for a plant that flags nothing.
    fn take_flags(&self) -> Option<Flags> {
        None
    }

    /// What the plant adds to a run's outputs.
    fn extension(&self) -> Option<&dyn Extension> {
        None
    }

    /// The model file the plant was built from, which a resumed run must
    /// find unchanged.
    fn model_file(&self) -> Option<&ModelFile> {
        None
    }

    /// False for a plant whose rollouts must run one at a time (a robot):
    /// the run then evaluates them on one thread, in order.
    fn parallel(&self) -> bool {
        true
    }

    /// Why the plant cannot go on (a robot gone silent), once it cannot:
    /// the run then stops with [`Error::Plant`] before saving the iteration.
    fn fault(&self) -> Option<String> {
        None
    }

    /// How the plant sends a movement to its robot, for the run's goal
    /// files ([`crate::goal`]): the robot's joint names and the points'
    /// rate. By default the recording's joint names and the trajectory's
    /// own samples.
    fn goal_form(&self) -> GoalForm {
        GoalForm::default()
    }

    /// What the warm start (`optimizer.init = "convex"`) aims at on this
    /// plant beyond the configured target, if anything.
    fn warm_goal(&self) -> Option<&dyn WarmGoal> {
        None
    }
}

/// The joint names and the rate of the points a plant sends a robot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GoalForm {
    /// The robot's names of the trajectory's joints; `None`: the recording's.
    pub joint_names: Option<Vec<String>>,
    /// Points a second; `None`: one point per sample of the trajectory.
    pub rate: Option<f64>,
}

/// A plant's goal for the warm start (docs/arm.md §5, the warm start): a quantity the
/// plant measures that the speed of the first target's joint sets (the
/// putt's launch speed), the value the task wants, and the crossing
/// velocity that closed forms say gives it. The warm start plans and
/// corrects for that velocity, then scales it by secant steps on the
/// measured quantity, each one rollout.
pub trait WarmGoal: Send + Sync {
    /// The first target's crossing velocity (every joint's) to plan for,
    /// and how it was derived (in `summary.json`'s warm start, `goal`).
    fn velocity(&self) -> (Vec<f64>, serde_json::Value);
    /// The value of the measured quantity the task wants.
    fn wanted(&self) -> f64;
    /// The quantity in what a rollout measured (`None`: not measured).
    fn measure(&self, measured: &Measured) -> Option<f64>;
    /// A second measured quantity the task wants at 0, which a one-joint
    /// shape offset around the target (`shape.around_target`) steers (the
    /// putt's aim error, rad); `None`: not measured, or none.
    fn steer(&self, _measured: &Measured) -> Option<f64> {
        None
    }
    /// How near 0 the steered quantity is near enough.
    fn steer_tolerance(&self) -> f64 {
        0.0
    }
}

/// A plant's model file and its digest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelFile {
    /// The file.
    pub path: PathBuf,
    /// [`crate::arm::file_digest`] of its bytes.
    pub digest: String,
}

/// What a plant is built from.
pub struct PlantContext<'a> {
    /// The config.
    pub loaded: &'a LoadedConfig,
    /// The demonstration.
    pub demo: &'a Demonstration,
    /// The mode: what `theta` is.
    pub param: AnyParam,
    /// The first target.
    pub target: &'a Target,
    /// Every target the rewards are measured against (the first one first).
    pub targets: &'a [Target],
    /// True when the run's task rewards the whole movement (the energy
    /// term): rollouts must not stop after the crossings.
    pub whole: bool,
}

impl PlantContext<'_> {
    /// The one target of a plant that rewards a single crossing; an error
    /// naming the plant when the config has several.
    pub fn single_target(&self, kind: &str) -> Result<&Target, ConfigError> {
        match self.targets {
            [one] => Ok(one),
            many => Err(self.loaded.error_at(
                "target",
                format!(
                    "{} targets, but rollout.kind = {kind:?} rewards one crossing; several targets need rollout.kind = \"ideal\"",
                    many.len()
                ),
            )),
        }
    }
}

impl PlantContext<'_> {
    /// The `[rollout.options]` table as the plant's settings `T` (unknown
    /// keys rejected where `T` says so, missing ones from its `Default`);
    /// errors name the key and its place in the config.
    pub fn options<T: DeserializeOwned>(&self) -> Result<T, ConfigError> {
        self.loaded.options_at("rollout.options", &self.loaded.config.rollout.options)
    }
}

impl PlantContext<'_> {
    /// An error naming the first key of `[rollout.options]`, for a plant
    /// that has no settings of its own.
    pub fn no_options(&self) -> Result<(), ConfigError> {
        self.options::<crate::config::NoOptions>().map(|_| ())
    }
}

/// Builds a plant of one kind.
pub type BuildPlant = fn(&PlantContext) -> Result<Box<dyn Plant>, Error>;
