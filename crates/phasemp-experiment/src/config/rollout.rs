//! `[rollout]`: the plant that executes the trajectories.

use super::{ConfigError, LoadedConfig};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// `[rollout]`: the plant that executes the trajectories
/// (`crate::plant`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RolloutConfig {
    /// The plant kind: `ideal` (default, perfect tracking) or `arm` (the
    /// simulated elastic arm), or a kind registered by the program.
    pub kind: String,
    /// The plant's model file (MJCF for `arm`, whose default is
    /// [`DEFAULT_MODEL`]: `../data/biorob.xml`, the shipped model, seen from
    /// a config in `experiments/`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<PathBuf>,
    /// The plant's own settings (`[rollout.options]`), read by the plant.
    #[serde(skip_serializing_if = "toml::Table::is_empty")]
    pub options: toml::Table,
}

impl Default for RolloutConfig {
    fn default() -> Self {
        Self { kind: "ideal".into(), model: None, options: toml::Table::new() }
    }
}

/// Default arm model file, relative to the config's directory.
pub const DEFAULT_MODEL: &str = "../data/biorob.xml";

impl LoadedConfig {
    pub(super) fn check_rollout(&self) -> Result<(), ConfigError> {
        let kind = &self.config.rollout.kind;
        self.require(!kind.is_empty(), "rollout.kind", "expected a plant kind such as \"ideal\"")
    }
}
