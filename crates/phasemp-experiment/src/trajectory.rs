//! Joint trajectories as files: MCAP (`sensor_msgs/msg/JointState` on a
//! topic, CDR), a rosbag2 directory of MCAP files, and CSV (`time,<joint
//! names>`), chosen by file extension; and how a recording's samples lie in
//! time ([`Timing`]: increasing, in seconds, equally spaced or not, gaps).

use crate::atomic::IoError;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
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
    /// The extension is neither `.mcap` nor `.csv` (and it is no directory).
    #[error("{}: unknown trajectory format (expected a .mcap or .csv file, or a rosbag2 directory)", .0.display())]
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

/// Default MCAP topic of joint trajectories.
pub const DEFAULT_TOPIC: &str = "/joint_states";

/// How a recording is read: the `[demonstration]` keys a reader needs.
#[derive(Debug, Clone, Copy)]
pub struct ReadOptions<'a> {
    /// MCAP topic of the `JointState` messages.
    pub topic: &'a str,
    /// Joints to take, in this order (every joint when empty).
    pub joints: &'a [String],
    /// Where an MCAP sample's time comes from.
    pub time: TimeSource,
}

/// Where an MCAP sample's time comes from (`demonstration.time`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeSource {
    /// `header.stamp` when the messages set it (any stamp not zero), the
    /// log time when every stamp is zero (a driver that leaves it unset).
    #[default]
    Auto,
    /// `header.stamp`: when the sensor sampled.
    Header,
    /// The MCAP log time: when the recorder received the message.
    Log,
}

/// Where the sample times of a reading came from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeUsed {
    /// `header.stamp`.
    #[default]
    Header,
    /// The MCAP log time.
    Log,
    /// A CSV's time column.
    Csv,
}

/// A recording as read, with what the reader found.
#[derive(Debug, Clone)]
pub struct Reading {
    /// The samples (the chosen joints, in their order), times as read.
    pub trajectory: Trajectory,
    /// What was read and skipped.
    pub report: ReadReport,
}

/// What reading a demonstration found: the `read` section of the summary's
/// `demonstration`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReadReport {
    /// Where the sample times came from: `header`, `log` or `csv`.
    pub time: TimeUsed,
    /// Files read (a rosbag2 directory's MCAP files; 1 otherwise).
    pub files: usize,
    /// Messages on the topic (rows of a CSV).
    pub messages: usize,
    /// Messages skipped because they lack a chosen joint (e.g. a gripper
    /// publishing its own joint on the same topic).
    pub skipped: usize,
    /// Median interval between samples, s.
    pub median_interval: f64,
    /// Whether the samples are equally spaced to the rounding of their
    /// times ([`Timing::equally_spaced`]).
    pub equally_spaced: bool,
    /// Intervals longer than [`GAP_FACTOR`] median intervals, in time order
    /// (at most [`MAX_GAPS`]; `gap_count` counts them all).
    pub gaps: Vec<Gap>,
    /// How many such gaps there are.
    pub gap_count: usize,
}

/// An interval between two samples longer than [`GAP_FACTOR`] median
/// intervals: messages lost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// The sample before the gap, 1-based.
    pub sample: usize,
    /// Its time, s from the first sample.
    pub time: f64,
    /// The interval to the next sample, s.
    pub length: f64,
}

/// An interval counts as a gap when it exceeds this many median
/// intervals. One lost message makes an interval of 2 (give or take the
/// jitter, a few percent), which a real robot's recording has now and
/// then and the spline bridges; two lost in a row make 3. 2.5 lies between
/// with a margin of a quarter of an interval for jitter either way.
pub const GAP_FACTOR: f64 = 2.5;

/// Gaps listed in a [`ReadReport`]; the rest are only counted.
pub const MAX_GAPS: usize = 100;

/// The longest median interval accepted as seconds: 0.5 s, a rate of 2 Hz.
/// No recorder samples a movement more slowly (joint-state broadcasters
/// run at 50 Hz to 1 kHz), while times in milliseconds of a recording at
/// 2 Hz to 2 kHz, or in microseconds or nanoseconds of any rate below
/// 2 MHz, give a median interval above it.
pub const MAX_INTERVAL: f64 = 0.5;

/// A unit of a CSV's time column (`demonstration.time_unit`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeUnit {
    /// Seconds.
    #[default]
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
    /// Nanoseconds.
    Ns,
}

impl TimeUnit {
    /// The unit in seconds.
    pub fn seconds(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
            TimeUnit::Ns => 1e-9,
        }
    }

    /// Its name in a config.
    pub fn name(self) -> &'static str {
        match self {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
            TimeUnit::Ns => "ns",
        }
    }

    /// The unit whose reading of `interval` gives a joint-state rate (2 Hz
    /// to 100 kHz), the smallest first; `None` when none does.
    fn plausible_for(interval: f64) -> Option<TimeUnit> {
        [TimeUnit::Ms, TimeUnit::Us, TimeUnit::Ns]
            .into_iter()
            .find(|u| (1e-5..=MAX_INTERVAL).contains(&(interval * u.seconds())))
    }
}

/// How a recording's samples lie in time.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// The mean interval, s: `(t_last - t_first) / (n - 1)`.
    pub mean: f64,
    /// The median interval, s.
    pub median: f64,
    /// Every sample within the rounding of its time of the grid `t_first +
    /// i mean` ([`Timing::TOLERANCE`]): the recording is resampled on its
    /// index grid (`spline::compress`), which is then its real times.
    pub equally_spaced: bool,
    /// Intervals longer than [`GAP_FACTOR`] median intervals.
    pub gaps: Vec<Gap>,
}

impl Timing {
    /// How far from the grid a sample of an equally spaced recording may
    /// be: a millionth of an interval, or 2 ns (times stored in whole
    /// nanoseconds are rounded by up to 0.5 ns, and so is the first).
    pub fn tolerance(mean: f64) -> f64 {
        (1e-6 * mean).max(2e-9)
    }
}

/// A rate in Hz to a thousandth, as a message gives it.
fn hertz(rate: f64) -> f64 {
    if rate.abs() >= 1e-3 { (rate * 1e3).round() / 1e3 } else { rate }
}

/// A unit's name in words.
fn unit_word(unit: TimeUnit) -> &'static str {
    match unit {
        TimeUnit::S => "seconds",
        TimeUnit::Ms => "milliseconds",
        TimeUnit::Us => "microseconds",
        TimeUnit::Ns => "nanoseconds",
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

    /// How the samples lie in time: at least two, at finite and strictly
    /// increasing times, whose median interval is at most [`MAX_INTERVAL`]
    /// (longer ones are times in another unit than seconds: the error names
    /// the unit that fits and `unit_fix`, how to say it).
    pub fn timing(&self, path: &Path, unit_fix: &str) -> Result<Timing, TrajectoryError> {
        let bad = |message: String| TrajectoryError::Samples { path: path.to_path_buf(), message };
        let (n, t) = (self.len(), &self.times);
        if n < 2 {
            return Err(bad(format!("{n} samples, expected at least 2")));
        }
        if let Some(i) = (0..n).find(|&i| !t[i].is_finite() || (i > 0 && t[i] <= t[i - 1])) {
            return Err(bad(if i == 0 || !t[i].is_finite() {
                format!("sample {} is at {} s; times must be finite", i + 1, t[i])
            } else {
                format!(
                    "sample {} is at {} s, sample {} before it at {} s: times must increase (a time that goes back or repeats)",
                    i + 1,
                    t[i],
                    i,
                    t[i - 1]
                )
            }));
        }
        let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let intervals = steps.clone();
        steps.sort_unstable_by(f64::total_cmp);
        let median = if steps.len() % 2 == 1 {
            steps[steps.len() / 2]
        } else {
            (steps[steps.len() / 2 - 1] + steps[steps.len() / 2]) / 2.0
        };
        if median > MAX_INTERVAL {
            let unit = TimeUnit::plausible_for(median)
                .map_or("no unit that gives a rate from 2 Hz to 100 kHz".into(), |u| {
                    format!("{} ({} Hz if they are)", unit_word(u), hertz(1.0 / (median * u.seconds())))
                });
            return Err(bad(format!(
                "the median interval between samples is {median} s ({} Hz), slower than any joint-state \
                 recording (at most {MAX_INTERVAL} s); the times look like {unit}: {unit_fix}",
                hertz(1.0 / median)
            )));
        }
        let mean = (t[n - 1] - t[0]) / (n - 1) as f64;
        let tolerance = Timing::tolerance(mean);
        let equally_spaced = (0..n).all(|i| (t[i] - t[0] - i as f64 * mean).abs() <= tolerance);
        let gaps = intervals
            .iter()
            .enumerate()
            .filter(|(_, step)| **step > GAP_FACTOR * median)
            .map(|(i, step)| Gap { sample: i + 1, time: t[i] - t[0], length: *step })
            .collect();
        Ok(Timing { mean, median, equally_spaced, gaps })
    }

    /// The trajectory with its times read in `unit` (seconds from then on).
    pub fn in_unit(mut self, unit: TimeUnit) -> Self {
        if unit != TimeUnit::S {
            let s = unit.seconds();
            self.times.iter_mut().for_each(|t| *t *= s);
        }
        self
    }

    /// The sampling rate in Hz, checking that the samples are equally spaced
    /// (every interval within 1% of the mean), that there are at least two,
    /// and that their times are in seconds ([`Trajectory::timing`]).
    pub fn rate(&self, path: &Path) -> Result<f64, TrajectoryError> {
        let bad = |message: String| TrajectoryError::Samples { path: path.to_path_buf(), message };
        let timing = self.timing(path, "write the file's times in seconds")?;
        let mean = timing.mean;
        for (i, w) in self.times.windows(2).enumerate() {
            let step = w[1] - w[0];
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
    use crate::formats::write;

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

    fn at_times(times: &[f64]) -> Trajectory {
        let q = DMatrix::from_fn(times.len(), 1, |i, _| i as f64);
        Trajectory { names: vec!["a".into()], times: times.to_vec(), positions: q }
    }

    #[test]
    fn a_gap_is_an_interval_over_two_and_a_half_median_ones() {
        // Intervals of 1 ms, one of 2.49 ms (a message lost, with jitter)
        // and one of 2.51 ms: only the second is a gap, named by the sample
        // before it (1-based) and its time from the first.
        let mut times = vec![10.0];
        for step in [1.0, 1.0, 2.49, 1.0, 1.0, 2.51, 1.0, 1.0] {
            times.push(times.last().unwrap() + step * 1e-3);
        }
        let timing = at_times(&times).timing(Path::new("x"), "fix").unwrap();
        assert!((timing.median - 1e-3).abs() < 1e-12);
        assert!(!timing.equally_spaced);
        assert_eq!(timing.gaps.len(), 1, "{:?}", timing.gaps);
        let gap = timing.gaps[0];
        assert_eq!(gap.sample, 6);
        assert_eq!(gap.time, times[5] - times[0]);
        assert_eq!(gap.length, times[6] - times[5]);
    }

    #[test]
    fn equal_spacing_allows_the_rounding_of_nanosecond_times_only() {
        // 480 Hz in whole nanoseconds: every time within 0.5 ns of the grid.
        let ns: Vec<f64> = (0..1000).map(|i| (i as f64 * 1e9 / 480.0).round() / 1e9).collect();
        assert!(at_times(&ns).timing(Path::new("x"), "").unwrap().equally_spaced);
        let mut moved = ns.clone();
        moved[500] += 5e-9;
        assert!(!at_times(&moved).timing(Path::new("x"), "").unwrap().equally_spaced);
    }

    #[test]
    fn times_must_increase_and_be_seconds() {
        let e = at_times(&[0.0, 0.1, 0.1]).timing(Path::new("x.csv"), "").unwrap_err().to_string();
        assert_eq!(
            e,
            "x.csv: sample 3 is at 0.1 s, sample 2 before it at 0.1 s: times must increase (a time that goes back or repeats)"
        );
        let ns: Vec<f64> = (0..10).map(|i| i as f64 * 1e9 / 480.0).collect();
        let e = at_times(&ns).timing(Path::new("x.csv"), "say so").unwrap_err().to_string();
        assert!(e.contains("the times look like nanoseconds (480"), "{e}");
        assert!(e.ends_with(": say so"), "{e}");
        let ms: Vec<f64> = (0..10).map(|i| i as f64 * 1e3 / 480.0).collect();
        let e = at_times(&ms).timing(Path::new("x.csv"), "").unwrap_err().to_string();
        assert!(e.contains("look like milliseconds (480"), "{e}");
        let s: Vec<f64> = (0..10).map(|i| i as f64 * 0.5).collect();
        assert!(at_times(&s).timing(Path::new("x.csv"), "").is_ok(), "2 Hz is still seconds");
        let scaled = at_times(&ms).in_unit(TimeUnit::Ms);
        assert!((scaled.timing(Path::new("x"), "").unwrap().median - 1.0 / 480.0).abs() < 1e-15);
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
