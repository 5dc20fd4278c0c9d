//! Experiment configs (TOML). Every section and field is optional and has
//! the documented default (the paper's Sec. V-A multi-phase experiment);
//! unknown keys are errors. Relative paths are resolved against the
//! directory of the config file. `experiments/reference.toml` lists every
//! field with its default.
//!
//! Errors name the file, line and column of the offending value and what
//! was expected.

mod demonstration;
mod locate;
mod optimizer;
mod output;
mod phase;
mod rollout;
mod target;
mod task;

pub use demonstration::Demonstration;
pub use locate::line_column;
pub use optimizer::{
    CmaesConfig, DEFAULT_OFFSET_VARIANCE, Init, MAX_SAMPLES, Method, Mode, OptimizerConfig, StopConfig,
    VarianceConfig,
};
pub use output::{DEFAULT_MEMORY_LIMIT, OutputConfig};
pub use phase::PhaseConfig;
pub use rollout::{DEFAULT_MODEL, RolloutConfig};
pub use target::{DEFAULT_RATIO, Reference, TargetConfig, TargetVelocity, Targets};
pub use task::{TaskConfig, VELOCITY_TASK};

use locate::{integer_range, key_at, key_named_at, key_written_at, plain_types};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use task::moved_reward_table;

/// A whole experiment.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The demonstration to adapt.
    pub demonstration: Demonstration,
    /// `[primitive]`: the shape basis and fit (docs/method.md §2.2-2.3),
    /// the core's fit settings (`n` 20, `variance` 100, `ridge` 0).
    pub primitive: phasemp_core::primitive::FitSettings,
    /// The phase basis and feasible set (docs/method.md §2.4, §2.7).
    pub phase: PhaseConfig,
    /// `[shape]`: the shape offset of `optimizer.mode = "multi_phase_shape"`
    /// (docs/method.md §4.4), the core's settings (`joints` every joint,
    /// `functions` 5, `bound` 0.05 rad). Not written to a run's config at
    /// its defaults.
    #[serde(skip_serializing_if = "phasemp_core::params::ShapeOffsetSettings::is_default")]
    pub shape: phasemp_core::params::ShapeOffsetSettings,
    /// The points of interest and the velocities wanted there
    /// (docs/method.md §2.5): one `[target]` table (the paper's) or several
    /// `[[target]]` tables.
    pub target: Targets,
    /// What is rewarded: `[task]`.
    pub task: TaskConfig,
    /// Reward-weighted regression (docs/method.md §2.7).
    pub optimizer: OptimizerConfig,
    /// How a `theta` is evaluated.
    pub rollout: RolloutConfig,
    /// Where results go.
    pub output: OutputConfig,
    /// `[plan]`: how the convex phase plan is made (docs/method.md §4.1;
    /// `optimizer.init = "convex"`, `phasemp plan`), the core's plan
    /// settings with their defaults. What is planned (the fitted
    /// demonstration, the target, amplitude 1 and `[phase]`'s mode) is built
    /// where it is used: `crate::experiment::plan_problem`.
    pub plan: phasemp_core::plan::PlanSettings,
    /// The warm start from the plan (`optimizer.init = "convex"`):
    /// `phasemp_core::warm::WarmStartSettings`, whose `max_variance`
    /// defaults to the mode's `[optimizer.variance]`.
    pub warm_start: phasemp_core::warm::WarmStartSettings,
}

/// The settings of a plant or task that has none: an options table with
/// any key is an error naming it.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoOptions {}

/// A config error: where and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {message}", file.display(), place.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default())]
pub struct ConfigError {
    /// The config file.
    pub file: PathBuf,
    /// 1-based line and column, when the problem is at one place.
    pub place: Option<(usize, usize)>,
    /// What is wrong and what was expected.
    pub message: String,
}

/// A parsed and checked config with its source, for locating later errors.
#[derive(Debug, Clone)]
pub struct LoadedConfig {
    /// The config.
    pub config: Config,
    /// The file it came from.
    pub file: PathBuf,
    /// Its text.
    pub source: String,
}

impl LoadedConfig {
    /// Reads, parses and checks `file`.
    pub fn read(file: &Path) -> Result<Self, ConfigError> {
        let source = crate::input::read_text(file).map_err(|e| ConfigError {
            file: file.to_path_buf(),
            place: None,
            message: format!("cannot read the config file: {e}"),
        })?;
        Self::parse(file, source)
    }

    /// Parses and checks `source` as the text of `file`.
    pub fn parse(file: &Path, source: String) -> Result<Self, ConfigError> {
        if let Some((key, message)) = moved_reward_table(&source) {
            let unchecked = Self { config: Config::default(), file: file.to_path_buf(), source };
            return Err(unchecked.error_at(&key, message));
        }
        let config: Config = toml::from_str(&source).map_err(|e| {
            let offset = e.span().map(|s| s.start);
            let message = plain_types(e.message().trim_end());
            // A text that does not parse as TOML (a key set twice among
            // them: the span is its second place) has no parsed keys: the
            // key is the one written on the span's line, under its header.
            let key = match toml::de::DeTable::parse(&source) {
                Ok(_) => offset.and_then(|o| key_at(&source, o)),
                Err(_) => e.span().and_then(|span| key_written_at(&source, &span)),
            };
            // A wrong type at an integer key with bounds says the bounds.
            let message = match key.as_deref().and_then(integer_range) {
                Some(range) => message.replace("expected an integer >= 0", &format!("expected {range}")),
                None => message,
            };
            ConfigError {
                file: file.to_path_buf(),
                place: offset.map(|o| line_column(&source, o)),
                message: key.map_or(message.clone(), |k| format!("{k}: {message}")),
            }
        })?;
        let loaded = Self { config, file: file.to_path_buf(), source };
        loaded.check()?;
        Ok(loaded)
    }

    /// An error about the value at `key` (dotted path), located in the file
    /// if the key is there.
    pub fn error_at(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.file.clone(),
            place: self.place_of(key),
            message: format!("{key}: {}", message.into()),
        }
    }

    /// The options table at `key` (`rollout.options`, `task.options`) as
    /// the settings `T` of the plant or task that reads it (unknown keys
    /// rejected where `T` says so, missing ones from its `Default`); errors
    /// name the key and its place in the config.
    pub fn options_at<T: serde::de::DeserializeOwned>(
        &self,
        key: &str,
        table: &toml::Table,
    ) -> Result<T, ConfigError> {
        let e = match toml::Value::Table(table.clone()).try_into::<T>() {
            Ok(options) => return Ok(options),
            Err(e) => e,
        };
        // The same table read from the config's text says where the error
        // is: the key it is on (an unknown key, a value of the wrong type);
        // a text that says otherwise (a config changed after it was read)
        // does not.
        let message = e.message().trim_end();
        let located = locate::error_of::<T>(&self.source, key)
            .filter(|located| located.message().trim_end() == message)
            .and_then(|located| Some((located.span()?, message.to_string())));
        Err(match located {
            Some((span, message)) => ConfigError {
                file: self.file.clone(),
                place: Some(line_column(&self.source, span.start)),
                message: format!(
                    "{}: {message}",
                    key_named_at(&self.source, span.start).unwrap_or_else(|| key.to_string())
                ),
            },
            None => self.error_at(key, message),
        })
    }

    fn place_of(&self, key: &str) -> Option<(usize, usize)> {
        let doc = toml::de::DeTable::parse(&self.source).ok()?;
        locate::value_at(doc.get_ref(), key).map(|value| line_column(&self.source, value.span().start))
    }

    /// The directory relative paths in the config are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        crate::atomic::parent_dir(&self.file)
    }

    /// The arm model file (`rollout.model` or [`DEFAULT_MODEL`]), resolved.
    pub fn model_path(&self) -> PathBuf {
        let model = self.config.rollout.model.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_MODEL));
        self.resolve(&model)
    }

    /// The files a run of this config reads: the config itself, the
    /// demonstration and a given model file.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut inputs = vec![self.file.clone(), self.resolve(&self.config.demonstration.path)];
        inputs.extend(self.config.rollout.model.as_ref().map(|m| self.resolve(m)));
        inputs
    }

    /// `path` resolved against [`LoadedConfig::base_dir`].
    pub fn resolve(&self, path: &Path) -> PathBuf {
        if path.is_absolute() { path.to_path_buf() } else { self.base_dir().join(path) }
    }

    fn check(&self) -> Result<(), ConfigError> {
        self.check_demonstration()?;
        self.check_primitive()?;
        self.check_phase()?;
        self.check_shape()?;
        self.check_targets()?;
        self.check_task()?;
        self.check_optimizer()?;
        self.check_plan()?;
        self.check_rollout()?;
        self.check_output()
    }

    fn positive(&self, key: &str, value: f64) -> Result<(), ConfigError> {
        self.require(
            value.is_finite() && value > 0.0,
            key,
            format!("is {value}, expected a finite number > 0"),
        )
    }

    fn require(&self, ok: bool, key: &str, message: impl Into<String>) -> Result<(), ConfigError> {
        if ok { Ok(()) } else { Err(self.error_at(key, message)) }
    }

    /// The config with every default written out (and `t_min`/`t_max`
    /// resolved), as TOML: what a run directory keeps. `demonstration` and
    /// `model` are the files the run reads (the plant's model file, if it
    /// has one); any other `rollout.model` is resolved against the config.
    pub fn resolved_toml(&self, demonstration: &Path, model: Option<&Path>) -> String {
        let mut c = self.config.clone();
        let (t_min, t_max) = self.step_range();
        c.phase.t_min = Some(t_min);
        c.phase.t_max = Some(t_max);
        c.demonstration.path = demonstration.to_path_buf();
        c.output.dir = None;
        c.rollout.model = match model {
            Some(m) => Some(std::fs::canonicalize(m).unwrap_or_else(|_| m.to_path_buf())),
            None => c.rollout.model.map(|m| self.resolve(&m)),
        };
        toml::to_string(&c).expect("a config always serializes")
    }
}

#[cfg(test)]
mod tests;
