//! Convex phase planning (docs/method.md §4.1): the timing of the fixed path that meets
//! velocity targets exactly under ideal tracking while staying closest to
//! the original timing, solved as a quadratic program with Clarabel, then
//! expressed in the paper's parameters `theta = [alpha_2..alpha_M, T, lambda]`.
//!
//! [`plan`] takes what to plan, a [`PlanProblem`] (the fitted
//! demonstration, the targets, the amplitude `lambda` and the multi-phase
//! mode of the fit), apart from how to plan, the [`PlanSettings`].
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
//! - a velocity target ([`Target`]: `joint`, `position`, and of its
//!   `velocity` only the joint's own entry `v = velocity[joint]`; the path
//!   fixes the other joints') fixes the phase `z*` of
//!   the joint's first crossing of `position` along the path; on the grid
//!   points covering the phases within [`PlanSettings::hold_steps`] time
//!   steps of `z*` (at the target rate) the joint's velocity is held at the target:
//!   `b_i = (v / q_j'(z_i))^2` (linear in `b`). Holding it over a whole time
//!   step is what makes the forward-difference velocity of docs/method.md §2.5, taken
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
//! docs/method.md §2.5, and the plan solved again, up to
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
//! use phasemp_core::plan::{PlanProblem, PlanSettings, plan};
//! use phasemp_core::prelude::*;
//! let (t0, dt) = (200, 0.01);
//! let demo = DMatrix::from_fn(t0, 1, |t, _| (t as f64 / (t0 - 1) as f64 * 3.0).sin());
//! let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
//! // Twice the original velocity where the joint passes 0.5 rad:
//! let target = Target::velocity_ratio(&demo, dt, 0, 0.5, 2.0).unwrap();
//! let goal = target.velocity[0];
//! let problem = PlanProblem::new(FittedDemo::new(primitive, dt, t0).unwrap(), vec![target]);
//! let p = plan(&problem, &PlanSettings::default()).unwrap();
//! let v = first_crossing(&p.trajectory, dt, 0, 0.5).unwrap().unwrap().velocity[0];
//! assert!((v / goal - 1.0).abs() < 5e-3);
//! assert_eq!(p.theta.len(), 9 + 1); // alpha_2..alpha_9, T, lambda
//! ```

mod error;
mod fit;
mod path;
mod problem;
mod qp;
mod sampling;
mod settings;
mod target;
mod timing;

pub use error::PlanError;
pub use fit::{FitReport, phase_distance};
pub use path::path_derivatives;
pub use problem::PlanProblem;
pub use settings::PlanSettings;

use crate::params::{MultiPhase, Parameterization};
use crate::reward::Target;
use fit::PhaseFit;
use nalgebra::DMatrix;
use path::Path;
use sampling::{Sampled, sample};
use serde::{Deserialize, Serialize};
use target::{goal, measure, velocity_error, velocity_error_of};
use timing::Program;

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
    /// `trajectory` (docs/method.md §2.5), `None` if it does not cross.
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

/// Plans the timing of `problem`'s path that meets its targets under ideal
/// tracking, and fits the paper's multi-phase parameters of its mode to it.
/// See the module documentation for the program.
pub fn plan(problem: &PlanProblem, settings: &PlanSettings) -> Result<Plan, PlanError> {
    settings.check()?;
    let multi = problem.check(settings)?;
    let (demo, targets) = (&problem.demo, problem.targets.as_slice());
    let amplitude = multi.amplitude();
    let path = Path::new(demo.primitive(), settings.grid, problem.lambda, amplitude)?;
    let program = Program {
        path: &path,
        settings,
        lambda: problem.lambda,
        amplitude,
        rate0: problem.rate0(),
        dt: demo.dt(),
        joints: demo.joints(),
    };
    let crossings = targets
        .iter()
        .enumerate()
        .map(|(i, t)| program.crossing(demo.primitive(), i, t))
        .collect::<Result<Vec<_>, _>>()?;
    let t_max = multi.bounds().upper[multi.m() - 1] as usize;
    let ((velocity_error, sampled, b, achieved), solves) =
        refine(problem, settings, &program, &crossings, t_max)?;
    let anchors = crossing_samples(&sampled.trajectory, demo.dt(), targets);
    let steps_range = settings.fit_steps_range;
    let phase_fit =
        PhaseFit { mode: &problem.mode, lambda: problem.lambda, steps_range, dt: demo.dt(), t_max };
    let (alpha, theta, anchored, fit_phase, max_phase_error) =
        phase_fit.over_steps(&sampled.phase, &anchors)?;
    let fit = fit_report(&multi, &theta, targets, fit_phase, max_phase_error, anchored)?;
    Ok(Plan {
        z_grid: path.z.clone(),
        b,
        steps: sampled.steps,
        dt: demo.dt(),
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

/// Solves, measures on the time samples, corrects the targets by the ratio
/// of asked to measured velocity and solves again (docs/method.md §4.1),
/// up to `refine_iterations` times; the best solve and the number of solves.
fn refine(
    problem: &PlanProblem,
    settings: &PlanSettings,
    program: &Program,
    crossings: &[f64],
    t_max: usize,
) -> Result<(Candidate, usize), PlanError> {
    let (targets, dt) = (problem.targets.as_slice(), problem.demo.dt());
    let mut scale = vec![1.0; targets.len()];
    let mut best: Option<Candidate> = None;
    let mut solves = 0;
    for _ in 0..=settings.refine_iterations {
        let goals: Vec<f64> = targets.iter().zip(&scale).map(|(t, s)| goal(t) * s).collect();
        let b = program.solve(targets, crossings, &goals)?;
        solves += 1;
        let sampled = sample(program.path, &b, dt, t_max)?;
        let trajectory =
            problem.demo.primitive().trajectory_with(&sampled.phase, problem.lambda, program.amplitude)?;
        let achieved = measure(&trajectory, dt, targets)?;
        let error = velocity_error(&achieved, targets);
        if best.as_ref().is_none_or(|(e, ..)| error < *e) {
            best = Some((error, Sampled { trajectory, ..sampled }, b, achieved.clone()));
        }
        if error <= settings.refine_tolerance {
            break;
        }
        for ((s, a), t) in scale.iter_mut().zip(&achieved).zip(targets) {
            if let Some(a) = a
                && a.is_finite()
                && *a != 0.0
                && a.signum() == goal(t).signum()
            {
                *s *= goal(t) / a;
            }
        }
    }
    let best = best.ok_or(PlanError::Solver { stage: "timing", status: "no solve ran".into() })?;
    Ok((best, solves))
}

/// The sample index of each target's crossing on `trajectory` (the fit is
/// anchored there), skipping targets that do not cross.
fn crossing_samples(trajectory: &DMatrix<f64>, dt: f64, targets: &[Target]) -> Vec<usize> {
    targets.iter().filter_map(|t| t.crossing_on(trajectory, dt).ok().flatten()).map(|x| x.index).collect()
}

/// How well `theta` reproduces the plan: its velocities under ideal
/// tracking on `multi` and the phase fit's own report.
fn fit_report(
    multi: &MultiPhase,
    theta: &[f64],
    targets: &[Target],
    phase: Vec<f64>,
    max_phase_error: f64,
    anchored: bool,
) -> Result<FitReport, PlanError> {
    let achieved = targets
        .iter()
        .map(|t| Ok(multi.target_crossing(theta, t)?.map(|x| x.velocity[t.joint])))
        .collect::<Result<Vec<_>, PlanError>>()?;
    Ok(FitReport {
        phase,
        max_phase_error,
        velocity_error: velocity_error_of(&achieved, targets),
        achieved,
        anchored,
    })
}

/// A solved timing: its velocity error, samples, `b` and achieved velocities.
type Candidate = (f64, Sampled, Vec<f64>, Vec<Option<f64>>);

/// `x > 0`, false for NaN.
fn is_positive(x: f64) -> bool {
    x > 0.0
}
