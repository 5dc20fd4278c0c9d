//! # phasemp-core
//!
//! Movement primitives with multiple phase parameters: adapt one
//! demonstrated movement to a new velocity at a point of interest by
//! optimizing the phase (its rate at several points, its duration) and the
//! amplitude with reward-weighted regression. This crate is the math of the
//! paper, exact to docs/method.md: bases, phase, fit, resampling,
//! crossings, metrics, reward, RWR with an ask/tell interface, and
//! ideal-tracking rollouts; beyond the paper, convex phase planning
//! ([`plan`]) and RWR's warm start from it, corrected on the plant
//! ([`warm`]).
//!
//! Fit a primitive to a demonstration and ask for twice its speed where
//! joint 1 passes 0.5:
//!
//! ```
//! use nalgebra::DMatrix;
//! use phasemp_core::prelude::*;
//! let (t0, dt) = (200, 0.01);
//! let demo = DMatrix::from_fn(t0, 1, |t, _| (t as f64 / (t0 - 1) as f64 * 3.0).sin());
//! let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
//! let target = Target::velocity_ratio(&demo, dt, 0, 0.5, 2.0).unwrap();
//! let param = MultiPhaseSettings::default().check(&FittedDemo::new(primitive, dt, t0).unwrap()).unwrap();
//! let variance = phasemp_core::presets::SEC_V_A.variance(9);
//! let settings = RwrSettings::new(param.initial_mean(), variance, 30, 1).with_bounds(param.bounds());
//! let (mut rwr, rollout) = (settings.check().unwrap(), IdealRollout::new(param, target, 10.0).unwrap());
//! optimize(&mut rwr, &rollout, 40, |_, _| std::ops::ControlFlow::Continue(())).unwrap();
//! assert!(rollout.evaluate(&rwr.projected_mean()).reward > 0.5);
//! ```
//!
//! Conventions: sample indices are 0-based in code (`t = 0..T`, docs/method.md §1:
//! `t = 1..T`); trajectories are `nalgebra::DMatrix` with one row per sample
//! and one column per joint; times are seconds, angles radians.

#![warn(missing_docs)]

pub mod basis;
pub mod cmaes;
pub mod crossing;
pub mod driver;
pub mod limits;
pub mod metrics;
mod nearest;
pub mod optimizer;
pub mod params;
pub mod phase;
pub mod plan;
pub mod presets;
pub mod primitive;
pub mod reward;
pub mod rollout;
pub mod rwr;
mod screen;
mod search;
pub mod spline;
pub mod warm;

/// Every error of this crate, for callers that handle them alike.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// See [`basis::BasisError`].
    #[error(transparent)]
    Basis(#[from] basis::BasisError),
    /// See [`phase::PhaseError`].
    #[error(transparent)]
    Phase(#[from] phase::PhaseError),
    /// See [`primitive::PrimitiveError`].
    #[error(transparent)]
    Primitive(#[from] primitive::PrimitiveError),
    /// See [`spline::SplineError`].
    #[error(transparent)]
    Spline(#[from] spline::SplineError),
    /// See [`crossing::CrossingError`].
    #[error(transparent)]
    Crossing(#[from] crossing::CrossingError),
    /// See [`reward::RewardError`].
    #[error(transparent)]
    Reward(#[from] reward::RewardError),
    /// See [`params::ParamError`].
    #[error(transparent)]
    Param(#[from] params::ParamError),
    /// See [`rwr::RwrError`].
    #[error(transparent)]
    Rwr(#[from] rwr::RwrError),
    /// See [`cmaes::CmaesError`].
    #[error(transparent)]
    Cmaes(#[from] cmaes::CmaesError),
    /// See [`plan::PlanError`].
    #[error(transparent)]
    Plan(#[from] plan::PlanError),
    /// See [`warm::WarmError`].
    #[error(transparent)]
    Warm(#[from] warm::WarmError),
}

/// The items most programs need.
pub mod prelude {
    pub use crate::basis::{GaussianBasis, PHASE_RANGE, phase_rate_basis, shape_basis};
    pub use crate::cmaes::{Cmaes, CmaesSettings};
    pub use crate::crossing::{Crossing, first_crossing, nth_crossing, velocities};
    pub use crate::driver::{IterationReport, optimize, step};
    pub use crate::metrics::{Comparison, Timed, TrajectoryMetrics, compare};
    pub use crate::optimizer::{AskTell, Method, Optimizer};
    pub use crate::params::{
        MultiPhase, MultiPhaseSettings, MultiPhaseShape, Parameterization, ShapeOffsetSettings, ShapeOnly,
        UniformPhase, UniformPhaseSettings,
    };
    pub use crate::phase::{phase, uniform_phase};
    pub use crate::plan::{Plan, PlanProblem, PlanSettings, plan};
    pub use crate::primitive::{Amplitude, AmplitudeForm, Fit, FitSettings, FittedDemo, Primitive};
    pub use crate::reward::{Target, reward};
    pub use crate::rollout::{Evaluator, IdealRollout, Outcome, Status};
    pub use crate::rwr::{Bounds, IterationStats, Rwr, RwrSettings};
    pub use crate::spline::{NaturalCubicSpline, Sampled, compress, compress_at, decompress};
    pub use crate::warm::{WarmStart, WarmStartResult, WarmStartSettings, warm_start};
}
