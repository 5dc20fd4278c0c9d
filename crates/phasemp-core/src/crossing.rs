//! Velocities by forward difference (eq. 8) and the first crossing of a
//! joint through a position (docs/method.md §2.5).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors from crossing and velocity computations.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CrossingError {
    /// The time step was not a finite number > 0.
    #[error("time step dt must be finite and > 0, got {0}")]
    BadTimeStep(f64),
    /// The joint index was out of range.
    #[error("joint {} (index {joint}) is out of range for a trajectory with {joints} joints", .joint + 1)]
    NoSuchJoint {
        /// Requested 0-based joint.
        joint: usize,
        /// Joints available.
        joints: usize,
    },
    /// The crossing position was not finite.
    #[error("crossing position must be finite, got {0}")]
    BadPosition(f64),
    /// The trajectory had fewer than two samples.
    #[error("a trajectory needs at least 2 samples for velocities, got {0}")]
    TooShort(usize),
}

/// The first crossing of a joint through a position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    /// 0-based sample index `t` of the crossing interval `[t, t+1]`.
    pub index: usize,
    /// Time of the crossing, `index * dt` (docs/method.md §2.5: `(t-1) dt`, 1-based).
    pub time: f64,
    /// Velocity `qdot_t` of every joint at that index.
    pub velocity: DVector<f64>,
}

/// Whether the interval from `a` to `b` crosses `p` (docs/method.md §2.5):
/// `(a - p)(b - p) <= 0` and `a != b`.
///
/// Written with signs rather than the product, which could underflow to 0
/// for values very close to `p` and report a crossing that is not there.
/// Any NaN gives `false`.
#[inline]
pub fn crosses(a: f64, b: f64, p: f64) -> bool {
    let (da, db) = (a - p, b - p);
    a != b && ((da <= 0.0 && db >= 0.0) || (da >= 0.0 && db <= 0.0))
}

/// Forward-difference velocities `(q_{t+1} - q_t)/dt`: `(T-1) x D`.
pub fn velocities(trajectory: &DMatrix<f64>, dt: f64) -> Result<DMatrix<f64>, CrossingError> {
    check_dt(dt)?;
    let t = trajectory.nrows();
    if t < 2 {
        return Err(CrossingError::TooShort(t));
    }
    Ok((trajectory.rows(1, t - 1) - trajectory.rows(0, t - 1)) / dt)
}

/// The first crossing of `joint` through `position`, with the velocity of
/// every joint there, or `None` if the joint never crosses.
///
/// ```
/// use nalgebra::DMatrix;
/// use phasemp_core::crossing::first_crossing;
/// let q = DMatrix::from_column_slice(4, 1, &[0.0, 0.05, 0.15, 0.3]);
/// let c = first_crossing(&q, 0.5, 0, 0.1).unwrap().unwrap();
/// assert_eq!(c.index, 1);
/// assert!((c.velocity[0] - 0.2).abs() < 1e-12);
/// ```
pub fn first_crossing(
    trajectory: &DMatrix<f64>,
    dt: f64,
    joint: usize,
    position: f64,
) -> Result<Option<Crossing>, CrossingError> {
    check_dt(dt)?;
    check_target(joint, trajectory.ncols(), position)?;
    let column = trajectory.column(joint);
    let found = column.as_slice().windows(2).position(|w| crosses(w[0], w[1], position));
    Ok(found.map(|index| {
        let velocity = (trajectory.row(index + 1) - trajectory.row(index)).transpose() / dt;
        Crossing { index, time: index as f64 * dt, velocity }
    }))
}

pub(crate) fn check_dt(dt: f64) -> Result<(), CrossingError> {
    if dt.is_finite() && dt > 0.0 { Ok(()) } else { Err(CrossingError::BadTimeStep(dt)) }
}

pub(crate) fn check_target(joint: usize, joints: usize, position: f64) -> Result<(), CrossingError> {
    if joint >= joints {
        return Err(CrossingError::NoSuchJoint { joint, joints });
    }
    if !position.is_finite() {
        return Err(CrossingError::BadPosition(position));
    }
    Ok(())
}
