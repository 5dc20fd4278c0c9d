//! Rollouts: what evaluating one `theta` means. [`IdealRollout`] is the
//! paper's Sec. V-A (the trajectory is tracked perfectly); other evaluators
//! (the simulated arm, a real robot) implement [`Evaluator`] too.

use crate::crossing::Crossing;
use crate::params::{ParamError, Parameterization};
use crate::reward::{RewardError, Target, check_beta, reward_of_targets_unchecked};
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
    /// The crossing, if there was one (of the first target, with several).
    pub crossing: Option<Crossing>,
    /// With several targets, the crossing of every target after the first,
    /// in order; empty for one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub later_crossings: Vec<Option<Crossing>>,
    /// The task's own test of success passed (e.g. every target met within
    /// a tolerance); evaluators without one leave it `false`. A run may
    /// stop once its policy mean succeeds (`optimizer.stop`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub succeeded: bool,
}

impl Outcome {
    /// The outcome of a rollout whose first crossing is `crossing`.
    pub fn from_crossing(crossing: Option<Crossing>, target: &Target, beta: f64) -> Self {
        Self::from_crossings(vec![crossing], std::slice::from_ref(target), beta)
    }

    /// The outcome of a rollout against several targets, `crossings[k]`
    /// being the crossing of `targets[k]`: rewarded by
    /// [`reward_of_targets`](crate::reward::reward_of_targets) if every
    /// target was crossed, `NoCrossing` otherwise. `crossing` is the first
    /// target's, `later_crossings` the others'.
    pub fn from_crossings(mut crossings: Vec<Option<Crossing>>, targets: &[Target], beta: f64) -> Self {
        let (reward, status) = if crossings.iter().any(Option::is_none) {
            (0.0, Status::NoCrossing)
        } else {
            let crossed = || crossings.iter().flatten();
            let pairs = crossed().zip(targets).map(|(c, t)| (c.velocity.as_slice(), t.velocity.as_slice()));
            let r = reward_of_targets_unchecked(pairs, beta);
            let finite = crossed().all(|c| c.velocity.iter().all(|v| v.is_finite()));
            if finite && r.is_finite() { (r, Status::Crossed) } else { (0.0, Status::NonFinite) }
        };
        let later_crossings = if crossings.len() > 1 { crossings.split_off(1) } else { Vec::new() };
        let crossing = crossings.into_iter().next().flatten();
        Self { reward, status, crossing, later_crossings, succeeded: false }
    }

    /// The outcome of a rollout without a crossing: `reward` 0 and `status`.
    pub fn uncrossed(status: Status) -> Self {
        Self { reward: 0.0, status, crossing: None, later_crossings: Vec::new(), succeeded: false }
    }

    /// The outcome of a rollout whose movement overflowed before any crossing.
    pub fn non_finite() -> Self {
        Self::uncrossed(Status::NonFinite)
    }

    /// The outcome of a rollout that failed with `error`.
    pub fn failed(error: impl std::fmt::Display) -> Self {
        Self::uncrossed(Status::Failed(error.to_string()))
    }

    /// A rewarded outcome without a crossing, as evaluators of a reward
    /// other than the crossing velocity's give it.
    pub fn rewarded(reward: f64) -> Self {
        Self {
            reward,
            status: Status::Crossed,
            crossing: None,
            later_crossings: Vec::new(),
            succeeded: false,
        }
    }

    /// The crossing of every target, in order: `crossing`, then
    /// `later_crossings`.
    pub fn crossings(self) -> Vec<Option<Crossing>> {
        std::iter::once(self.crossing).chain(self.later_crossings).collect()
    }
}

/// Anything that maps `theta` to a rollout outcome. Evaluations must be pure
/// (the same `theta` gives the same outcome) so that parallel runs are
/// deterministic.
pub trait Evaluator: Sync {
    /// Runs one rollout.
    fn evaluate(&self, theta: &[f64]) -> Outcome;
}

/// Ideal-tracking rollouts (Sec. V-A): `theta` -> trajectory -> crossings
/// of every target -> reward.
#[derive(Debug, Clone)]
pub struct IdealRollout<P> {
    param: P,
    targets: Vec<Target>,
    beta: f64,
}

impl<P: Parameterization> IdealRollout<P> {
    /// Rollouts of `param` rewarded against `target` with `beta`.
    pub fn new(param: P, target: Target, beta: f64) -> Result<Self, RewardError> {
        Self::with_targets(param, vec![target], beta)
    }

    /// Rollouts of `param` rewarded against every one of `targets` (at
    /// least one) with `beta` (docs/method.md §2.5, several targets).
    pub fn with_targets(param: P, targets: Vec<Target>, beta: f64) -> Result<Self, RewardError> {
        check_beta(beta)?;
        if targets.is_empty() {
            return Err(RewardError::TargetCount { velocities: 0, targets: 0 });
        }
        for target in &targets {
            target.check(param.joints())?;
        }
        Ok(Self { param, targets, beta })
    }

    /// The parameterization.
    pub fn param(&self) -> &P {
        &self.param
    }

    /// The first target.
    pub fn target(&self) -> &Target {
        &self.targets[0]
    }

    /// Every target.
    pub fn targets(&self) -> &[Target] {
        &self.targets
    }

    /// The crossing of `theta`'s trajectory through the first target.
    pub fn crossing(&self, theta: &[f64]) -> Result<Option<Crossing>, ParamError> {
        self.param.target_crossing(theta, self.target())
    }

    /// The crossing of `theta`'s trajectory through each target.
    pub fn crossings(&self, theta: &[f64]) -> Result<Vec<Option<Crossing>>, ParamError> {
        self.targets.iter().map(|t| self.param.target_crossing(theta, t)).collect()
    }
}

impl<P: Parameterization> Evaluator for IdealRollout<P> {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        match self.crossings(theta) {
            Ok(crossings) => Outcome::from_crossings(crossings, &self.targets, self.beta),
            Err(e) if e.is_non_finite() => Outcome::non_finite(),
            Err(e) => Outcome::failed(e),
        }
    }
}
