//! Trajectory files by format: MCAP ([`crate::mcap_io`]), rosbag2
//! directories of MCAP files, and CSV ([`crate::csv_io`]), chosen by the
//! path's extension (a directory with `metadata.yaml` is a bag).

use crate::atomic::Durability;
use crate::trajectory::{
    ReadOptions, ReadReport, Reading, TimeSource, TimeUsed, Trajectory, TrajectoryError, check_names,
};
use std::path::Path;

/// The file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// MCAP with `sensor_msgs/msg/JointState` messages.
    Mcap,
    /// CSV with a `time,<joints>` header.
    Csv,
}

impl Format {
    /// The format of `path` by its extension.
    pub fn of(path: &Path) -> Result<Self, TrajectoryError> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("mcap") => Ok(Self::Mcap),
            Some("csv") => Ok(Self::Csv),
            _ => Err(TrajectoryError::UnknownFormat(path.to_path_buf())),
        }
    }
}

/// Reads a trajectory from `path` (MCAP messages on `topic`, a rosbag2
/// directory's, or CSV): every joint, times as [`TimeSource::Auto`] takes
/// them.
pub fn read(path: &Path, topic: &str) -> Result<Trajectory, TrajectoryError> {
    Ok(read_with(path, &ReadOptions { topic, joints: &[], time: TimeSource::Auto })?.trajectory)
}

/// Reads a recording from `path` as `options` say, with what the reading
/// found. The MCAP readers pick `options.joints` from every message and
/// skip the messages that lack one; a CSV's columns are selected after.
pub fn read_with(path: &Path, options: &ReadOptions) -> Result<Reading, TrajectoryError> {
    let reading = if path.is_dir() && path.join("metadata.yaml").exists() {
        crate::mcap_io::read_bag(path, options)?
    } else {
        let format = Format::of(path).map_err(|e| match path.is_dir() {
            true => TrajectoryError::Mcap {
                path: path.to_path_buf(),
                message: "a directory without metadata.yaml, so no rosbag2 bag (`ros2 bag record` writes \
                          metadata.yaml beside the bag's .mcap files)"
                    .into(),
            },
            false => e,
        })?;
        match format {
            Format::Mcap => crate::mcap_io::read_with(path, options)?,
            Format::Csv => {
                let trajectory = crate::csv_io::read(path)?;
                let messages = trajectory.len();
                let report = ReadReport { time: TimeUsed::Csv, files: 1, messages, ..ReadReport::default() };
                Reading { trajectory: trajectory.select(options.joints, path)?, report }
            }
        }
    };
    check_names(&reading.trajectory.names, path)?;
    Ok(reading)
}

/// Writes `trajectory` to `path` atomically (MCAP on `topic`, or CSV).
pub fn write(path: &Path, topic: &str, trajectory: &Trajectory) -> Result<(), TrajectoryError> {
    write_with(path, topic, trajectory, Durability::Synced)
}

/// [`write`] with `durability`.
pub fn write_with(
    path: &Path,
    topic: &str,
    trajectory: &Trajectory,
    durability: Durability,
) -> Result<(), TrajectoryError> {
    check_names(&trajectory.names, path)?;
    match Format::of(path)? {
        Format::Mcap => crate::mcap_io::write_with(path, topic, trajectory, durability),
        Format::Csv => {
            crate::csv_io::check_writable(trajectory, path)?;
            Ok(crate::csv_io::write(path, trajectory, durability)?)
        }
    }
}
