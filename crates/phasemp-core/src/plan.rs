//! Convex phase planning (issue 6): the timing of the fixed path that meets
//! velocity targets exactly under ideal tracking while staying closest to
//! the original timing, solved as a quadratic program with Clarabel, then
//! expressed in the paper's parameters `theta = [alpha_2..alpha_M, T, lambda]`.
//!
//! # Formulation
//!
//! The path is the primitive's `q(z) = lambda Psi(z) w` (amplitude fixed).
//! On a grid `z_0 = 0 < ... < z_{G-1} = Z` (spacing `dz`) the unknowns are
//! `x_i = b_i / b_0`, where `b(z) = zdot(z)^2` is the squared phase rate
//! (time-optimal path parameterization style) and `b_0 = (Z / ((T0-1) dt))^2`
//! that of the uniform phase of the demonstration. Between grid points the
//! phase acceleration `zddot = b'/2` is constant, so that joint velocities
//! `q'(z) zdot` and accelerations `a_i = q''(z_i) b_i + q'(z_i) (b_{i+1} - b_i) / (2 dz)`
//! are exact functions of `b` (the accelerations linear in it).
//! `q'` and `q''` are the analytic derivatives of the normalized Gaussian
//! basis ([`path_derivatives`]).
//!
//! Objective (a sum over grid points, each weighted by `tau = dz / zdot_0`,
//! the time a grid step takes at the original rate):
//! - [`PlanSettings::accel_weight`] times `||a_i - q''(z_i) b_0||^2`: the
//!   deviation of the joint accelerations from the original ones (rad/s^2);
//! - [`PlanSettings::rate_weight`] times `(x_i - 1)^2`: the deviation of the
//!   squared phase rate from the original one (this fixes `b` where the path
//!   stands still, where accelerations do not care about it);
//! - [`PlanSettings::smooth_weight`] times `(zddot_i (T0-1)^2 dt^2 / Z)^2`:
//!   the phase acceleration in units of the original movement;
//! - optionally [`PlanSettings::duration_weight`] times the first-order
//!   change of the duration, `tau (1 - x_i) / 2` (a linear term).
//!
//! Constraints:
//! - a velocity target `(joint, position, velocity)` fixes the phase `z*` of
//!   the joint's first crossing of `position` along the path; on every grid
//!   point within [`PlanSettings::hold_steps`] time steps of `z*` (at the
//!   target rate) the joint's velocity is held at the target:
//!   `b_i = (v / q_j'(z_i))^2` (linear in `b`). Holding it over a whole time
//!   step is what makes the forward-difference velocity of SPEC 2.5, taken
//!   on the time samples, equal to the target whichever sample interval
//!   contains the crossing. `sign(q_j'(z*))` must be `sign(v)`;
//! - `b_i >= b_min = (min_rate_ratio * zdot_0)^2`;
//! - optional per-joint speed limits `q_d'(z_i)^2 b_i <= vmax_d^2` and
//!   acceleration limits `|a_{i,d}| <= amax_d`.
//!
//! The solution becomes time samples at the demonstration's fixed `dt`:
//! `t(z)` is integrated exactly along the grid (constant `zddot` per
//! segment), `T = round(t(Z) / dt) + 1`, and `z_t` is sampled at `t = k dt`
//! (the plan's clock scaled by `t(Z) / ((T-1) dt)`, within half a step, so
//! that the last sample is `Z` exactly). Since that scaling and the grid
//! change velocities by a little, the targets are corrected by the ratio of
//! the target to the velocity measured on the samples by the rule of
//! SPEC 2.5, and the plan solved again, up to
//! [`PlanSettings::refine_iterations`] times.
//!
//! Finally the paper's parameters are fitted to the plan's phase on the
//! phase-rate basis `Phi` of a candidate `T` (a small QP, also Clarabel).
//! The normalization (6) makes only the ratios of `alpha` matter, so the fit
//! is over `beta = c alpha` scaled so that the unnormalized phase ends at
//! `Z`; then the phase `z(beta)` is linear in `beta`, and the fit is
//! `min ||z(beta) - z_plan||^2` with `beta_m >= alpha_min beta_1`, plus,
//! at every target's crossing sample `t_c`, `z(beta)` equal to the plan's at
//! `t_c` and `t_c + 1` (so that `theta` has the plan's crossing velocity
//! under ideal tracking; dropped if that has no solution), and finally
//! `alpha = beta / beta_1`, so that `alpha_1 = 1`. The fit is repeated for
//! `T` within [`PlanSettings::fit_steps_range`] of the plan's and the one
//! closest to the plan's phase over time is kept.
//!
//! ```
//! use nalgebra::DMatrix;
//! use phasemp_core::plan::{PlanSettings, VelocityConstraint, plan};
//! use phasemp_core::prelude::*;
//! let (t0, dt) = (200, 0.01);
//! let demo = DMatrix::from_fn(t0, 1, |t, _| (t as f64 / (t0 - 1) as f64 * 3.0).sin());
//! let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
//! // Twice the original velocity where the joint passes 0.5 rad:
//! let original = first_crossing(&demo, dt, 0, 0.5).unwrap().unwrap().velocity[0];
//! let target = VelocityConstraint { joint: 0, position: 0.5, velocity: 2.0 * original };
//! let p = plan(&primitive, dt, t0, &[target], &PlanSettings::default()).unwrap();
//! let v = first_crossing(&p.trajectory, dt, 0, 0.5).unwrap().unwrap().velocity[0];
//! assert!((v / (2.0 * original) - 1.0).abs() < 5e-3);
//! assert_eq!(p.theta.len(), 9 + 1); // alpha_2..alpha_9, T, lambda
//! ```

use crate::basis::{BasisError, PHASE_RANGE, phase_rate_basis};
use crate::crossing::{CrossingError, crosses, first_crossing};
use crate::params::{MultiPhaseSettings, ParamError, Parameterization};
use crate::phase::{PhaseError, phase};
use crate::primitive::{Primitive, PrimitiveError};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT, ZeroConeT,
};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use thiserror::Error;

/// Errors from planning. Every variant that concerns one velocity target
/// names it by its 0-based index in the list given to [`plan`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// A setting out of range.
    #[error("plan setting {what} is {value}, expected {expected}")]
    BadSetting {
        /// The setting.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// Per-joint limits of the wrong length.
    #[error("{what} has {got} entries, expected one per joint ({expected})")]
    LimitLength {
        /// Which limits.
        what: &'static str,
        /// Entries given.
        got: usize,
        /// Joints of the primitive.
        expected: usize,
    },
    /// A velocity target that cannot mean anything (bad joint, non-finite
    /// or zero velocity).
    #[error("velocity target {index} ({constraint}): {reason}")]
    BadConstraint {
        /// Index of the target.
        index: usize,
        /// The target.
        constraint: VelocityConstraint,
        /// What is wrong with it.
        reason: String,
    },
    /// The joint never crosses the position along the path.
    #[error("velocity target {index} ({constraint}): the path never crosses that position")]
    NoCrossing {
        /// Index of the target.
        index: usize,
        /// The target.
        constraint: VelocityConstraint,
    },
    /// The path passes the position in the other direction than the target
    /// velocity (retiming cannot reverse a path), or turns right there.
    #[error(
        "velocity target {index} ({constraint}): the path moves joint {joint} at {slope} rad per \
         phase unit at phase {phase:.3}, which no positive phase rate turns into {velocity} rad/s",
        joint = .constraint.joint, velocity = .constraint.velocity
    )]
    WrongDirection {
        /// Index of the target.
        index: usize,
        /// The target.
        constraint: VelocityConstraint,
        /// Phase where the direction was checked.
        phase: f64,
        /// `q_j'(z)` there.
        slope: f64,
    },
    /// The target needs a phase rate below the minimum.
    #[error(
        "velocity target {index} ({constraint}) needs a phase rate {rate:.4}/s below the minimum \
         {min_rate:.4}/s (min_rate_ratio)"
    )]
    BelowMinimumRate {
        /// Index of the target.
        index: usize,
        /// The target.
        constraint: VelocityConstraint,
        /// Phase rate the target needs.
        rate: f64,
        /// Smallest allowed.
        min_rate: f64,
    },
    /// A speed limit is below what a target needs.
    #[error(
        "velocity target {index} ({constraint}) needs joint {joint} at {required:.4} rad/s, above \
         its speed limit {limit}"
    )]
    SpeedLimit {
        /// Index of the target.
        index: usize,
        /// The target.
        constraint: VelocityConstraint,
        /// The limited joint.
        joint: usize,
        /// Its limit, rad/s.
        limit: f64,
        /// The speed the target needs, rad/s.
        required: f64,
    },
    /// An acceleration limit is below what holding a target needs.
    #[error(
        "velocity target {index} ({constraint}) needs joint {joint} at {required:.4} rad/s^2 near \
         the crossing, above its acceleration limit {limit}"
    )]
    AccelLimit {
        /// Index of the target.
        index: usize,
        /// The target.
        constraint: VelocityConstraint,
        /// The limited joint.
        joint: usize,
        /// Its limit, rad/s^2.
        limit: f64,
        /// The acceleration the target needs, rad/s^2.
        required: f64,
    },
    /// Two targets need different phase rates at the same point of the path.
    #[error(
        "velocity targets {first} and {second} need different phase rates at phase {phase:.3} \
         ({first_rate:.4}/s and {second_rate:.4}/s)"
    )]
    Conflict {
        /// Index of the first target.
        first: usize,
        /// Index of the second target.
        second: usize,
        /// Phase where they meet.
        phase: f64,
        /// Rate the first needs.
        first_rate: f64,
        /// Rate the second needs.
        second_rate: f64,
    },
    /// The solver proved the program infeasible: the targets cannot be met
    /// within the speed and acceleration limits. `constraint` is the first
    /// target that is infeasible on its own with the limits, if any.
    #[error(
        "no timing meets the velocity targets within the limits (solver: {status}){}",
        match .constraint { Some(i) => format!("; target {i} alone is already infeasible"), None => String::new() }
    )]
    Infeasible {
        /// The first target infeasible on its own with the limits.
        constraint: Option<usize>,
        /// The solver's status.
        status: String,
    },
    /// The solver stopped without a solution.
    #[error("the {stage} solver stopped without a solution: {status}")]
    Solver {
        /// Which program (`"timing"` or `"phase fit"`).
        stage: &'static str,
        /// The solver's status or error.
        status: String,
    },
    /// The planned movement has more samples than the fit's `t_max`.
    #[error("the plan takes {steps} time steps, more than t_max = {max}")]
    TooLong {
        /// Time steps of the plan.
        steps: usize,
        /// The largest allowed (the fit's `t_max`).
        max: usize,
    },
    /// The time step or `T0` was invalid.
    #[error(transparent)]
    Crossing(#[from] CrossingError),
    /// The primitive could not be evaluated.
    #[error(transparent)]
    Primitive(#[from] PrimitiveError),
    /// The phase (of the fit) could not be computed.
    #[error(transparent)]
    Phase(#[from] PhaseError),
    /// The multi-phase mode of the fit could not be built or evaluated.
    #[error(transparent)]
    Param(#[from] ParamError),
}

impl From<BasisError> for PlanError {
    fn from(e: BasisError) -> Self {
        Self::Phase(e.into())
    }
}

/// A velocity target: `joint` (0-based) passes `position` (rad), on its
/// first crossing along the path, at `velocity` (rad/s, signed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocityConstraint {
    /// 0-based joint.
    pub joint: usize,
    /// Position, rad.
    pub position: f64,
    /// Velocity at the crossing, rad/s.
    pub velocity: f64,
}

impl fmt::Display for VelocityConstraint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "joint {} through {} rad at {} rad/s", self.joint, self.position, self.velocity)
    }
}

/// Settings of [`plan`]; [`PlanSettings::check`] validates them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanSettings {
    /// Number of grid points over the phase `[0, Z]` (default 1001).
    pub grid: usize,
    /// Amplitude `lambda` of the path (default 1).
    pub lambda: f64,
    /// Smallest phase rate, as a fraction of the original `Z / ((T0-1) dt)`
    /// (default 0.1): `b >= b_min = (min_rate_ratio zdot_0)^2`.
    pub min_rate_ratio: f64,
    /// Per-joint speed limits, rad/s (default none).
    pub speed_limits: Option<Vec<f64>>,
    /// Per-joint acceleration limits, rad/s^2 (default none).
    pub accel_limits: Option<Vec<f64>>,
    /// Weight of the joint-acceleration deviation (default 1).
    pub accel_weight: f64,
    /// Weight of the squared-rate deviation `(b/b_0 - 1)^2` (default 1e-2).
    pub rate_weight: f64,
    /// Weight of the phase acceleration (default 1e-5).
    pub smooth_weight: f64,
    /// Weight of the duration, per second (default 0): adds `duration_weight`
    /// times the first-order change of the duration about the original rate,
    /// `sum_i tau (1 - x_i) / 2`, which favours faster timings.
    pub duration_weight: f64,
    /// Half-width, in time steps at the target rate, of the window around
    /// each target's crossing where the joint's velocity is held (default 1.5).
    pub hold_steps: f64,
    /// Largest number of corrections of the targets (default 6).
    pub refine_iterations: usize,
    /// Relative velocity error at which corrections stop (default 1e-4).
    pub refine_tolerance: f64,
    /// Relative range of `T` around the plan's that the fit searches
    /// (default 0.1; 0 fits the plan's `T` only).
    pub fit_steps_range: f64,
    /// The multi-phase mode the plan is fitted to (`M`, `k_phi`, `alpha_min`
    /// and the bounds of `T`); default the paper's.
    pub fit: MultiPhaseSettings,
}

impl Default for PlanSettings {
    fn default() -> Self {
        Self {
            grid: 1001,
            lambda: 1.0,
            min_rate_ratio: 0.1,
            speed_limits: None,
            accel_limits: None,
            accel_weight: 1.0,
            rate_weight: 1e-2,
            smooth_weight: 1e-5,
            duration_weight: 0.0,
            hold_steps: 1.5,
            refine_iterations: 6,
            refine_tolerance: 1e-4,
            fit_steps_range: 0.1,
            fit: MultiPhaseSettings::default(),
        }
    }
}

/// Largest grid: the program has a few variables and rows per point.
const MAX_GRID: usize = 1_000_000;

impl PlanSettings {
    /// Checks every setting that does not depend on the primitive.
    pub fn check(&self) -> Result<(), PlanError> {
        let bad = |what, value, expected| Err(PlanError::BadSetting { what, value, expected });
        if !(3..=MAX_GRID).contains(&self.grid) {
            return bad("grid", self.grid as f64, "from 3 to 1e6 points");
        }
        if !(self.lambda.is_finite() && self.lambda != 0.0) {
            return bad("lambda", self.lambda, "finite and != 0");
        }
        if !(self.min_rate_ratio.is_finite() && self.min_rate_ratio >= 1e-3) {
            return bad("min_rate_ratio", self.min_rate_ratio, "finite and >= 1e-3");
        }
        for (what, value) in [
            ("accel_weight", self.accel_weight),
            ("rate_weight", self.rate_weight),
            ("smooth_weight", self.smooth_weight),
            ("duration_weight", self.duration_weight),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(what, value, "finite and >= 0");
            }
        }
        if self.rate_weight + self.smooth_weight <= 0.0 {
            return bad("rate_weight", self.rate_weight, "> 0 (or smooth_weight > 0)");
        }
        if !(self.hold_steps.is_finite() && (0.0..=1e3).contains(&self.hold_steps)) {
            return bad("hold_steps", self.hold_steps, "finite, from 0 to 1000");
        }
        if !(self.fit_steps_range.is_finite() && (0.0..=0.9).contains(&self.fit_steps_range)) {
            return bad("fit_steps_range", self.fit_steps_range, "from 0 to 0.9");
        }
        if !(self.refine_tolerance.is_finite() && self.refine_tolerance > 0.0) {
            return bad("refine_tolerance", self.refine_tolerance, "finite and > 0");
        }
        for (what, limits) in [("speed_limits", &self.speed_limits), ("accel_limits", &self.accel_limits)] {
            if let Some(v) = limits.iter().flatten().find(|v| !is_positive(**v)) {
                return bad(what, *v, "> 0 (infinity for no limit)");
            }
        }
        Ok(())
    }
}

/// A planned timing of the path and its fit to the paper's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The phase grid, `0..=Z`.
    pub z_grid: Vec<f64>,
    /// Squared phase rate `b = zdot^2` on the grid, 1/s^2.
    pub b: Vec<f64>,
    /// Number of time steps `T`.
    pub steps: usize,
    /// Time step, s (the demonstration's).
    pub dt: f64,
    /// The phase at the time samples, `z_0 = 0 .. z_{T-1} = Z`.
    pub phase: Vec<f64>,
    /// The trajectory `lambda Psi(z_t) w` at the time samples, `T x D`.
    pub trajectory: DMatrix<f64>,
    /// Per target, the velocity of its joint at its first crossing on
    /// `trajectory` (SPEC 2.5), `None` if it does not cross.
    pub achieved: Vec<Option<f64>>,
    /// Largest relative error `|achieved / target - 1|` over the targets (0 without targets).
    pub velocity_error: f64,
    /// Number of solves of the timing program (1 + corrections).
    pub solves: usize,
    /// The fitted multi-phase parameters `[alpha_2..alpha_M, T, lambda]`.
    pub theta: Vec<f64>,
    /// All fitted phase weights, `alpha_1 = 1` first.
    pub alpha: Vec<f64>,
    /// The fit of `theta` to the plan.
    pub fit: FitReport,
}

/// How well the fitted multi-phase parameters reproduce the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The phase of `theta` (eqs. 4-6).
    pub phase: Vec<f64>,
    /// `max_t |z_fit,t - z_plan,t|`, phase units, over both phases (each
    /// `Z` past its end, since `theta`'s `T` may differ from the plan's):
    /// [`phase_distance`].
    pub max_phase_error: f64,
    /// Per target, the velocity of its joint at its first crossing under
    /// `theta` with ideal tracking, `None` if it does not cross.
    pub achieved: Vec<Option<f64>>,
    /// Largest relative error `|achieved / target - 1|` under `theta`
    /// (infinite if a target joint does not cross).
    pub velocity_error: f64,
    /// Whether the fit matches the plan's phase at every target's crossing
    /// (false: that had no solution, and the fit is the unanchored one).
    pub anchored: bool,
}

/// The path `q(z)`, `q'(z)` and `q''(z)` (per phase unit) of `lambda Psi(z) w`
/// at phase `z`, each of length `D`, from the analytic derivatives of the
/// normalized Gaussian basis: with `u_k = -(z - c_k)/h` and
/// `ubar = sum_k psi_k u_k`, `psi_k' = psi_k (u_k - ubar)` and
/// `psi_k'' = psi_k' (u_k - ubar) - psi_k sum_j psi_j' u_j`.
pub fn path_derivatives(primitive: &Primitive, z: f64, lambda: f64) -> Result<[Vec<f64>; 3], PrimitiveError> {
    if !lambda.is_finite() {
        return Err(PrimitiveError::BadAmplitude(lambda));
    }
    if !z.is_finite() {
        return Err(BasisError::BadPoint { index: 0, value: z }.into());
    }
    let basis = primitive.basis();
    let n = basis.len();
    let mut psi = vec![0.0; n];
    basis.row(z, &mut psi);
    let h = basis.variance();
    let u: Vec<f64> = (0..n).map(|k| -(z - basis.center(k)) / h).collect();
    let ubar: f64 = psi.iter().zip(&u).map(|(p, u)| p * u).sum();
    let d1: Vec<f64> = psi.iter().zip(&u).map(|(p, u)| p * (u - ubar)).collect();
    let s1: f64 = d1.iter().zip(&u).map(|(p, u)| p * u).sum();
    let d2: Vec<f64> = (0..n).map(|k| d1[k] * (u[k] - ubar) - psi[k] * s1).collect();
    let w = primitive.weights();
    let combine = |row: &[f64]| -> Vec<f64> {
        (0..w.ncols()).map(|d| lambda * (0..n).map(|k| row[k] * w[(k, d)]).sum::<f64>()).collect()
    };
    Ok([combine(&psi), combine(&d1), combine(&d2)])
}

/// The path and its derivatives on the grid.
struct Path {
    z: Vec<f64>,
    dz: f64,
    q: Vec<Vec<f64>>,
    d1: Vec<Vec<f64>>,
    d2: Vec<Vec<f64>>,
}

impl Path {
    fn new(primitive: &Primitive, grid: usize, lambda: f64) -> Result<Self, PlanError> {
        let dz = PHASE_RANGE / (grid - 1) as f64;
        let z: Vec<f64> =
            (0..grid).map(|i| if i + 1 == grid { PHASE_RANGE } else { i as f64 * dz }).collect();
        let (mut q, mut d1, mut d2) = (Vec::new(), Vec::new(), Vec::new());
        for &zi in &z {
            let [a, b, c] = path_derivatives(primitive, zi, lambda)?;
            q.push(a);
            d1.push(b);
            d2.push(c);
        }
        Ok(Self { z, dz, q, d1, d2 })
    }
}

/// What one target fixes: the grid points where its joint's velocity is held.
struct Hold {
    /// Grid indices of the window.
    indices: Vec<usize>,
}

/// Plans the timing of `primitive`'s path (fitted on `t0` samples at step
/// `dt`) that meets `constraints` under ideal tracking, and fits the
/// paper's multi-phase parameters to it. See the module documentation for
/// the program.
pub fn plan(
    primitive: &Primitive,
    dt: f64,
    t0: usize,
    constraints: &[VelocityConstraint],
    settings: &PlanSettings,
) -> Result<Plan, PlanError> {
    settings.check()?;
    crate::crossing::check_dt(dt)?;
    if t0 < 2 {
        return Err(PlanError::BadSetting { what: "t0", value: t0 as f64, expected: ">= 2" });
    }
    let joints = primitive.joints();
    for (what, limits) in [("speed_limits", &settings.speed_limits), ("accel_limits", &settings.accel_limits)]
    {
        if let Some(l) = limits
            && l.len() != joints
        {
            return Err(PlanError::LimitLength { what, got: l.len(), expected: joints });
        }
    }
    let multi = settings.fit.check(primitive.clone(), dt, t0)?;
    let bounds = multi.bounds();
    let lambda_bounds = (bounds.lower[multi.m()], bounds.upper[multi.m()]);
    if !(settings.lambda >= lambda_bounds.0 && settings.lambda <= lambda_bounds.1) {
        return Err(PlanError::BadSetting {
            what: "lambda",
            value: settings.lambda,
            expected: "within the fit's lambda_min..lambda_max",
        });
    }
    check_constraints(constraints, joints)?;

    let t_max = bounds.upper[multi.m() - 1] as usize;
    let path = Path::new(primitive, settings.grid, settings.lambda)?;
    let rate0 = PHASE_RANGE / ((t0 - 1) as f64 * dt);
    if !(rate0 * rate0).is_normal() {
        return Err(PlanError::BadSetting {
            what: "dt",
            value: dt,
            expected: "such that the original phase rate squared is a normal number",
        });
    }
    let program = Program { path: &path, settings, rate0, dt, joints };
    let crossings = constraints
        .iter()
        .enumerate()
        .map(|(i, c)| program.crossing(primitive, i, c))
        .collect::<Result<Vec<_>, _>>()?;

    // Solve, measure on the time samples, correct the targets, solve again.
    let mut scale = vec![1.0; constraints.len()];
    let mut best: Option<Candidate> = None;
    let mut solves = 0;
    for _ in 0..=settings.refine_iterations {
        let goals: Vec<f64> = constraints.iter().zip(&scale).map(|(c, s)| c.velocity * s).collect();
        let b = program.solve(constraints, &crossings, &goals)?;
        solves += 1;
        let sampled = sample(&path, &b, dt, t_max)?;
        let trajectory = primitive.trajectory(&sampled.phase, settings.lambda)?;
        let achieved = measure(&trajectory, dt, constraints)?;
        let error = velocity_error(&achieved, constraints);
        let better = best.as_ref().is_none_or(|(e, ..)| error < *e);
        if better {
            best = Some((error, Sampled { trajectory, ..sampled }, b, achieved.clone()));
        }
        if error <= settings.refine_tolerance {
            break;
        }
        for ((s, a), c) in scale.iter_mut().zip(&achieved).zip(constraints) {
            if let Some(a) = a
                && a.is_finite()
                && *a != 0.0
                && a.signum() == c.velocity.signum()
            {
                *s *= c.velocity / a;
            }
        }
    }
    let (velocity_error, sampled, b, achieved) =
        best.ok_or(PlanError::Solver { stage: "timing", status: "no solve ran".into() })?;
    let anchors: Vec<usize> = constraints
        .iter()
        .filter_map(|c| first_crossing(&sampled.trajectory, dt, c.joint, c.position).ok().flatten())
        .map(|x| x.index)
        .collect();
    let (alpha, theta, anchored, fit_phase, max_phase_error) =
        fit_over_steps(&sampled.phase, &anchors, dt, t_max, settings)?;
    let fit_achieved = constraints
        .iter()
        .map(|c| Ok(multi.first_crossing(&theta, c.joint, c.position)?.map(|x| x.velocity[c.joint])))
        .collect::<Result<Vec<_>, PlanError>>()?;
    let fit = FitReport {
        phase: fit_phase,
        max_phase_error,
        velocity_error: velocity_error_of(&fit_achieved, constraints),
        achieved: fit_achieved,
        anchored,
    };
    Ok(Plan {
        z_grid: path.z.clone(),
        b,
        steps: sampled.steps,
        dt,
        phase: sampled.phase,
        trajectory: sampled.trajectory,
        achieved,
        velocity_error,
        solves,
        theta,
        alpha,
        fit,
    })
}

/// A solved timing: its velocity error, samples, `b` and achieved velocities.
type Candidate = (f64, Sampled, Vec<f64>, Vec<Option<f64>>);

/// `x > 0`, false for NaN.
fn is_positive(x: f64) -> bool {
    x > 0.0
}

fn check_constraints(constraints: &[VelocityConstraint], joints: usize) -> Result<(), PlanError> {
    for (index, c) in constraints.iter().enumerate() {
        let reason = if c.joint >= joints {
            format!("joint out of range for {joints} joints")
        } else if !c.position.is_finite() {
            "position is not finite".into()
        } else if !c.velocity.is_finite() {
            "velocity is not finite".into()
        } else if c.velocity == 0.0 {
            "a zero velocity would stop the phase (not a retiming)".into()
        } else {
            continue;
        };
        return Err(PlanError::BadConstraint { index, constraint: *c, reason });
    }
    Ok(())
}

fn velocity_error_of(achieved: &[Option<f64>], constraints: &[VelocityConstraint]) -> f64 {
    achieved
        .iter()
        .zip(constraints)
        .map(|(a, c)| a.map_or(f64::INFINITY, |a| (a / c.velocity - 1.0).abs()))
        .fold(0.0, f64::max)
}

fn velocity_error(achieved: &[Option<f64>], constraints: &[VelocityConstraint]) -> f64 {
    let e = velocity_error_of(achieved, constraints);
    if e.is_nan() { f64::INFINITY } else { e }
}

fn measure(
    trajectory: &DMatrix<f64>,
    dt: f64,
    constraints: &[VelocityConstraint],
) -> Result<Vec<Option<f64>>, PlanError> {
    constraints
        .iter()
        .map(|c| Ok(first_crossing(trajectory, dt, c.joint, c.position)?.map(|x| x.velocity[c.joint])))
        .collect()
}

/// The timing program's data.
struct Program<'a> {
    path: &'a Path,
    settings: &'a PlanSettings,
    /// Original phase rate `zdot_0`.
    rate0: f64,
    dt: f64,
    joints: usize,
}

impl Program<'_> {
    fn b0(&self) -> f64 {
        self.rate0 * self.rate0
    }

    /// The phase of the first crossing of target `c` along the path, and
    /// the direction check there.
    fn crossing(
        &self,
        primitive: &Primitive,
        index: usize,
        c: &VelocityConstraint,
    ) -> Result<f64, PlanError> {
        let path = self.path;
        let j = c.joint;
        let interval = (0..path.z.len() - 1).find(|&i| crosses(path.q[i][j], path.q[i + 1][j], c.position));
        let Some(i) = interval else {
            return Err(PlanError::NoCrossing { index, constraint: *c });
        };
        // Bisection on the continuous path within the grid interval.
        let (mut lo, mut hi) = (path.z[i], path.z[i + 1]);
        let below = path.q[i][j] < c.position;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let q = path_derivatives(primitive, mid, self.settings.lambda)?[0][j];
            if (q < c.position) == below {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let z_star = 0.5 * (lo + hi);
        let slope = path_derivatives(primitive, z_star, self.settings.lambda)?[1][j];
        if !is_positive(slope * c.velocity) {
            return Err(PlanError::WrongDirection { index, constraint: *c, phase: z_star, slope });
        }
        Ok(z_star)
    }

    /// The window of grid points around `z_star` where a target holds its
    /// joint at `velocity`.
    fn hold(
        &self,
        index: usize,
        c: &VelocityConstraint,
        z_star: f64,
        velocity: f64,
    ) -> Result<Hold, PlanError> {
        let path = self.path;
        let j = c.joint;
        let bracket = ((z_star / path.dz).floor() as usize).min(path.z.len() - 2);
        // Phase rate at the target, from the slope at the bracketing points.
        let slope = 0.5 * (path.d1[bracket][j] + path.d1[bracket + 1][j]);
        let half = self.settings.hold_steps * self.dt * (velocity / slope).abs();
        let first = ((z_star - half) / path.dz).floor().max(0.0) as usize;
        let last = (((z_star + half) / path.dz).ceil() as usize).min(path.z.len() - 1);
        let indices: Vec<usize> = (first.min(bracket)..=last.max(bracket + 1)).collect();
        for &i in &indices {
            let slope = path.d1[i][j];
            if !is_positive(slope * velocity) {
                return Err(PlanError::WrongDirection { index, constraint: *c, phase: path.z[i], slope });
            }
        }
        Ok(Hold { indices })
    }

    /// Solves the timing program for targets with velocities `goals`; `b` on the grid.
    fn solve(
        &self,
        constraints: &[VelocityConstraint],
        crossings: &[f64],
        goals: &[f64],
    ) -> Result<Vec<f64>, PlanError> {
        let b0 = self.b0();
        let min_x = self.settings.min_rate_ratio * self.settings.min_rate_ratio;
        // Held values x_i = b_i / b0, by grid index, with the target that fixed them.
        let mut held: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
        for (index, ((c, &z_star), &v)) in constraints.iter().zip(crossings).zip(goals).enumerate() {
            let hold = self.hold(index, c, z_star, v)?;
            for &i in &hold.indices {
                let x = (v / self.path.d1[i][c.joint]).powi(2) / b0;
                if !x.is_finite() {
                    return Err(PlanError::BadConstraint {
                        index,
                        constraint: *c,
                        reason: format!("needs a phase rate of {} times the original", x.sqrt()),
                    });
                }
                if x < min_x {
                    return Err(PlanError::BelowMinimumRate {
                        index,
                        constraint: *c,
                        rate: (x * b0).sqrt(),
                        min_rate: self.rate0 * self.settings.min_rate_ratio,
                    });
                }
                if let Some(&(other, first)) = held.get(&i)
                    && (other / x - 1.0).abs() > 1e-9
                {
                    return Err(PlanError::Conflict {
                        first,
                        second: index,
                        phase: self.path.z[i],
                        first_rate: (other * b0).sqrt(),
                        second_rate: (x * b0).sqrt(),
                    });
                }
                held.entry(i).or_insert((x, index));
            }
            self.check_limits_at_hold(index, c, &hold, &held)?;
        }
        let solution = self.solve_qp(&held);
        match solution {
            Ok(x) => Ok(x.iter().map(|x| x.max(min_x) * b0).collect()),
            Err(status) if is_infeasible(status) => {
                // Name the first target that is infeasible on its own with the limits.
                let mut culprit = None;
                for index in 0..constraints.len() {
                    let alone: BTreeMap<usize, (f64, usize)> =
                        held.iter().filter(|(_, (_, k))| *k == index).map(|(i, v)| (*i, *v)).collect();
                    if self.solve_qp(&alone).is_err_and(is_infeasible) {
                        culprit = Some(index);
                        break;
                    }
                }
                Err(PlanError::Infeasible { constraint: culprit, status: format!("{status:?}") })
            }
            Err(status) => Err(PlanError::Solver { stage: "timing", status: format!("{status:?}") }),
        }
    }

    /// Speed and acceleration limits that the held points alone already break.
    fn check_limits_at_hold(
        &self,
        index: usize,
        c: &VelocityConstraint,
        hold: &Hold,
        held: &BTreeMap<usize, (f64, usize)>,
    ) -> Result<(), PlanError> {
        let path = self.path;
        let b0 = self.b0();
        if let Some(limits) = &self.settings.speed_limits {
            for &i in &hold.indices {
                let b = held[&i].0 * b0;
                for (d, &limit) in limits.iter().enumerate() {
                    let required = path.d1[i][d].abs() * b.sqrt();
                    if required > limit * (1.0 + 1e-9) {
                        return Err(PlanError::SpeedLimit {
                            index,
                            constraint: *c,
                            joint: d,
                            limit,
                            required,
                        });
                    }
                }
            }
        }
        if let Some(limits) = &self.settings.accel_limits {
            for w in hold.indices.windows(2) {
                let (i, k) = (w[0], w[1]);
                let (bi, bk) = (held[&i].0 * b0, held[&k].0 * b0);
                for (d, &limit) in limits.iter().enumerate() {
                    let a = path.d2[i][d] * bi + path.d1[i][d] * (bk - bi) / (2.0 * path.dz);
                    if a.abs() > limit * (1.0 + 1e-9) {
                        return Err(PlanError::AccelLimit {
                            index,
                            constraint: *c,
                            joint: d,
                            limit,
                            required: a.abs(),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// The QP in `x = b / b0` with the held points fixed; the solver's
    /// status when it has no solution.
    fn solve_qp(&self, held: &BTreeMap<usize, (f64, usize)>) -> Result<Vec<f64>, SolverStatus> {
        let path = self.path;
        let s = self.settings;
        let g = path.z.len();
        let b0 = self.b0();
        let dz = path.dz;
        let tau = dz / self.rate0;
        let mut obj = Quadratic::new(g);
        let mut row: Vec<(usize, f64)> = Vec::with_capacity(2);
        for i in 0..g {
            if s.rate_weight > 0.0 {
                obj.add_square(&[(i, 1.0)], 1.0, s.rate_weight * tau);
            }
            obj.q[i] -= 0.5 * s.duration_weight * tau;
            if i + 1 == g {
                continue;
            }
            if s.smooth_weight > 0.0 {
                let k = PHASE_RANGE / (2.0 * dz);
                obj.add_square(&[(i, -k), (i + 1, k)], 0.0, s.smooth_weight * tau);
            }
            if s.accel_weight > 0.0 {
                for d in 0..self.joints {
                    // a - a0 = b0 [q'' (x_i - 1) + q' (x_{i+1} - x_i) / (2 dz)]
                    let (q1, q2) = (path.d1[i][d], path.d2[i][d]);
                    let k = q1 / (2.0 * dz);
                    row.clear();
                    row.push((i, b0 * (q2 - k)));
                    row.push((i + 1, b0 * k));
                    obj.add_square(&row, b0 * q2, s.accel_weight * tau);
                }
            }
        }
        let mut cons = Constraints::default();
        for (&i, &(x, _)) in held {
            cons.equality(&[(i, 1.0)], x);
        }
        let min_x = s.min_rate_ratio * s.min_rate_ratio;
        for i in 0..g {
            cons.inequality(&[(i, -1.0)], -min_x);
        }
        if let Some(limits) = &s.speed_limits {
            for i in 0..g {
                for (d, &limit) in limits.iter().enumerate() {
                    let k = b0 * path.d1[i][d] * path.d1[i][d];
                    if limit.is_finite() && k > 0.0 {
                        cons.inequality(&[(i, k)], limit * limit);
                    }
                }
            }
        }
        if let Some(limits) = &s.accel_limits {
            for i in 0..g - 1 {
                for (d, &limit) in limits.iter().enumerate() {
                    if !limit.is_finite() {
                        continue;
                    }
                    let (q1, q2) = (path.d1[i][d], path.d2[i][d]);
                    let k = q1 / (2.0 * dz);
                    let (a, c) = (b0 * (q2 - k), b0 * k);
                    cons.inequality(&[(i, a), (i + 1, c)], limit);
                    cons.inequality(&[(i, -a), (i + 1, -c)], limit);
                }
            }
        }
        solve_clarabel(obj, cons, g)
    }
}

fn is_infeasible(status: SolverStatus) -> bool {
    matches!(status, SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible)
}

/// `1/2 x^T P x + q^T x`, `P` accumulated as upper-triangle triplets.
struct Quadratic {
    rows: Vec<usize>,
    cols: Vec<usize>,
    values: Vec<f64>,
    q: Vec<f64>,
}

impl Quadratic {
    fn new(n: usize) -> Self {
        Self { rows: Vec::new(), cols: Vec::new(), values: Vec::new(), q: vec![0.0; n] }
    }

    /// Adds `weight (r . x - c)^2` for a sparse row `r` of (index, value).
    fn add_square(&mut self, r: &[(usize, f64)], c: f64, weight: f64) {
        for &(i, a) in r {
            for &(k, b) in r {
                if i <= k {
                    // 1/2 x^T P x = weight (r.x)^2: P = 2 weight r r^T, off-diagonals once each.
                    self.rows.push(i);
                    self.cols.push(k);
                    self.values.push(2.0 * weight * a * b);
                }
            }
            self.q[i] -= 2.0 * weight * c * a;
        }
    }
}

/// Rows of `A x + s = b`: equalities (zero cone) and `<=` inequalities.
#[derive(Default)]
struct Constraints {
    eq: Vec<(Vec<(usize, f64)>, f64)>,
    ineq: Vec<(Vec<(usize, f64)>, f64)>,
}

impl Constraints {
    fn equality(&mut self, r: &[(usize, f64)], b: f64) {
        self.eq.push((r.to_vec(), b));
    }

    fn inequality(&mut self, r: &[(usize, f64)], b: f64) {
        self.ineq.push((r.to_vec(), b));
    }
}

fn solve_clarabel(obj: Quadratic, cons: Constraints, n: usize) -> Result<Vec<f64>, SolverStatus> {
    let p = CscMatrix::new_from_triplets(n, n, obj.rows, obj.cols, obj.values);
    let (mut ri, mut ci, mut vi, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (r, (entries, rhs)) in cons.eq.iter().chain(&cons.ineq).enumerate() {
        for &(c, v) in entries {
            ri.push(r);
            ci.push(c);
            vi.push(v);
        }
        b.push(*rhs);
    }
    let m = b.len();
    let a = CscMatrix::new_from_triplets(m, n, ri, ci, vi);
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    if !cons.eq.is_empty() {
        cones.push(ZeroConeT(cons.eq.len()));
    }
    if !cons.ineq.is_empty() {
        cones.push(NonnegativeConeT(cons.ineq.len()));
    }
    let settings = DefaultSettings { verbose: false, presolve_enable: true, ..DefaultSettings::default() };
    let mut solver =
        DefaultSolver::new(&p, &obj.q, &a, &b, &cones, settings).map_err(|_| SolverStatus::NumericalError)?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved
            if solver.solution.x.iter().all(|v| v.is_finite()) =>
        {
            Ok(solver.solution.x.clone())
        }
        SolverStatus::Solved | SolverStatus::AlmostSolved => Err(SolverStatus::NumericalError),
        status => Err(status),
    }
}

/// A plan at the time samples.
struct Sampled {
    steps: usize,
    phase: Vec<f64>,
    trajectory: DMatrix<f64>,
}

/// Time samples at step `dt` of the timing `b` on the path's grid: exact
/// integration with constant phase acceleration per grid segment, the clock
/// scaled by less than half a step so that the last sample is at `Z`.
fn sample(path: &Path, b: &[f64], dt: f64, t_max: usize) -> Result<Sampled, PlanError> {
    let g = path.z.len();
    let rate: Vec<f64> = b.iter().map(|b| b.sqrt()).collect();
    let mut times = vec![0.0; g];
    for i in 0..g - 1 {
        times[i + 1] = times[i] + 2.0 * (path.z[i + 1] - path.z[i]) / (rate[i] + rate[i + 1]);
    }
    let total = times[g - 1];
    let steps_f = (total / dt).round() + 1.0;
    if !(steps_f.is_finite() && steps_f <= t_max as f64) {
        let steps = if steps_f.is_finite() { steps_f as usize } else { usize::MAX };
        return Err(PlanError::TooLong { steps, max: t_max });
    }
    let steps = (steps_f as usize).max(2);
    let clock = total / ((steps - 1) as f64 * dt);
    let mut phase = Vec::with_capacity(steps);
    let mut seg = 0;
    for k in 0..steps {
        let t = (k as f64 * dt * clock).min(total);
        while seg + 2 < g && times[seg + 1] <= t {
            seg += 1;
        }
        let u = t - times[seg];
        let accel = (b[seg + 1] - b[seg]) / (2.0 * (path.z[seg + 1] - path.z[seg]));
        let z = path.z[seg] + rate[seg] * u + 0.5 * accel * u * u;
        phase.push(z.clamp(path.z[seg], path.z[seg + 1]));
    }
    phase[0] = 0.0;
    phase[steps - 1] = PHASE_RANGE;
    Ok(Sampled { steps, phase, trajectory: DMatrix::zeros(0, 0) })
}

/// The plan's phase at sample `t`, `Z` once it has ended.
fn extended(z: &[f64], t: usize) -> f64 {
    z.get(t).copied().unwrap_or(PHASE_RANGE)
}

/// `max_t |a_t - b_t|` over both phases, each extended by `Z` past its end.
pub fn phase_distance(a: &[f64], b: &[f64]) -> f64 {
    (0..a.len().max(b.len())).map(|t| (extended(a, t) - extended(b, t)).abs()).fold(0.0, f64::max)
}

/// Fits `theta` for `T` from `(1 - r) T_plan` to `(1 + r) T_plan`
/// (`r` = [`PlanSettings::fit_steps_range`], 21 candidates) and keeps the
/// one with the smallest [`phase_distance`] to the plan, anchored fits first.
#[allow(clippy::type_complexity)]
fn fit_over_steps(
    z_plan: &[f64],
    anchors: &[usize],
    dt: f64,
    t_max: usize,
    settings: &PlanSettings,
) -> Result<(Vec<f64>, Vec<f64>, bool, Vec<f64>, f64), PlanError> {
    let t_plan = z_plan.len() as f64;
    let lowest = anchors.iter().map(|t| t + 3).max().unwrap_or(2).max(settings.fit.m + 1).max(2);
    let mut candidates: Vec<usize> = (0..=20)
        .map(|k| (t_plan * (1.0 + settings.fit_steps_range * (k as f64 - 10.0) / 10.0)).round() as usize)
        .map(|t| t.clamp(lowest.min(z_plan.len()), t_max.max(z_plan.len())))
        .collect();
    candidates.push(z_plan.len());
    candidates.sort_unstable();
    candidates.dedup();
    let mut best: Option<(Vec<f64>, Vec<f64>, bool, Vec<f64>, f64)> = None;
    let mut last_error = None;
    for steps in candidates {
        match fit_alpha(z_plan, steps, anchors, settings) {
            Ok((alpha, theta, anchored)) => {
                let fit_phase = phase(&alpha, steps, dt, settings.fit.k_phi)?;
                let error = phase_distance(&fit_phase, z_plan);
                let better = best.as_ref().is_none_or(|b| (anchored, -error) > (b.2, -b.4));
                if better {
                    best = Some((alpha, theta, anchored, fit_phase, error));
                }
            }
            Err(e) => last_error = Some(e),
        }
    }
    best.ok_or_else(|| {
        last_error.unwrap_or(PlanError::Solver { stage: "phase fit", status: "no candidate T".into() })
    })
}

/// Fits `alpha` (alpha_1 = 1) for `steps` samples to the plan's phase `z_plan`
/// (extended by `Z` past its end);
/// returns `alpha` and `theta`.
///
/// With `beta = alpha / c` scaled so that the unnormalized phase ends at `Z`
/// (a linear equality), the phase `z_t = sum_{s<t} (Phi beta)_s` (in units
/// of `dt`, which cancels in the normalization (6)) is
/// linear in `beta`: the fit is `min ||z(beta) - z_plan||^2` with
/// `beta_1 > 0` and `beta_m >= alpha_min beta_1`, and, for every sample
/// index in `anchors`, `z(beta)` equal to the plan at it and the next
/// sample, so that the forward-difference velocity of SPEC 2.5 there is the
/// plan's. If the anchored fit has no solution the unanchored one is used
/// (the last value returned says which).
fn fit_alpha(
    z_plan: &[f64],
    steps: usize,
    anchors: &[usize],
    settings: &PlanSettings,
) -> Result<(Vec<f64>, Vec<f64>, bool), PlanError> {
    let z: Vec<f64> = (0..steps).map(|t| extended(z_plan, t)).collect();
    let m = settings.fit.m;
    let phi = phase_rate_basis(steps, m, settings.fit.k_phi)?;
    // Cumulative phase matrix C (steps x m): z = C beta. In units of dt
    // (dt cancels in the normalization).
    let mut c = DMatrix::zeros(steps, m);
    for t in 1..steps {
        for k in 0..m {
            c[(t, k)] = c[(t - 1, k)] + phi[(t - 1, k)];
        }
    }
    let gram = c.transpose() * &c;
    let rhs = c.transpose() * nalgebra::DVector::from_column_slice(&z);
    let solve = |anchored: bool| {
        let mut obj = Quadratic::new(m);
        for col in 0..m {
            for row in 0..=col {
                obj.rows.push(row);
                obj.cols.push(col);
                obj.values.push(gram[(row, col)]);
            }
            obj.q[col] = -rhs[col];
        }
        let mut cons = Constraints::default();
        let row_of = |t: usize| (0..m).map(|k| (k, c[(t, k)])).collect::<Vec<_>>();
        cons.equality(&row_of(steps - 1), PHASE_RANGE);
        if anchored {
            let mut rows: Vec<usize> =
                anchors.iter().flat_map(|&t| [t, t + 1]).filter(|&t| t > 0 && t + 1 < steps).collect();
            rows.sort_unstable();
            rows.dedup();
            for t in rows {
                cons.equality(&row_of(t), z[t]);
            }
        }
        let scale = PHASE_RANGE / c[(steps - 1, 0)].max(f64::MIN_POSITIVE);
        cons.inequality(&[(0, -1.0)], -1e-9 * scale);
        for k in 1..m {
            cons.inequality(&[(0, settings.fit.alpha_min), (k, -1.0)], 0.0);
        }
        solve_clarabel(obj, cons, m)
    };
    let (beta, anchored) = match solve(true) {
        Ok(beta) => (beta, true),
        Err(_) => (
            solve(false)
                .map_err(|status| PlanError::Solver { stage: "phase fit", status: format!("{status:?}") })?,
            false,
        ),
    };
    if !is_positive(beta[0]) {
        return Err(PlanError::Solver {
            stage: "phase fit",
            status: format!("alpha_1 fitted as {}", beta[0]),
        });
    }
    let mut alpha: Vec<f64> = beta.iter().map(|b| (b / beta[0]).max(settings.fit.alpha_min)).collect();
    alpha[0] = 1.0;
    let mut theta: Vec<f64> = alpha[1..].to_vec();
    theta.push(steps as f64);
    theta.push(settings.lambda);
    Ok((alpha, theta, anchored))
}
