//! Experiment configs (TOML). Every section and field is optional and has
//! the documented default (the paper's Sec. V-A multi-phase experiment);
//! unknown keys are errors. Relative paths are resolved against the
//! directory of the config file. `experiments/reference.toml` lists every
//! field with its default.
//!
//! Errors name the file, line and column of the offending value and what
//! was expected.

pub use phasemp_core::optimizer::Method;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A whole experiment.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The demonstration to adapt.
    pub demonstration: Demonstration,
    /// `[primitive]`: the shape basis and fit (docs/method.md §2.2-2.3),
    /// the core's fit settings (`n` 20, `variance` 100, `ridge` 0).
    pub primitive: phasemp_core::primitive::FitSettings,
    /// The phase basis and feasible set (docs/method.md §2.4, §2.7).
    pub phase: PhaseConfig,
    /// `[shape]`: the shape offset of `optimizer.mode = "multi_phase_shape"`
    /// (docs/method.md §4.4), the core's settings (`joints` every joint,
    /// `functions` 5, `bound` 0.05 rad). Not written to a run's config at
    /// its defaults.
    #[serde(skip_serializing_if = "phasemp_core::params::ShapeOffsetSettings::is_default")]
    pub shape: phasemp_core::params::ShapeOffsetSettings,
    /// The points of interest and the velocities wanted there
    /// (docs/method.md §2.5): one `[target]` table (the paper's) or several
    /// `[[target]]` tables.
    pub target: Targets,
    /// What is rewarded: `[task]`.
    pub task: TaskConfig,
    /// Reward-weighted regression (docs/method.md §2.7).
    pub optimizer: OptimizerConfig,
    /// How a `theta` is evaluated.
    pub rollout: RolloutConfig,
    /// Where results go.
    pub output: OutputConfig,
    /// `[plan]`: how the convex phase plan is made (docs/method.md §4.1;
    /// `optimizer.init = "convex"`, `phasemp plan`), the core's plan
    /// settings with their defaults. What is planned (the fitted
    /// demonstration, the target, amplitude 1 and `[phase]`'s mode) is built
    /// where it is used: `crate::experiment::plan_problem`.
    pub plan: phasemp_core::plan::PlanSettings,
    /// The warm start from the plan (`optimizer.init = "convex"`):
    /// `phasemp_core::warm::WarmStartSettings`, whose `max_variance`
    /// defaults to the mode's `[optimizer.variance]`.
    pub warm_start: phasemp_core::warm::WarmStartSettings,
}

/// `[demonstration]`: the recording, resampled to `resample` samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Demonstration {
    /// MCAP or CSV file (by extension), or a rosbag2 directory of MCAP
    /// files (`ros2 bag record -s mcap`). Default
    /// `../data/original_trajectory.mcap`: the shipped original trajectory,
    /// seen from a config in `experiments/`.
    pub path: PathBuf,
    /// Where an MCAP sample's time comes from: `auto` (the default:
    /// `header.stamp`, or the log time when no message sets its stamp),
    /// `header` or `log` (the time the recorder received the message). Not
    /// written to a run's config at its default.
    #[serde(skip_serializing_if = "is_auto")]
    pub time: crate::trajectory::TimeSource,
    /// The unit of a CSV's time column: `s` (the default), `ms`, `us` or
    /// `ns`. Not written to a run's config at its default.
    #[serde(skip_serializing_if = "is_seconds")]
    pub time_unit: crate::trajectory::TimeUnit,
    /// MCAP topic of the `sensor_msgs/msg/JointState` messages. Default `/joint_states`.
    pub topic: String,
    /// Joints to use, in this order; empty (the default) means all, in file order.
    pub joints: Vec<String>,
    /// Samples `T0` after resampling (docs/method.md §2.6). Default 500.
    pub resample: usize,
}

impl Default for Demonstration {
    fn default() -> Self {
        Self {
            path: PathBuf::from("../data/original_trajectory.mcap"),
            time: crate::trajectory::TimeSource::Auto,
            time_unit: crate::trajectory::TimeUnit::S,
            topic: crate::trajectory::DEFAULT_TOPIC.into(),
            joints: Vec::new(),
            resample: 500,
        }
    }
}

fn is_auto(t: &crate::trajectory::TimeSource) -> bool {
    *t == crate::trajectory::TimeSource::Auto
}

fn is_seconds(u: &crate::trajectory::TimeUnit) -> bool {
    *u == crate::trajectory::TimeUnit::S
}

/// `[phase]`: the phase basis and the feasible set of the phase parameters,
/// the core's multi-phase settings (`m` 9, `k_phi` 1, `alpha_min` 1e-3,
/// `t_min` default `max(M + 1, 10)` (10 in uniform-phase mode), `t_max`
/// default `20 * resample`, `lambda_min` 1e-3, `lambda_max` 1e3).
pub type PhaseConfig = phasemp_core::params::MultiPhaseSettings;

/// `[target]`: joint `joint` passing `position` at `ratio` times its
/// original velocity (or at `velocity`), the other joints at their original
/// velocities (or at `velocity`'s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetConfig {
    /// Joint of interest, 1-based like the paper. Default 1.
    pub joint: usize,
    /// Position of interest, rad. Default 0.1.
    pub position: f64,
    /// Wanted velocity over the original one. Default 2 when `velocity` is
    /// not given; not both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio: Option<f64>,
    /// The wanted velocity itself, rad/s, instead of `ratio`: one number
    /// (the joint of interest; the others keep their original velocities)
    /// or one number per joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<TargetVelocity>,
    /// Half-width (s) of the window around the crossing in which peak speeds
    /// count as "near" (docs/method.md §3). Default 0.5.
    pub half_window: f64,
    /// What the original crossing velocity is measured on: `recording`
    /// (the default) or `reproduction`.
    pub reference: Reference,
    /// Which crossing of `position` by the joint is meant, from 1 (the
    /// first, the paper's; docs/method.md §2.5). Default 1.
    #[serde(skip_serializing_if = "is_first")]
    pub crossing: usize,
}

fn is_first(n: &usize) -> bool {
    *n == 1
}

impl Default for TargetConfig {
    fn default() -> Self {
        Self {
            joint: 1,
            position: 0.1,
            ratio: Some(DEFAULT_RATIO),
            velocity: None,
            half_window: 0.5,
            reference: Reference::Recording,
            crossing: 1,
        }
    }
}

/// Default `target.ratio`.
pub const DEFAULT_RATIO: f64 = 2.0;

impl TargetConfig {
    /// `ratio` at its default when neither it nor `velocity` is given.
    fn with_default_ratio(mut self) -> Self {
        if self.ratio.is_none() && self.velocity.is_none() {
            self.ratio = Some(DEFAULT_RATIO);
        }
        self
    }
}

/// `target.velocity`: the joint of interest's wanted velocity, or every joint's.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetVelocity {
    /// The joint of interest's, rad/s.
    Joint(f64),
    /// Every joint's, in the demonstration's joint order, rad/s.
    Every(Vec<f64>),
}

impl TargetVelocity {
    /// The values given.
    pub fn values(&self) -> &[f64] {
        match self {
            Self::Joint(v) => std::slice::from_ref(v),
            Self::Every(v) => v,
        }
    }
}

impl Serialize for TargetVelocity {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Joint(v) => v.serialize(s),
            Self::Every(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for TargetVelocity {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = TargetVelocity;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a velocity in rad/s or a list of one per joint")
            }
            fn visit_f64<E>(self, v: f64) -> Result<TargetVelocity, E> {
                Ok(TargetVelocity::Joint(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<TargetVelocity, E> {
                Ok(TargetVelocity::Joint(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<TargetVelocity, E> {
                Ok(TargetVelocity::Joint(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<TargetVelocity, A::Error> {
                let every = Vec::<f64>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))?;
                Ok(TargetVelocity::Every(every))
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// The velocity targets of a run, at least one: a `[target]` table in a
/// config is one target and is written back as one table; `[[target]]`
/// tables are several. The run rewards all of them at once
/// (docs/method.md §2.5, several targets).
#[derive(Debug, Clone, PartialEq)]
pub struct Targets(Vec<TargetConfig>);

impl Default for Targets {
    fn default() -> Self {
        Self(vec![TargetConfig::default()])
    }
}

impl Targets {
    /// The first target: the one the summary's `target`, the progress line
    /// and a single-target figure describe.
    pub fn first(&self) -> &TargetConfig {
        &self.0[0]
    }

    /// Every target, in config order.
    pub fn all(&self) -> &[TargetConfig] {
        &self.0
    }

    /// The dotted key of field `field` of target `index` (0-based) as errors
    /// name it: `target.ratio` for a single table, `target[2].ratio` (from 1)
    /// in a list.
    pub fn key(&self, index: usize, field: &str) -> String {
        if self.0.len() == 1 { format!("target.{field}") } else { format!("target[{}].{field}", index + 1) }
    }
}

impl Serialize for Targets {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.0.as_slice() {
            [one] => one.serialize(s),
            many => many.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Targets {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Targets;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a [target] table or [[target]] tables")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Targets, A::Error> {
                let one = TargetConfig::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(Targets(vec![one.with_default_ratio()]))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<Targets, A::Error> {
                let many =
                    Vec::<TargetConfig>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))?;
                if many.is_empty() {
                    return Err(serde::de::Error::invalid_length(0, &"at least one target"));
                }
                Ok(Targets(many.into_iter().map(TargetConfig::with_default_ratio).collect()))
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// The trajectory whose crossing velocity `target.ratio` multiplies
/// (docs/method.md §2.5), and which a run's `original` metrics describe.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reference {
    /// The demonstration as recorded, at its own rate: "twice as fast" is
    /// twice what was demonstrated, whatever the plant.
    #[default]
    Recording,
    /// The fitted primitive's reproduction of the demonstration (the
    /// optimizer's starting point) at the primitive's step.
    Reproduction,
}

/// `[task]`: what a run rewards. `kind` names a registered task
/// (`crate::registry`): the paper's velocity targets, `velocity`, R =
/// exp(-beta ||v - v*||) (eq. 7), or `putt`, the ball's final distance to
/// the hole (docs/arm.md §5); `[task.options]` holds the kind's own
/// settings, which the task reads and checks. With `energy_weight > 0` the
/// reward is multiplied by `exp(-energy_weight W / W_0)` for the motors'
/// positive work `W` over the whole movement and `W_0` that of the original
/// movement. Keys left at their defaults are not written to a run's
/// `config.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskConfig {
    /// What is rewarded. Default `velocity`.
    #[serde(skip_serializing_if = "is_velocity")]
    pub kind: String,
    /// `beta` of the velocity reward (eq. 7), which also scores the
    /// original movement in `summary.json`. Default 10.
    pub beta: f64,
    /// Weight of the energy term. Default 0 (no energy term).
    #[serde(skip_serializing_if = "is_zero")]
    pub energy_weight: f64,
    /// `[task.options]`: the kind's own settings; empty by default.
    #[serde(skip_serializing_if = "toml::Table::is_empty")]
    pub options: toml::Table,
}

/// The task kind of the paper.
pub const VELOCITY_TASK: &str = "velocity";

fn is_velocity(kind: &str) -> bool {
    kind == VELOCITY_TASK
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self { kind: VELOCITY_TASK.into(), beta: 10.0, energy_weight: 0.0, options: toml::Table::new() }
    }
}

/// Where each key of the `[reward]` table of earlier configs went.
const MOVED_REWARD_KEYS: [(&str, &str); 4] = [
    ("kind", "task.kind"),
    ("beta", "task.beta"),
    ("energy_weight", "task.energy_weight"),
    ("beta_distance", "task.options.beta_distance"),
];

/// The error for a config that still has a `[reward]` table: the first
/// key, with where it is now.
fn moved_reward_table(source: &str) -> Option<(String, String)> {
    let doc = toml::de::DeTable::parse(source).ok()?;
    let (_, reward) = doc.get_ref().iter().find(|(k, _)| k.get_ref().as_ref() == "reward")?;
    let first = match reward.get_ref() {
        toml::de::DeValue::Table(t) => t.iter().next().map(|(k, _)| k.get_ref().to_string()),
        _ => None,
    };
    let moved =
        MOVED_REWARD_KEYS.iter().map(|(old, new)| format!("reward.{old} is {new}")).collect::<Vec<_>>();
    let message = format!("the [reward] table is now [task] ({})", moved.join(", "));
    Some((first.map_or("reward".into(), |k| format!("reward.{k}")), message))
}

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

/// `[rollout]`: the plant that executes the trajectories
/// (`crate::plant`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RolloutConfig {
    /// The plant kind: `ideal` (default, perfect tracking) or `arm` (the
    /// simulated elastic arm), or a kind registered by the program.
    pub kind: String,
    /// The plant's model file (MJCF for `arm`, whose default is
    /// [`DEFAULT_MODEL`]: `../data/biorob.xml`, the shipped model, seen from
    /// a config in `experiments/`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<PathBuf>,
    /// The plant's own settings (`[rollout.options]`), read by the plant.
    #[serde(skip_serializing_if = "toml::Table::is_empty")]
    pub options: toml::Table,
}

impl Default for RolloutConfig {
    fn default() -> Self {
        Self { kind: "ideal".into(), model: None, options: toml::Table::new() }
    }
}

/// Most samples per iteration: bounds the memory of one iteration (the
/// samples and their rollouts) before anything is allocated.
pub const MAX_SAMPLES: usize = 100_000;

/// Default arm model file, relative to the config's directory.
pub const DEFAULT_MODEL: &str = "../data/biorob.xml";

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Run directory; default `runs/<config file name without .toml>` in the
    /// current directory. `--out` overrides it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dir: Option<PathBuf>,
    /// MCAP topic of the written trajectories. Default `/joint_states`.
    pub topic: String,
    /// Draw the SVG figures. Default true.
    pub figures: bool,
    /// Most bytes the settings may make a run hold at once (`crate::bounds`).
    /// Default 4 GiB. Not written to a run's config at its default.
    #[serde(skip_serializing_if = "is_default_memory_limit")]
    pub memory_limit: u64,
}

fn is_default_memory_limit(x: &u64) -> bool {
    *x == DEFAULT_MEMORY_LIMIT
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            dir: None,
            topic: crate::trajectory::DEFAULT_TOPIC.into(),
            figures: true,
            memory_limit: DEFAULT_MEMORY_LIMIT,
        }
    }
}

/// The settings of a plant or task that has none: an options table with
/// any key is an error naming it.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoOptions {}

/// Default `output.memory_limit`, bytes: 4 GiB.
pub const DEFAULT_MEMORY_LIMIT: u64 = 4 << 30;

/// A config error: where and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {message}", file.display(), place.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default())]
pub struct ConfigError {
    /// The config file.
    pub file: PathBuf,
    /// 1-based line and column, when the problem is at one place.
    pub place: Option<(usize, usize)>,
    /// What is wrong and what was expected.
    pub message: String,
}

/// A parsed and checked config with its source, for locating later errors.
#[derive(Debug, Clone)]
pub struct LoadedConfig {
    /// The config.
    pub config: Config,
    /// The file it came from.
    pub file: PathBuf,
    /// Its text.
    pub source: String,
}

impl LoadedConfig {
    /// Reads, parses and checks `file`.
    pub fn read(file: &Path) -> Result<Self, ConfigError> {
        let source = crate::input::read_text(file).map_err(|e| ConfigError {
            file: file.to_path_buf(),
            place: None,
            message: format!("cannot read the config file: {e}"),
        })?;
        Self::parse(file, source)
    }

    /// Parses and checks `source` as the text of `file`.
    pub fn parse(file: &Path, source: String) -> Result<Self, ConfigError> {
        if let Some((key, message)) = moved_reward_table(&source) {
            let unchecked = Self { config: Config::default(), file: file.to_path_buf(), source };
            return Err(unchecked.error_at(&key, message));
        }
        let config: Config = toml::from_str(&source).map_err(|e| {
            let offset = e.span().map(|s| s.start);
            let message = plain_types(e.message().trim_end());
            let key = offset.and_then(|o| key_at(&source, o));
            // A key set twice: the error's span is the second key; the text
            // does not parse as TOML, so its table is the header above it.
            let key = match (e.span(), message.starts_with("duplicate key")) {
                (Some(span), true) => {
                    let name = source.get(span.clone()).unwrap_or_default().trim().trim_matches('"');
                    Some(table_above(&source, span.start).map_or(name.to_string(), |t| format!("{t}.{name}")))
                }
                _ => key,
            };
            // A wrong type at an integer key with bounds says the bounds.
            let message = match key.as_deref().and_then(integer_range) {
                Some(range) => message.replace("expected an integer >= 0", &format!("expected {range}")),
                None => message,
            };
            ConfigError {
                file: file.to_path_buf(),
                place: offset.map(|o| line_column(&source, o)),
                message: key.map_or(message.clone(), |k| format!("{k}: {message}")),
            }
        })?;
        let loaded = Self { config, file: file.to_path_buf(), source };
        loaded.check()?;
        Ok(loaded)
    }

    /// An error about the value at `key` (dotted path), located in the file
    /// if the key is there.
    pub fn error_at(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.file.clone(),
            place: self.place_of(key),
            message: format!("{key}: {}", message.into()),
        }
    }

    /// The options table at `key` (`rollout.options`, `task.options`) as
    /// the settings `T` of the plant or task that reads it (unknown keys
    /// rejected where `T` says so, missing ones from its `Default`); errors
    /// name the key and its place in the config.
    pub fn options_at<T: serde::de::DeserializeOwned>(
        &self,
        key: &str,
        table: &toml::Table,
    ) -> Result<T, ConfigError> {
        toml::Value::Table(table.clone()).try_into().map_err(|e: toml::de::Error| {
            let message = e.message().trim_end().to_string();
            let at = message
                .split('`')
                .nth(1)
                .filter(|_| message.starts_with("unknown field"))
                .map_or(key.to_string(), |k| format!("{key}.{k}"));
            self.error_at(&at, message)
        })
    }

    fn place_of(&self, key: &str) -> Option<(usize, usize)> {
        let doc = toml::de::DeTable::parse(&self.source).ok()?;
        let mut table = doc.get_ref();
        let mut parts = key.split('.').peekable();
        while let Some(part) = parts.next() {
            // `name[i]`: the i-th (from 1) table of an array of tables.
            let (name, index) = match part.strip_suffix(']').and_then(|p| p.split_once('[')) {
                Some((name, i)) => (name, Some(i.parse::<usize>().ok()?.checked_sub(1)?)),
                None => (part, None),
            };
            let (_, mut value) = table.iter().find(|(k, _)| k.get_ref().as_ref() == name)?;
            if let (Some(i), toml::de::DeValue::Array(items)) = (index, value.get_ref()) {
                value = items.get(i)?;
            }
            if parts.peek().is_none() {
                return Some(line_column(&self.source, value.span().start));
            }
            match value.get_ref() {
                toml::de::DeValue::Table(t) => table = t,
                _ => return None,
            }
        }
        None
    }

    /// The directory relative paths in the config are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        crate::atomic::parent_dir(&self.file)
    }

    /// The arm model file (`rollout.model` or [`DEFAULT_MODEL`]), resolved.
    pub fn model_path(&self) -> PathBuf {
        let model = self.config.rollout.model.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_MODEL));
        self.resolve(&model)
    }

    /// The files a run of this config reads: the config itself, the
    /// demonstration and a given model file.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut inputs = vec![self.file.clone(), self.resolve(&self.config.demonstration.path)];
        inputs.extend(self.config.rollout.model.as_ref().map(|m| self.resolve(m)));
        inputs
    }

    /// `path` resolved against [`LoadedConfig::base_dir`].
    pub fn resolve(&self, path: &Path) -> PathBuf {
        if path.is_absolute() { path.to_path_buf() } else { self.base_dir().join(path) }
    }

    fn check(&self) -> Result<(), ConfigError> {
        let c = &self.config;
        let d = &c.demonstration;
        self.require(!d.path.as_os_str().is_empty(), "demonstration.path", "expected a file name")?;
        self.require(
            !d.topic.is_empty(),
            "demonstration.topic",
            "expected a topic name such as \"/joint_states\"",
        )?;
        for (i, j) in d.joints.iter().enumerate() {
            self.require(!j.is_empty(), "demonstration.joints", "joint names must not be empty")?;
            self.require(
                !d.joints[..i].contains(j),
                "demonstration.joints",
                format!("joint {j:?} is listed twice"),
            )?;
        }
        self.require(
            d.resample >= 2 && d.resample <= 1_000_000,
            "demonstration.resample",
            format!("is {}, expected an integer from 2 to 1000000", d.resample),
        )?;
        let p = &c.primitive;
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
        )?;
        self.check_phase()?;
        self.check_shape()?;
        self.check_targets()?;
        self.require(!c.task.kind.is_empty(), "task.kind", "expected a task kind such as \"velocity\"")?;
        self.positive("task.beta", c.task.beta)?;
        let w = c.task.energy_weight;
        self.require(
            w.is_finite() && w >= 0.0,
            "task.energy_weight",
            format!("is {w}, expected a finite number >= 0"),
        )?;
        self.check_optimizer()?;
        self.check_plan()?;
        self.require(!c.rollout.kind.is_empty(), "rollout.kind", "expected a plant kind such as \"ideal\"")?;
        self.require(
            !c.output.topic.is_empty(),
            "output.topic",
            "expected a topic name such as \"/joint_states\"",
        )?;
        self.require(c.output.memory_limit > 0, "output.memory_limit", "is 0, expected a number of bytes > 0")
    }

    fn check_targets(&self) -> Result<(), ConfigError> {
        let targets = &self.config.target;
        for (i, t) in targets.all().iter().enumerate() {
            let key = |field| targets.key(i, field);
            self.require(
                t.joint >= 1,
                &key("joint"),
                "is 0, expected a 1-based joint number (1 = the first joint)",
            )?;
            self.require(t.position.is_finite(), &key("position"), "expected a finite number (rad)")?;
            self.require(
                t.crossing >= 1,
                &key("crossing"),
                "is 0, expected which crossing of the position is meant, from 1 (the first)",
            )?;
            match (t.ratio, &t.velocity) {
                (Some(ratio), None) => self.positive(&key("ratio"), ratio)?,
                (None, Some(v)) => self.require(
                    !v.values().is_empty() && v.values().iter().all(|x| x.is_finite()),
                    &key("velocity"),
                    "expected finite velocities (rad/s)",
                )?,
                (Some(_), Some(_)) => {
                    let message =
                        "is given with velocity: give the wanted velocity as a ratio or in rad/s, not both";
                    return Err(self.error_at(&key("ratio"), message));
                }
                (None, None) => return Err(self.error_at(&key("ratio"), "expected a ratio or a velocity")),
            }
            self.positive(&key("half_window"), t.half_window)?;
            let same = targets.all()[..i]
                .iter()
                .position(|o| o.joint == t.joint && o.position == t.position && o.crossing == t.crossing);
            if let Some(j) = same {
                let message = format!(
                    "the same joint and position as target[{}]: one crossing cannot have two velocities",
                    j + 1
                );
                return Err(self.error_at(&key("position"), message));
            }
        }
        Ok(())
    }

    fn check_phase(&self) -> Result<(), ConfigError> {
        let ph = &self.config.phase;
        self.require(ph.m >= 1, "phase.m", "is 0, expected an integer >= 1")?;
        self.positive("phase.k_phi", ph.k_phi)?;
        self.positive("phase.alpha_min", ph.alpha_min)?;
        self.positive("phase.lambda_min", ph.lambda_min)?;
        self.require(
            ph.lambda_max.is_finite() && ph.lambda_max >= ph.lambda_min,
            "phase.lambda_max",
            format!("is {}, expected a finite number >= phase.lambda_min = {}", ph.lambda_max, ph.lambda_min),
        )?;
        let (t_min, t_max) = self.step_range();
        let t0 = self.config.demonstration.resample;
        // A default `t_min` of `M + 1` comes from `phase.m`: name the key the user set.
        let from_m =
            ph.t_min.is_none() && self.config.optimizer.mode.has_phase_parameters() && t_min == ph.m + 1;
        if from_m && t_min > t0.min(t_max) {
            let message = format!(
                "is {}, so the default phase.t_min = phase.m + 1 = {t_min} exceeds demonstration.resample = {t0}; expected phase.m below demonstration.resample",
                ph.m
            );
            return Err(self.error_at("phase.m", message));
        }
        self.require(t_min >= 2, "phase.t_min", format!("is {t_min}, expected an integer >= 2"))?;
        self.require(
            t_max >= t_min,
            "phase.t_max",
            format!("is {t_max}, expected an integer >= phase.t_min = {t_min}"),
        )?;
        self.require(
            t_max >= t0 && t_min <= t0,
            if t_max < t0 { "phase.t_max" } else { "phase.t_min" },
            format!("the range {t_min}..={t_max} must hold demonstration.resample = {t0}"),
        )?;
        self.check_amplitude()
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
    fn check_shape(&self) -> Result<(), ConfigError> {
        let sh = &self.config.shape;
        self.check_joint_numbers("shape.joints", &sh.joints)?;
        self.require(
            (2..=100).contains(&sh.functions),
            "shape.functions",
            format!("is {}, expected an integer from 2 to 100", sh.functions),
        )?;
        self.positive("shape.bound", sh.bound)?;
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

    fn check_optimizer(&self) -> Result<(), ConfigError> {
        let o = &self.config.optimizer;
        self.require(
            (1..=MAX_SAMPLES).contains(&o.samples),
            "optimizer.samples",
            format!("is {}, expected an integer from 1 to {MAX_SAMPLES}", o.samples),
        )?;
        self.require(o.iterations <= 1_000_000, "optimizer.iterations", "expected at most 1000000")?;
        let v = &o.variance;
        for (key, value) in [
            ("alpha", v.alpha),
            ("t", v.t),
            ("lambda", v.lambda),
            ("w", v.w),
            ("offset", v.offset),
            ("min_variance", o.min_variance),
        ] {
            let key = if key == "min_variance" {
                "optimizer.min_variance".to_string()
            } else {
                format!("optimizer.variance.{key}")
            };
            self.require(
                value.is_finite() && value >= 0.0,
                &key,
                format!("is {value}, expected a finite number >= 0"),
            )?;
        }
        self.positive("optimizer.cmaes.sigma", o.cmaes.sigma)?;
        if let Err((key, message)) = o.stop.check() {
            return Err(self.error_at(&format!("optimizer.stop.{key}"), message));
        }
        if o.method == Method::Cmaes {
            self.check_cmaes()?;
        }
        Ok(())
    }

    /// What CMA-ES needs beyond RWR: two samples to rank, a covariance
    /// matrix with no zero variance, and no RWR-only setting.
    fn check_cmaes(&self) -> Result<(), ConfigError> {
        let o = &self.config.optimizer;
        let uses = "with optimizer.method = \"cmaes\"";
        self.require(
            o.samples >= 2,
            "optimizer.samples",
            format!("is {}, expected at least 2 {uses} (the best half is recombined)", o.samples),
        )?;
        self.require(
            o.min_variance == 0.0,
            "optimizer.min_variance",
            format!("is {}, expected 0 {uses}: it is RWR's; CMA-ES adapts its own step size", o.min_variance),
        )?;
        let v = &o.variance;
        let used: &[(&str, f64)] = match o.mode {
            Mode::MultiPhase => &[("alpha", v.alpha), ("t", v.t), ("lambda", v.lambda)],
            Mode::UniformPhase => &[("t", v.t)],
            Mode::ShapeOnly => &[("w", v.w)],
            Mode::MultiPhaseShape => {
                &[("alpha", v.alpha), ("t", v.t), ("lambda", v.lambda), ("offset", v.offset)]
            }
        };
        for (key, value) in used {
            self.require(
                *value > 0.0,
                &format!("optimizer.variance.{key}"),
                format!("is {value}, expected > 0 {uses} (its covariance matrix must be positive definite)"),
            )?;
        }
        Ok(())
    }

    fn check_plan(&self) -> Result<(), ConfigError> {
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
        if let Err(e) = self.config.warm_start.check(dim) {
            let phasemp_core::warm::WarmError::BadSetting { what, value, expected } = e else {
                return Err(self.error_at("warm_start", e.to_string()));
            };
            let message = if what == "max_variance" && expected.starts_with("one entry") {
                format!("has {value} entries, expected {expected}: {dim} (alpha_2..alpha_M, T, lambda)")
            } else {
                format!("is {value}, expected {expected}")
            };
            return Err(self.error_at(&format!("warm_start.{what}"), message));
        }
        let p = &self.config.plan;
        self.require(
            p.refine_iterations <= 1000,
            "plan.refine_iterations",
            format!("is {}, expected at most 1000", p.refine_iterations),
        )?;
        match p.check() {
            Ok(()) => Ok(()),
            Err(phasemp_core::plan::PlanError::BadSetting { what, value, expected }) => {
                Err(self.error_at(&format!("plan.{what}"), format!("is {value}, expected {expected}")))
            }
            Err(e) => Err(self.error_at("plan", e.to_string())),
        }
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

    fn positive(&self, key: &str, value: f64) -> Result<(), ConfigError> {
        self.require(
            value.is_finite() && value > 0.0,
            key,
            format!("is {value}, expected a finite number > 0"),
        )
    }

    fn require(&self, ok: bool, key: &str, message: impl Into<String>) -> Result<(), ConfigError> {
        if ok { Ok(()) } else { Err(self.error_at(key, message)) }
    }

    /// The config with every default written out (and `t_min`/`t_max`
    /// resolved), as TOML: what a run directory keeps. `demonstration` and
    /// `model` are the files the run reads (the plant's model file, if it
    /// has one); any other `rollout.model` is resolved against the config.
    pub fn resolved_toml(&self, demonstration: &Path, model: Option<&Path>) -> String {
        let mut c = self.config.clone();
        let (t_min, t_max) = self.step_range();
        c.phase.t_min = Some(t_min);
        c.phase.t_max = Some(t_max);
        c.demonstration.path = demonstration.to_path_buf();
        c.output.dir = None;
        c.rollout.model = match model {
            Some(m) => Some(std::fs::canonicalize(m).unwrap_or_else(|_| m.to_path_buf())),
            None => c.rollout.model.map(|m| self.resolve(&m)),
        };
        toml::to_string(&c).expect("a config always serializes")
    }
}

/// The dotted key whose value holds byte `offset` of `source` (the table
/// holding it, for an offset on a key), if the text parses as TOML.
fn key_at(source: &str, offset: usize) -> Option<String> {
    let doc = toml::de::DeTable::parse(source).ok()?;
    key_in(doc.get_ref(), offset, &[])
}

fn key_in(table: &toml::de::DeTable, offset: usize, prefix: &[String]) -> Option<String> {
    for (k, v) in table.iter() {
        let mut path = prefix.to_vec();
        if k.span().contains(&offset) {
            return (!prefix.is_empty()).then(|| prefix.join("."));
        }
        path.push(k.get_ref().to_string());
        if let toml::de::DeValue::Table(t) = v.get_ref()
            && let Some(found) = key_in(t, offset, &path)
        {
            return Some(found);
        }
        if let toml::de::DeValue::Array(items) = v.get_ref() {
            for (i, item) in items.iter().enumerate() {
                let mut indexed = prefix.to_vec();
                indexed.push(format!("{}[{}]", k.get_ref(), i + 1));
                if let toml::de::DeValue::Table(t) = item.get_ref()
                    && let Some(found) = key_in(t, offset, &indexed)
                {
                    return Some(found);
                }
            }
        }
        if v.span().contains(&offset) {
            return Some(path.join("."));
        }
    }
    None
}

/// The table whose header is the last one before byte `offset` of
/// `source` (`target` for `[[target]]`), if any.
fn table_above(source: &str, offset: usize) -> Option<String> {
    let before = source.get(..offset)?;
    before.lines().rev().find_map(|line| {
        let line = line.trim();
        let name = line.strip_prefix('[')?.trim_start_matches('[');
        let name = name.split(']').next()?.trim();
        (!name.is_empty()).then(|| name.to_string())
    })
}

/// Serde's Rust type names in words.
/// What the integer keys whose bounds are not just `>= 0` accept, in the
/// words of their checks.
fn integer_range(key: &str) -> Option<String> {
    // `target[2].joint` has the bounds of `target.joint`.
    let key = match key.split_once("].") {
        Some((table, field)) if table.starts_with("target[") => format!("target.{field}"),
        _ => key.to_string(),
    };
    Some(match key.as_str() {
        "target.joint" => "a 1-based joint number (1 = the first joint)".into(),
        "target.crossing" => "which crossing of the position is meant, from 1 (the first)".into(),
        "shape.functions" => "an integer from 2 to 100".into(),
        "plan.grid" => "an integer from 3 to 1000000".into(),
        "demonstration.resample" => "an integer from 2 to 1000000".into(),
        "primitive.n" | "phase.t_min" => "an integer >= 2".into(),
        "phase.m" => "an integer >= 1".into(),
        "optimizer.samples" => format!("an integer from 1 to {MAX_SAMPLES}"),
        "optimizer.iterations" => "an integer from 0 to 1000000".into(),
        _ => return None,
    })
}

fn plain_types(message: &str) -> String {
    let mut m = message.to_string();
    for (rust, plain) in [
        ("expected usize", "expected an integer >= 0"),
        ("expected u64", "expected an integer >= 0"),
        ("expected f64", "expected a number"),
        ("expected a sequence", "expected an array"),
        ("expected a map", "expected a table"),
    ] {
        m = m.replace(rust, plain);
    }
    m
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<LoadedConfig, ConfigError> {
        LoadedConfig::parse(Path::new("e.toml"), text.to_string())
    }

    #[test]
    fn empty_config_is_the_paper_default() {
        let c = parse("").unwrap();
        assert_eq!(c.config, Config::default());
        assert_eq!(c.config.optimizer.variance.t, 1000.0);
        assert_eq!(c.step_range(), (10, 10000));
    }

    #[test]
    fn unknown_key_wrong_type_and_range_are_located() {
        let e = parse("[phase]\nm = 9\nbogus = 1\n").unwrap_err();
        assert_eq!(e.place, Some((3, 1)));
        assert!(e.message.contains("unknown field `bogus`"), "{e}");
        let e = parse("[optimizer]\nsamples = \"many\"\n").unwrap_err();
        assert_eq!(e.place, Some((2, 11)));
        assert_eq!(
            e.message,
            "optimizer.samples: invalid type: string \"many\", expected an integer from 1 to 100000"
        );
        let e = parse("[optimizer]\nsamples = 2.5\n").unwrap_err();
        assert_eq!(
            e.message,
            "optimizer.samples: invalid type: floating point `2.5`, expected an integer from 1 to 100000"
        );
        let e = parse("[optimizer]\nseed = -1\n").unwrap_err();
        assert!(e.message.ends_with("expected an integer >= 0"), "{}", e.message);
        let e = parse("[optimizer.variance]\nt = true\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "e.toml:2:5: optimizer.variance.t: invalid type: boolean `true`, expected a number"
        );
        let e = parse("[task]\n  beta = -1.0\n").unwrap_err();
        assert_eq!(e.to_string(), "e.toml:2:10: task.beta: is -1, expected a finite number > 0");
        let e = parse("[optimizer.variance]\nt = -5.0\n").unwrap_err();
        assert_eq!(e.place, Some((2, 5)));
    }

    #[test]
    fn messages_name_the_key_the_user_wrote_and_its_bounds() {
        // A key set twice is named, at its second place.
        let e = parse("[primitive]\nn = 20\nn = 30\n").unwrap_err();
        assert_eq!(e.place, Some((3, 1)), "{e}");
        assert!(e.message.starts_with("primitive.n: duplicate key"), "{e}");
        // Keys whose minimum is 1 say so for a wrong type too, in a list of targets as well.
        for (text, key, says) in [
            ("[target]\njoint = -1\n", "target.joint", "expected a 1-based joint number"),
            (
                "[[target]]\njoint = 1\n[[target]]\ncrossing = -2\n",
                "target[2].crossing",
                "from 1 (the first)",
            ),
            ("[shape]\nfunctions = 1.5\n", "shape.functions", "expected an integer from 2 to 100"),
        ] {
            let e = parse(text).unwrap_err();
            assert!(e.message.starts_with(&format!("{key}: ")), "{e}");
            assert!(e.message.contains(says) && !e.message.contains(">= 0"), "{e}");
        }
        // A default t_min of M + 1 beyond T0 is phase.m's doing.
        let e = parse("[demonstration]\nresample = 100\n[phase]\nm = 150\n").unwrap_err();
        assert_eq!(e.place, Some((4, 5)), "{e}");
        assert!(
            e.message.starts_with("phase.m: is 150, so the default phase.t_min = phase.m + 1 = 151"),
            "{e}"
        );
        let e = parse("[demonstration]\nresample = 100\n[phase]\nm = 150\nt_min = 120\n").unwrap_err();
        assert!(e.message.starts_with("phase.t_min: "), "{e}");
    }

    #[test]
    fn resolved_config_reads_back_the_same() {
        let c = parse("[optimizer]\nmode = \"uniform_phase\"\n").unwrap();
        let text = c.resolved_toml(Path::new("/d/x.csv"), None);
        let back = parse(&text).unwrap();
        assert_eq!(back.config.optimizer.mode, Mode::UniformPhase);
        assert_eq!(back.config.phase.t_min, Some(10));
        assert_eq!(back.config.demonstration.path, PathBuf::from("/d/x.csv"));
    }

    #[test]
    fn model_defaults_next_to_the_config_and_resolves_absolute() {
        let c =
            LoadedConfig::parse(Path::new("/x/exp/e.toml"), "[rollout]\nkind = \"arm\"\n".into()).unwrap();
        assert_eq!(c.model_path(), PathBuf::from("/x/exp/../data/biorob.xml"));
        let resolved = c.resolved_toml(Path::new("/d.csv"), Some(&c.model_path()));
        let resolved: Config = toml::from_str(&resolved).unwrap();
        assert_eq!(resolved.rollout.model, Some(PathBuf::from("/x/exp/../data/biorob.xml")));
        let ideal = parse("").unwrap();
        let resolved: Config = toml::from_str(&ideal.resolved_toml(Path::new("/d.csv"), None)).unwrap();
        assert_eq!(resolved.rollout.model, None);
        let given =
            LoadedConfig::parse(Path::new("/x/e.toml"), "[rollout]\nmodel = \"m.xml\"\n".into()).unwrap();
        let resolved: Config = toml::from_str(&given.resolved_toml(Path::new("/d.csv"), None)).unwrap();
        assert_eq!(resolved.rollout.model, Some(PathBuf::from("/x/m.xml")));
    }

    /// The config's budget and exploration are the preset's.
    fn assert_preset(c: &Config, p: phasemp_core::presets::Preset) {
        assert_eq!((c.optimizer.iterations, c.optimizer.samples), (p.iterations, p.samples));
        let v = &c.optimizer.variance;
        assert_eq!((v.alpha, v.t, v.lambda), (p.alpha_variance, p.t_variance, p.lambda_variance));
    }

    fn shipped(name: &str) -> Config {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments").join(name);
        LoadedConfig::read(&path).unwrap().config
    }

    #[test]
    fn every_shipped_experiment_is_a_valid_config() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments");
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".toml"))
            .collect();
        names.sort();
        assert!(names.len() >= 20, "{names:?}");
        for name in names {
            LoadedConfig::read(&dir.join(&name)).unwrap_or_else(|e| panic!("{e}"));
        }
        let putt = shipped("putt_3_5m_multi_phase_shape.toml");
        assert_eq!(
            (putt.optimizer.mode, putt.shape.joints.as_slice()),
            (Mode::MultiPhaseShape, &[2, 3, 4][..])
        );
    }

    #[test]
    fn reference_config_is_the_defaults() {
        assert_eq!(shipped("reference.toml"), Config::default());
    }

    #[test]
    fn shipped_experiments_are_spec_2_8() {
        for (name, mode) in [
            ("v_a_multi_phase.toml", Mode::MultiPhase),
            ("v_a_uniform_phase.toml", Mode::UniformPhase),
            ("v_a_shape_only.toml", Mode::ShapeOnly),
        ] {
            let c = shipped(name);
            assert_eq!(c.optimizer.mode, mode, "{name}");
            assert_eq!((c.optimizer.iterations, c.optimizer.samples), (100, 50), "{name}");
            assert_preset(&c, phasemp_core::presets::SEC_V_A);
            assert_eq!(
                (c.target.first().joint, c.target.first().position, c.target.first().ratio),
                (1, 0.1, Some(2.0))
            );
            assert_eq!(c.rollout.kind, "ideal");
        }
        for (name, ratio) in [("v_b_half.toml", 0.5), ("v_b_double.toml", 2.0)] {
            let c = shipped(name);
            assert_eq!(c.optimizer.mode, Mode::MultiPhase);
            assert_eq!((c.optimizer.iterations, c.optimizer.samples), (20, 30), "{name}");
            assert_preset(&c, phasemp_core::presets::SEC_V_B);
            assert_eq!(
                (c.target.first().joint, c.target.first().position, c.target.first().ratio),
                (1, 0.1, Some(ratio))
            );
            assert_eq!(c.rollout.kind, "arm");
            assert_eq!(c.rollout.model, Some(PathBuf::from(DEFAULT_MODEL)));
        }
        for c in ["v_a_multi_phase.toml", "v_a_uniform_phase.toml", "v_a_shape_only.toml", "v_b_half.toml"]
            .map(shipped)
        {
            assert_eq!(c.demonstration.path, PathBuf::from("../data/original_trajectory.mcap"));
            assert_eq!(
                (c.demonstration.resample, c.primitive.n, c.primitive.variance, c.phase.m, c.task.beta),
                (500, 20, 100.0, 9, 10.0)
            );
        }
    }

    #[test]
    fn shipped_convex_experiment_is_v_b_double_warm_started() {
        let c = shipped("v_b_double_convex.toml");
        let paper = shipped("v_b_double.toml");
        assert_eq!(c.optimizer.init, Init::Convex);
        assert_eq!((c.optimizer.iterations, c.optimizer.samples), (5, 30));
        assert_eq!(c.warm_start, phasemp_core::warm::WarmStartSettings::default());
        assert_eq!((c.target, c.rollout, c.phase), (paper.target, paper.rollout, paper.phase));
    }

    #[test]
    fn sections_are_the_core_settings() {
        let c = parse("[primitive]\nn = 30\n[plan]\ngrid = 501\nspeed_limits = [1.0, 2.0]\n").unwrap();
        let fit = phasemp_core::primitive::FitSettings { n: 30, ..Default::default() };
        assert_eq!(c.config.primitive, fit);
        let plan = phasemp_core::plan::PlanSettings {
            grid: 501,
            speed_limits: Some(vec![1.0, 2.0]),
            ..Default::default()
        };
        assert_eq!(c.config.plan, plan);
        let e = parse("[plan]\nlambda = 1.0\n").unwrap_err();
        assert!(e.message.contains("unknown field `lambda`"), "{e}");
        let e = parse("[plan]\nhold_steps = -1.0\n").unwrap_err();
        assert_eq!(e.to_string(), "e.toml:2:14: plan.hold_steps: is -1, expected finite, from 0 to 1000");
    }

    /// Optional fields that serialize to nothing, which reference.toml
    /// lists commented out (`# key = value`, `# [table]`).
    const OPTIONAL: [&str; 24] = [
        "demonstration.time",
        "demonstration.time_unit",
        "shape.joints",
        "target.crossing",
        "shape.functions",
        "shape.bound",
        "optimizer.variance.offset",
        "target.velocity",
        "phase.amplitude",
        "phase.amplitude_joints",
        "optimizer.method",
        "optimizer.cmaes.sigma",
        "task.kind",
        "task.energy_weight",
        "task.options",
        "phase.t_min",
        "phase.t_max",
        "rollout.model",
        "rollout.options",
        "output.dir",
        "output.memory_limit",
        "plan.speed_limits",
        "plan.accel_limits",
        "warm_start.max_variance",
    ];

    /// The dotted keys of `table`, an empty table counting as a key.
    fn dotted_keys(table: &toml::Table, prefix: &str, keys: &mut std::collections::BTreeSet<String>) {
        for (k, v) in table {
            let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            match v.as_table() {
                Some(t) if !t.is_empty() => dotted_keys(t, &key, keys),
                _ => {
                    keys.insert(key);
                }
            }
        }
    }

    /// `text` with commented-out assignments (`# key = value`) and table
    /// headers (`# [table]`) uncommented.
    fn uncommented(text: &str) -> String {
        text.lines().map(uncommented_line).collect::<Vec<_>>().join("\n")
    }

    /// A comment that is TOML by itself (`# key = value`, `# [table]`),
    /// uncommented; any other line as it is.
    fn uncommented_line(line: &str) -> &str {
        let is_key = |k: &str| !k.is_empty() && k.chars().all(|c| c.is_ascii_lowercase() || c == '_');
        let rest = line.strip_prefix("# ").unwrap_or_default();
        let header = rest.starts_with('[') && rest.trim_end().ends_with(']');
        let assignment = rest.split_once(" = ").is_some_and(|(k, _)| is_key(k));
        let toml = (header || assignment) && rest.parse::<toml::Table>().is_ok();
        if toml { rest } else { line }
    }

    #[test]
    fn reference_config_lists_every_field() {
        let mut defaults = std::collections::BTreeSet::new();
        let text = toml::to_string(&Config::default()).unwrap();
        dotted_keys(&toml::from_str(&text).unwrap(), "", &mut defaults);
        for key in OPTIONAL {
            assert!(!defaults.contains(key), "{key} serializes by default: not optional");
            defaults.insert(key.to_string());
        }
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/reference.toml");
        let reference = uncommented(&std::fs::read_to_string(path).unwrap());
        let mut listed = std::collections::BTreeSet::new();
        dotted_keys(&toml::from_str(&reference).unwrap(), "", &mut listed);
        assert_eq!(listed, defaults, "reference.toml (left) against Config's fields (right)");
    }

    /// Every key the config validates, with a value just outside what it
    /// accepts: (table, key, bad value, what the message must say).
    const BAD_VALUES: &[(&str, &str, &str, &str)] = &[
        ("demonstration", "path", "\"\"", "expected a file name"),
        ("demonstration", "topic", "\"\"", "expected a topic name"),
        (
            "demonstration",
            "time",
            "\"stamp\"",
            "unknown variant `stamp`, expected one of `auto`, `header`, `log`",
        ),
        (
            "demonstration",
            "time_unit",
            "\"sec\"",
            "unknown variant `sec`, expected one of `s`, `ms`, `us`, `ns`",
        ),
        ("demonstration", "joints", "[\"a\", \"a\"]", "listed twice"),
        ("demonstration", "joints", "[\"\"]", "must not be empty"),
        ("demonstration", "resample", "1", "is 1, expected an integer from 2 to 1000000"),
        ("demonstration", "resample", "1000001", "expected an integer from 2 to 1000000"),
        ("primitive", "n", "1", "is 1, expected an integer >= 2"),
        ("primitive", "n", "501", "expected at most demonstration.resample = 500"),
        ("primitive", "variance", "0.0", "is 0, expected a finite number > 0"),
        ("primitive", "ridge", "-1e-9", "expected a finite number >= 0"),
        ("phase", "m", "0", "is 0, expected an integer >= 1"),
        ("phase", "k_phi", "-1.0", "expected a finite number > 0"),
        ("phase", "alpha_min", "0.0", "expected a finite number > 0"),
        ("phase", "lambda_min", "0.0", "expected a finite number > 0"),
        ("phase", "lambda_max", "1e-4", "expected a finite number >= phase.lambda_min"),
        ("phase", "t_min", "1", "is 1, expected an integer >= 2"),
        ("phase", "t_max", "499", "must hold demonstration.resample = 500"),
        ("phase", "t_min", "501", "must hold demonstration.resample = 500"),
        ("phase", "amplitude", "\"pose\"", "unknown variant `pose`, expected `zero` or `start`"),
        ("phase", "amplitude_joints", "[0]", "joint numbers count from 1"),
        ("phase", "amplitude_joints", "[2, 2]", "joint 2 is listed twice"),
        ("target", "joint", "0", "expected a 1-based joint number"),
        ("target", "position", "nan", "expected a finite number"),
        ("target", "ratio", "0.0", "expected a finite number > 0"),
        ("target", "velocity", "nan", "expected finite velocities (rad/s)"),
        ("target", "velocity", "[1.0, inf]", "expected finite velocities (rad/s)"),
        ("target", "velocity", "\"fast\"", "expected a velocity in rad/s or a list of one per joint"),
        ("shape", "joints", "[0]", "joint numbers count from 1"),
        ("shape", "joints", "[3, 3]", "joint 3 is listed twice"),
        ("shape", "functions", "1", "is 1, expected an integer from 2 to 100"),
        ("shape", "bound", "0.0", "is 0, expected a finite number > 0"),
        ("target", "half_window", "-0.5", "expected a finite number > 0"),
        ("target", "crossing", "0", "is 0, expected which crossing of the position is meant, from 1"),
        ("target", "reference", "\"recorded\"", "unknown variant `recorded`"),
        ("task", "beta", "inf", "expected a finite number > 0"),
        ("optimizer", "samples", "0", "is 0, expected an integer from 1 to 100000"),
        ("optimizer", "samples", "100001", "is 100001, expected an integer from 1 to 100000"),
        ("optimizer", "iterations", "1000001", "expected at most 1000000"),
        ("optimizer", "min_variance", "-1.0", "expected a finite number >= 0"),
        ("optimizer.variance", "alpha", "-1.0", "expected a finite number >= 0"),
        ("optimizer.variance", "t", "nan", "expected a finite number >= 0"),
        ("optimizer.variance", "lambda", "-0.1", "expected a finite number >= 0"),
        ("optimizer.variance", "w", "inf", "expected a finite number >= 0"),
        ("optimizer.variance", "offset", "-1.0", "expected a finite number >= 0"),
        ("optimizer", "mode", "\"multi\"", "unknown variant `multi`"),
        ("optimizer", "method", "\"cma\"", "unknown variant `cma`"),
        ("optimizer.cmaes", "sigma", "0.0", "is 0, expected a finite number > 0"),
        ("plan", "grid", "2", "is 2, expected from 3 to 1e6 points"),
        ("plan", "min_rate_ratio", "1e-4", "expected finite and >= 1e-3"),
        ("plan", "accel_weight", "-1.0", "expected finite and >= 0"),
        ("plan", "rate_weight", "-1.0", "expected finite and >= 0"),
        ("plan", "smooth_weight", "nan", "expected finite and >= 0"),
        ("plan", "duration_weight", "-1.0", "expected finite and >= 0"),
        ("plan", "hold_steps", "1001.0", "expected finite, from 0 to 1000"),
        ("plan", "fit_steps_range", "0.95", "expected from 0 to 0.9"),
        ("plan", "refine_tolerance", "0.0", "expected finite and > 0"),
        ("plan", "refine_iterations", "1001", "expected at most 1000"),
        ("plan", "speed_limits", "[1.0, 0.0]", "expected > 0"),
        ("plan", "accel_limits", "[-1.0]", "expected > 0"),
        ("warm_start", "tolerance", "0.0", "expected finite and > 0"),
        ("warm_start", "lambda_step", "-1.0", "expected finite and > 0"),
        ("warm_start", "ratio_step", "nan", "expected finite and > 0"),
        ("warm_start", "max_lambda_change", "0.0", "expected finite and > 0"),
        ("warm_start", "max_ratio_change", "0.0", "expected finite and > 0"),
        ("warm_start", "velocity_spread", "-0.01", "expected finite and > 0"),
        ("warm_start", "sensitivity_step", "0.0", "expected finite and > 0"),
        ("warm_start", "max_rounds", "1001", "expected at most 1000"),
        ("warm_start", "max_variance", "[1.0]", "has 1 entries, expected one entry per parameter: 10"),
        (
            "warm_start",
            "max_variance",
            "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0]",
            "expected finite and > 0",
        ),
        ("task", "kind", "\"\"", "expected a task kind"),
        ("task", "energy_weight", "-0.5", "expected a finite number >= 0"),
        ("rollout", "kind", "\"\"", "expected a plant kind"),
        ("output", "topic", "\"\"", "expected a topic name"),
        ("output", "memory_limit", "0", "is 0, expected a number of bytes > 0"),
    ];

    #[test]
    fn every_validated_key_rejects_a_bad_value_where_it_stands() {
        for &(table, key, value, says) in BAD_VALUES {
            // A comment line first, so the value's place is not trivially 1:1.
            let text = format!("# bad {key}\n[{table}]\n{key} = {value}\n");
            let e = parse(&text).expect_err(&format!("{table}.{key} = {value} was accepted"));
            let dotted = format!("{table}.{key}");
            assert!(e.message.starts_with(&format!("{dotted}: ")), "{dotted} = {value}: {e}");
            assert!(e.message.contains(says), "{dotted} = {value}: {e}");
            assert_eq!(e.place, Some((3, key.chars().count() + 4)), "{dotted} = {value}: {e}");
        }
        // Every key the checks above this module name is in the table (the
        // variance keys are named through a loop, the plan and warm-start
        // keys by the core: the table lists those by hand).
        let source = include_str!("config.rs").split("#[cfg(test)]").next().unwrap();
        let table_keys: std::collections::BTreeSet<String> =
            BAD_VALUES.iter().map(|(t, k, _, _)| format!("{t}.{k}")).collect();
        let named = source.split('"').filter(|k| {
            let section = k.split('.').next().unwrap_or_default();
            k.contains('.') && !k.contains([' ', '{']) && !k.ends_with('.') && SECTIONS.contains(&section)
        });
        for key in named {
            // Not single-key values: the model and directory are paths checked when
            // used, the options by their plant, `init` against `mode`.
            // The moved `[reward]` keys are named in the error for that table.
            let unchecked = [
                "rollout.model",
                "output.dir",
                "rollout.options",
                "optimizer.init",
                "task.options",
                "task.options.beta_distance",
            ];
            if !unchecked.contains(&key) {
                assert!(table_keys.contains(key), "{key} is validated but has no bad-value case");
            }
        }
    }

    /// The config's sections.
    const SECTIONS: [&str; 11] = [
        "demonstration",
        "primitive",
        "phase",
        "shape",
        "target",
        "task",
        "optimizer",
        "plan",
        "warm_start",
        "rollout",
        "output",
    ];

    #[test]
    fn the_reward_table_of_earlier_configs_says_where_its_keys_went() {
        for (key, new) in MOVED_REWARD_KEYS {
            let e = parse(&format!("# earlier\n[reward]\n{key} = 1.0\n")).unwrap_err();
            assert_eq!(e.place, Some((3, key.len() + 4)), "{e}");
            assert!(
                e.message.starts_with(&format!("reward.{key}: the [reward] table is now [task] (")),
                "{e}"
            );
            assert!(e.message.contains(&format!("reward.{key} is {new}")), "{e}");
        }
        let e = parse("[reward]\n").unwrap_err();
        assert!(e.message.starts_with("reward: the [reward] table is now [task]"), "{e}");
        // Where each key went is where the config reads it.
        let moved =
            "[task]\nkind = \"putt\"\nbeta = 3.0\nenergy_weight = 0.5\n[task.options]\nbeta_distance = 4.0\n";
        let task = parse(moved).unwrap().config.task;
        assert_eq!((task.kind.as_str(), task.beta, task.energy_weight), ("putt", 3.0, 0.5));
        assert_eq!(task.options.get("beta_distance").and_then(toml::Value::as_float), Some(4.0));
    }

    #[test]
    fn the_shape_offset_is_for_its_mode_and_a_velocity_replaces_the_ratio() {
        let e = parse("[shape]\nbound = 0.1\n").unwrap_err();
        assert!(
            e.to_string().starts_with("e.toml:1:1: shape: applies to optimizer.mode = \"multi_phase_shape\""),
            "{e}"
        );
        let ok =
            parse("[optimizer]\nmode = \"multi_phase_shape\"\n[shape]\njoints = [2]\nbound = 0.1\n").unwrap();
        assert_eq!((ok.config.shape.joints.clone(), ok.config.shape.functions), (vec![2], 5));
        let e = parse("[target]\nratio = 2.0\nvelocity = 1.5\n").unwrap_err();
        assert!(e.to_string().starts_with("e.toml:2:9: target.ratio: is given with velocity"), "{e}");
        let one = parse("[target]\nvelocity = 1.5\n").unwrap();
        assert_eq!(
            (one.config.target.first().ratio, one.config.target.first().velocity.clone()),
            (None, Some(TargetVelocity::Joint(1.5)))
        );
        // Written back as given: no ratio appears beside the velocity.
        let back = toml::to_string(&one.config).unwrap();
        let again = parse(&back).unwrap().config.target.first().clone();
        assert_eq!((again.ratio, again.velocity), (None, Some(TargetVelocity::Joint(1.5))), "{back}");
        let every = parse("[[target]]\nvelocity = [1, 0, 0, 0.5]\n[[target]]\nposition = -0.2\n").unwrap();
        let targets = every.config.target.all();
        assert_eq!(targets[0].velocity, Some(TargetVelocity::Every(vec![1.0, 0.0, 0.0, 0.5])));
        assert_eq!((targets[1].ratio, targets[1].velocity.clone()), (Some(DEFAULT_RATIO), None));
    }

    #[test]
    fn the_amplitude_is_for_the_multi_phase_mode() {
        let e = parse("[optimizer]\nmode = \"uniform_phase\"\n[phase]\namplitude = \"start\"\n").unwrap_err();
        assert!(e.to_string().starts_with("e.toml:4:13: phase.amplitude: applies to optimizer.mode"), "{e}");
        let e = parse("[optimizer]\nmode = \"shape_only\"\n[phase]\namplitude_joints = [1]\n").unwrap_err();
        assert!(e.to_string().contains("phase.amplitude_joints: applies to"), "{e}");
        let c = parse("[phase]\namplitude = \"start\"\namplitude_joints = [2, 1]\n").unwrap();
        assert_eq!(c.config.phase.amplitude_joints, vec![2, 1]);
    }

    #[test]
    fn targets_are_one_table_or_a_list_of_tables() {
        let one = parse("[target]\nratio = 0.5\n").unwrap();
        assert_eq!(one.config.target.all().len(), 1);
        // One target is written back as one table: a run's config.toml is unchanged.
        let text = toml::to_string(&one.config).unwrap();
        assert!(text.contains("[target]\n") && !text.contains("[[target]]"), "{text}");
        let two = parse("[[target]]\nratio = 2.0\n[[target]]\nposition = -0.2\nratio = 0.5\n").unwrap();
        let targets = two.config.target.all();
        assert_eq!(
            (targets.len(), targets[1].position, targets[1].ratio, targets[1].joint),
            (2, -0.2, Some(0.5), 1)
        );
        let again: Config = toml::from_str(&toml::to_string(&two.config).unwrap()).unwrap();
        assert_eq!(again, two.config);
        // Errors name the entry, from 1, and where it is.
        let e = parse("[[target]]\nratio = 2.0\n[[target]]\nratio = -1.0\n").unwrap_err();
        assert_eq!(e.to_string(), "e.toml:4:9: target[2].ratio: is -1, expected a finite number > 0");
        let e = parse("[[target]]\nratio = 2.0\n[[target]]\nratoi = 1.0\n").unwrap_err();
        assert!(e.to_string().starts_with("e.toml:4:1: target[2]: unknown field `ratoi`"), "{e}");
        let e = parse("[[target]]\n[[target]]\nratio = 0.5\n").unwrap_err();
        assert!(
            e.to_string().contains("target[2].position: the same joint and position as target[1]"),
            "{e}"
        );
        assert!(parse("target = []\n").unwrap_err().to_string().contains("at least one target"));
    }

    #[test]
    fn cmaes_needs_two_samples_positive_variances_and_no_rwr_setting() {
        let cmaes = "[optimizer]\nmethod = \"cmaes\"\n";
        let c = parse(cmaes).unwrap();
        assert_eq!((c.config.optimizer.method, c.config.optimizer.cmaes.sigma), (Method::Cmaes, 1.0));
        for (extra, place, says) in [
            (
                "samples = 1\n",
                (3, 11),
                "optimizer.samples: is 1, expected at least 2 with optimizer.method = \"cmaes\"",
            ),
            ("min_variance = 0.5\n", (3, 16), "optimizer.min_variance: is 0.5, expected 0 with"),
            ("[optimizer.variance]\nt = 0.0\n", (4, 5), "optimizer.variance.t: is 0, expected > 0 with"),
        ] {
            let e = parse(&format!("{cmaes}{extra}")).unwrap_err();
            assert_eq!(e.place, Some(place), "{e}");
            assert!(e.message.starts_with(says), "{e}");
        }
        // A variance the mode does not use may be 0; with RWR every variance may.
        parse(&format!("{cmaes}[optimizer.variance]\nw = 0.0\n")).unwrap();
        parse("[optimizer]\nsamples = 1\n[optimizer.variance]\nt = 0.0\n").unwrap();
        // RWR's resolved config does not mention CMA-ES; CMA-ES's names its method.
        let rwr = parse("").unwrap().resolved_toml(Path::new("/d.csv"), None);
        assert!(!rwr.contains("method") && !rwr.contains("cmaes"), "{rwr}");
        let sigma = parse(&format!("{cmaes}[optimizer.cmaes]\nsigma = 0.5\n")).unwrap();
        let text = sigma.resolved_toml(Path::new("/d.csv"), None);
        assert!(text.contains("method = \"cmaes\"") && text.contains("sigma = 0.5"), "{text}");
        assert_eq!(parse(&text).unwrap().config.optimizer, sigma.config.optimizer);
    }

    #[test]
    fn line_column_counts_characters() {
        assert_eq!(line_column("ab\ncé d", 7), (2, 4));
    }
}
