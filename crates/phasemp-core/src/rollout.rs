//! Rollouts: what evaluating one `theta` means. [`IdealRollout`] is the
//! paper's Sec. V-A (the trajectory is tracked perfectly); other evaluators
//! (the simulated arm, a real robot) implement [`Evaluator`] too.

use crate::crossing::Crossing;
use crate::params::{ParamError, Parameterization};
use crate::reward::{RewardError, Target, check_beta, reward_unchecked};
use serde::{Deserialize, Serialize};

/// How a rollout ended (docs/method.md §2.5: the last three all get reward 0 and are
/// counted in the run's report).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "status", content = "message")]
pub enum Status {
    /// The joint crossed the target position; the reward is from its velocity.
    Crossed,
    /// The joint never crossed the target position.
    NoCrossing,
    /// The rollout produced a NaN or infinite value.
    NonFinite,
    /// `theta` could not be turned into a movement, or the rollout failed.
    Failed(String),
}

/// The result of one rollout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The reward `R` (0 unless `status` is `Crossed`).
    pub reward: f64,
    /// How the rollout ended.
    pub status: Status,
    /// The crossing, if there was one.
    pub crossing: Option<Crossing>,
}

impl Outcome {
    /// The outcome of a rollout whose first crossing is `crossing`.
    pub fn from_crossing(crossing: Option<Crossing>, target: &Target, beta: f64) -> Self {
        let Some(crossing) = crossing else {
            return Self { reward: 0.0, status: Status::NoCrossing, crossing: None };
        };
        let r = reward_unchecked(crossing.velocity.as_slice(), target.velocity.as_slice(), beta);
        if crossing.velocity.iter().all(|v| v.is_finite()) && r.is_finite() {
            Self { reward: r, status: Status::Crossed, crossing: Some(crossing) }
        } else {
            Self { reward: 0.0, status: Status::NonFinite, crossing: Some(crossing) }
        }
    }

    /// The outcome of a rollout whose movement overflowed before any crossing.
    pub fn non_finite() -> Self {
        Self { reward: 0.0, status: Status::NonFinite, crossing: None }
    }

    /// The outcome of a rollout that failed with `error`.
    pub fn failed(error: impl std::fmt::Display) -> Self {
        Self { reward: 0.0, status: Status::Failed(error.to_string()), crossing: None }
    }
}

/// Anything that maps `theta` to a rollout outcome. Evaluations must be pure
/// (the same `theta` gives the same outcome) so that parallel runs are
/// deterministic.
pub trait Evaluator: Sync {
    /// Runs one rollout.
    fn evaluate(&self, theta: &[f64]) -> Outcome;
}

/// Ideal-tracking rollouts (Sec. V-A): `theta` -> trajectory -> crossing -> reward.
#[derive(Debug, Clone)]
pub struct IdealRollout<P> {
    param: P,
    target: Target,
    beta: f64,
}

impl<P: Parameterization> IdealRollout<P> {
    /// Rollouts of `param` rewarded against `target` with `beta`.
    pub fn new(param: P, target: Target, beta: f64) -> Result<Self, RewardError> {
        check_beta(beta)?;
        target.check(param.joints())?;
        Ok(Self { param, target, beta })
    }

    /// The parameterization.
    pub fn param(&self) -> &P {
        &self.param
    }

    /// The target.
    pub fn target(&self) -> &Target {
        &self.target
    }

    /// The crossing of `theta`'s trajectory.
    pub fn crossing(&self, theta: &[f64]) -> Result<Option<Crossing>, ParamError> {
        self.param.first_crossing(theta, self.target.joint, self.target.position)
    }
}

impl<P: Parameterization> Evaluator for IdealRollout<P> {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        match self.crossing(theta) {
            Ok(crossing) => Outcome::from_crossing(crossing, &self.target, self.beta),
            Err(e) if e.is_non_finite() => Outcome::non_finite(),
            Err(e) => Outcome::failed(e),
        }
    }
}
