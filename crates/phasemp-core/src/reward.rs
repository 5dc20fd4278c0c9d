//! The velocity target and the reward of eq. (7) (docs/method.md §2.5).

use crate::crossing::{Crossing, CrossingError, check_target, nth_crossing};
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
    /// The original trajectory does not cross the target position (as
    /// often as the target's crossing number asks).
    #[error("the original trajectory's joint {} {}", .joint + 1, never_crosses(*.position, *.crossing))]
    OriginalDoesNotCross {
        /// 0-based joint.
        joint: usize,
        /// Position in rad.
        position: f64,
        /// The crossing asked for, from 1.
        crossing: usize,
    },
    /// A crossing velocity for each target was expected.
    #[error("{velocities} crossing velocities for {targets} targets")]
    TargetCount {
        /// Velocities given.
        velocities: usize,
        /// Targets.
        targets: usize,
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

/// Pass `joint` through `position` with joint velocities `velocity` (all
/// joints), at its first crossing of `position` or a later one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// 0-based joint whose crossing defines the point of interest.
    pub joint: usize,
    /// Position in rad.
    pub position: f64,
    /// Desired velocity of every joint at the crossing, rad/s.
    pub velocity: DVector<f64>,
    /// Which crossing of `position` is meant, from 1 (the first, the
    /// paper's; counted as [`crate::crossing::CrossingCounter`] does).
    #[serde(default = "first", skip_serializing_if = "is_first")]
    pub crossing: usize,
}

fn first() -> usize {
    1
}

fn is_first(n: &usize) -> bool {
    *n == 1
}

impl Target {
    /// Pass `joint` through `position` at `velocity`, at the first crossing.
    pub fn new(joint: usize, position: f64, velocity: DVector<f64>) -> Self {
        Self { joint, position, velocity, crossing: 1 }
    }

    /// The same target at the `n`-th crossing of its position (from 1).
    pub fn at_crossing(self, n: usize) -> Self {
        Self { crossing: n, ..self }
    }

    /// This target's crossing on `trajectory` (`T x D` at step `dt`).
    pub fn crossing_on(&self, trajectory: &DMatrix<f64>, dt: f64) -> Result<Option<Crossing>, CrossingError> {
        nth_crossing(trajectory, dt, self.joint, self.position, self.crossing)
    }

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
        Self::new(joint, position, DVector::zeros(0)).with_ratio_of(original, dt, ratio)
    }

    /// This target's joint, position and crossing with the velocity of
    /// [`Target::velocity_ratio`]: `ratio` times `joint`'s original velocity
    /// at that crossing of `original`, the others' kept.
    pub fn with_ratio_of(self, original: &DMatrix<f64>, dt: f64, ratio: f64) -> Result<Self, RewardError> {
        if !ratio.is_finite() {
            return Err(RewardError::BadValue { what: "ratio", expected: "finite", value: ratio });
        }
        let (joint, position, crossing) = (self.joint, self.position, self.crossing);
        let found = self.crossing_on(original, dt)?;
        let found = found.ok_or(RewardError::OriginalDoesNotCross { joint, position, crossing })?;
        let mut velocity = found.velocity;
        velocity[joint] *= ratio;
        Ok(Self { velocity, ..self })
    }

    /// `|v_j - v*_j| / |v*_j|`: the relative error of `velocity` (every
    /// joint's, at the crossing) at the joint of interest.
    pub fn joint_error(&self, velocity: &[f64]) -> f64 {
        let wanted = self.velocity[self.joint];
        (velocity[self.joint] - wanted).abs() / wanted.abs()
    }

    /// Checks that the target is usable for trajectories of `joints` joints.
    pub fn check(&self, joints: usize) -> Result<(), RewardError> {
        check_target(self.joint, joints, self.position)?;
        if self.crossing == 0 {
            return Err(CrossingError::NoCrossingNumber.into());
        }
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
    (-beta * squared_error(velocity, target).sqrt()).exp()
}

/// `||v - v*||^2`.
fn squared_error(velocity: &[f64], target: &[f64]) -> f64 {
    velocity.iter().zip(target).map(|(v, t)| (v - t) * (v - t)).sum()
}

/// The reward of several targets at once (docs/method.md §2.5): eq. (7)
/// over all of their velocity vectors stacked,
/// `R = exp(-beta sqrt(sum_k ||v_k - v*_k||^2))`, which is eq. (7) itself
/// for one target. `velocities[k]` is the crossing velocity of `targets[k]`.
///
/// ```
/// use phasemp_core::reward::{reward, reward_of_targets};
/// let (a, b) = ([2.0, 0.0], [0.5, 0.1]);
/// let (ta, tb) = ([2.3, 0.0], [0.5, -0.3]);
/// let r = reward_of_targets(&[&a[..], &b[..]], &[&ta[..], &tb[..]], 10.0).unwrap();
/// assert!((r - (-10.0 * 0.25f64.sqrt()).exp()).abs() < 1e-15);
/// assert_eq!(reward_of_targets(&[&a[..]], &[&ta[..]], 10.0), reward(&a, &ta, 10.0));
/// ```
pub fn reward_of_targets(velocities: &[&[f64]], targets: &[&[f64]], beta: f64) -> Result<f64, RewardError> {
    check_beta(beta)?;
    if velocities.len() != targets.len() {
        return Err(RewardError::TargetCount { velocities: velocities.len(), targets: targets.len() });
    }
    if let Some((v, t)) = velocities.iter().zip(targets).find(|(v, t)| v.len() != t.len()) {
        return Err(RewardError::LengthMismatch { velocity: v.len(), target: t.len() });
    }
    Ok(reward_of_targets_unchecked(velocities.iter().copied().zip(targets.iter().copied()), beta))
}

/// [`reward_of_targets`] without validation, over `(velocity, target)` pairs.
pub(crate) fn reward_of_targets_unchecked<'a>(
    pairs: impl Iterator<Item = (&'a [f64], &'a [f64])>,
    beta: f64,
) -> f64 {
    let sq: f64 = pairs.map(|(v, t)| squared_error(v, t)).sum();
    (-beta * sq.sqrt()).exp()
}

/// "never crosses 0.1", or "crosses 0.1 fewer than 2 times".
fn never_crosses(position: f64, crossing: usize) -> String {
    if crossing == 1 {
        format!("never crosses {position}")
    } else {
        format!("crosses {position} fewer than {crossing} times")
    }
}

pub(crate) fn check_beta(beta: f64) -> Result<(), RewardError> {
    if beta.is_finite() && beta >= 0.0 {
        Ok(())
    } else {
        Err(RewardError::BadValue { what: "beta", expected: "finite and >= 0", value: beta })
    }
}
