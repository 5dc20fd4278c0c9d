//! [`PlanError`]: everything that can go wrong in planning, from a bad
//! setting or target to a solver without a solution.

use super::target::{Named, goal};
use crate::basis::BasisError;
use crate::crossing::CrossingError;
use crate::params::ParamError;
use crate::phase::PhaseError;
use crate::primitive::PrimitiveError;
use crate::reward::Target;
use thiserror::Error;

/// Errors from planning. Every variant that concerns one velocity target
/// names it by its index in [`PlanProblem::targets`](super::PlanProblem::targets)
/// and shows it: joint, position and the velocity asked of that joint.
/// Fields hold 0-based indices; messages count targets and joints from 1,
/// as configs and the paper do.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// A [`PlanSettings`](super::PlanSettings) field out of range.
    #[error("plan setting {what} is {value}, expected {expected}")]
    BadSetting {
        /// The field's name (a config names it `plan.<what>`).
        what: &'static str,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// Data of the [`PlanProblem`](super::PlanProblem) out of range (its
    /// amplitude, or a step too small or large for the original phase rate).
    #[error("plan problem: {what} is {value}, expected {expected}")]
    BadProblem {
        /// The quantity.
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
    /// A velocity target that cannot mean anything (bad joint, velocity of
    /// the wrong length, non-finite or zero velocity).
    #[error("velocity target {} ({}): {reason}", .index + 1, Named(.target))]
    BadConstraint {
        /// Index of the target.
        index: usize,
        /// The target.
        target: Box<Target>,
        /// What is wrong with it.
        reason: String,
    },
    /// The joint never crosses the position along the path (or fewer
    /// times than the target's crossing number).
    #[error("velocity target {} ({}): the path {}", .index + 1, Named(.target),
        if .target.crossing == 1 { "never crosses that position".to_string() }
        else { format!("crosses that position fewer than {} times", .target.crossing) })]
    NoCrossing {
        /// Index of the target.
        index: usize,
        /// The target.
        target: Box<Target>,
    },
    /// The path passes the position in the other direction than the target
    /// velocity (retiming cannot reverse a path), or turns right there.
    #[error(
        "velocity target {} ({}): the path moves joint {joint} at {slope} rad per \
         phase unit at phase {phase:.3}, which no positive phase rate turns into {velocity} rad/s",
        .index + 1, Named(.target), joint = .target.joint + 1, velocity = goal(.target)
    )]
    WrongDirection {
        /// Index of the target.
        index: usize,
        /// The target.
        target: Box<Target>,
        /// Phase where the direction was checked.
        phase: f64,
        /// `q_j'(z)` there.
        slope: f64,
    },
    /// The target needs a phase rate below the minimum.
    #[error(
        "velocity target {} ({}) needs a phase rate {rate:.4}/s below the minimum \
         {min_rate:.4}/s (min_rate_ratio)",
        .index + 1, Named(.target)
    )]
    BelowMinimumRate {
        /// Index of the target.
        index: usize,
        /// The target.
        target: Box<Target>,
        /// Phase rate the target needs.
        rate: f64,
        /// Smallest allowed.
        min_rate: f64,
    },
    /// A speed limit is below what a target needs.
    #[error(
        "velocity target {} ({}) needs joint {} at {required:.4} rad/s, above \
         its speed limit {limit}",
        .index + 1, Named(.target), .joint + 1
    )]
    SpeedLimit {
        /// Index of the target.
        index: usize,
        /// The target.
        target: Box<Target>,
        /// The limited joint.
        joint: usize,
        /// Its limit, rad/s.
        limit: f64,
        /// The speed the target needs, rad/s.
        required: f64,
    },
    /// An acceleration limit is below what holding a target needs.
    #[error(
        "velocity target {} ({}) needs joint {} at {required:.4} rad/s^2 near \
         the crossing, above its acceleration limit {limit}",
        .index + 1, Named(.target), .joint + 1
    )]
    AccelLimit {
        /// Index of the target.
        index: usize,
        /// The target.
        target: Box<Target>,
        /// The limited joint.
        joint: usize,
        /// Its limit, rad/s^2.
        limit: f64,
        /// The acceleration the target needs, rad/s^2.
        required: f64,
    },
    /// Two targets need different phase rates at the same point of the path.
    #[error(
        "velocity targets {} and {} need different phase rates at phase {phase:.3} \
         ({first_rate:.4}/s and {second_rate:.4}/s)",
        .first + 1, .second + 1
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
    /// within the speed and acceleration limits. `target` is the index of
    /// the first target that is infeasible on its own with the limits, if any.
    #[error(
        "no timing meets the velocity targets within the limits (solver: {status}){}",
        match .target { Some(i) => format!("; target {} alone is already infeasible", i + 1), None => String::new() }
    )]
    Infeasible {
        /// The first target infeasible on its own with the limits.
        target: Option<usize>,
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
    /// A crossing could not be computed.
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
