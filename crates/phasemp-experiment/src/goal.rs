//! The optimized movement as a robot takes it, so that a result replays on
//! the robot without phasemp: trajectory points (positions and velocities
//! at times from the start), written as one
//! `trajectory_msgs/msg/JointTrajectory` message (`goal.mcap`) and as the
//! YAML goal of `ros2 action send_goal <action>
//! control_msgs/action/FollowJointTrajectory` (`goal.yaml`).
//!
//! ```
//! use nalgebra::DMatrix;
//! use phasemp_experiment::goal::{self, Points};
//!
//! // Two joints, three samples 0.5 s apart.
//! let q = DMatrix::from_row_slice(3, 2, &[0.0, 1.0, 0.5, 1.0, 1.0, 1.0]);
//! let points = Points::at_samples(&q, 0.5).unwrap();
//! assert_eq!(points.times, vec![0.0, 0.5, 1.0]);
//! let yaml = goal::yaml(&["a".to_string(), "b".to_string()], &points);
//! assert!(yaml.contains("joint_names: [a, b]"));
//! ```

use crate::atomic::{self, Durability, IoError};
use crate::mcap_io::{self, header_schema};
use nalgebra::DMatrix;
use phasemp_core::spline::{NaturalCubicSpline, SplineError};
use std::fmt::Write as _;
use std::path::Path;

/// The goal's MCAP topic.
pub const TOPIC: &str = "/goal";

/// Schema name of the goal message.
pub const SCHEMA_NAME: &str = "trajectory_msgs/msg/JointTrajectory";

/// The `ros2msg` schema text of `trajectory_msgs/msg/JointTrajectory` with
/// its dependencies, in the layout rosbag2 writes.
pub const SCHEMA_TEXT: &str = concat!(
    "std_msgs/Header header
string[] joint_names
JointTrajectoryPoint[] points

",
    header_schema!(),
    "
================================================================================
MSG: trajectory_msgs/JointTrajectoryPoint
float64[] positions
float64[] velocities
float64[] accelerations
float64[] effort
builtin_interfaces/Duration time_from_start

================================================================================
MSG: builtin_interfaces/Duration
int32 sec
uint32 nanosec
"
);

/// Trajectory points: positions and velocities at times from the start.
#[derive(Debug, Clone, PartialEq)]
pub struct Points {
    /// Seconds from the start, increasing.
    pub times: Vec<f64>,
    /// Positions, rad, one row a point.
    pub positions: DMatrix<f64>,
    /// Velocities, rad/s, one row a point.
    pub velocities: DMatrix<f64>,
}

impl Points {
    /// `desired` (`T x D` at step `dt`) at `rate` points a second: the
    /// natural cubic spline through its samples (docs/method.md §2.6) and
    /// its derivative at `k / rate` for every such time before the end,
    /// and at the end.
    pub fn sampled(desired: &DMatrix<f64>, dt: f64, rate: f64) -> Result<Self, SplineError> {
        let end = (desired.nrows().max(1) - 1) as f64 * dt;
        let mut times: Vec<f64> = (0..).map(|k| k as f64 / rate).take_while(|t| *t < end - 1e-9).collect();
        times.push(end);
        Self::on_spline(desired, dt, times)
    }

    /// `desired` at its own samples, with the spline's velocities there.
    pub fn at_samples(desired: &DMatrix<f64>, dt: f64) -> Result<Self, SplineError> {
        let times = (0..desired.nrows()).map(|i| i as f64 * dt).collect();
        Self::on_spline(desired, dt, times)
    }

    fn on_spline(desired: &DMatrix<f64>, dt: f64, times: Vec<f64>) -> Result<Self, SplineError> {
        let knots: Vec<f64> = (0..desired.nrows()).map(|i| i as f64 * dt).collect();
        let spline = NaturalCubicSpline::new(&knots, desired)?;
        Ok(Self { positions: spline.eval(&times)?, velocities: spline.derivative(&times)?, times })
    }

    /// The duration, s.
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }
}

/// A `builtin_interfaces` time or duration of `seconds` (>= 0): whole
/// seconds and nanoseconds, rounded to the nanosecond.
fn sec_nanosec(seconds: f64) -> (i32, u32) {
    let ns = (seconds * 1e9).round() as i64;
    ((ns / 1_000_000_000) as i32, (ns % 1_000_000_000) as u32)
}

/// The CDR serialization of the `JointTrajectory` of `points` for the
/// joints `names`: a zero stamp (start at once), empty accelerations and
/// efforts (the controller interpolates positions and velocities).
pub fn encode(names: &[String], points: &Points) -> Vec<u8> {
    let mut w = mcap_io::cdr::Writer::new();
    w.i32(0);
    w.u32(0);
    w.string("");
    w.strings(names);
    w.u32(points.times.len() as u32);
    for (k, &t) in points.times.iter().enumerate() {
        w.f64s(points.positions.row(k).iter().copied());
        w.f64s(points.velocities.row(k).iter().copied());
        w.f64s(std::iter::empty());
        w.f64s(std::iter::empty());
        let (sec, nanosec) = sec_nanosec(t);
        w.i32(sec);
        w.u32(nanosec);
    }
    w.buf
}

/// A float as YAML reads it back exactly: the shortest decimal that
/// round-trips, always with a point (`1.0`, not `1`, which YAML reads as
/// an integer).
fn yaml_float(x: f64) -> String {
    let s = format!("{x}");
    if s.contains('.') || s.contains("inf") || s.contains("NaN") { s } else { s + ".0" }
}

fn yaml_list(values: impl Iterator<Item = f64>) -> String {
    let items: Vec<String> = values.map(yaml_float).collect();
    format!("[{}]", items.join(", "))
}

/// A name as a YAML plain scalar where it can be one, else single-quoted.
fn yaml_name(name: &str) -> String {
    let plain = !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || "_/-.".contains(c));
    let reserved =
        ["true", "false", "yes", "no", "on", "off", "null", "~"].contains(&name.to_lowercase().as_str());
    let numeric = name.parse::<f64>().is_ok();
    if plain && !reserved && !numeric { name.to_string() } else { format!("'{}'", name.replace('\'', "''")) }
}

/// The YAML goal of `control_msgs/action/FollowJointTrajectory` that
/// `ros2 action send_goal` takes: the trajectory of `points` for the
/// joints `names`, a zero stamp, every float exactly as it is.
pub fn yaml(names: &[String], points: &Points) -> String {
    let mut out = String::from("trajectory:\n  header:\n    stamp: {sec: 0, nanosec: 0}\n    frame_id: ''\n");
    let names: Vec<String> = names.iter().map(|n| yaml_name(n)).collect();
    let _ = writeln!(out, "  joint_names: [{}]", names.join(", "));
    out.push_str("  points:\n");
    for (k, &t) in points.times.iter().enumerate() {
        let (sec, nanosec) = sec_nanosec(t);
        let _ = writeln!(out, "  - positions: {}", yaml_list(points.positions.row(k).iter().copied()));
        let _ = writeln!(out, "    velocities: {}", yaml_list(points.velocities.row(k).iter().copied()));
        let _ = writeln!(out, "    time_from_start: {{sec: {sec}, nanosec: {nanosec}}}");
    }
    out
}

/// Writes `goal.mcap` and `goal.yaml` (`stem` `.mcap` and `.yaml` in `dir`)
/// of `points` for the joints `names`, atomically, with `durability`.
pub fn write(
    dir: &Path,
    stem: &str,
    names: &[String],
    points: &Points,
    durability: Durability,
) -> Result<(), IoError> {
    let message = encode(names, points);
    let path = dir.join(format!("{stem}.mcap"));
    atomic::write_file_with(&path, durability, |w| {
        mcap_io::write_one_message(w, TOPIC, (SCHEMA_NAME, SCHEMA_TEXT), &message)
    })?;
    atomic::write_bytes_with(&dir.join(format!("{stem}.yaml")), durability, yaml(names, points).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_read_back_as_floats_and_names_as_strings() {
        assert_eq!(yaml_float(1.0), "1.0");
        assert_eq!(yaml_float(-0.25), "-0.25");
        assert_eq!(yaml_float(1e-20).parse::<f64>().unwrap(), 1e-20);
        assert_eq!(yaml_name("shoulder_yaw"), "shoulder_yaw");
        assert_eq!(yaml_name("yes"), "'yes'");
        assert_eq!(yaml_name("1.5"), "'1.5'");
        assert_eq!(yaml_name("it's"), "'it''s'");
    }

    #[test]
    fn times_split_into_seconds_and_nanoseconds() {
        assert_eq!(sec_nanosec(0.0), (0, 0));
        assert_eq!(sec_nanosec(2.5), (2, 500_000_000));
        assert_eq!(sec_nanosec(1.000_000_000_4), (1, 0));
    }
}
