//! `[output]`: where and how results are written.

use super::{ConfigError, LoadedConfig};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Run directory; default `runs/<config file name without .toml>` in the
    /// current directory. `--out` overrides it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dir: Option<PathBuf>,
    /// MCAP topic of the written trajectories. Default `/joint_states`.
    pub topic: String,
    /// Draw the SVG figures. Default true.
    pub figures: bool,
    /// Most bytes the settings may make a run hold at once (`crate::bounds`).
    /// Default 4 GiB. Not written to a run's config at its default.
    #[serde(skip_serializing_if = "is_default_memory_limit")]
    pub memory_limit: u64,
}

fn is_default_memory_limit(x: &u64) -> bool {
    *x == DEFAULT_MEMORY_LIMIT
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            dir: None,
            topic: crate::trajectory::DEFAULT_TOPIC.into(),
            figures: true,
            memory_limit: DEFAULT_MEMORY_LIMIT,
        }
    }
}

/// Default `output.memory_limit`, bytes: 4 GiB.
pub const DEFAULT_MEMORY_LIMIT: u64 = 4 << 30;

impl LoadedConfig {
    pub(super) fn check_output(&self) -> Result<(), ConfigError> {
        let o = &self.config.output;
        self.require(!o.topic.is_empty(), "output.topic", "expected a topic name such as \"/joint_states\"")?;
        self.require(o.memory_limit > 0, "output.memory_limit", "is 0, expected a number of bytes > 0")
    }
}
