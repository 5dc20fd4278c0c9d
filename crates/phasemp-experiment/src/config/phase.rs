//! `[primitive]`, `[phase]` and `[shape]`: the shape basis and fit, the
//! phase basis and its feasible set, and the shape offset.

use super::{ConfigError, LoadedConfig, Mode};
use phasemp_core::params::{ParamError, check_step_range};

/// `[phase]`: the phase basis and the feasible set of the phase parameters,
/// the core's multi-phase settings (`m` 9, `k_phi` 1, `alpha_min` 1e-3,
/// `t_min` default `max(M + 1, 10)` (10 in uniform-phase mode), `t_max`
/// default `20 * resample`, `lambda_min` 1e-3, `lambda_max` 1e3).
pub type PhaseConfig = phasemp_core::params::MultiPhaseSettings;

impl LoadedConfig {
    pub(super) fn check_primitive(&self) -> Result<(), ConfigError> {
        let (p, d) = (&self.config.primitive, &self.config.demonstration);
        self.require(p.n >= 2, "primitive.n", format!("is {}, expected an integer >= 2", p.n))?;
        self.require(
            p.n <= d.resample,
            "primitive.n",
            format!("is {}, expected at most demonstration.resample = {}", p.n, d.resample),
        )?;
        self.positive("primitive.variance", p.variance)?;
        self.require(
            p.ridge.is_finite() && p.ridge >= 0.0,
            "primitive.ridge",
            format!("is {}, expected a finite number >= 0", p.ridge),
        )
    }

    pub(super) fn check_phase(&self) -> Result<(), ConfigError> {
        let ph = &self.config.phase;
        ph.check_values().map_err(|e| self.phase_error(e))?;
        let (t_min, t_max) = self.step_range();
        let t0 = self.config.demonstration.resample;
        // A default `t_min` of `M + 1` comes from `phase.m`: name the key the user set.
        let from_m =
            ph.t_min.is_none() && self.config.optimizer.mode.has_phase_parameters() && t_min == ph.m + 1;
        if from_m && t_min > t0 {
            let message = format!(
                "is {}, so the default phase.t_min = phase.m + 1 = {t_min} exceeds demonstration.resample = {t0}; expected phase.m below demonstration.resample",
                ph.m
            );
            return Err(self.error_at("phase.m", message));
        }
        check_step_range(t_min, t_max).map_err(|e| self.phase_error(e))?;
        self.require(
            t_max >= t0 && t_min <= t0,
            if t_max < t0 { "phase.t_max" } else { "phase.t_min" },
            format!("the range {t_min}..={t_max} must hold demonstration.resample = {t0}"),
        )?;
        self.check_amplitude()
    }

    /// A core error of the phase settings at its key: a bound set by
    /// another setting says that setting's value.
    fn phase_error(&self, e: ParamError) -> ConfigError {
        let ParamError::BadSetting { what, value, expected } = e else {
            return self.error_at("phase", e.to_string());
        };
        let (t_min, _) = self.step_range();
        let bound = match what {
            "lambda_max" => format!(" (phase.lambda_min = {})", self.config.phase.lambda_min),
            "t_max" => format!(" (phase.t_min = {t_min})"),
            _ => String::new(),
        };
        self.error_at(&format!("phase.{what}"), format!("is {value}, expected {expected}{bound}"))
    }

    /// `phase.amplitude` and `phase.amplitude_joints`; that the joints exist
    /// is checked once the demonstration is read.
    fn check_amplitude(&self) -> Result<(), ConfigError> {
        let ph = &self.config.phase;
        let key = "phase.amplitude_joints";
        self.check_joint_numbers(key, &ph.amplitude_joints)?;
        let paper = ph.amplitude.is_zero() && ph.amplitude_joints.is_empty();
        let mode = self.config.optimizer.mode;
        self.require(
            paper || mode.has_phase_parameters(),
            if ph.amplitude.is_zero() { key } else { "phase.amplitude" },
            format!(
                "applies to optimizer.mode = \"multi_phase\" or \"multi_phase_shape\" only (mode {:?} has no amplitude)",
                mode.as_str()
            ),
        )
    }

    /// `[shape]`: only for the mode that has an offset; its joints exist is
    /// checked once the demonstration is read.
    pub(super) fn check_shape(&self) -> Result<(), ConfigError> {
        let sh = &self.config.shape;
        self.check_joint_numbers("shape.joints", &sh.joints)?;
        sh.check_values().map_err(|e| match e {
            ParamError::BadSetting { what, value, expected } => {
                let key = if what == "shape bound" { "shape.bound" } else { "shape.functions" };
                self.error_at(key, format!("is {value}, expected {expected}"))
            }
            e => self.error_at("shape", e.to_string()),
        })?;
        let mode = self.config.optimizer.mode;
        self.require(
            sh.is_default() || mode == Mode::MultiPhaseShape,
            "shape",
            format!(
                "applies to optimizer.mode = \"multi_phase_shape\" only (mode {:?} has no shape offset)",
                mode.as_str()
            ),
        )
    }

    /// A list of joint numbers from 1, each once; that they exist is
    /// checked once the demonstration is read.
    fn check_joint_numbers(&self, key: &str, numbers: &[usize]) -> Result<(), ConfigError> {
        for (i, &j) in numbers.iter().enumerate() {
            self.require(j >= 1, key, "joint numbers count from 1 (1 = the first joint), got 0")?;
            self.require(!numbers[..i].contains(&j), key, format!("joint {j} is listed twice"))?;
        }
        Ok(())
    }

    /// The resolved `[T_min, T_max]` of the configured mode.
    pub fn step_range(&self) -> (usize, usize) {
        let ph = &self.config.phase;
        let t0 = self.config.demonstration.resample;
        match self.config.optimizer.mode {
            Mode::UniformPhase => {
                phasemp_core::params::UniformPhaseSettings { t_min: ph.t_min, t_max: ph.t_max }.step_range(t0)
            }
            _ => ph.step_range(t0),
        }
    }
}
