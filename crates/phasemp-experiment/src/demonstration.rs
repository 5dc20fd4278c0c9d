//! The demonstration: the recording a config names, resampled
//! (docs/method.md §2.6) and fitted (§2.2-2.3).

use crate::config::LoadedConfig;
use crate::digest::Fnv;
use crate::error::{Error, core};
use crate::formats;
use crate::trajectory::{
    self, ReadOptions, ReadReport, Reading, TimeUnit, TimeUsed, Trajectory, TrajectoryError,
};
use nalgebra::DMatrix;
use phasemp_core::prelude::*;
use std::path::{Path, PathBuf};

/// A demonstration loaded, resampled and fitted.
#[derive(Debug, Clone)]
pub struct Demonstration {
    /// The file it came from.
    pub path: PathBuf,
    /// The recording (selected joints), times from 0.
    pub recording: Trajectory,
    /// Its rate, Hz.
    pub rate: f64,
    /// Resampled to `T0` samples (docs/method.md §2.6).
    pub sampled: Sampled,
    /// The fit: the primitive, its rank and residual.
    pub fit: Fit,
    /// The fitted primitive with the step and `T0` of the resampled
    /// demonstration: what the modes, the plan and the warm start take.
    pub fitted: FittedDemo,
    /// The primitive on the uniform phase of `T0` samples: what the
    /// optimizer starts from (and what the target is measured on with
    /// `target.reference = "reproduction"`).
    pub reproduction: DMatrix<f64>,
    /// What reading the file found (the summary's `demonstration.read`).
    pub read: ReadReport,
}

/// Reads the configured recording at `path` and resamples it
/// (docs/method.md §2.6): the recording at its own rate (times from 0),
/// that rate, its `T0` samples, and what the reading found. An equally
/// spaced recording is resampled on its index grid; any other by the
/// spline through its samples at their real times, and is itself that
/// spline at the nearest rate to its median interval that puts a sample
/// at both ends (what the target's original velocity and the plant's rate
/// are taken from).
fn read_recording(
    loaded: &LoadedConfig,
    path: &Path,
) -> Result<(Trajectory, f64, Sampled, ReadReport), Error> {
    let d = &loaded.config.demonstration;
    if d.time_unit != TimeUnit::S && !matches!(formats::Format::of(path), Ok(formats::Format::Csv)) {
        return Err(Error::Trajectory(TrajectoryError::Samples {
            path: path.to_path_buf(),
            message: format!(
                "demonstration.time_unit = \"{}\" applies to a CSV's time column; MCAP times are read from their \
                 nanoseconds (remove the key)",
                d.time_unit.name()
            ),
        }));
    }
    let options = ReadOptions { topic: &d.topic, joints: &d.joints, time: d.time };
    let Reading { trajectory, mut report } = formats::read_with(path, &options)?;
    let mut recording = trajectory.in_unit(d.time_unit);
    crate::csv_io::check_writable(&recording, path)?;
    let unit_fix = match report.time {
        TimeUsed::Csv => "say so with demonstration.time_unit (\"ms\", \"us\" or \"ns\")",
        _ => "the publisher's header.stamp is not in seconds; try demonstration.time = \"log\"",
    };
    let timing = recording.timing(path, unit_fix)?;
    report.median_interval = timing.median;
    report.equally_spaced = timing.equally_spaced;
    report.gap_count = timing.gaps.len();
    report.gaps = timing.gaps.iter().take(trajectory::MAX_GAPS).copied().collect();
    let start = recording.times[0];
    recording.times.iter_mut().for_each(|t| *t -= start);
    let t0 = d.resample;
    if timing.equally_spaced {
        let rate = 1.0 / timing.mean;
        let sampled =
            compress(&recording.positions, rate, t0).map_err(core("resampling the demonstration"))?;
        return Ok((recording, rate, sampled, report));
    }
    let sampled = compress_at(&recording.times, &recording.positions, t0)
        .map_err(core("resampling the demonstration"))?;
    let (regular, rate) = at_own_rate(&recording, timing.median, path)?;
    Ok((regular, rate, sampled, report))
}

/// The irregular `recording` (times from 0) as the spline through its
/// samples at their times, evaluated at `count` equally spaced times from
/// its first to its last, `count - 1` the number of `median` intervals
/// nearest its duration; and that rate. The size is checked against the
/// core's limit before it is allocated.
fn at_own_rate(recording: &Trajectory, median: f64, path: &Path) -> Result<(Trajectory, f64), Error> {
    let duration = recording.times[recording.len() - 1];
    let steps = (duration / median).round();
    let count = if steps < (usize::MAX / 2) as f64 { steps as usize + 1 } else { usize::MAX };
    phasemp_core::limits::check(
        "the demonstration at its own rate",
        &[("samples", count), ("joints", recording.names.len())],
    )
    .map_err(|e| TrajectoryError::Samples {
        path: path.to_path_buf(),
        message: format!(
            "{duration} s at a median interval of {median} s: {e} (are the times in seconds? \
             demonstration.time_unit, demonstration.time)"
        ),
    })?;
    let rate = (count - 1) as f64 / duration;
    let mut times: Vec<f64> = (0..count).map(|k| (k as f64 / rate).min(duration)).collect();
    times[count - 1] = duration;
    let spline = NaturalCubicSpline::new(&recording.times, &recording.positions)
        .map_err(core("the spline through the demonstration"))?;
    let positions = spline.eval(&times).map_err(core("the demonstration at its own rate"))?;
    Ok((Trajectory { names: recording.names.clone(), times, positions }, rate))
}

/// The warning of a recording with gaps: how many, and where the first
/// few are (time and sample), so that a lost stretch of the movement is
/// not resampled unnoticed.
fn gap_warning(path: &Path, read: &ReadReport) -> Option<String> {
    if read.gaps.is_empty() {
        return None;
    }
    let listed: Vec<String> = read
        .gaps
        .iter()
        .take(5)
        .map(|g| format!("{:.6} s after sample {} at {:.6} s", g.length, g.sample, g.time))
        .collect();
    let more = if read.gap_count > listed.len() {
        format!(" and {} more", read.gap_count - listed.len())
    } else {
        String::new()
    };
    Some(format!(
        "{}: {} gap(s) longer than {} median intervals ({} s), where messages were lost: {}{more}; \
         the spline bridges each (summary.json: demonstration.read.gaps)",
        path.display(),
        read.gap_count,
        trajectory::GAP_FACTOR,
        read.median_interval,
        listed.join(", ")
    ))
}

impl Demonstration {
    /// Loads the configured demonstration and fits the configured primitive.
    pub fn load(loaded: &LoadedConfig) -> Result<Self, Error> {
        let d = &loaded.config.demonstration;
        let path = loaded.resolve(&d.path);
        let (recording, rate, sampled, read) = read_recording(loaded, &path)?;
        let fit = Primitive::fit(&sampled.positions, &loaded.config.primitive)
            .map_err(core("fitting the primitive"))?;
        let fitted = FittedDemo::new(fit.primitive.clone(), sampled.dt, d.resample)
            .map_err(core("the fitted demonstration"))?;
        let z = uniform_phase(d.resample).map_err(core("the uniform phase"))?;
        let reproduction =
            fit.primitive.trajectory(&z, 1.0).map_err(core("reproducing the demonstration"))?;
        Ok(Self { path, recording, rate, sampled, fit, fitted, reproduction, read })
    }

    /// The warnings of the reading: the gaps in the recording.
    pub fn warnings(&self) -> Vec<String> {
        gap_warning(&self.path, &self.read).into_iter().collect()
    }

    /// Joint names.
    pub fn names(&self) -> &[String] {
        &self.recording.names
    }

    /// A fingerprint of the recording, so a resumed run can tell that its
    /// demonstration changed.
    pub fn digest(&self) -> String {
        let mut h = Fnv::new();
        for n in &self.recording.names {
            h.eat(n.as_bytes());
            h.eat(&[0]);
        }
        for v in self.recording.times.iter().chain(self.recording.positions.iter()) {
            h.eat(&v.to_bits().to_le_bytes());
        }
        h.hex()
    }
}
