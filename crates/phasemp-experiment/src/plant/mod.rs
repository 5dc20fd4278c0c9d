//! Plants: what executes the trajectories of a run and reports what
//! happened.
//!
//! A run's rollouts are `theta` -> trajectory (the mode) -> execution (the
//! plant) -> crossing and reward (docs/method.md §2.5). The plant is chosen
//! by `rollout.kind` from a registry, [`Plants`]: ideal tracking
//! ([`ideal`]) and the simulated elastic arm ([`arm`]) are built in. The
//! run, its checkpoints, the summary and the files never ask which kind
//! they have: everything they need is in the [`Plant`] trait.
//!
//! A new plant kind is one file with a type implementing [`Plant`] and a
//! [`BuildPlant`] function, plus one line in [`Plants::builtin`] (or
//! [`Plants::with`] from outside this crate, as the tests and the Python
//! package do). Its own settings are the `[rollout.options]` table of the
//! config, read with [`PlantContext::options`].
//!
//! A robot that cannot be called from Rust drives the optimizer from the
//! outside instead, through the ask/tell interface of
//! `phasemp_core::rwr::Rwr` (see `examples/python/ask_tell.py`).

pub mod arm;
pub mod ideal;
pub mod putt;

use crate::config::{ConfigError, LoadedConfig};
use crate::error::Error;
use crate::experiment::{AnyParam, Demonstration};
use crate::trajectory::Trajectory;
use biorob_sim::FlagCounts;
use nalgebra::DMatrix;
use phasemp_core::prelude::*;
use serde::de::DeserializeOwned;
use std::path::PathBuf;
use std::sync::Arc;

/// What executes a run's trajectories. An [`Evaluator`]: `evaluate(theta)`
/// is one rollout (it may stop early once the reward is known), pure and
/// callable from several threads at once.
pub trait Plant: Evaluator + Send {
    /// Executes `theta`'s whole trajectory, for the run's outputs and the
    /// summary (no early stop); errors name it `what`.
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error>;

    /// How an execution of `what` (e.g. "the final policy mean") is
    /// described in `summary.json`'s `measured_on`.
    fn describe(&self, what: &str) -> String;

    /// Rollouts the plant flagged since the last call, by cause, resetting
    /// the counts; `None` for a plant that flags nothing.
    fn take_flags(&self) -> Option<FlagCounts> {
        None
    }

    /// The model file the plant was built from, which a resumed run must
    /// find unchanged.
    fn model_file(&self) -> Option<&ModelFile> {
        None
    }

    /// The putt the plant executes, for a plant with a ball and a hole.
    fn putt(&self) -> Option<&biorob_sim::golf::Putt> {
        None
    }

    /// For a plant with a ball: the ball's path (time, x, y, z) when
    /// `theta` is putted as in a rollout.
    fn ball_path(&self, _theta: &[f64]) -> Option<Result<Vec<[f64; 4]>, Error>> {
        None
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

/// One whole execution of a trajectory.
#[derive(Debug, Clone)]
pub struct Execution {
    /// The joint positions as executed, one row a sample, with their times.
    pub trajectory: Trajectory,
    /// The step of its samples, s: what velocities are measured with.
    pub dt: f64,
    /// True when the plant did not follow the desired trajectory exactly (a
    /// simulated or real robot): the run then writes the executions as
    /// files of their own and reports how the initial policy executed.
    pub executed: bool,
    /// More signals to write beside the positions in MCAP files, on topics
    /// of their own (the arm's motor angles and torques).
    pub channels: Vec<Channel>,
    /// Crossing and reward measured on this execution.
    pub outcome: Outcome,
    /// What the motors spent, for a plant with motors.
    pub energy: Option<biorob_sim::Energy>,
    /// For a plant with motors, one row a sample: each motor's torque
    /// (`tau_<joint>`, N m), then its positive work so far (`work_<joint>`,
    /// J); the run writes it as `motors_<execution>.csv`.
    pub motors: Option<Trajectory>,
    /// What the ball did, for a plant with a ball.
    pub putt: Option<biorob_sim::golf::PuttResult>,
}

/// A signal an execution carries besides the joint positions.
#[derive(Debug, Clone)]
pub struct Channel {
    /// Its MCAP topic; the run's `output.topic` must differ.
    pub topic: &'static str,
    /// Its values (`JointState.position`), one row a sample.
    pub trajectory: Trajectory,
    /// `JointState.effort`, one row a sample, if any.
    pub effort: Option<DMatrix<f64>>,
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
        let table = self.loaded.config.rollout.options.clone();
        toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| {
            let message = e.message().trim_end().to_string();
            let key = message
                .split('`')
                .nth(1)
                .filter(|_| message.starts_with("unknown field"))
                .map_or("rollout.options".to_string(), |k| format!("rollout.options.{k}"));
            self.loaded.error_at(&key, message)
        })
    }
}

/// Builds a plant of one kind.
pub type BuildPlant = fn(&PlantContext) -> Result<Box<dyn Plant>, Error>;

/// Rejects a reward that needs what a plant without motors or a ball
/// cannot measure (`kind`: the plant's name, for the message).
pub fn require_velocity_reward(context: &PlantContext, kind: &str) -> Result<(), Error> {
    let r = &context.loaded.config.reward;
    if r.kind == crate::config::RewardKind::Putt {
        let message =
            format!("is \"putt\", but \"{kind}\" rollouts have no ball: use rollout.kind = \"putt\"");
        return Err(context.loaded.error_at("reward.kind", message).into());
    }
    if r.energy_weight > 0.0 {
        let message = format!(
            "is {}, but \"{kind}\" rollouts report no motor energy: use rollout.kind = \"arm\" or \"putt\"",
            r.energy_weight
        );
        return Err(context.loaded.error_at("reward.energy_weight", message).into());
    }
    Ok(())
}

/// A plant builder that may hold state of its own (e.g. a Python callable).
type Builder = Arc<dyn Fn(&PlantContext) -> Result<Box<dyn Plant>, Error> + Send + Sync>;

/// The plant kinds a run can use, by their `rollout.kind` name.
#[derive(Clone)]
pub struct Plants(Vec<(String, Builder)>);

impl Plants {
    /// The built-in kinds: `ideal`, `arm` and `putt`.
    pub fn builtin() -> Self {
        Self(Vec::new()).with("ideal", ideal::build).with("arm", arm::build).with("putt", putt::build)
    }

    /// These kinds and `kind` (replacing a kind of that name), built by
    /// `build`.
    pub fn with(
        mut self,
        kind: &str,
        build: impl Fn(&PlantContext) -> Result<Box<dyn Plant>, Error> + Send + Sync + 'static,
    ) -> Self {
        self.0.retain(|(k, _)| k != kind);
        self.0.push((kind.to_string(), Arc::new(build)));
        self
    }

    /// The kind names.
    pub fn kinds(&self) -> Vec<&str> {
        self.0.iter().map(|(k, _)| k.as_str()).collect()
    }

    /// Builds the plant `rollout.kind` names; an unknown kind is a config
    /// error listing the known ones.
    pub fn build(&self, context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
        let kind = &context.loaded.config.rollout.kind;
        match self.0.iter().find(|(k, _)| k == kind) {
            Some((_, build)) => build(context),
            None => {
                let known = self.kinds().iter().map(|k| format!("\"{k}\"")).collect::<Vec<_>>().join(", ");
                let message = format!("is \"{kind}\", expected one of {known}");
                Err(context.loaded.error_at("rollout.kind", message).into())
            }
        }
    }
}

impl Default for Plants {
    fn default() -> Self {
        Self::builtin()
    }
}

impl std::fmt::Debug for Plants {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Plants").field(&self.kinds()).finish()
    }
}
