//! The move to the start pose, and the movement as the robot reports it
//! (joint states by `header.stamp`, resampled to a regular grid).

use crate::msg::JointState;
use nalgebra::DMatrix;
use phasemp_core::spline::{NaturalCubicSpline, SplineError};
pub use phasemp_experiment::goal::Points;

/// The move from `from` to `to` in `duration` seconds as a trajectory
/// controller interpolates one point from rest to rest (a cubic with
/// zero end velocities, its peak speed `1.5 |to - from| / duration` at
/// the middle), at `samples` equally spaced times.
pub fn rest_to_rest(from: &[f64], to: &[f64], duration: f64, samples: usize) -> Points {
    let times: Vec<f64> = (0..samples).map(|k| duration * k as f64 / (samples - 1) as f64).collect();
    let position = |s: f64, j: usize| from[j] + (to[j] - from[j]) * s * s * (3.0 - 2.0 * s);
    let velocity = |s: f64, j: usize| (to[j] - from[j]) * 6.0 * s * (1.0 - s) / duration;
    let s = |k: usize| times[k] / duration;
    Points {
        positions: DMatrix::from_fn(samples, from.len(), |k, j| position(s(k), j)),
        velocities: DMatrix::from_fn(samples, from.len(), |k, j| velocity(s(k), j)),
        times,
    }
}

/// The joint states of one execution: the robot's joints picked by name,
/// by `header.stamp`.
#[derive(Debug, Clone)]
pub struct Recording {
    joints: Vec<String>,
    /// Where each of `joints` is in the last message's names.
    columns: Option<(Vec<String>, Vec<usize>)>,
    times: Vec<f64>,
    rows: Vec<f64>,
    /// Messages that lacked a joint (or its position), or whose stamp did
    /// not come after the one before.
    pub skipped: usize,
}

/// A recording that cannot be measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    /// Fewer than two usable joint states.
    #[error("{0} joint states with every joint were recorded during the execution; at least 2 are needed")]
    TooShort(usize),
    /// The spline failed (a non-finite position).
    #[error("resampling the recorded joint states: {0}")]
    Spline(#[from] SplineError),
}

impl Recording {
    /// An empty recording of the robot joints `joints`.
    pub fn new(joints: &[String]) -> Self {
        Self { joints: joints.to_vec(), columns: None, times: Vec::new(), rows: Vec::new(), skipped: 0 }
    }

    /// Adds `state` if it has a position of every joint and comes after
    /// the last sample; otherwise counts it as skipped. True when it had
    /// every joint (whatever its stamp): the robot is heard.
    pub fn push(&mut self, state: &JointState) -> bool {
        let stamp = state.header.stamp.seconds();
        let later = self.times.last().is_none_or(|last| stamp > *last);
        let columns = self.columns_of(&state.name).filter(|c| c.iter().all(|&c| c < state.position.len()));
        match columns {
            Some(columns) if later => {
                self.rows.extend(columns.iter().map(|&c| state.position[c]));
                self.times.push(stamp);
                true
            }
            found => {
                self.skipped += 1;
                found.is_some()
            }
        }
    }

    /// Where the joints are in `names`, cached while the names stay the same.
    fn columns_of(&mut self, names: &[String]) -> Option<Vec<usize>> {
        if let Some((cached, columns)) = &self.columns
            && cached.as_slice() == names
        {
            return Some(columns.clone());
        }
        let columns: Option<Vec<usize>> =
            self.joints.iter().map(|j| names.iter().position(|n| n == j)).collect();
        if let Some(c) = &columns {
            self.columns = Some((names.to_vec(), c.clone()));
        }
        columns
    }

    /// Samples recorded.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// The last sample's positions, if any.
    pub fn last(&self) -> Option<&[f64]> {
        let d = self.joints.len();
        (!self.times.is_empty()).then(|| &self.rows[self.rows.len() - d..])
    }

    /// The recording resampled to as many equally spaced times from its
    /// first to its last stamp (its mean rate): the positions (`n x D`) and
    /// their step.
    pub fn resampled(&self) -> Result<(DMatrix<f64>, f64), RecordingError> {
        let n = self.times.len();
        if n < 2 {
            return Err(RecordingError::TooShort(n));
        }
        let q = DMatrix::from_row_slice(n, self.joints.len(), &self.rows);
        let spline = NaturalCubicSpline::new(&self.times, &q)?;
        let (start, end) = (self.times[0], self.times[n - 1]);
        let dt = (end - start) / (n - 1) as f64;
        let grid: Vec<f64> = (0..n).map(|k| if k + 1 == n { end } else { start + k as f64 * dt }).collect();
        Ok((spline.eval(&grid)?, dt))
    }
}
