//! The simulated elastic arm (`biorob-sim`) in the command: loading its
//! model file, executed trajectories as files, `phasemp demo` and
//! `phasemp simulate`.
//!
//! An executed trajectory is written as MCAP with the link angles `q` on the
//! configured topic (`/joint_states`) and the motor angles `theta` on
//! [`MOTOR_TOPIC`] (with the motor torques as `JointState.effort`), both
//! under the same joint names; as CSV it holds the link angles only (get the
//! motor angles with `phasemp convert FILE.mcap motor.csv --topic
//! /motor_states`).

use crate::atomic::IoError;
use crate::config::ConfigError;
use crate::digest;
use crate::error::{Error, sim};
use crate::formats::{self, Format};
use crate::mcap_io::{self, Topic};
use crate::trajectory::{self, Trajectory};
use biorob_sim::{ArmModel, DemoConfig, DesiredTrajectory, Executed, NJ, TrackOptions};
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};

/// MCAP topic of the motor angles of executed trajectories.
pub const MOTOR_TOPIC: &str = "/motor_states";

/// Joint names of the files `phasemp demo` writes.
pub const JOINT_NAMES: [&str; NJ] = ["joint1", "joint2", "joint3", "joint4"];

/// Loads the arm model file (MJCF); the error names the file and, for a
/// malformed file, the element or field.
pub fn load_model(path: &Path) -> Result<ArmModel, Error> {
    let xml = crate::input::read_text(path)
        .map_err(|source| biorob_sim::SimError::Io { path: path.to_path_buf(), source })
        .map_err(sim("loading the arm model"))?;
    ArmModel::from_str_at(&xml, path).map_err(sim("loading the arm model"))
}

/// A fingerprint of a file's bytes ([`crate::digest`]), so a resumed run
/// can tell that its arm model changed.
pub fn file_digest(path: &Path) -> Result<String, Error> {
    Ok(digest::file_digest(path).map_err(|e| IoError::new(path, "cannot read the arm model file", e))?)
}

/// The link angles, motor angles and motor torques of an executed
/// trajectory, under joint names `names`.
pub fn executed_trajectories(
    names: &[String],
    executed: &Executed,
) -> (Trajectory, Trajectory, DMatrix<f64>) {
    let n = executed.len();
    let rows = |v: &[[f64; NJ]]| DMatrix::from_fn(n, NJ, |i, j| v[i][j]);
    let link =
        Trajectory { names: names.to_vec(), times: executed.time.clone(), positions: rows(&executed.link) };
    let motor =
        Trajectory { names: names.to_vec(), times: executed.time.clone(), positions: rows(&executed.motor) };
    (link, motor, rows(&executed.torque))
}

/// Writes an executed trajectory to `path` atomically: MCAP with the link
/// angles on `topic` and the motor angles and torques on [`MOTOR_TOPIC`],
/// or CSV with the link angles.
pub fn write_executed(path: &Path, topic: &str, names: &[String], executed: &Executed) -> Result<(), Error> {
    let (link, motor, torque) = executed_trajectories(names, executed);
    match Format::of(path)? {
        Format::Csv => formats::write(path, topic, &link)?,
        Format::Mcap => mcap_io::write_topics(
            path,
            &[
                Topic { name: topic, trajectory: &link, effort: None },
                Topic { name: MOTOR_TOPIC, trajectory: &motor, effort: Some(&torque) },
            ],
        )?,
    }
    Ok(())
}

/// The link angles' topic in an executed trajectory's MCAP: any but
/// [`MOTOR_TOPIC`], which carries the motor angles in the same file.
fn check_link_topic(topic: &str) -> Result<(), Error> {
    if topic == MOTOR_TOPIC {
        return Err(Error::Usage(format!(
            "--topic {MOTOR_TOPIC}: that topic carries the executed motor angles; choose another"
        )));
    }
    Ok(())
}

/// A trajectory as the arm's desired trajectory: exactly [`NJ`] joints at
/// the file's rate.
pub fn desired_from(t: &Trajectory, path: &Path) -> Result<DesiredTrajectory, Error> {
    if t.names.len() != NJ {
        return Err(Error::Usage(format!(
            "{}: {} joints ({}), but the arm has {NJ}; choose them with --joints",
            path.display(),
            t.names.len(),
            t.names.join(", ")
        )));
    }
    let rate = t.rate(path)?;
    let rows = (0..t.len()).map(|i| std::array::from_fn(|j| t.positions[(i, j)])).collect();
    DesiredTrajectory::new(rate, rows).map_err(|e| Error::Sim {
        what: format!("{}: not usable as a desired trajectory", path.display()),
        source: e.into(),
    })
}

/// The files `phasemp demo` writes into its output directory.
pub mod demo_files {
    /// The synthetic kinesthetic demonstration (desired), `.mcap` and `.csv`.
    pub const DEMONSTRATION: &str = "demonstration";
    /// The arm tracking it: the "original trajectory", `.mcap` and `.csv`.
    pub const ORIGINAL: &str = "original_trajectory";
}

/// What `phasemp demo` wrote.
#[derive(Debug, Clone)]
pub struct DemoWritten {
    /// The files, in the order written.
    pub files: Vec<PathBuf>,
    /// Samples of each trajectory.
    pub samples: usize,
    /// Their rate, Hz.
    pub rate: f64,
    /// RMS link-angle tracking error per joint, rad.
    pub rms_error: [f64; NJ],
    /// The tracker flagged the original trajectory (saturation, a stop or range hit).
    pub flagged: bool,
}

/// Reads a demonstration config (TOML with the fields of
/// [`biorob_sim::DemoConfig`]; every field optional).
pub fn read_demo_config(path: &Path) -> Result<DemoConfig, ConfigError> {
    let source = crate::input::read_text(path).map_err(|e| ConfigError {
        file: path.to_path_buf(),
        place: None,
        message: format!("cannot read the demonstration config: {e}"),
    })?;
    toml::from_str(&source).map_err(|e| ConfigError {
        file: path.to_path_buf(),
        place: e.span().map(|s| crate::config::line_column(&source, s.start)),
        message: e.message().trim_end().to_string(),
    })
}

/// `phasemp demo`: the synthetic demonstration of `cfg` and the arm of
/// `model` tracking it (docs/arm.md §3), written to `out/demonstration.{mcap,csv}`
/// and `out/original_trajectory.{mcap,csv}` on `topic` (motor angles on
/// [`MOTOR_TOPIC`] in the MCAP). Same inputs, same bytes.
/// `settings` names the file `cfg` came from, for errors.
pub fn demo(
    out: &Path,
    model_path: &Path,
    cfg: &DemoConfig,
    settings: Option<&Path>,
    topic: &str,
) -> Result<DemoWritten, Error> {
    check_link_topic(topic)?;
    let desired = biorob_sim::demonstration(cfg).map_err(|e| {
        let source = settings.map_or("the demonstration settings".into(), |p| p.display().to_string());
        Error::Usage(format!("{source}: not a usable demonstration: {e}"))
    })?;
    let model = load_model(model_path)?;
    let executed = biorob_sim::track(&model, &desired, &TrackOptions::default())
        .map_err(sim("tracking the demonstration"))?;
    if executed.status.non_finite {
        return Err(Error::Sim {
            what: "tracking the demonstration".into(),
            source: biorob_sim::SimError::InvalidInput("the arm's state became non-finite".into()).into(),
        });
    }
    let names: Vec<String> = JOINT_NAMES.map(String::from).to_vec();
    let positions = DMatrix::from_fn(desired.positions().len(), NJ, |i, j| desired.positions()[i][j]);
    let demonstration = Trajectory::at_rate(names.clone(), positions, desired.rate_hz());
    let n = executed.len().min(desired.positions().len());
    let rms_error = std::array::from_fn(|j| {
        let sum: f64 = (0..n).map(|i| (executed.link[i][j] - desired.positions()[i][j]).powi(2)).sum();
        (sum / n as f64).sqrt()
    });
    std::fs::create_dir_all(out).map_err(|e| IoError::new(out, "cannot create the output directory", e))?;
    let mut files = Vec::new();
    for ext in ["mcap", "csv"] {
        let path = out.join(format!("{}.{ext}", demo_files::DEMONSTRATION));
        formats::write(&path, topic, &demonstration)?;
        files.push(path);
        let path = out.join(format!("{}.{ext}", demo_files::ORIGINAL));
        write_executed(&path, topic, &names, &executed)?;
        files.push(path);
    }
    Ok(DemoWritten {
        files,
        samples: executed.len(),
        rate: executed.rate_hz,
        rms_error,
        flagged: executed.status.flagged(),
    })
}

/// `phasemp simulate`: the arm of `model_path` tracks the trajectory in
/// `input` (its `joints`, all when empty, at the file's rate, read from
/// `topic` for MCAP); the executed trajectory is written to `out` (see
/// [`write_executed`]).
pub fn simulate(
    model_path: &Path,
    input: &Path,
    topic: &str,
    joints: &[String],
    out: &Path,
) -> Result<Executed, Error> {
    Format::of(out)?;
    check_link_topic(topic)?;
    let options = trajectory::ReadOptions { topic, joints, time: Default::default() };
    let t = formats::read_with(input, &options)?.trajectory;
    let desired = desired_from(&t, input)?;
    let model = load_model(model_path)?;
    let executed = biorob_sim::track(&model, &desired, &TrackOptions::default())
        .map_err(sim("tracking the trajectory"))?;
    write_executed(out, topic, &t.names, &executed)?;
    Ok(executed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demo_config_errors_are_located() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.toml");
        std::fs::write(&path, "seed = 3\nsampels = 10\n").unwrap();
        let e = read_demo_config(&path).unwrap_err();
        assert_eq!(e.place, Some((2, 1)));
        assert!(e.message.contains("unknown field `sampels`"), "{e}");
        std::fs::write(&path, "seed = 3\nsamples = 1200\n").unwrap();
        let c = read_demo_config(&path).unwrap();
        assert_eq!((c.seed, c.samples), (3, 1200));
        assert_eq!(c.rate_hz, DemoConfig::default().rate_hz);
    }
}
