//! Joint trajectories as files: MCAP (`sensor_msgs/msg/JointState` on a
//! topic, CDR) and CSV (`time,<joint names>`), chosen by file extension.

use crate::atomic::{Durability, IoError};
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};

/// A recorded or generated joint trajectory: sample `i` of every joint at
/// `times[i]` seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Joint names, one per column.
    pub names: Vec<String>,
    /// Sample times in seconds, strictly increasing.
    pub times: Vec<f64>,
    /// Joint positions in rad, one row a sample, one column a joint.
    pub positions: DMatrix<f64>,
}

/// Why a trajectory file could not be read or used. Every variant names the
/// file, and where it applies the place in it.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// The file could not be opened or read.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The extension is neither `.mcap` nor `.csv`.
    #[error("{}: unknown trajectory format (expected a .mcap or .csv file)", .0.display())]
    UnknownFormat(PathBuf),
    /// A malformed CSV file.
    #[error("{}:{line}{}: {message}", path.display(), column.map(|c| format!(":{c}")).unwrap_or_default())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (field), if the problem is in one field.
        column: Option<usize>,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A truncated or corrupt MCAP file, or a message that does not decode.
    #[error("{}: {message}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        message: String,
    },
    /// No messages on the requested topic.
    #[error("{}: no messages on topic {topic} (topics in the file: {available})", path.display())]
    MissingTopic {
        /// The file.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
        /// The topics that are there.
        available: String,
    },
    /// A requested joint is not in the file.
    #[error("{}: no joint named {joint:?} (joints in the file: {available})", path.display())]
    MissingJoint {
        /// The file.
        path: PathBuf,
        /// The joint asked for.
        joint: String,
        /// The joints that are there.
        available: String,
    },
    /// Joint names that are empty or repeated.
    #[error("{}: {message}", path.display())]
    JointNames {
        /// The file.
        path: PathBuf,
        /// Which name, and the names.
        message: String,
    },
    /// The samples are unusable as a recording at a fixed rate.
    #[error("{}: {message}", path.display())]
    Samples {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Joint names must be non-empty and distinct: a file that phasemp wrote
/// must read back, and a joint must be selectable by its name.
pub fn check_names(names: &[String], path: &Path) -> Result<(), TrajectoryError> {
    let bad = |message: String| Err(TrajectoryError::JointNames { path: path.to_path_buf(), message });
    if let Some(i) = names.iter().position(|n| n.is_empty()) {
        return bad(format!("joint {} has an empty name (names: {})", i + 1, names.join(", ")));
    }
    if let Some((i, name)) = names.iter().enumerate().find(|(i, n)| names[..*i].contains(n)) {
        return bad(format!("joint {} repeats the name {name:?} (names: {})", i + 1, names.join(", ")));
    }
    Ok(())
}

/// Positions must be finite: both readers refuse a NaN or infinite angle.
pub(crate) fn check_positions(trajectory: &Trajectory) -> Result<(), String> {
    let q = &trajectory.positions;
    match (0..q.nrows())
        .flat_map(|i| (0..q.ncols()).map(move |j| (i, j)))
        .find(|&(i, j)| !q[(i, j)].is_finite())
    {
        Some((i, j)) => Err(format!(
            "sample {}: position of {} is {}; positions must be finite",
            i + 1,
            trajectory.names[j],
            q[(i, j)]
        )),
        None => Ok(()),
    }
}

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

/// Default MCAP topic of joint trajectories.
pub const DEFAULT_TOPIC: &str = "/joint_states";

/// Reads a trajectory from `path` (MCAP messages on `topic`, or CSV).
pub fn read(path: &Path, topic: &str) -> Result<Trajectory, TrajectoryError> {
    let trajectory = match Format::of(path)? {
        Format::Mcap => crate::mcap_io::read(path, topic),
        Format::Csv => crate::csv_io::read(path),
    }?;
    check_names(&trajectory.names, path)?;
    Ok(trajectory)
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

impl Trajectory {
    /// A trajectory sampled at `rate` Hz from time 0.
    pub fn at_rate(names: Vec<String>, positions: DMatrix<f64>, rate: f64) -> Self {
        let times = (0..positions.nrows()).map(|i| i as f64 / rate).collect();
        Self { names, times, positions }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// The columns of `joints`, in that order (all of them when empty).
    pub fn select(&self, joints: &[String], path: &Path) -> Result<Trajectory, TrajectoryError> {
        if joints.is_empty() {
            return Ok(self.clone());
        }
        let columns = joints
            .iter()
            .map(|j| {
                self.names.iter().position(|n| n == j).ok_or_else(|| TrajectoryError::MissingJoint {
                    path: path.to_path_buf(),
                    joint: j.clone(),
                    available: self.names.join(", "),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let positions = DMatrix::from_fn(self.len(), columns.len(), |i, j| self.positions[(i, columns[j])]);
        Ok(Trajectory { names: joints.to_vec(), times: self.times.clone(), positions })
    }

    /// The sampling rate in Hz, checking that the samples are equally spaced
    /// (every interval within 1% of the mean) and that there are at least two.
    pub fn rate(&self, path: &Path) -> Result<f64, TrajectoryError> {
        let bad = |message: String| TrajectoryError::Samples { path: path.to_path_buf(), message };
        let n = self.len();
        if n < 2 {
            return Err(bad(format!("{n} samples, expected at least 2")));
        }
        let mean = (self.times[n - 1] - self.times[0]) / (n - 1) as f64;
        for (i, w) in self.times.windows(2).enumerate() {
            let step = w[1] - w[0];
            if step.is_nan() || step <= 0.0 {
                return Err(bad(format!("sample {} is not later than the one before it", i + 2)));
            }
            if (step - mean).abs() > 0.01 * mean {
                return Err(bad(format!(
                    "samples are not equally spaced: sample {} comes {step} s after the one before, \
                     the mean interval is {mean} s (resample the recording to a fixed rate)",
                    i + 2
                )));
            }
        }
        Ok(1.0 / mean)
    }

    /// Finite-difference joint velocities (central inside, one-sided at the
    /// ends), as written into `JointState.velocity`.
    pub fn velocities(&self) -> DMatrix<f64> {
        let (n, d) = self.positions.shape();
        let q = &self.positions;
        let t = &self.times;
        DMatrix::from_fn(n, d, |i, j| {
            if n < 2 {
                return 0.0;
            }
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (q[(b, j)] - q[(a, j)]) / (t[b] - t[a])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Trajectory {
        let q = DMatrix::from_fn(5, 2, |i, j| (i * 10 + j) as f64);
        Trajectory::at_rate(vec!["a".into(), "b".into()], q, 10.0)
    }

    #[test]
    fn select_reorders_and_reports_missing_joints() {
        let t = sample();
        let s = t.select(&["b".into(), "a".into()], Path::new("x.csv")).unwrap();
        assert_eq!(s.positions[(3, 0)], 31.0);
        assert_eq!(s.positions[(3, 1)], 30.0);
        let e = t.select(&["c".into()], Path::new("x.csv")).unwrap_err().to_string();
        assert_eq!(e, "x.csv: no joint named \"c\" (joints in the file: a, b)");
    }

    #[test]
    fn rate_requires_equal_spacing() {
        let mut t = sample();
        assert!((t.rate(Path::new("x")).unwrap() - 10.0).abs() < 1e-9);
        t.times[3] += 0.05;
        let e = t.rate(Path::new("x")).unwrap_err().to_string();
        assert!(e.contains("sample 4"), "{e}");
    }

    #[test]
    fn velocities_are_exact_on_a_line() {
        let v = sample().velocities();
        assert!(v.iter().all(|x| (x - 100.0).abs() < 1e-9));
    }

    #[test]
    fn files_with_repeated_or_empty_joint_names_are_never_written() {
        let dir = tempfile::tempdir().unwrap();
        for names in [["a", "a"], ["a", ""]] {
            let t = Trajectory { names: names.map(String::from).to_vec(), ..sample() };
            for file in ["t.mcap", "t.csv"] {
                let path = dir.path().join(file);
                let e = write(&path, DEFAULT_TOPIC, &t).unwrap_err();
                assert!(matches!(e, TrajectoryError::JointNames { .. }), "{e}");
                assert!(e.to_string().contains("joint 2"), "{e}");
                assert!(!path.exists());
            }
        }
    }
}
