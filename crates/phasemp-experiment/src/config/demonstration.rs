//! `[demonstration]`: the recording a run adapts.

use super::{ConfigError, LoadedConfig};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// `[demonstration]`: the recording, resampled to `resample` samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Demonstration {
    /// MCAP or CSV file (by extension), or a rosbag2 directory of MCAP
    /// files (`ros2 bag record -s mcap`). Default
    /// `../data/original_trajectory.mcap`: the shipped original trajectory,
    /// seen from a config in `experiments/`.
    pub path: PathBuf,
    /// Where an MCAP sample's time comes from: `auto` (the default:
    /// `header.stamp`, or the log time when no message sets its stamp),
    /// `header` or `log` (the time the recorder received the message). Not
    /// written to a run's config at its default.
    #[serde(skip_serializing_if = "is_auto")]
    pub time: crate::trajectory::TimeSource,
    /// The unit of a CSV's time column: `s` (the default), `ms`, `us` or
    /// `ns`. Not written to a run's config at its default.
    #[serde(skip_serializing_if = "is_seconds")]
    pub time_unit: crate::trajectory::TimeUnit,
    /// MCAP topic of the `sensor_msgs/msg/JointState` messages. Default `/joint_states`.
    pub topic: String,
    /// Joints to use, in this order; empty (the default) means all, in file order.
    pub joints: Vec<String>,
    /// Samples `T0` after resampling (docs/method.md §2.6). Default 500.
    pub resample: usize,
}

impl Default for Demonstration {
    fn default() -> Self {
        Self {
            path: PathBuf::from("../data/original_trajectory.mcap"),
            time: crate::trajectory::TimeSource::Auto,
            time_unit: crate::trajectory::TimeUnit::S,
            topic: crate::trajectory::DEFAULT_TOPIC.into(),
            joints: Vec::new(),
            resample: 500,
        }
    }
}

fn is_auto(t: &crate::trajectory::TimeSource) -> bool {
    *t == crate::trajectory::TimeSource::Auto
}

fn is_seconds(u: &crate::trajectory::TimeUnit) -> bool {
    *u == crate::trajectory::TimeUnit::S
}

impl LoadedConfig {
    pub(super) fn check_demonstration(&self) -> Result<(), ConfigError> {
        let d = &self.config.demonstration;
        self.require(!d.path.as_os_str().is_empty(), "demonstration.path", "expected a file name")?;
        self.require(
            !d.topic.is_empty(),
            "demonstration.topic",
            "expected a topic name such as \"/joint_states\"",
        )?;
        for (i, j) in d.joints.iter().enumerate() {
            self.require(!j.is_empty(), "demonstration.joints", "joint names must not be empty")?;
            self.require(
                !d.joints[..i].contains(j),
                "demonstration.joints",
                format!("joint {j:?} is listed twice"),
            )?;
        }
        self.require(
            d.resample >= 2 && d.resample <= 1_000_000,
            "demonstration.resample",
            format!("is {}, expected an integer from 2 to 1000000", d.resample),
        )
    }
}
