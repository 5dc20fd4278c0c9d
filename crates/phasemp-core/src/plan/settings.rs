//! [`PlanSettings`]: how to plan (docs/method.md §4.1) — the grid, the
//! objective's weights, the limits, the refinement and the search of the
//! fit — with their defaults and their check. What to plan (the fitted
//! demonstration, the targets, the amplitude and the mode of the fit) is
//! the [`PlanProblem`](super::PlanProblem).

use super::{PlanError, is_positive};
use serde::{Deserialize, Serialize};

/// Settings of [`plan`](super::plan); [`PlanSettings::check`] validates
/// them. A config's `[plan]` section is this struct, field for field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanSettings {
    /// Number of grid points over the phase `[0, Z]` (default 1001).
    pub grid: usize,
    /// Smallest phase rate, as a fraction of the original `Z / ((T0-1) dt)`
    /// (default 0.1): `b >= b_min = (min_rate_ratio zdot_0)^2`.
    pub min_rate_ratio: f64,
    /// Per-joint speed limits, rad/s, one per joint (default none; not
    /// written when none, as TOML has no null).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_limits: Option<Vec<f64>>,
    /// Per-joint acceleration limits, rad/s^2, one per joint (default none).
    #[serde(skip_serializing_if = "Option::is_none")]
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
    /// Largest number of corrections of the targets (default 6, at most 1000).
    pub refine_iterations: usize,
    /// Relative velocity error at which corrections stop (default 1e-4).
    pub refine_tolerance: f64,
    /// Relative range of `T` around the plan's that the fit searches
    /// (default 0.1; 0 fits the plan's `T` only).
    pub fit_steps_range: f64,
}

impl Default for PlanSettings {
    fn default() -> Self {
        Self {
            grid: 1001,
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
        }
    }
}

/// Largest grid: the program has a few variables and rows per point.
const MAX_GRID: usize = 1_000_000;

/// Most refinements: each solves the program once more.
const MAX_REFINE_ITERATIONS: usize = 1000;

impl PlanSettings {
    /// Checks every setting that does not depend on the problem (the
    /// limits' lengths do: [`plan`](super::plan) checks them).
    pub fn check(&self) -> Result<(), PlanError> {
        let bad = |what, value, expected| Err(PlanError::BadSetting { what, value, expected });
        if !(3..=MAX_GRID).contains(&self.grid) {
            return bad("grid", self.grid as f64, "from 3 to 1e6 points");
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
        if self.refine_iterations > MAX_REFINE_ITERATIONS {
            return bad("refine_iterations", self.refine_iterations as f64, "at most 1000");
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
