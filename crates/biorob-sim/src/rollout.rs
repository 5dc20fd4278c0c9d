//! Arm rollouts for reward-weighted regression: the paper's Sec. V-B
//! (docs/arm.md §4), where a primitive's trajectory is *executed by the
//! arm* and the reward is measured on what the arm did.
//!
//! One rollout of `theta` ([`ArmRollout`]):
//! 1. the parameterization maps `theta` to a trajectory `T x 4` at its step
//!    `dt`;
//! 2. that is decompressed to the robot rate (docs/method.md §2.6, default 480 Hz) and
//!    becomes the [`DesiredTrajectory`];
//! 3. the arm tracks it ([`track_until`]), stopping a few samples after the
//!    target joint first crosses the target position (the reward needs
//!    nothing later, and this saves about 40 % of the physics);
//! 4. the crossing and the velocity of every joint there are measured on
//!    the *executed* link angles at the sensor rate with the rule of docs/method.md §2.5
//!    (`dt = 1 / 480` s), and rewarded with
//!    [`Outcome::from_crossing`].
//!
//! This module runs rollouts; it does not assemble experiments. The
//! paper's Sec. V-B (demonstration, fit, target, mode, arm) is assembled
//! from a config by `phasemp-experiment` (`Setup::new`, the `arm` plant;
//! its `sec_vb` example). Built by hand, an [`ArmRollout`] needs a
//! parameterization with the arm's 4 joints, the model and a target:
//!
//! ```no_run
//! use biorob_sim::{ArmModel, ArmRollout, ArmRolloutSettings, DemoConfig, link_matrix, original_trajectory};
//! use phasemp_core::prelude::*;
//! use std::sync::Arc;
//! let model = Arc::new(ArmModel::load_default()?);
//! // Any parameterization with 4 joints; here the multi-phase mode of a fit
//! // to the executed original putt (5959 samples at 480 Hz) on 500 samples.
//! let original = original_trajectory(&model, &DemoConfig::default())?;
//! let link = link_matrix(&original);
//! let sampled = compress(&link, original.rate_hz, 500)?;
//! let primitive = Primitive::fit(&sampled.positions, &FitSettings::default())?.primitive;
//! let param = MultiPhaseSettings::default().check(&FittedDemo::new(primitive, sampled.dt, 500)?)?;
//! // Joint 1 through 0.1 rad at twice the velocity it has there.
//! let target = Target::velocity_ratio(&link, 1.0 / original.rate_hz, 0, 0.1, 2.0)?;
//! let rollout = ArmRollout::new(param, model, target, ArmRolloutSettings::default())?;
//! let mu0 = rollout.param().initial_mean();
//! let run = rollout.run(&mu0)?.expect("a finite desired trajectory");
//! println!("reward {:.3}, flagged {}", run.outcome.reward, run.flagged());
//! // An Evaluator: one RWR iteration, rollouts in parallel.
//! let variance = phasemp_core::presets::SEC_V_B.variance(9);
//! let mut rwr = RwrSettings::new(mu0, variance, 30, 1).with_bounds(rollout.param().bounds()).check()?;
//! let report = step(&mut rwr, &rollout)?;
//! println!("{:.3} (flagged {})", report.stats.mean_reward, rollout.take_flag_counts().flagged);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::DMatrix;
use phasemp_core::crossing::{self, Crossing, CrossingCounter};
use phasemp_core::params::{ParamError, Parameterization};
use phasemp_core::reward::{DEFAULT_BETA, RewardError, Target};
use phasemp_core::rollout::{Evaluator, Outcome};
use phasemp_core::spline::{Sampled, SplineError, decompress};
use serde::{Deserialize, Serialize};

use crate::desired::DesiredTrajectory;
use crate::error::SimError;
use crate::model::{ArmModel, Joints, NJ};
use crate::track::{Executed, StopCondition, TrackOptions, TrackStatus, track_until};

/// Errors from building arm rollouts and from one rollout (which [`Evaluator::evaluate`] turns into [`Outcome::failed`]).
#[derive(Debug, thiserror::Error)]
pub enum RolloutError {
    /// A setting is out of range.
    #[error("arm rollout settings: {0}")]
    Settings(String),
    /// `theta` could not be turned into a trajectory.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Decompression failed.
    #[error(transparent)]
    Spline(#[from] SplineError),
    /// The target could not be built or does not fit the arm.
    #[error(transparent)]
    Reward(#[from] RewardError),
    /// The simulation rejected its input.
    #[error(transparent)]
    Sim(#[from] SimError),
}

impl RolloutError {
    /// Whether `theta` was valid but its movement overflowed (a rollout
    /// outcome, [`Status::NonFinite`](phasemp_core::rollout::Status::NonFinite),
    /// rather than a failure).
    pub fn is_non_finite(&self) -> bool {
        matches!(self, Self::Param(e) if e.is_non_finite())
    }
}

/// Settings of [`ArmRollout`]. `Default`: desired trajectories decompressed
/// to 480 Hz, stop 4 samples after the crossing, default [`TrackOptions`],
/// `beta = 10`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmRolloutSettings {
    /// Rate the primitive's trajectory is decompressed to (docs/method.md §2.6) and
    /// handed to the tracker at, Hz. The robot rate, 480 Hz, by default.
    pub desired_rate_hz: f64,
    /// `Some(n)`: end the rollout `n` sensor samples after the first
    /// executed crossing (the crossing of sample `t` needs sample `t + 1`,
    /// so any `n` gives the same crossing); `None`: track the whole desired
    /// trajectory.
    pub early_stop: Option<usize>,
    /// Tracking options (initial state, compensation, extra time, solver).
    /// `track.stop` must be [`StopCondition::Never`]: the rollout sets its
    /// own stop from `early_stop` and the target.
    pub track: TrackOptions,
    /// Reward sharpness `beta` of `R = exp(-beta ||v - v*||)`.
    pub beta: f64,
}

impl Default for ArmRolloutSettings {
    fn default() -> Self {
        ArmRolloutSettings {
            desired_rate_hz: 480.0,
            early_stop: Some(4),
            track: TrackOptions::default(),
            beta: DEFAULT_BETA,
        }
    }
}

impl ArmRolloutSettings {
    /// Sets the decompression rate, Hz.
    pub fn with_desired_rate(mut self, rate_hz: f64) -> Self {
        self.desired_rate_hz = rate_hz;
        self
    }

    /// Sets the early stop (`None`: full rollouts).
    pub fn with_early_stop(mut self, extra_samples: Option<usize>) -> Self {
        self.early_stop = extra_samples;
        self
    }

    /// Sets the tracking options.
    pub fn with_track(mut self, track: TrackOptions) -> Self {
        self.track = track;
        self
    }

    /// Sets `beta`.
    pub fn with_beta(mut self, beta: f64) -> Self {
        self.beta = beta;
        self
    }

    /// Checks the settings.
    pub fn check(&self) -> Result<(), RolloutError> {
        if !(self.desired_rate_hz.is_finite() && self.desired_rate_hz > 0.0) {
            return Err(RolloutError::Settings(format!(
                "desired_rate_hz must be finite and > 0, got {}",
                self.desired_rate_hz
            )));
        }
        if self.track.stop != StopCondition::Never {
            return Err(RolloutError::Settings(
                "track.stop must be Never: the rollout stops after the target crossing (early_stop)".into(),
            ));
        }
        if !(self.track.extra_time.is_finite() && self.track.extra_time >= 0.0) {
            return Err(RolloutError::Settings("track.extra_time must be finite and >= 0".into()));
        }
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return Err(RolloutError::Settings(format!("beta must be finite and >= 0, got {}", self.beta)));
        }
        Ok(())
    }
}

/// Everything one arm rollout produced.
#[derive(Clone, Debug)]
pub struct ArmRun {
    /// The desired trajectory the arm tracked (decompressed primitive).
    pub desired: DesiredTrajectory,
    /// What the arm executed, at the sensor rate (ends a few samples after
    /// the crossing when stopped early).
    pub executed: Executed,
    /// Reward, status and crossing, measured on `executed`.
    pub outcome: Outcome,
}

impl ArmRun {
    /// True if the arm saturated, hit a stop or range, had its desired
    /// clamped, or blew up ([`TrackStatus::flagged`]). A flagged rollout
    /// that crossed keeps its reward.
    pub fn flagged(&self) -> bool {
        self.executed.status.flagged()
    }
}

/// How many rollouts an [`ArmRollout`] ran and how many were flagged, by
/// cause (a rollout may count under several causes). Totals do not depend
/// on the order or thread count of the evaluations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FlagCounts {
    /// Rollouts that reached the tracker.
    pub tracked: usize,
    /// Rollouts with any flag ([`TrackStatus::flagged`]).
    pub flagged: usize,
    /// Rollouts in which some motor torque saturated.
    pub saturated: usize,
    /// Rollouts that hit a motor, spring or link stop.
    pub hit_stop: usize,
    /// Rollouts whose desired angles were clamped into the controller's range.
    pub desired_clamped: usize,
    /// Rollouts that produced a non-finite state.
    pub non_finite: usize,
}

#[derive(Debug, Default)]
struct Counters {
    tracked: AtomicUsize,
    flagged: AtomicUsize,
    saturated: AtomicUsize,
    hit_stop: AtomicUsize,
    desired_clamped: AtomicUsize,
    non_finite: AtomicUsize,
}

impl Counters {
    fn record(&self, s: &TrackStatus) {
        let any = |a: &[usize; NJ]| a.iter().any(|&n| n > 0);
        let add = |c: &AtomicUsize, yes: bool| {
            if yes {
                c.fetch_add(1, Ordering::Relaxed);
            }
        };
        add(&self.tracked, true);
        add(&self.flagged, s.flagged());
        add(&self.saturated, any(&s.saturated_steps));
        add(&self.hit_stop, any(&s.motor_stop_steps) || any(&s.spring_stop_steps) || any(&s.link_stop_steps));
        add(&self.desired_clamped, any(&s.desired_clamped_ticks));
        add(&self.non_finite, s.non_finite);
    }

    fn take(&self, reset: bool) -> FlagCounts {
        let get =
            |c: &AtomicUsize| if reset { c.swap(0, Ordering::Relaxed) } else { c.load(Ordering::Relaxed) };
        FlagCounts {
            tracked: get(&self.tracked),
            flagged: get(&self.flagged),
            saturated: get(&self.saturated),
            hit_stop: get(&self.hit_stop),
            desired_clamped: get(&self.desired_clamped),
            non_finite: get(&self.non_finite),
        }
    }
}

/// Rollouts of a parameterization executed by the simulated arm (Sec. V-B):
/// `theta` -> trajectory -> decompressed desired trajectory -> tracked by
/// the arm -> crossing and velocity on the executed link angles -> reward.
///
/// An [`Evaluator`]: pure (the outcome depends on `theta` only, bit for
/// bit, whatever the thread count) and `Sync`, so the core's driver runs
/// rollouts in parallel with rayon. The model is shared through an [`Arc`].
/// The only state that evaluations change are the [`FlagCounts`] counters,
/// which do not affect outcomes.
#[derive(Debug)]
pub struct ArmRollout<P> {
    param: P,
    model: Arc<ArmModel>,
    targets: Vec<Target>,
    settings: ArmRolloutSettings,
    counters: Counters,
}

/// A copy with the same parameterization, model, target and settings, and
/// its own counters starting at the current counts.
impl<P: Clone> Clone for ArmRollout<P> {
    fn clone(&self) -> Self {
        let c = self.counters.take(false);
        let counters = Counters {
            tracked: c.tracked.into(),
            flagged: c.flagged.into(),
            saturated: c.saturated.into(),
            hit_stop: c.hit_stop.into(),
            desired_clamped: c.desired_clamped.into(),
            non_finite: c.non_finite.into(),
        };
        ArmRollout {
            param: self.param.clone(),
            model: self.model.clone(),
            targets: self.targets.clone(),
            settings: self.settings.clone(),
            counters,
        }
    }
}

impl<P: Parameterization> ArmRollout<P> {
    /// Rollouts of `param` on the arm of `model`, rewarded against `target`.
    /// `param` must have one column per arm joint.
    pub fn new(
        param: P,
        model: Arc<ArmModel>,
        target: Target,
        settings: ArmRolloutSettings,
    ) -> Result<Self, RolloutError> {
        Self::with_targets(param, model, vec![target], settings)
    }

    /// Rollouts rewarded against every one of `targets` (at least one) at
    /// once (docs/method.md §2.5, several targets); an early stop waits for
    /// the last of their crossings.
    pub fn with_targets(
        param: P,
        model: Arc<ArmModel>,
        targets: Vec<Target>,
        settings: ArmRolloutSettings,
    ) -> Result<Self, RolloutError> {
        settings.check()?;
        if targets.is_empty() {
            return Err(RolloutError::Settings("an arm rollout needs at least one target".into()));
        }
        if param.joints() != NJ {
            return Err(RolloutError::Settings(format!(
                "the parameterization has {} joints, the arm {NJ}",
                param.joints()
            )));
        }
        for target in &targets {
            target.check(NJ)?;
        }
        model.validate_controller()?;
        Ok(ArmRollout { param, model, targets, settings, counters: Counters::default() })
    }

    /// The parameterization.
    pub fn param(&self) -> &P {
        &self.param
    }

    /// The arm model.
    pub fn model(&self) -> &Arc<ArmModel> {
        &self.model
    }

    /// The first target.
    pub fn target(&self) -> &Target {
        &self.targets[0]
    }

    /// Every target.
    pub fn targets(&self) -> &[Target] {
        &self.targets
    }

    /// The settings.
    pub fn settings(&self) -> &ArmRolloutSettings {
        &self.settings
    }

    /// Rollouts tracked and flagged since creation or the last
    /// [`ArmRollout::take_flag_counts`].
    pub fn flag_counts(&self) -> FlagCounts {
        self.counters.take(false)
    }

    /// Rollouts tracked and flagged since the last call (or since creation),
    /// resetting the counters: call it between iterations for per-iteration
    /// counts.
    pub fn take_flag_counts(&self) -> FlagCounts {
        self.counters.take(true)
    }

    /// The desired trajectory of `theta`: its primitive trajectory
    /// decompressed to `settings.desired_rate_hz` (docs/method.md §2.6); `Ok(None)` if
    /// it has a non-finite sample.
    pub fn desired(&self, theta: &[f64]) -> Result<Option<DesiredTrajectory>, RolloutError> {
        let positions = self.param.trajectory(theta)?;
        if positions.iter().any(|x| !x.is_finite()) {
            return Ok(None);
        }
        let samples = Sampled { dt: self.param.dt(), positions };
        let dense = decompress(&samples, self.settings.desired_rate_hz)?;
        if dense.iter().any(|x| !x.is_finite()) {
            return Ok(None);
        }
        Ok(Some(DesiredTrajectory::new(self.settings.desired_rate_hz, joint_rows(&dense))?))
    }

    /// One rollout of `theta` with everything it produced. `Err` when
    /// `theta` gives no trajectory (wrong length, bad `T`) or the tracker
    /// rejects it; `Ok(None)` when the desired trajectory is not finite
    /// (the evaluator's [`Status::NonFinite`]). A state that blows up
    /// during tracking is a run with status `NonFinite`.
    pub fn run(&self, theta: &[f64]) -> Result<Option<ArmRun>, RolloutError> {
        let Some(desired) = self.desired(theta)? else { return Ok(None) };
        let executed = self.execute(&desired)?;
        self.counters.record(&executed.status);
        let outcome = self.outcome_of(&executed);
        Ok(Some(ArmRun { desired, executed, outcome }))
    }

    /// Counts `status` in the flag counters, for a rollout tracked outside
    /// [`ArmRollout::run`] (e.g. a putt).
    pub fn record_flags(&self, status: &TrackStatus) {
        self.counters.record(status);
    }

    /// Tracks `desired` with this rollout's options and early stop (`extra`
    /// samples after the last target's crossing).
    pub fn execute(&self, desired: &DesiredTrajectory) -> Result<Executed, RolloutError> {
        let mut counters: Vec<CrossingCounter> = self
            .targets
            .iter()
            .map(|t| CrossingCounter::new(t.position, t.crossing))
            .collect::<Result<_, _>>()
            .map_err(|e| RolloutError::Reward(e.into()))?;
        let mut fed = 0;
        let extra = self.settings.early_stop;
        let stop = |ex: &Executed| {
            let Some(extra) = extra else { return false };
            let n = ex.link.len();
            for sample in &ex.link[fed..n] {
                for (counter, t) in counters.iter_mut().zip(&self.targets) {
                    counter.push(sample[t.joint]);
                }
            }
            fed = n;
            let last = counters.iter().try_fold(0, |last, c| c.found().map(|c| last.max(c)));
            last.is_some_and(|c| n > c + 1 + extra)
        };
        Ok(track_until(&self.model, desired, &self.settings.track, stop)?)
    }

    /// The outcome of an executed rollout: the crossing of docs/method.md §2.5 on its link
    /// angles at its own rate, rewarded against the target; `NonFinite` if
    /// the state blew up.
    pub fn outcome_of(&self, executed: &Executed) -> Outcome {
        if executed.status.non_finite {
            return Outcome::non_finite();
        }
        let (link, dt) = (link_matrix(executed), 1.0 / executed.rate_hz);
        let crossings: Result<Vec<_>, _> = self.targets.iter().map(|t| t.crossing_on(&link, dt)).collect();
        match crossings {
            Ok(crossings) => Outcome::from_crossings(crossings, &self.targets, self.settings.beta),
            Err(e) => Outcome::failed(e),
        }
    }
}

impl<P: Parameterization> Evaluator for ArmRollout<P> {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        match self.run(theta) {
            Ok(Some(run)) => run.outcome,
            Ok(None) => Outcome::non_finite(),
            Err(e) if e.is_non_finite() => Outcome::non_finite(),
            Err(e) => Outcome::failed(e),
        }
    }
}

/// Rows of a `T x 4` matrix as joint arrays.
fn joint_rows(m: &DMatrix<f64>) -> Vec<Joints> {
    (0..m.nrows()).map(|i| std::array::from_fn(|j| m[(i, j)])).collect()
}

/// The executed link angles as a `T x 4` matrix (one row a sample).
pub fn link_matrix(executed: &Executed) -> DMatrix<f64> {
    DMatrix::from_fn(executed.link.len(), NJ, |i, j| executed.link[i][j])
}

/// The first crossing of `position` by `joint` in the executed link angles,
/// with the forward-difference velocity of every joint there, at the
/// recording's own rate (docs/method.md §2.5, `dt = 1 / rate_hz`).
pub fn executed_crossing(
    executed: &Executed,
    joint: usize,
    position: f64,
) -> Result<Option<Crossing>, crossing::CrossingError> {
    crossing::first_crossing(&link_matrix(executed), 1.0 / executed.rate_hz, joint, position)
}
