//! The velocity target and the reward of eq. (7) (docs/method.md §2.5).

use crate::crossing::{CrossingError, check_target, first_crossing};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The paper's `beta`.
pub const DEFAULT_BETA: f64 = 10.0;

/// Errors from building a target or computing a reward.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RewardError {
    /// The crossing could not be computed.
    #[error(transparent)]
    Crossing(#[from] CrossingError),
    /// The original trajectory never crosses the target position.
    #[error("the original trajectory's joint {} never crosses {position}", .joint + 1)]
    OriginalDoesNotCross {
        /// 0-based joint.
        joint: usize,
        /// Position in rad.
        position: f64,
    },
    /// Velocity and target have different lengths.
    #[error("velocity has {velocity} joints but the target has {target}")]
    LengthMismatch {
        /// Joints in the velocity.
        velocity: usize,
        /// Joints in the target.
        target: usize,
    },
    /// `beta`, a ratio or a target velocity was not a finite number in range.
    #[error("{what} must be {expected}, got {value}")]
    BadValue {
        /// Which quantity.
        what: &'static str,
        /// What was expected.
        expected: &'static str,
        /// What was given.
        value: f64,
    },
}

/// Pass `joint` through `position` with joint velocities `velocity` (all joints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// 0-based joint whose crossing defines the point of interest.
    pub joint: usize,
    /// Position in rad.
    pub position: f64,
    /// Desired velocity of every joint at the crossing, rad/s.
    pub velocity: DVector<f64>,
}

impl Target {
    /// The paper's target: `joint` gets `ratio` times its original crossing
    /// velocity, every other joint keeps its original crossing velocity,
    /// both measured on `original` (`T x D` at step `dt`) with the same rule.
    pub fn velocity_ratio(
        original: &DMatrix<f64>,
        dt: f64,
        joint: usize,
        position: f64,
        ratio: f64,
    ) -> Result<Self, RewardError> {
        if !ratio.is_finite() {
            return Err(RewardError::BadValue { what: "ratio", expected: "finite", value: ratio });
        }
        let crossing = first_crossing(original, dt, joint, position)?
            .ok_or(RewardError::OriginalDoesNotCross { joint, position })?;
        let mut velocity = crossing.velocity;
        velocity[joint] *= ratio;
        Ok(Self { joint, position, velocity })
    }

    /// Checks that the target is usable for trajectories of `joints` joints.
    pub fn check(&self, joints: usize) -> Result<(), RewardError> {
        check_target(self.joint, joints, self.position)?;
        if self.velocity.len() != joints {
            return Err(RewardError::LengthMismatch { velocity: joints, target: self.velocity.len() });
        }
        if let Some(v) = self.velocity.iter().find(|v| !v.is_finite()) {
            return Err(RewardError::BadValue { what: "target velocity", expected: "finite", value: *v });
        }
        Ok(())
    }
}

/// `R = exp(-beta ||v - v*||_2)` (eq. 7).
///
/// ```
/// let r = phasemp_core::reward::reward(&[2.0, 0.0], &[2.0, 0.1], 10.0).unwrap();
/// assert!((r - (-1.0f64).exp()).abs() < 1e-15);
/// ```
pub fn reward(velocity: &[f64], target: &[f64], beta: f64) -> Result<f64, RewardError> {
    check_beta(beta)?;
    if velocity.len() != target.len() {
        return Err(RewardError::LengthMismatch { velocity: velocity.len(), target: target.len() });
    }
    Ok(reward_unchecked(velocity, target, beta))
}

/// The reward without validation (NaN in, NaN out); hot path.
pub(crate) fn reward_unchecked(velocity: &[f64], target: &[f64], beta: f64) -> f64 {
    let sq: f64 = velocity.iter().zip(target).map(|(v, t)| (v - t) * (v - t)).sum();
    (-beta * sq.sqrt()).exp()
}

pub(crate) fn check_beta(beta: f64) -> Result<(), RewardError> {
    if beta.is_finite() && beta >= 0.0 {
        Ok(())
    } else {
        Err(RewardError::BadValue { what: "beta", expected: "finite and >= 0", value: beta })
    }
}
