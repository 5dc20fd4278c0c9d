//! `[task]`: what a run rewards, and the `[reward]` table of earlier configs.

use super::{ConfigError, LoadedConfig};
use serde::{Deserialize, Serialize};

/// `[task]`: what a run rewards. `kind` names a registered task
/// (`crate::registry`): the paper's velocity targets, `velocity`, R =
/// exp(-beta ||v - v*||) (eq. 7), or `putt`, the ball's final distance to
/// the hole (docs/arm.md §5); `[task.options]` holds the kind's own
/// settings, which the task reads and checks. With `energy_weight > 0` the
/// reward is multiplied by `exp(-energy_weight W / W_0)` for the motors'
/// positive work `W` over the whole movement and `W_0` that of the original
/// movement. Keys left at their defaults are not written to a run's
/// `config.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskConfig {
    /// What is rewarded. Default `velocity`.
    #[serde(skip_serializing_if = "is_velocity")]
    pub kind: String,
    /// `beta` of the velocity reward (eq. 7), which also scores the
    /// original movement in `summary.json`. Default 10.
    pub beta: f64,
    /// Weight of the energy term. Default 0 (no energy term).
    #[serde(skip_serializing_if = "is_zero")]
    pub energy_weight: f64,
    /// `[task.options]`: the kind's own settings; empty by default.
    #[serde(skip_serializing_if = "toml::Table::is_empty")]
    pub options: toml::Table,
}

/// The task kind of the paper.
pub const VELOCITY_TASK: &str = "velocity";

fn is_velocity(kind: &str) -> bool {
    kind == VELOCITY_TASK
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self { kind: VELOCITY_TASK.into(), beta: 10.0, energy_weight: 0.0, options: toml::Table::new() }
    }
}

/// Where each key of the `[reward]` table of earlier configs went.
pub(super) const MOVED_REWARD_KEYS: [(&str, &str); 4] = [
    ("kind", "task.kind"),
    ("beta", "task.beta"),
    ("energy_weight", "task.energy_weight"),
    ("beta_distance", "task.options.beta_distance"),
];

/// The error for a config that still has a `[reward]` table: the first
/// key, with where it is now.
pub(super) fn moved_reward_table(source: &str) -> Option<(String, String)> {
    let doc = toml::de::DeTable::parse(source).ok()?;
    let (_, reward) = doc.get_ref().iter().find(|(k, _)| k.get_ref().as_ref() == "reward")?;
    let first = match reward.get_ref() {
        toml::de::DeValue::Table(t) => t.iter().next().map(|(k, _)| k.get_ref().to_string()),
        _ => None,
    };
    let moved =
        MOVED_REWARD_KEYS.iter().map(|(old, new)| format!("reward.{old} is {new}")).collect::<Vec<_>>();
    let message = format!("the [reward] table is now [task] ({})", moved.join(", "));
    Some((first.map_or("reward".into(), |k| format!("reward.{k}")), message))
}

impl LoadedConfig {
    pub(super) fn check_task(&self) -> Result<(), ConfigError> {
        let task = &self.config.task;
        self.require(!task.kind.is_empty(), "task.kind", "expected a task kind such as \"velocity\"")?;
        self.positive("task.beta", task.beta)?;
        let w = task.energy_weight;
        self.require(
            w.is_finite() && w >= 0.0,
            "task.energy_weight",
            format!("is {w}, expected a finite number >= 0"),
        )
    }
}
