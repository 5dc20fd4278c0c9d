//! What a run reports beyond the reward (docs/method.md §3): crossing, duration,
//! peak speeds near and far from the crossing, path deviation and mean
//! squared acceleration, for the original and the optimized trajectory.

use crate::crossing::{CrossingError, check_dt, check_target, nth_crossing, velocities};
use crate::nearest::Polyline;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Half-width of the window around the crossing that counts as "near", s.
pub const DEFAULT_HALF_WINDOW: f64 = 0.5;

/// A trajectory with its time step: `positions` is `T x D`, sample `t` at `t * dt`.
#[derive(Debug, Clone, Copy)]
pub struct Timed<'a> {
    /// Positions, one row a sample.
    pub positions: &'a DMatrix<f64>,
    /// Time step in seconds.
    pub dt: f64,
}

/// The docs/method.md §3 metrics of one trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryMetrics {
    /// Time of the first crossing, s (`None`: never crosses): by docs/method.md §2.5
    /// the time of the sample that starts the crossing interval.
    pub crossing_time: Option<f64>,
    /// Velocity of every joint at the crossing, rad/s.
    pub crossing_velocity: Option<Vec<f64>>,
    /// Duration `(T-1) dt`, s.
    pub duration: f64,
    /// Per joint, the largest `|qdot|` within the window around the crossing.
    pub peak_speed_near: Option<Vec<f64>>,
    /// Per joint, the largest `|qdot|` outside that window (whole trajectory without a crossing).
    pub peak_speed_far: Vec<f64>,
    /// Largest distance from a point of this path to the reference path,
    /// in joint space, independent of timing (0 for the reference itself).
    pub path_deviation: f64,
    /// Mean over samples of `||qddot||^2` (second differences), rad^2/s^4.
    pub mean_sq_accel: f64,
}

/// Metrics of the original and the optimized trajectory side by side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Metrics of the original trajectory.
    pub original: TrajectoryMetrics,
    /// Metrics of the optimized trajectory (path deviation to the original).
    pub optimized: TrajectoryMetrics,
    /// Per joint, optimized over original peak speed near the crossing.
    pub peak_speed_near_ratio: Option<Vec<f64>>,
    /// Per joint, optimized over original peak speed far from the crossing.
    pub peak_speed_far_ratio: Vec<f64>,
}

/// The metrics of `trajectory` for the `n`-th crossing (from 1) of `joint`
/// through `position`, with path deviation measured against `reference`.
pub fn trajectory_metrics(
    trajectory: Timed,
    reference: &DMatrix<f64>,
    joint: usize,
    position: f64,
    n: usize,
    half_window: f64,
) -> Result<TrajectoryMetrics, CrossingError> {
    check_dt(trajectory.dt)?;
    check_target(joint, trajectory.positions.ncols(), position)?;
    let crossing = nth_crossing(trajectory.positions, trajectory.dt, joint, position, n)?;
    let speeds = velocities(trajectory.positions, trajectory.dt)?;
    let crossing_time = crossing.as_ref().map(|c| c.time);
    let (near, far) = peak_speeds(&speeds, trajectory.dt, crossing_time, half_window);
    Ok(TrajectoryMetrics {
        crossing_time,
        crossing_velocity: crossing.map(|c| c.velocity.as_slice().to_vec()),
        duration: (trajectory.positions.nrows() - 1) as f64 * trajectory.dt,
        peak_speed_near: near,
        peak_speed_far: far,
        path_deviation: path_deviation(trajectory.positions, reference),
        mean_sq_accel: mean_squared_acceleration(trajectory.positions, trajectory.dt),
    })
}

/// Metrics of both trajectories at the `n`-th crossing (from 1) and the
/// peak-speed ratios.
pub fn compare(
    original: Timed,
    optimized: Timed,
    joint: usize,
    position: f64,
    n: usize,
    half_window: f64,
) -> Result<Comparison, CrossingError> {
    let before = trajectory_metrics(original, original.positions, joint, position, n, half_window)?;
    let after = trajectory_metrics(optimized, original.positions, joint, position, n, half_window)?;
    let ratio = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x / y).collect::<Vec<_>>();
    let near = match (&after.peak_speed_near, &before.peak_speed_near) {
        (Some(a), Some(b)) => Some(ratio(a, b)),
        _ => None,
    };
    let far = ratio(&after.peak_speed_far, &before.peak_speed_far);
    Ok(Comparison {
        original: before,
        optimized: after,
        peak_speed_near_ratio: near,
        peak_speed_far_ratio: far,
    })
}

/// Per-joint peak `|qdot|` inside (`|t - t_c| <= half_window`) and outside
/// the window; velocity sample `t` is at time `t * dt` like the crossing.
pub fn peak_speeds(
    speeds: &DMatrix<f64>,
    dt: f64,
    crossing_time: Option<f64>,
    half_window: f64,
) -> (Option<Vec<f64>>, Vec<f64>) {
    let joints = speeds.ncols();
    let mut near = vec![0.0f64; joints];
    let mut far = vec![0.0f64; joints];
    for t in 0..speeds.nrows() {
        let is_near = crossing_time.is_some_and(|tc| (t as f64 * dt - tc).abs() <= half_window);
        let peaks = if is_near { &mut near } else { &mut far };
        for (d, peak) in peaks.iter_mut().enumerate() {
            *peak = peak.max(speeds[(t, d)].abs());
        }
    }
    (crossing_time.map(|_| near), far)
}

/// Largest distance from a point of `path` to the polyline through
/// `reference` (both `T x D`, any lengths): the directed Hausdorff distance
/// of the sampled path to the reference curve, independent of timing.
///
/// It is the largest over the points of the smallest over the segments of
/// the squared distance to the segment's nearest point, square-rooted, NaN distances left out
/// (as by `f64::min` and `f64::max`); the smallest is found in a tree of the
/// segments ([`crate::nearest`]), to the same bits, in `O(T log T)` for
/// paths that stay near the reference. Only the first `min(D)` coordinates
/// count when the two have different numbers of columns.
pub fn path_deviation(path: &DMatrix<f64>, reference: &DMatrix<f64>) -> f64 {
    let dims = path.ncols().min(reference.ncols());
    let mut polyline = Polyline::new(rows_of(reference, dims), reference.nrows(), dims);
    let mut point = vec![0.0; dims];
    (0..path.nrows())
        .map(|i| {
            point.iter_mut().enumerate().for_each(|(k, x)| *x = path[(i, k)]);
            polyline.distance(&point)
        })
        .fold(0.0, f64::max)
}

/// The first `dims` coordinates of every row, one row after another.
fn rows_of(m: &DMatrix<f64>, dims: usize) -> Vec<f64> {
    (0..m.nrows()).flat_map(|i| (0..dims).map(move |k| m[(i, k)])).collect()
}

/// Mean over `t` of `||(q_{t+2} - 2 q_{t+1} + q_t) / dt^2||^2` (0 for fewer than 3 samples).
pub fn mean_squared_acceleration(trajectory: &DMatrix<f64>, dt: f64) -> f64 {
    let t = trajectory.nrows();
    if t < 3 {
        return 0.0;
    }
    let acc =
        (trajectory.rows(2, t - 2) - trajectory.rows(1, t - 2) * 2.0 + trajectory.rows(0, t - 2)) / (dt * dt);
    acc.norm_squared() / (t - 2) as f64
}
