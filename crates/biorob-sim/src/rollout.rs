//! Arm rollouts for reward-weighted regression (issue 3, item 5): the
//! paper's Sec. V-B, where a primitive's trajectory is *executed by the arm*
//! and the reward is measured on what the arm did.
//!
//! One rollout of `theta` ([`ArmRollout`]):
//! 1. the parameterization maps `theta` to a trajectory `T x 4` at its step
//!    `dt`;
//! 2. that is decompressed to the robot rate (SPEC 2.6, default 480 Hz) and
//!    becomes the [`DesiredTrajectory`];
//! 3. the arm tracks it ([`track_until`]), stopping a few samples after the
//!    target joint first crosses the target position (the reward needs
//!    nothing later, and this saves about 40 % of the physics);
//! 4. the crossing and the velocity of every joint there are measured on
//!    the *executed* link angles at the sensor rate with SPEC 2.5's rule
//!    (`dt = 1 / 480` s), and rewarded with
//!    [`Outcome::from_crossing`].
//!
//! [`sec_vb_setup`] builds the experiment from an executed original
//! trajectory: compression to `T0` samples, fit, multi-phase mode and the
//! target `ratio x v_orig`, with `v_orig` measured on the executed original
//! by the same rule.
//!
//! ```no_run
//! use biorob_sim::{ArmModel, ArmRolloutSettings, DemoConfig, SecVbSettings, original_trajectory, sec_vb_setup};
//! use phasemp_core::prelude::*;
//! use std::sync::Arc;
//! let model = Arc::new(ArmModel::load_default()?);
//! let original = original_trajectory(&model, &DemoConfig::default())?;
//! let setup = sec_vb_setup(&original, &SecVbSettings { ratio: 2.0, ..Default::default() })?;
//! let rollout = setup.rollout(model, ArmRolloutSettings::default())?;
//! let settings = RwrSettings::new(setup.param.initial_mean(), setup.initial_variance(), 30, 1)
//!     .with_bounds(setup.param.bounds());
//! let mut rwr = settings.check()?;
//! optimize(&mut rwr, &rollout, 20, |_, report| {
//!     println!("{:.3} (flagged {})", report.stats.mean_reward, rollout.take_flag_counts().flagged);
//!     std::ops::ControlFlow::Continue(())
//! })?;
//! let outcome = rollout.evaluate(&rwr.projected_mean());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::DMatrix;
use phasemp_core::crossing::{self, Crossing, crosses};
use phasemp_core::params::{MultiPhase, MultiPhaseSettings, ParamError, Parameterization};
use phasemp_core::primitive::{Fit, FitSettings, Primitive, PrimitiveError};
use phasemp_core::reward::{DEFAULT_BETA, RewardError, Target};
use phasemp_core::rollout::{Evaluator, Outcome, Status};
use phasemp_core::spline::{Sampled, SplineError, compress, decompress};
use serde::{Deserialize, Serialize};

use crate::desired::DesiredTrajectory;
use crate::error::SimError;
use crate::model::{ArmModel, Joints, NJ};
use crate::track::{Executed, StopCondition, TrackOptions, TrackStatus, track_until};

/// Errors from building arm rollouts or the Sec. V-B setup, and from one
/// rollout (which [`Evaluator::evaluate`] turns into [`Outcome::failed`]).
#[derive(Debug, thiserror::Error)]
pub enum RolloutError {
    /// A setting is out of range.
    #[error("arm rollout settings: {0}")]
    Settings(String),
    /// `theta` could not be turned into a trajectory.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Compression or decompression failed.
    #[error(transparent)]
    Spline(#[from] SplineError),
    /// The primitive could not be fitted.
    #[error(transparent)]
    Primitive(#[from] PrimitiveError),
    /// The target could not be built or does not fit the arm.
    #[error(transparent)]
    Reward(#[from] RewardError),
    /// The simulation rejected its input.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// Settings of [`ArmRollout`]. `Default`: desired trajectories decompressed
/// to 480 Hz, stop 4 samples after the crossing, default [`TrackOptions`],
/// `beta = 10`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmRolloutSettings {
    /// Rate the primitive's trajectory is decompressed to (SPEC 2.6) and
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
    target: Target,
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
            target: self.target.clone(),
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
        settings.check()?;
        if param.joints() != NJ {
            return Err(RolloutError::Settings(format!(
                "the parameterization has {} joints, the arm {NJ}",
                param.joints()
            )));
        }
        target.check(NJ)?;
        model.validate_controller()?;
        Ok(ArmRollout { param, model, target, settings, counters: Counters::default() })
    }

    /// The parameterization.
    pub fn param(&self) -> &P {
        &self.param
    }

    /// The arm model.
    pub fn model(&self) -> &Arc<ArmModel> {
        &self.model
    }

    /// The target.
    pub fn target(&self) -> &Target {
        &self.target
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
    /// decompressed to `settings.desired_rate_hz` (SPEC 2.6); `Ok(None)` if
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

    /// Tracks `desired` with this rollout's options and early stop.
    pub fn execute(&self, desired: &DesiredTrajectory) -> Result<Executed, RolloutError> {
        let (joint, p) = (self.target.joint, self.target.position);
        let mut crossing: Option<usize> = None;
        let extra = self.settings.early_stop;
        let stop = |ex: &Executed| {
            let Some(extra) = extra else { return false };
            let n = ex.link.len();
            if crossing.is_none() && n >= 2 && crosses(ex.link[n - 2][joint], ex.link[n - 1][joint], p) {
                crossing = Some(n - 2);
            }
            crossing.is_some_and(|c| n > c + 1 + extra)
        };
        Ok(track_until(&self.model, desired, &self.settings.track, stop)?)
    }

    /// The outcome of an executed rollout: SPEC 2.5's crossing on its link
    /// angles at its own rate, rewarded against the target; `NonFinite` if
    /// the state blew up.
    pub fn outcome_of(&self, executed: &Executed) -> Outcome {
        if executed.status.non_finite {
            return Outcome { reward: 0.0, status: Status::NonFinite, crossing: None };
        }
        match executed_crossing(executed, self.target.joint, self.target.position) {
            Ok(c) => Outcome::from_crossing(c, &self.target, self.settings.beta),
            Err(e) => Outcome::failed(e),
        }
    }
}

impl<P: Parameterization> Evaluator for ArmRollout<P> {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        match self.run(theta) {
            Ok(Some(run)) => run.outcome,
            Ok(None) => Outcome { reward: 0.0, status: Status::NonFinite, crossing: None },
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
/// recording's own rate (SPEC 2.5, `dt = 1 / rate_hz`).
pub fn executed_crossing(
    executed: &Executed,
    joint: usize,
    position: f64,
) -> Result<Option<Crossing>, crossing::CrossingError> {
    crossing::first_crossing(&link_matrix(executed), 1.0 / executed.rate_hz, joint, position)
}

/// Settings of [`sec_vb_setup`]. `Default` is the paper's Sec. V-B with the
/// 2x target: `T0 = 500`, `N = 20`, `h_psi = 100`, `M = 9`, joint 1 through
/// 0.1 rad.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SecVbSettings {
    /// Samples of the compressed demonstration, `T0`.
    pub t0: usize,
    /// Shape basis and fit.
    pub fit: FitSettings,
    /// Phase basis and feasible set.
    pub phase: MultiPhaseSettings,
    /// 0-based joint of the point of interest.
    pub joint: usize,
    /// Its position, rad.
    pub position: f64,
    /// Target velocity ratio of `joint` (the paper: 0.5 and 2).
    pub ratio: f64,
}

impl Default for SecVbSettings {
    fn default() -> Self {
        SecVbSettings {
            t0: 500,
            fit: FitSettings::default(),
            phase: MultiPhaseSettings::default(),
            joint: 0,
            position: 0.1,
            ratio: 2.0,
        }
    }
}

/// The Sec. V-B experiment built from an executed original trajectory.
#[derive(Clone, Debug)]
pub struct SecVbSetup {
    /// The original trajectory's link angles, `n x 4` at `rate_hz`.
    pub original: DMatrix<f64>,
    /// Its rate, Hz.
    pub rate_hz: f64,
    /// Its first crossing, measured at `rate_hz` (gives `v_orig`).
    pub original_crossing: Crossing,
    /// The original compressed to `T0` samples (SPEC 2.6).
    pub compressed: Sampled,
    /// The primitive fitted to `compressed`.
    pub fit: Fit,
    /// The multi-phase mode of the fitted primitive.
    pub param: MultiPhase,
    /// `ratio x v_orig` on the target joint, `v_orig` on the others.
    pub target: Target,
}

impl SecVbSetup {
    /// The paper's Sec. V-B initial variances (SPEC 2.8): `alpha_m` 10,
    /// `T` 50000, `lambda` 0.25.
    pub fn initial_variance(&self) -> Vec<f64> {
        let mut v = vec![10.0; self.param.m() - 1];
        v.extend([50_000.0, 0.25]);
        v
    }

    /// Arm rollouts of this setup's mode and target.
    pub fn rollout(
        &self,
        model: Arc<ArmModel>,
        settings: ArmRolloutSettings,
    ) -> Result<ArmRollout<MultiPhase>, RolloutError> {
        ArmRollout::new(self.param.clone(), model, self.target.clone(), settings)
    }
}

/// Builds Sec. V-B from `original` (the executed original trajectory, the
/// paper's 5959 samples at 480 Hz): compresses it to `T0` samples, fits the
/// primitive, builds the multi-phase mode and the target `ratio x v_orig`,
/// where `v_orig` is the velocity at the first crossing measured on the
/// executed original at its own rate by the same rule as the rollouts.
pub fn sec_vb_setup(original: &Executed, settings: &SecVbSettings) -> Result<SecVbSetup, RolloutError> {
    if original.status.non_finite || original.link.iter().flatten().any(|x| !x.is_finite()) {
        return Err(RolloutError::Settings("the original trajectory is not finite".into()));
    }
    let rate_hz = original.rate_hz;
    let link = link_matrix(original);
    let dt = 1.0 / rate_hz;
    let target = Target::velocity_ratio(&link, dt, settings.joint, settings.position, settings.ratio)?;
    let original_crossing = crossing::first_crossing(&link, dt, settings.joint, settings.position)
        .map_err(RewardError::from)?
        .ok_or(RewardError::OriginalDoesNotCross { joint: settings.joint, position: settings.position })?;
    let compressed = compress(&link, rate_hz, settings.t0)?;
    let fit = Primitive::fit(&compressed.positions, &settings.fit)?;
    let param = settings.phase.check(fit.primitive.clone(), compressed.dt, settings.t0)?;
    Ok(SecVbSetup { original: link, rate_hz, original_crossing, compressed, fit, param, target })
}
