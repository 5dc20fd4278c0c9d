//! Velocities by forward difference (eq. 8) and the first (or `n`-th)
//! crossing of a joint through a position (docs/method.md §2.5).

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
    /// Crossings are counted from 1.
    #[error("the crossing to use is counted from 1 (the first), got 0")]
    NoCrossingNumber,
}

/// A crossing of a joint through a position.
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
    Ok(found.map(|index| crossing_at(trajectory, dt, index)))
}

/// The `n`-th crossing (from 1) of `joint` through `position`, with the
/// velocity of every joint there, or `None` if the joint crosses fewer
/// times. Crossings are counted as [`CrossingCounter`] counts them; the
/// first is [`first_crossing`]'s.
///
/// ```
/// use nalgebra::DMatrix;
/// use phasemp_core::crossing::nth_crossing;
/// // Up through 0.1, back down through it (touching it on the way), up again.
/// let q = DMatrix::from_column_slice(7, 1, &[0.0, 0.2, 0.1, 0.1, 0.0, 0.05, 0.3]);
/// let index = |n| nth_crossing(&q, 1.0, 0, 0.1, n).unwrap().map(|c| c.index);
/// assert_eq!((index(1), index(2), index(3), index(4)), (Some(0), Some(1), Some(5), None));
/// ```
pub fn nth_crossing(
    trajectory: &DMatrix<f64>,
    dt: f64,
    joint: usize,
    position: f64,
    n: usize,
) -> Result<Option<Crossing>, CrossingError> {
    check_dt(dt)?;
    check_target(joint, trajectory.ncols(), position)?;
    let mut counter = CrossingCounter::new(position, n)?;
    let found = trajectory.column(joint).iter().find_map(|&q| counter.push(q));
    Ok(found.map(|index| crossing_at(trajectory, dt, index)))
}

fn crossing_at(trajectory: &DMatrix<f64>, dt: f64, index: usize) -> Crossing {
    let velocity = (trajectory.row(index + 1) - trajectory.row(index)).transpose() / dt;
    Crossing { index, time: index as f64 * dt, velocity }
}

/// Finds the `n`-th crossing of a position, fed one sample at a time (a
/// rollout can stop as soon as it is known; docs/method.md §2.5).
///
/// A crossing is an interval `[t, t+1]` that [`crosses`] the position. The
/// first is the first such interval. After a crossing at `t` the count
/// resumes at the first sample after `t` that is not exactly at the
/// position, so a movement that reaches the position, rests on it and goes
/// on crosses it once, while every later interval that crosses it again
/// (going back, or coming back to it) is the next crossing.
#[derive(Debug, Clone)]
pub struct CrossingCounter {
    position: f64,
    wanted: usize,
    seen: usize,
    /// The previous sample, if the next interval starts there; `None` at
    /// the start and while resting on the position after a crossing.
    previous: Option<f64>,
    started: bool,
    next: usize,
    found: Option<usize>,
}

impl CrossingCounter {
    /// A counter of crossings of `position` that looks for the `n`-th
    /// (from 1).
    pub fn new(position: f64, n: usize) -> Result<Self, CrossingError> {
        if n == 0 {
            return Err(CrossingError::NoCrossingNumber);
        }
        Ok(Self { position, wanted: n, seen: 0, previous: None, started: false, next: 0, found: None })
    }

    /// Feeds the next sample; once the `n`-th crossing is known, its
    /// 0-based interval start `t`, for this and every later sample.
    pub fn push(&mut self, q: f64) -> Option<usize> {
        let t = self.next;
        self.next += 1;
        if self.found.is_some() {
            return self.found;
        }
        let p = self.position;
        match self.previous {
            Some(a) if crosses(a, q, p) => {
                self.seen += 1;
                if self.seen == self.wanted {
                    self.found = Some(t - 1);
                }
                self.previous = (q != p).then_some(q);
            }
            Some(_) => self.previous = Some(q),
            None if !self.started || q != p => self.previous = Some(q),
            None => {}
        }
        self.started = true;
        self.found
    }

    /// The crossing, once found.
    pub fn found(&self) -> Option<usize> {
        self.found
    }

    /// Crossings counted so far.
    pub fn seen(&self) -> usize {
        self.seen
    }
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
