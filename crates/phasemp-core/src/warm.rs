//! The convex warm start (docs/method.md §4.2): RWR's initial policy from a convex plan, corrected
//! on the plant that will run the rollouts.
//!
//! A [`plan`](crate::plan) meets one joint's target velocity under ideal
//! tracking. A real or simulated elastic arm differs in two ways: the
//! target joint over- or undershoots the planned velocity, and the other
//! joints' crossing velocities, which the ideal path barely moves, are set
//! by the arm's dynamics. Knobs of the plan move the whole crossing
//! velocity vector smoothly: the amplitude `lambda` and, per target `k`,
//! the velocity asked of its joint, `rho_k v*_k,j`. A warm start
//!
//! 1. **corrects** `u = (lambda, rho_1, ..., rho_K)` on the plant by
//!    Levenberg-Marquardt on the residual `v(theta(u)) - v*`, where
//!    `theta(u)` is the plan's fitted `theta`, `v` the crossing velocities
//!    the plant measured and `v*` the targets', every target's stacked (the
//!    reward depends on nothing else; its norm is the distance of the
//!    reward of several targets). The Jacobian is by forward differences:
//!    each round executes a trial `u` and its `K + 1` neighbours in one
//!    batch. A trial is kept only if it lowers `||v - v*||`; the
//!    rounds stop when that improves by less than
//!    [`WarmStartSettings::tolerance`], or after
//!    [`WarmStartSettings::max_rounds`];
//! 2. **measures** at the corrected `theta` how far each parameter alone
//!    moves the crossing velocity, `s_i = ||dv / dtheta_i||` (forward
//!    differences, one batch), and sets the initial covariance to
//!    `diag((velocity_spread / s_i)^2)`, capped by
//!    [`WarmStartSettings::max_variance`]: each parameter at one standard
//!    deviation moves the crossing velocity by
//!    [`WarmStartSettings::velocity_spread`], so the samples start close to
//!    the corrected plan's reward instead of scattering over the whole
//!    reward landscape as a cold start must.
//!
//! It is an ask/tell loop like [`Rwr`](crate::rwr::Rwr), so the plant may
//! be a simulator or a real robot; [`warm_start`] runs it on an
//! [`Evaluator`]. [`WarmStart::state`] checkpoints it (what it was told;
//! [`WarmStart::replay`] restores it without a rollout).
//!
//! ```
//! use nalgebra::{DMatrix, DVector};
//! use phasemp_core::prelude::*;
//! use phasemp_core::warm::{WarmStart, WarmStartSettings, warm_start};
//! let (t0, dt) = (200, 0.01);
//! let demo = DMatrix::from_fn(t0, 2, |t, d| {
//!     let s = t as f64 / (t0 - 1) as f64;
//!     if d == 0 { (3.0 * s).sin() } else { 0.3 * (5.0 * s).cos() }
//! });
//! let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
//! let target = Target::velocity_ratio(&demo, dt, 0, 0.5, 2.0).unwrap();
//! let fitted = FittedDemo::new(primitive, dt, t0).unwrap();
//! // Rollouts with ideal tracking stand in for the plant here.
//! let mode = MultiPhaseSettings::default().check(&fitted).unwrap();
//! let plant = IdealRollout::new(mode, target.clone(), 10.0).unwrap();
//! let problem = PlanProblem::new(fitted, vec![target]);
//! let start = WarmStart::new(problem, PlanSettings::default(), WarmStartSettings::default()).unwrap();
//! let warm = warm_start(start, &plant).unwrap();
//! assert!(warm.reward(10.0) > 0.5 && warm.variance.len() == warm.theta.len());
//! ```

use crate::driver::evaluate_all;
use crate::params::{ParamError, Parameterization};
use crate::plan::{Plan, PlanError, PlanProblem, PlanSettings, plan};
use crate::reward::{RewardError, Target};
use crate::rollout::{Evaluator, Outcome, Status};
use crate::rwr::Bounds;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors of a warm start.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WarmError {
    /// A setting is out of its range.
    #[error("warm start setting {what} = {value}: expected {expected}")]
    BadSetting {
        /// The setting.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// A list setting with another number of entries than the parameters.
    #[error("warm start setting {what} has {got} entries, expected {expected} (one per parameter)")]
    Length {
        /// The setting.
        what: &'static str,
        /// Entries given.
        got: usize,
        /// Parameters.
        expected: usize,
    },
    /// The problem to start from has no target.
    #[error("a warm start corrects the plan of at least one velocity target, the problem has none")]
    NoTarget,
    /// The plan to start from cannot be made.
    #[error("planning the warm start (lambda {lambda}, joint velocities {velocities:?} rad/s)")]
    Plan {
        /// Amplitude of the plan.
        lambda: f64,
        /// Velocity asked of each target's joint.
        velocities: Vec<f64>,
        /// Why.
        #[source]
        source: PlanError,
    },
    /// The plan's `theta` does not cross a target's position on the plant.
    #[error(
        "the plan's theta does not pass {} on the rollouts: there is no crossing velocity to correct",
        crossing_names(.targets)
    )]
    NoCrossing {
        /// Every target, `(0-based joint, position in rad)`: one of them
        /// was not crossed.
        targets: Vec<(usize, f64)>,
    },
    /// `tell` got a different number of velocities than `ask` gave thetas.
    #[error("tell got {got} crossing velocities for the {expected} thetas of ask")]
    BatchSize {
        /// Thetas asked.
        expected: usize,
        /// Velocities told.
        got: usize,
    },
    /// A told velocity has the wrong number of entries.
    #[error(
        "crossing velocity {index} has {got} entries, expected {expected}: one per joint, every target's stacked"
    )]
    VelocityLength {
        /// Its index in the batch.
        index: usize,
        /// Entries given.
        got: usize,
        /// Joints.
        expected: usize,
    },
    /// `tell` without a pending `ask`.
    #[error("tell without a pending ask")]
    NothingAsked,
    /// A replayed state asks other thetas than this warm start does.
    #[error(
        "the saved warm start does not match this one at batch {batch} (another primitive, target or settings, or this one is not fresh)"
    )]
    ReplayMismatch {
        /// 0-based batch where they part.
        batch: usize,
    },
    /// The target does not fit the primitive.
    #[error(transparent)]
    Target(#[from] RewardError),
    /// The multi-phase mode of the plan's fit is invalid.
    #[error(transparent)]
    Param(#[from] ParamError),
}

/// Settings of a warm start; [`WarmStart::new`] checks them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WarmStartSettings {
    /// Largest number of executed correction rounds after the first, which
    /// executes the plan itself and its two neighbours (3 rollouts each;
    /// default 8; 0 executes the plan alone, keeps it and only measures the
    /// covariance).
    pub max_rounds: usize,
    /// A round that improves `||v - v*||` by less than this, rad/s, ends the
    /// correction (default 1e-3).
    pub tolerance: f64,
    /// Forward-difference step of `lambda` (default 0.02).
    pub lambda_step: f64,
    /// Forward-difference step of each `rho`, the asked over the target
    /// velocity of a target's joint (default 0.01).
    pub ratio_step: f64,
    /// Largest change of `lambda` in one round (default 0.3; halved after
    /// each rejected round, doubled back after each kept one).
    pub max_lambda_change: f64,
    /// Largest change of each `rho` in one round (default 0.25).
    pub max_ratio_change: f64,
    /// Crossing-velocity change, rad/s, that one standard deviation of each
    /// parameter causes in the initial covariance (default 0.01, which
    /// costs a sample about `exp(-beta 0.01)`, 10% reward at `beta = 10`).
    pub velocity_spread: f64,
    /// Relative forward-difference step of the sensitivities:
    /// `step * max(|theta_i|, 1)`, at least 1 for integer parameters
    /// (default 0.01).
    pub sensitivity_step: f64,
    /// Largest initial variance per parameter (default: the cold start's of
    /// docs/method.md §2.8 Sec. V-A, 10 per `alpha`, 1000 for `T`, 0.1 for `lambda`).
    pub max_variance: Option<Vec<f64>>,
}

impl Default for WarmStartSettings {
    fn default() -> Self {
        Self {
            max_rounds: 8,
            tolerance: 1e-3,
            lambda_step: 0.02,
            ratio_step: 0.01,
            max_lambda_change: 0.3,
            max_ratio_change: 0.25,
            velocity_spread: 0.01,
            sensitivity_step: 0.01,
            max_variance: None,
        }
    }
}

impl WarmStartSettings {
    /// Checks the settings for a `theta` of `dim` parameters.
    pub fn check(&self, dim: usize) -> Result<(), WarmError> {
        let bad = |what, value, expected| Err(WarmError::BadSetting { what, value, expected });
        for (what, value) in [
            ("tolerance", self.tolerance),
            ("lambda_step", self.lambda_step),
            ("ratio_step", self.ratio_step),
            ("max_lambda_change", self.max_lambda_change),
            ("max_ratio_change", self.max_ratio_change),
            ("velocity_spread", self.velocity_spread),
            ("sensitivity_step", self.sensitivity_step),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return bad(what, value, "finite and > 0");
            }
        }
        if self.max_rounds > 1000 {
            return bad("max_rounds", self.max_rounds as f64, "at most 1000");
        }
        if let Some(v) = &self.max_variance {
            if v.len() != dim {
                return Err(WarmError::Length { what: "max_variance", got: v.len(), expected: dim });
            }
            if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                return bad("max_variance", *x, "finite and > 0");
            }
        }
        Ok(())
    }

    fn variance_cap(&self, m: usize) -> Vec<f64> {
        self.max_variance.clone().unwrap_or_else(|| crate::presets::SEC_V_A.variance(m))
    }
}

/// One correction round: the trial and whether it was kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectionRound {
    /// Amplitude of the trial plan.
    pub lambda: f64,
    /// Asked over target velocity of the (first) target's joint.
    pub ratio: f64,
    /// With several targets, `rho` of every target after the first, in
    /// order; empty for one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub later_ratios: Vec<f64>,
    /// `||v - v*||` on the plant, rad/s (`None`: no crossing, or no plan
    /// could be made there, which costs no rollout and no round).
    pub error: Option<f64>,
    /// Whether the trial became the current point.
    pub accepted: bool,
    /// Rollouts the round executed (0 where no plan could be made).
    pub rollouts: usize,
}

/// What a finished warm start hands to RWR.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WarmStartResult {
    /// The initial policy mean: the corrected plan's `theta`.
    pub theta: Vec<f64>,
    /// The initial covariance diagonal.
    pub variance: Vec<f64>,
    /// `||dv / dtheta_i||` on the plant, (rad/s) per unit of `theta_i`.
    pub sensitivity: Vec<f64>,
    /// Amplitude of the corrected plan.
    pub lambda: f64,
    /// Asked over target velocity of the (first) target's joint in the
    /// corrected plan.
    pub ratio: f64,
    /// With several targets, `rho` of every target after the first;
    /// empty for one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub later_ratios: Vec<f64>,
    /// Crossing velocity of `theta` on the plant (with several targets,
    /// every target's, stacked in order).
    pub velocity: Vec<f64>,
    /// `||velocity - v*||`, rad/s.
    pub error: f64,
    /// Rollouts the warm start executed.
    pub rollouts: usize,
    /// The correction rounds, the plan itself first.
    pub rounds: Vec<CorrectionRound>,
}

impl WarmStartResult {
    /// The reward of `theta` on the plant (eq. 7).
    pub fn reward(&self, beta: f64) -> f64 {
        (-beta * self.error).exp()
    }

    /// The corrected plan's `theta` for `problem`, the warm start's problem
    /// with other target velocities: planned at this result's `lambda`
    /// with each target's joint asked this result's ratio times its
    /// velocity, without a rollout. A plant's crossing velocity follows the
    /// asked one near the corrected point, so a target scaled by `s` gives
    /// a `theta` whose measured velocity is about `s` times this one's.
    pub fn replanned(&self, problem: &PlanProblem, settings: &PlanSettings) -> Result<Vec<f64>, WarmError> {
        let mut targets = problem.targets.clone();
        let ratios = std::iter::once(self.ratio).chain(self.later_ratios.iter().copied());
        for (target, rho) in targets.iter_mut().zip(ratios) {
            target.velocity[target.joint] *= rho;
        }
        let asked = PlanProblem { lambda: self.lambda, targets, ..problem.clone() };
        match plan(&asked, settings) {
            Ok(plan) => Ok(plan.theta),
            Err(source) => {
                let velocities = asked.targets.iter().map(|t| t.velocity[t.joint]).collect();
                Err(WarmError::Plan { lambda: self.lambda, velocities, source })
            }
        }
    }
}

/// A point of the correction: `u = (lambda, rho_1, ..., rho_K)` and its
/// plan.
#[derive(Debug, Clone)]
struct Point {
    u: DVector<f64>,
    plan: Plan,
}

impl Point {
    /// A round that tried this point.
    fn round(&self, error: Option<f64>, accepted: bool, rollouts: usize) -> CorrectionRound {
        round_at(&self.u, error, accepted, rollouts)
    }
}

fn round_at(u: &DVector<f64>, error: Option<f64>, accepted: bool, rollouts: usize) -> CorrectionRound {
    let (ratio, later_ratios) = (u[1], u.iter().skip(2).copied().collect());
    CorrectionRound { lambda: u[0], ratio, later_ratios, error, accepted, rollouts }
}

/// The accepted point with what the plant measured there.
#[derive(Debug, Clone)]
struct Current {
    point: Point,
    velocity: DVector<f64>,
    error: f64,
    /// `dv/du`, one column per entry of `u` (0 where its neighbour gave
    /// nothing).
    jacobian: Vec<DVector<f64>>,
}

/// What an ask is waiting for.
#[derive(Debug, Clone)]
enum Pending {
    /// A trial and, where a plan could be made, its neighbours.
    Correction { trial: Box<Point>, neighbours: Vec<bool> },
    /// `theta` with one coordinate stepped, and the steps.
    Sensitivity { steps: Vec<f64> },
}

/// A pending ask: what it is and the thetas it gave.
#[derive(Debug, Clone)]
struct Batch {
    pending: Pending,
    thetas: Vec<Vec<f64>>,
}

/// An ask/tell warm start; see the module documentation.
#[derive(Debug, Clone)]
pub struct WarmStart {
    /// The plan problem of `u = (lambda, 1, ..., 1)`: its targets, its
    /// starting amplitude and the mode of `theta`.
    problem: PlanProblem,
    plan: PlanSettings,
    settings: WarmStartSettings,
    bounds: Bounds,
    current: Option<Current>,
    damping: f64,
    /// Fraction of the largest changes a round may make (a trust region:
    /// damping alone cannot shorten a step that the limits clip).
    trust: f64,
    pending: Option<Batch>,
    rounds: Vec<CorrectionRound>,
    correcting: bool,
    rollouts: usize,
    result: Option<WarmStartResult>,
    told: Vec<ToldBatch>,
}

/// One batch a warm start asked and was told.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToldBatch {
    /// The thetas asked.
    pub thetas: Vec<Vec<f64>>,
    /// The crossing velocities told, every target's stacked (`None`: a
    /// target not crossed).
    pub velocities: Vec<Option<Vec<f64>>>,
}

/// What a warm start was told so far: replayed on a fresh [`WarmStart`] of
/// the same problem and settings ([`WarmStart::replay`]), it
/// brings it back to the same point, bit for bit, without a rollout.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarmStartState {
    /// Every told batch, in order.
    pub batches: Vec<ToldBatch>,
}

/// Starting Levenberg-Marquardt damping (relative to `diag(J^T J)`), and
/// the damping at which the correction gives up.
const DAMPING_START: f64 = 1e-3;
const DAMPING_MAX: f64 = 1e6;

impl WarmStart {
    /// A warm start from the plan of `problem`, which has at least one
    /// target (each target's whole crossing velocity is what the plant is
    /// corrected to), planned with `plan`. Its `lambda` is the starting
    /// amplitude and its `mode` the multi-phase mode of `theta`; every
    /// trial plan is `problem` at another amplitude and joint velocities.
    pub fn new(
        problem: PlanProblem,
        plan: PlanSettings,
        settings: WarmStartSettings,
    ) -> Result<Self, WarmError> {
        if problem.targets.is_empty() {
            return Err(WarmError::NoTarget);
        }
        let mode = problem.mode.check(&problem.demo)?;
        for target in &problem.targets {
            target.check(problem.demo.joints())?;
        }
        settings.check(mode.dim())?;
        Ok(Self {
            bounds: mode.bounds(),
            current: None,
            damping: DAMPING_START,
            trust: 1.0,
            pending: None,
            rounds: Vec::new(),
            correcting: true,
            rollouts: 0,
            result: None,
            problem,
            plan,
            settings,
            told: Vec::new(),
        })
    }

    /// The thetas to execute next (the same until [`WarmStart::tell`]);
    /// empty once the warm start is done.
    pub fn ask(&mut self) -> Result<&[Vec<f64>], WarmError> {
        if self.pending.is_none() && self.result.is_none() {
            if self.correcting {
                self.pending = self.next_correction()?;
            }
            if self.pending.is_none() {
                self.pending = Some(self.sensitivity_batch());
            }
        }
        Ok(self.pending.as_ref().map_or(&[], |b| b.thetas.as_slice()))
    }

    /// The crossing velocities the plant measured for the thetas of the
    /// last [`WarmStart::ask`], in order, each target's stacked (as
    /// [`crossing_velocities`] gives them); `None` (or a non-finite entry)
    /// where a target's joint did not cross.
    pub fn tell(&mut self, velocities: &[Option<DVector<f64>>]) -> Result<(), WarmError> {
        let batch = self.pending.as_ref().ok_or(WarmError::NothingAsked)?;
        if velocities.len() != batch.thetas.len() {
            return Err(WarmError::BatchSize { expected: batch.thetas.len(), got: velocities.len() });
        }
        let expected = self.stacked_target().len();
        for (index, v) in velocities.iter().enumerate() {
            if let Some(v) = v.as_ref().filter(|v| v.len() != expected) {
                return Err(WarmError::VelocityLength { index, got: v.len(), expected });
            }
        }
        let velocities: Vec<Option<DVector<f64>>> =
            velocities.iter().map(|v| v.clone().filter(|v| v.iter().all(|x| x.is_finite()))).collect();
        let first_round = matches!(batch.pending, Pending::Correction { .. }) && self.current.is_none();
        if first_round && velocities[0].is_none() {
            let targets = self.problem.targets.iter().map(|t| (t.joint, t.position)).collect();
            return Err(WarmError::NoCrossing { targets });
        }
        let batch = self.pending.take().expect("checked above");
        let told = velocities.iter().map(|v| v.as_ref().map(|v| v.iter().copied().collect())).collect();
        self.told.push(ToldBatch { thetas: batch.thetas, velocities: told });
        self.rollouts += velocities.len();
        let pending = batch.pending;
        match pending {
            Pending::Correction { trial, neighbours } => {
                self.tell_correction(*trial, neighbours, &velocities)
            }
            Pending::Sensitivity { steps } => self.tell_sensitivity(&steps, &velocities),
        }
        Ok(())
    }

    /// What the warm start was told so far, to checkpoint it (serde).
    pub fn state(&self) -> WarmStartState {
        WarmStartState { batches: self.told.clone() }
    }

    /// Replays `state` on this warm start, which must be fresh and of the
    /// same problem and settings as the one `state` came from:
    /// every batch it asks must be the batch `state` recorded.
    pub fn replay(&mut self, state: &WarmStartState) -> Result<(), WarmError> {
        if !self.told.is_empty() || self.pending.is_some() {
            return Err(WarmError::ReplayMismatch { batch: 0 });
        }
        for (batch, told) in state.batches.iter().enumerate() {
            if self.ask()? != told.thetas.as_slice() {
                return Err(WarmError::ReplayMismatch { batch });
            }
            let velocities: Vec<Option<DVector<f64>>> =
                told.velocities.iter().map(|v| v.as_ref().map(|v| DVector::from_column_slice(v))).collect();
            self.tell(&velocities)?;
        }
        Ok(())
    }

    /// Whether the warm start is done ([`WarmStart::result`] is there).
    pub fn is_done(&self) -> bool {
        self.result.is_some()
    }

    /// The result, once done.
    pub fn result(&self) -> Option<&WarmStartResult> {
        self.result.as_ref()
    }

    /// The plan of the current point (the corrected plan once done).
    pub fn plan(&self) -> Option<&Plan> {
        self.current.as_ref().map(|c| &c.point.plan)
    }

    /// The first target.
    pub fn target(&self) -> &Target {
        &self.problem.targets[0]
    }

    /// Every target.
    pub fn targets(&self) -> &[Target] {
        &self.problem.targets
    }

    /// `v*`: every target's crossing velocity, stacked.
    fn stacked_target(&self) -> DVector<f64> {
        let all = self.problem.targets.iter().flat_map(|t| t.velocity.iter().copied());
        DVector::from_iterator(self.problem.targets.len() * self.target().velocity.len(), all)
    }

    /// Rollouts told so far.
    pub fn rollouts(&self) -> usize {
        self.rollouts
    }

    /// The plan at `u = (lambda, rho_1, ..., rho_K)`: the base problem at
    /// amplitude `lambda`, target `k`'s joint asked `rho_k` times its
    /// target velocity (the plan reads no other entry).
    fn point(&self, u: DVector<f64>) -> Result<Point, WarmError> {
        let mut targets = self.problem.targets.clone();
        for (target, rho) in targets.iter_mut().zip(u.iter().skip(1)) {
            target.velocity[target.joint] *= rho;
        }
        let problem = PlanProblem { lambda: u[0], targets, ..self.problem.clone() };
        match plan(&problem, &self.plan) {
            Ok(plan) => Ok(Point { u, plan }),
            Err(source) => {
                let velocities = problem.targets.iter().map(|t| t.velocity[t.joint]).collect();
                Err(WarmError::Plan { lambda: u[0], velocities, source })
            }
        }
    }

    /// The starting point, `u = (lambda, 1, ..., 1)`.
    fn start(&self) -> DVector<f64> {
        let mut u = DVector::from_element(self.problem.targets.len() + 1, 1.0);
        u[0] = self.problem.lambda;
        u
    }

    /// Forward-difference step of `u`'s entry `k`.
    fn u_step(&self, k: usize) -> f64 {
        if k == 0 { self.settings.lambda_step } else { self.settings.ratio_step }
    }

    /// `u` with entry `k` moved by its forward-difference step.
    fn neighbour(&self, u: &DVector<f64>, k: usize) -> DVector<f64> {
        let mut n = u.clone();
        n[k] += self.u_step(k);
        n
    }

    /// The next correction batch, or `None` once the correction gives up.
    fn next_correction(&mut self) -> Result<Option<Batch>, WarmError> {
        let trial = loop {
            let Some(current) = &self.current else {
                break self.point(self.start())?;
            };
            let u = self.lm_step(current);
            match self.point(u.clone()) {
                Ok(trial) => break trial,
                Err(_) => {
                    // No plan there (e.g. the joint no longer passes the
                    // position): a rejected round, without a rollout.
                    self.rounds.push(round_at(&u, None, false, 0));
                    self.reject();
                    if !self.correcting {
                        return Ok(None);
                    }
                }
            }
        };
        let with_neighbours = self.current.is_some() || self.settings.max_rounds > 0;
        let mut thetas = vec![trial.plan.theta.clone()];
        let neighbours = (0..trial.u.len())
            .map(|k| {
                let plan = with_neighbours.then(|| self.point(self.neighbour(&trial.u, k)).ok()).flatten();
                plan.map(|p| thetas.push(p.plan.theta)).is_some()
            })
            .collect();
        Ok(Some(Batch { pending: Pending::Correction { trial: Box::new(trial), neighbours }, thetas }))
    }

    /// A rejected round: more damping, a smaller trust region; the
    /// correction ends when the damping or the rounds run out.
    fn reject(&mut self) {
        self.damping *= 10.0;
        self.trust *= 0.5;
        if self.damping > DAMPING_MAX || self.rounds_out() {
            self.correcting = false;
        }
    }

    /// Whether the executed rounds after the first reached `max_rounds`.
    fn rounds_out(&self) -> bool {
        self.rounds.iter().filter(|r| r.rollouts > 0).count() > self.settings.max_rounds
    }

    /// The damped Gauss-Newton step from `current`, limited per round.
    fn lm_step(&self, current: &Current) -> DVector<f64> {
        let residual = &current.velocity - self.stacked_target();
        let j = &current.jacobian;
        let n = j.len();
        let a = DMatrix::from_fn(n, n, |r, c| j[r].dot(&j[c]));
        let g = DVector::from_fn(n, |r, _| j[r].dot(&residual));
        let damped = &a + DMatrix::from_diagonal(&(a.diagonal().map(|d| d.max(1e-12)) * self.damping));
        let step = damped.try_inverse().map_or(DVector::zeros(n), |inv| -(inv * g));
        let s = &self.settings;
        let (dl, dr) = (self.trust * s.max_lambda_change, self.trust * s.max_ratio_change);
        let limited =
            step.map_with_location(|k, _, x| if k == 0 { x.clamp(-dl, dl) } else { x.clamp(-dr, dr) });
        let last = self.bounds.lower.len() - 1;
        let mut u = &current.point.u + limited;
        u[0] = u[0].clamp(self.bounds.lower[last], self.bounds.upper[last]);
        u
    }

    fn tell_correction(&mut self, trial: Point, neighbours: Vec<bool>, velocities: &[Option<DVector<f64>>]) {
        let rollouts = velocities.len();
        let target = self.stacked_target();
        let error = velocities[0].as_ref().map(|v| (v - &target).norm());
        let previous = self.current.as_ref().map(|c| c.error);
        let accepted = match (error, previous) {
            (Some(e), Some(p)) => e < p,
            (Some(_), None) => true,
            (None, _) => false,
        };
        self.rounds.push(trial.round(error, accepted, rollouts));
        if accepted {
            let (velocity, error) =
                (velocities[0].clone().expect("accepted trials crossed"), error.unwrap_or(0.0));
            let mut told = velocities[1..].iter();
            let jacobian = (0..neighbours.len())
                .map(|k| {
                    let measured = if neighbours[k] { told.next().cloned().flatten() } else { None };
                    measured.map_or(DVector::zeros(velocity.len()), |v| (v - &velocity) / self.u_step(k))
                })
                .collect();
            if previous.is_some_and(|p| p - error < self.settings.tolerance) {
                self.correcting = false;
            }
            self.current = Some(Current { point: trial, velocity, error, jacobian });
            self.damping = (self.damping / 3.0).max(1e-9);
            self.trust = (2.0 * self.trust).min(1.0);
        } else {
            self.reject();
        }
        if self.rounds_out() {
            self.correcting = false;
        }
    }

    fn sensitivity_batch(&self) -> Batch {
        let theta = &self.current.as_ref().expect("the first round sets the current point").point.plan.theta;
        let b = &self.bounds;
        let mut steps = Vec::with_capacity(theta.len());
        let mut thetas = Vec::with_capacity(theta.len());
        for (i, &x) in theta.iter().enumerate() {
            let mut h = self.settings.sensitivity_step * x.abs().max(1.0);
            if b.integer[i] {
                h = h.round().max(1.0);
            }
            if x + h > b.upper[i] {
                h = -h;
            }
            let mut stepped = theta.clone();
            stepped[i] += h;
            b.project(&mut stepped);
            steps.push(stepped[i] - x);
            thetas.push(stepped);
        }
        Batch { pending: Pending::Sensitivity { steps }, thetas }
    }

    fn tell_sensitivity(&mut self, steps: &[f64], velocities: &[Option<DVector<f64>>]) {
        let current = self.current.as_ref().expect("the first round sets the current point");
        let v0 = &current.velocity;
        let cap = self.settings.variance_cap(self.problem.mode.m);
        // A step that loses the crossing counts as losing the whole velocity.
        let sensitivity: Vec<f64> =
            steps
                .iter()
                .zip(velocities)
                .map(|(h, v)| {
                    if *h == 0.0 { 0.0 } else { v.as_ref().map_or(v0.norm(), |v| (v - v0).norm()) / h.abs() }
                })
                .collect();
        let spread = self.settings.velocity_spread;
        let variance = sensitivity
            .iter()
            .zip(&cap)
            .map(|(s, c)| if *s > 0.0 { (spread / s).powi(2).min(*c) } else { *c })
            .collect();
        self.result = Some(WarmStartResult {
            theta: current.point.plan.theta.clone(),
            variance,
            sensitivity,
            lambda: current.point.u[0],
            ratio: current.point.u[1],
            later_ratios: current.point.u.iter().skip(2).copied().collect(),
            velocity: v0.iter().copied().collect(),
            error: current.error,
            rollouts: self.rollouts,
            rounds: self.rounds.clone(),
        });
    }
}

/// The crossing velocities of `outcomes` as [`WarmStart::tell`] takes
/// them: every target's stacked in order, `None` unless all were crossed.
pub fn crossing_velocities(outcomes: &[Outcome]) -> Vec<Option<DVector<f64>>> {
    outcomes.iter().map(stacked_velocity).collect()
}

fn stacked_velocity(outcome: &Outcome) -> Option<DVector<f64>> {
    if outcome.status != Status::Crossed {
        return None;
    }
    let first = outcome.crossing.as_ref()?;
    if outcome.later_crossings.is_empty() {
        return Some(first.velocity.clone());
    }
    let mut stacked: Vec<f64> = first.velocity.iter().copied().collect();
    for later in &outcome.later_crossings {
        stacked.extend(later.as_ref()?.velocity.iter());
    }
    Some(DVector::from_vec(stacked))
}

/// "joint 1 through 0.1 rad and joint 1 through -0.2 rad" (1-based).
fn crossing_names(targets: &[(usize, f64)]) -> String {
    let names: Vec<String> = targets
        .iter()
        .map(|(joint, position)| format!("joint {} through {position} rad", joint + 1))
        .collect();
    names.join(" and ")
}

/// Runs `start` to the end on `plant`, each batch in parallel on the current
/// rayon pool (deterministic whatever the thread count).
pub fn warm_start<E: Evaluator + ?Sized>(
    mut start: WarmStart,
    plant: &E,
) -> Result<WarmStartResult, WarmError> {
    loop {
        let thetas = start.ask()?.to_vec();
        if thetas.is_empty() {
            break;
        }
        start.tell(&crossing_velocities(&evaluate_all(plant, &thetas)))?;
    }
    Ok(start.result.expect("ask is empty only once the result is there"))
}
