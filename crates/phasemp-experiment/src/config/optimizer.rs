//! `[optimizer]` (with `stop`, `init`, `cmaes`, `variance`), and the
//! convex warm start's `[plan]` and `[warm_start]`.

use super::{ConfigError, LoadedConfig};
use phasemp_core::cmaes::{CmaesError, CmaesSettings};
pub use phasemp_core::optimizer::Method;
use phasemp_core::rwr::{RwrError, RwrSettings};
use phasemp_core::warm::WarmError;
use serde::{Deserialize, Serialize};

/// What `theta` is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// `theta = [alpha_2..alpha_M, T, lambda]` (the paper's method).
    #[default]
    MultiPhase,
    /// `theta = [T]`, uniform phase (Fig. 4 baseline).
    UniformPhase,
    /// `theta` = every shape weight, uniform phase of `T0` samples (Fig. 3 baseline).
    ShapeOnly,
    /// The multi-phase `theta` and a bounded shape offset of `[shape]`'s
    /// joints (docs/method.md §4.4).
    MultiPhaseShape,
}

impl Mode {
    /// The config spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::MultiPhase => "multi_phase",
            Mode::UniformPhase => "uniform_phase",
            Mode::ShapeOnly => "shape_only",
            Mode::MultiPhaseShape => "multi_phase_shape",
        }
    }

    /// Whether `theta` holds the multi-phase parameters (and so an amplitude).
    pub fn has_phase_parameters(self) -> bool {
        matches!(self, Mode::MultiPhase | Mode::MultiPhaseShape)
    }
}

/// Where the initial RWR mean comes from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Init {
    /// The paper's `mu_0`: the primitive's reproduction of the
    /// demonstration (all `alpha` 1, `T = T0`, `lambda = 1`), covariance
    /// `optimizer.variance`.
    #[default]
    Paper,
    /// The convex phase plan for the run's target, corrected on
    /// the run's rollouts (`[warm_start]`, `phasemp_core::warm`): `mu_0` is
    /// the corrected plan's `theta`, the covariance is scaled by how much
    /// each parameter moves the crossing velocity there. On a plant with a
    /// warm-start goal (the putt's launch speed, docs/arm.md §5) the plan
    /// is for the velocity the goal derives, then corrected on the goal.
    /// Multi-phase mode only.
    Convex,
}

impl Init {
    /// The config spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Init::Paper => "paper",
            Init::Convex => "convex",
        }
    }
}

/// `[optimizer]`: reward-weighted regression, or CMA-ES (`method`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimizerConfig {
    /// What `theta` is. Default `multi_phase`.
    pub mode: Mode,
    /// Initial mean: `paper` (default) or `convex` (multi-phase only).
    pub init: Init,
    /// The optimizer: `rwr` (default, the paper's) or `cmaes`
    /// (docs/method.md §4.3). Not written to a run's config at its default.
    #[serde(skip_serializing_if = "Method::is_rwr")]
    pub method: Method,
    /// Iterations. Default 100.
    pub iterations: usize,
    /// Samples per iteration `S`. Default 50.
    pub samples: usize,
    /// Seed of the sampling generator. Default 1.
    pub seed: u64,
    /// Diagonal of the initial covariance.
    pub variance: VarianceConfig,
    /// Added to the covariance diagonal after each update. Default 0 (RWR only).
    pub min_variance: f64,
    /// `[optimizer.cmaes]`: CMA-ES's own settings. Not written to a run's
    /// config at their defaults.
    #[serde(skip_serializing_if = "CmaesConfig::is_default")]
    pub cmaes: CmaesConfig,
    /// `[optimizer.stop]`: end the run once the task says its policy mean
    /// succeeded in enough consecutive iterations. Not written to a run's
    /// config at its default (never stop early).
    #[serde(skip_serializing_if = "StopConfig::is_default")]
    pub stop: StopConfig,
}

/// `[optimizer.stop]` (docs/method.md §4.5): a run ends before
/// `optimizer.iterations` once the policy mean's rollout succeeded in
/// `consecutive` iterations in a row. What success is, the task says: the
/// putt's is a holed ball; the velocity task's is every target's crossing
/// velocity within `target_error` of it (relative, at the target's joint);
/// a task without a test of success never stops a run early.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StopConfig {
    /// Consecutive successful policy means that end the run; 0 (default)
    /// never ends it early.
    pub consecutive: usize,
    /// Velocity tasks: the largest relative error `|v_j - v*_j| / |v*_j|`
    /// of every target that counts as success. Default 0.01.
    pub target_error: f64,
}

impl Default for StopConfig {
    fn default() -> Self {
        Self { consecutive: 0, target_error: 0.01 }
    }
}

impl StopConfig {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether the rule ends runs early at all.
    pub fn enabled(&self) -> bool {
        self.consecutive > 0
    }

    /// The first setting out of range: its key under `optimizer.stop` and
    /// what is wrong.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.target_error.is_finite() && self.target_error > 0.0) {
            return Err(("target_error", format!("is {}, expected a finite number > 0", self.target_error)));
        }
        Ok(())
    }
}

/// `[optimizer.cmaes]` (`method = "cmaes"`): the population is
/// `optimizer.samples`, the initial covariance matrix `C_0` the diagonal of
/// `[optimizer.variance]` (or the warm start's), and `sigma` the initial
/// step size that scales it: the first samples are drawn from
/// `N(mu_0, sigma^2 C_0)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CmaesConfig {
    /// Initial step size `sigma_0`. Default 1: the first generation
    /// explores as RWR's first iteration does.
    pub sigma: f64,
}

impl Default for CmaesConfig {
    fn default() -> Self {
        Self { sigma: 1.0 }
    }
}

impl CmaesConfig {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        Self {
            mode: Mode::MultiPhase,
            init: Init::Paper,
            iterations: phasemp_core::presets::SEC_V_A.iterations,
            samples: phasemp_core::presets::SEC_V_A.samples,
            seed: 1,
            variance: VarianceConfig::default(),
            min_variance: 0.0,
            method: Method::Rwr,
            cmaes: CmaesConfig::default(),
            stop: StopConfig::default(),
        }
    }
}

/// `[optimizer.variance]`: initial variances; each mode uses its own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VarianceConfig {
    /// Each `alpha_m` (multi-phase). Default 10.
    pub alpha: f64,
    /// `T`, in steps^2 (multi-phase, uniform phase). Default 1000.
    pub t: f64,
    /// `lambda` (multi-phase). Default 0.1.
    pub lambda: f64,
    /// Each shape weight, rad^2 (shape only). Default 0.1: the weights are
    /// positions (each basis row sums to 1, so changing a weight by `d` moves
    /// the trajectory by at most `|d|`), and doubling a ~1 rad/s crossing
    /// velocity takes changes of a few tenths of a rad; the fitted weights'
    /// own size (~1e4, alternating, from the strongly overlapping basis) says
    /// nothing about that. See `experiments/v_a_shape_only.toml`.
    pub w: f64,
    /// Each shape offset weight, rad^2 (multi-phase shape). Default 4e-4
    /// (a standard deviation of 0.02 rad, within the default `[shape]`
    /// bound of 0.05 rad). Not written to a run's config at its default.
    #[serde(skip_serializing_if = "is_default_offset_variance")]
    pub offset: f64,
}

/// Default `optimizer.variance.offset`, rad^2.
pub const DEFAULT_OFFSET_VARIANCE: f64 = 4e-4;

fn is_default_offset_variance(x: &f64) -> bool {
    *x == DEFAULT_OFFSET_VARIANCE
}

impl Default for VarianceConfig {
    /// The paper's Sec. V-A exploration (`phasemp_core::presets::SEC_V_A`).
    fn default() -> Self {
        let p = phasemp_core::presets::SEC_V_A;
        Self {
            alpha: p.alpha_variance,
            t: p.t_variance,
            lambda: p.lambda_variance,
            w: 0.1,
            offset: DEFAULT_OFFSET_VARIANCE,
        }
    }
}

/// Most samples per iteration: bounds the memory of one iteration (the
/// samples and their rollouts) before anything is allocated.
pub const MAX_SAMPLES: usize = 100_000;

impl LoadedConfig {
    pub(super) fn check_optimizer(&self) -> Result<(), ConfigError> {
        let o = &self.config.optimizer;
        self.require(
            (1..=MAX_SAMPLES).contains(&o.samples),
            "optimizer.samples",
            format!("is {}, expected an integer from 1 to {MAX_SAMPLES}", o.samples),
        )?;
        self.require(o.iterations <= 1_000_000, "optimizer.iterations", "expected at most 1000000")?;
        // RWR's checks of every initial variance and the minimum variance,
        // and CMA-ES's of its step size, whichever method runs.
        let variances = self.variances();
        let rwr = RwrSettings {
            min_variance: o.min_variance,
            ..RwrSettings::new(vec![0.0; variances.len()], variances.iter().map(|v| v.1).collect(), 1, 0)
        };
        rwr.check().map_err(|e| self.search_error(e, &variances, ""))?;
        let step = CmaesSettings { sigma: o.cmaes.sigma, ..CmaesSettings::new(vec![0.0], vec![1.0], 2, 0) };
        step.check().map_err(|e| self.cmaes_error(e, &[], ""))?;
        if let Err((key, message)) = o.stop.check() {
            return Err(self.error_at(&format!("optimizer.stop.{key}"), message));
        }
        if o.method == Method::Cmaes {
            self.check_cmaes()?;
        }
        Ok(())
    }

    /// What CMA-ES needs beyond RWR (its own checks of the mode's initial
    /// variances, two samples to rank), and no RWR-only setting.
    pub(super) fn check_cmaes(&self) -> Result<(), ConfigError> {
        let o = &self.config.optimizer;
        let uses = "with optimizer.method = \"cmaes\"";
        self.require(
            o.min_variance == 0.0,
            "optimizer.min_variance",
            format!("is {}, expected 0 {uses}: it is RWR's; CMA-ES adapts its own step size", o.min_variance),
        )?;
        let used: Vec<(&str, f64)> =
            self.variances().into_iter().filter(|(key, _)| used_by(o.mode, key)).collect();
        let cmaes = CmaesSettings {
            sigma: o.cmaes.sigma,
            ..CmaesSettings::new(vec![0.0; used.len()], used.iter().map(|v| v.1).collect(), o.samples, o.seed)
        };
        let why = format!(" {uses} (its covariance matrix must be positive definite)");
        cmaes.check().map(|_| ()).map_err(|e| self.cmaes_error(e, &used, &why))
    }

    /// Every `[optimizer.variance]` key and its value, in order.
    fn variances(&self) -> Vec<(&'static str, f64)> {
        let v = &self.config.optimizer.variance;
        vec![("alpha", v.alpha), ("t", v.t), ("lambda", v.lambda), ("w", v.w), ("offset", v.offset)]
    }

    /// A core error of the optimizer's settings at its key; `variances`
    /// are the keys of the initial variances the settings were given, and
    /// `why` ends a message about one of them.
    fn search_error(&self, e: RwrError, variances: &[(&str, f64)], why: &str) -> ConfigError {
        match e {
            RwrError::BadValue { what: "variance", index, value, expected } => {
                let key = format!("optimizer.variance.{}", variances[index].0);
                self.error_at(&key, format!("is {value}, expected {expected}{why}"))
            }
            RwrError::BadValue { what, value, expected, .. } => {
                let key = match what {
                    "sigma" => "optimizer.cmaes.sigma",
                    "min_variance" => "optimizer.min_variance",
                    _ => "optimizer",
                };
                self.error_at(key, format!("is {value}, expected {expected}"))
            }
            RwrError::NoSamples => self.error_at("optimizer.samples", "is 0, expected an integer >= 1"),
            e => self.error_at("optimizer", e.to_string()),
        }
    }

    fn cmaes_error(&self, e: CmaesError, variances: &[(&str, f64)], why: &str) -> ConfigError {
        match e {
            CmaesError::TooFewSamples(n) => self.error_at(
                "optimizer.samples",
                format!("is {n}, expected at least 2 with optimizer.method = \"cmaes\" (the best half is recombined)"),
            ),
            CmaesError::Rwr(e) => self.search_error(e, variances, why),
            e => self.error_at("optimizer", e.to_string()),
        }
    }

    pub(super) fn check_plan(&self) -> Result<(), ConfigError> {
        let o = &self.config.optimizer;
        self.require(
            o.init == Init::Paper || o.mode.has_phase_parameters(),
            "optimizer.init",
            format!(
                "is \"convex\", which needs optimizer.mode = \"multi_phase\" or \"multi_phase_shape\" (the plan is fitted to the phase parameters), not {:?}",
                o.mode.as_str()
            ),
        )?;
        let dim = self.config.phase.m + 1;
        match self.config.warm_start.check(dim) {
            Ok(()) => {}
            Err(WarmError::BadSetting { what, value, expected }) => {
                return Err(
                    self.error_at(&format!("warm_start.{what}"), format!("is {value}, expected {expected}"))
                );
            }
            Err(WarmError::Length { what, got, expected }) => {
                let message = format!(
                    "has {got} entries, expected one entry per parameter: {expected} (alpha_2..alpha_M, T, lambda)"
                );
                return Err(self.error_at(&format!("warm_start.{what}"), message));
            }
            Err(e) => return Err(self.error_at("warm_start", e.to_string())),
        }
        let p = &self.config.plan;
        match p.check() {
            Ok(()) => Ok(()),
            Err(phasemp_core::plan::PlanError::BadSetting { what, value, expected }) => {
                Err(self.error_at(&format!("plan.{what}"), format!("is {value}, expected {expected}")))
            }
            Err(e) => Err(self.error_at("plan", e.to_string())),
        }
    }
}

/// Whether `mode`'s `theta` has parameters with the initial variance
/// `optimizer.variance.<key>`.
fn used_by(mode: Mode, key: &str) -> bool {
    match mode {
        Mode::MultiPhase => ["alpha", "t", "lambda"].contains(&key),
        Mode::UniformPhase => key == "t",
        Mode::ShapeOnly => key == "w",
        Mode::MultiPhaseShape => ["alpha", "t", "lambda", "offset"].contains(&key),
    }
}
