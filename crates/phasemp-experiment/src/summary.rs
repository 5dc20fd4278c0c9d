//! `summary.json`: what a run found, machine-readable.
//!
//! Metrics are measured where the target and the rewards are defined, and
//! `measured_on` says which trajectories they are:
//! - ideal rollouts: at the primitive's step `dt` (the resampled
//!   demonstration's); `original` is the primitive's reproduction of the
//!   demonstration (the optimizer's starting point `mu_0`), `optimized` the
//!   trajectory of the final policy mean;
//! - executing plants (a simulator, a robot): on executed trajectories at
//!   their own rate; `original` is the
//!   recording (the executed original trajectory, on which the target is
//!   measured), `optimized` the final policy mean as the plant executed it
//!   (`executed_optimized.csv`), and `executed_initial` `mu_0` as it
//!   executed it (`executed_initial.csv`).
//!
//! Ratios are optimized over original (`null` where the original is 0).

use crate::checkpoint::{Checkpoint, Record, WarmRecord};
use crate::config::{Init, Method, Mode, Reference};
use crate::error::{Error, core};
use crate::experiment::{Scored, Setup};
use crate::plant::Execution;
use phasemp_core::driver::IterationReport;
use phasemp_core::metrics::trajectory_metrics;
use phasemp_core::prelude::*;
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::PathBuf;

/// The summary of a finished run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Optimizer mode.
    pub mode: Mode,
    /// The optimizer (`optimizer.method`); absent for RWR, the default.
    #[serde(default, skip_serializing_if = "Method::is_rwr")]
    pub method: Method,
    /// The plant kind (`rollout.kind`).
    pub rollout: String,
    /// Seed of the sampling generator.
    pub seed: u64,
    /// Iterations run.
    pub iterations: usize,
    /// Samples per iteration.
    pub samples: usize,
    /// The demonstration and the fit.
    pub demonstration: DemonstrationSummary,
    /// The (first) target.
    pub target: TargetSummary,
    /// Runs with several targets (`[[target]]`): every target, the first
    /// one again first, with the crossing the optimized trajectory makes.
    /// Not written for one target.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub targets: Vec<TargetReport>,
    /// Metrics of the primitive's reproduction of the demonstration.
    pub original: Metrics,
    /// Metrics, reward and parameters of the optimized trajectory.
    pub optimized: Optimized,
    /// Per joint, optimized over original peak speed near the crossing.
    pub peak_speed_near_ratio: Option<Vec<Option<f64>>>,
    /// Per joint, optimized over original peak speed far from the crossing.
    pub peak_speed_far_ratio: Vec<Option<f64>>,
    /// The per-iteration history file.
    pub history: String,
    /// Which trajectories `original` and `optimized` are, and their steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured_on: Option<MeasuredOn>,
    /// Executing plants: metrics and reward of `mu_0` as executed (path
    /// deviation to `original`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub executed_initial: Option<Metrics>,
    /// How the initial policy mean was chosen (`optimizer.init`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initialization: Option<Initialization>,
    /// `optimizer.stop`, when it is on: whether it ended the run, and
    /// when the policy mean first succeeded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop: Option<crate::stop::StopSummary>,
    /// The sections the plant and the task add
    /// ([`Extension::summary`](crate::plant::Extension::summary)),
    /// by key, in their order.
    #[serde(flatten)]
    pub sections: serde_json::Map<String, serde_json::Value>,
    /// What the user should know about the run's setup.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// Why the run's result means nothing ([`degenerate`]): its original
    /// movement has no crossing, or every rollout failed. The command then
    /// exits 1 with the run directory published.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub degenerate: Vec<String>,
}

/// Why a run's result means nothing, if it does: the original movement
/// (`mu_0` executed by the plant) does not cross the first target's
/// position, or no rollout of any iteration crossed it (every rollout
/// failed, whatever its reason). Such a run is not an optimization of the
/// target but a setting that leaves nothing to optimize (a shape basis
/// too wide, a ridge too strong), which a reward of 0 would hide.
pub fn degenerate(setup: &Setup, initial: &Outcome, records: &[Record]) -> Vec<String> {
    let mut problems = Vec::new();
    let first = setup.loaded.config.target.first();
    let target = format!("joint {} through {} rad", setup.joint + 1, first.position);
    if initial.crossing.is_none() {
        problems.push(format!(
            "the original movement (mu_0) executed by the plant does not pass {target} ({}): the optimizer had no crossing to start from",
            status(&initial.status)
        ));
    }
    let rollouts = records.len() * setup.loaded.config.optimizer.samples;
    let count = |of: fn(&IterationReport) -> usize| records.iter().map(|r| of(&r.report)).sum::<usize>();
    let (none, non_finite, failed) = (count(|r| r.no_crossing), count(|r| r.non_finite), count(|r| r.failed));
    if rollouts > 0 && none + non_finite + failed >= rollouts {
        problems.push(format!(
            "every one of the {rollouts} rollouts failed to pass {target} ({none} without a crossing, {non_finite} not finite, {failed} failed): every reward was 0"
        ));
    }
    problems
}

fn status(s: &phasemp_core::rollout::Status) -> String {
    use phasemp_core::rollout::Status;
    match s {
        Status::Crossed => "it crossed".into(),
        Status::NoCrossing => "no crossing".into(),
        Status::NonFinite => "not finite".into(),
        Status::Failed(why) => format!("failed: {why}"),
    }
}

/// How a run was initialized.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Initialization {
    /// `paper` or `convex`.
    pub init: Init,
    /// The initial policy mean `mu_0`, by parameter name.
    pub mean: Named,
    /// The initial covariance diagonal, in the same order.
    pub variance: Vec<f64>,
    /// CMA-ES: the initial step size `sigma_0` that scales `variance`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_size: Option<f64>,
    /// Reward of `mu_0` with the run's rollouts.
    pub reward: f64,
    /// `convex`: the plan for ideal tracking the warm start began from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan: Option<PlanSummary>,
    /// `convex`: the warm start (the plan corrected on the run's rollouts,
    /// the covariance measured there) that gave `mean` and `variance`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<WarmRecord>,
}

/// The convex plan of a `convex` run, in short (`phasemp plan` writes it in full).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    /// Joint of the target, 1-based.
    pub joint: usize,
    /// Its position, rad.
    pub position: f64,
    /// Target velocity of the joint there, rad/s.
    pub velocity: f64,
    /// The plan's velocity there (ideal tracking, docs/method.md §2.5).
    pub achieved: Option<f64>,
    /// `|achieved / velocity - 1|`.
    pub velocity_error: f64,
    /// Steps `T` of the plan.
    pub steps: usize,
    /// Solves of the timing program.
    pub solves: usize,
    /// The fitted `theta`'s velocity there (ideal tracking).
    pub fit_achieved: Option<f64>,
    /// `|fit_achieved / velocity - 1|`.
    pub fit_velocity_error: f64,
    /// Largest phase distance between the fit and the plan.
    pub fit_max_phase_error: f64,
    /// Whether the fit is anchored at the crossing.
    pub fit_anchored: bool,
}

impl PlanSummary {
    /// The summary of `planned`.
    pub fn of(planned: &crate::experiment::Planned) -> Self {
        let (t, p) = (planned.target(), &planned.plan);
        Self {
            joint: t.joint + 1,
            position: t.position,
            velocity: t.velocity[t.joint],
            achieved: p.achieved.first().copied().flatten(),
            velocity_error: p.velocity_error,
            steps: p.steps,
            solves: p.solves,
            fit_achieved: p.fit.achieved.first().copied().flatten(),
            fit_velocity_error: p.fit.velocity_error,
            fit_max_phase_error: p.fit.max_phase_error,
            fit_anchored: p.fit.anchored,
        }
    }
}

/// What the metrics of a summary were measured on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasuredOn {
    /// The trajectory of `original`.
    pub original: String,
    /// Its step, s.
    pub original_dt: f64,
    /// The trajectory of `optimized`.
    pub optimized: String,
    /// Its step, s.
    pub optimized_dt: f64,
}

/// `mu_0` and the final policy mean executed by the run's plant over their
/// entire trajectories.
pub struct Executions {
    /// `mu_0` executed.
    pub initial: Scored,
    /// The final policy mean executed.
    pub optimized: Scored,
}

/// The demonstration as used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemonstrationSummary {
    /// Its file.
    pub path: PathBuf,
    /// Recorded samples.
    pub samples: usize,
    /// Recording rate, Hz.
    pub rate: f64,
    /// Joint names.
    pub joints: Vec<String>,
    /// Samples after resampling, `T0`.
    pub resample: usize,
    /// Step of the resampled samples, s.
    pub dt: f64,
    /// Numerical rank of the fit.
    pub fit_rank: usize,
    /// RMS residual of the fit, rad.
    pub fit_rms_residual: f64,
    /// What reading the file found: where the times came from, the
    /// messages skipped, the spacing and the gaps.
    #[serde(default)]
    pub read: crate::trajectory::ReadReport,
}

/// The target of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetSummary {
    /// Joint of interest, 1-based.
    pub joint: usize,
    /// Its name.
    pub joint_name: String,
    /// Position of interest, rad.
    pub position: f64,
    /// Wanted velocity over the original.
    pub ratio: f64,
    /// Wanted velocity of every joint at the crossing, rad/s.
    pub velocity: Vec<f64>,
    /// What `ratio` multiplies: the crossing velocity measured on the
    /// recording or on the reproduction (`target.reference`).
    pub reference: Reference,
    /// The original crossing velocity of every joint on both.
    pub original_velocity: crate::experiment::OriginalVelocity,
    /// Which crossing of `position` is meant, from 1 (written only when
    /// not the first).
    #[serde(default = "first_crossing_number", skip_serializing_if = "is_first_crossing")]
    pub crossing: usize,
}

fn first_crossing_number() -> usize {
    1
}

fn is_first_crossing(n: &usize) -> bool {
    *n == 1
}

/// One of several targets and how the optimized trajectory met it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetReport {
    /// The target, as `target` describes the first.
    #[serde(flatten)]
    pub target: TargetSummary,
    /// When the target's original trajectory (its `reference`) crosses, s.
    pub original_crossing_time: Option<f64>,
    /// When the optimized trajectory crosses, s (`None`: never).
    pub optimized_crossing_time: Option<f64>,
    /// Its velocity of every joint there, rad/s.
    pub optimized_crossing_velocity: Option<Vec<f64>>,
    /// `|v_j - v*_j| / |v*_j|` of the target's joint.
    pub target_error: Option<f64>,
}

/// docs/method.md §3 metrics of one trajectory, with its reward.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// The metrics (`phasemp_core::metrics`); in JSON, fields of this object.
    #[serde(flatten)]
    pub trajectory: TrajectoryMetrics,
    /// Reward of this trajectory against the target.
    pub reward: f64,
}

/// The optimized trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Optimized {
    /// Its metrics and reward.
    #[serde(flatten)]
    pub metrics: Metrics,
    /// Relative error of the joint of interest's crossing velocity,
    /// `|v - v*| / |v*|` (`null`: never crosses).
    pub target_error: Option<f64>,
    /// When the target gives every joint's velocity (`target.velocity` a
    /// list): the relative error of the full crossing velocity,
    /// `||v - v*|| / ||v*||` (`null`: never crosses). Not written otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_error: Option<Option<f64>>,
    /// The final policy mean (projected), by parameter name.
    pub theta: Named,
    /// The best single sample seen.
    pub best_sample: Option<BestSample>,
}

/// The best sample of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestSample {
    /// Its reward.
    pub reward: f64,
    /// The iteration it came from, 1-based.
    pub iteration: usize,
    /// Its parameters.
    pub theta: Named,
}

/// Named values, kept in order (serialized as a JSON object).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Named(pub Vec<(String, f64)>);

impl Named {
    /// `names` paired with `values`.
    pub fn new(names: Vec<String>, values: &[f64]) -> Self {
        Self(names.into_iter().zip(values.iter().copied()).collect())
    }

    /// The value named `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }
}

impl Serialize for Named {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for Named {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Named;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of numbers")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Named, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry::<String, f64>()? {
                    out.push(entry);
                }
                Ok(Named(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// The summary of a finished run whose final mean is `theta`, executed by
/// the run's plant with `mu_0` beside it in `executions`.
pub fn build(
    setup: &Setup,
    checkpoint: &Checkpoint,
    theta: &[f64],
    executions: &Executions,
    sections: serde_json::Map<String, serde_json::Value>,
) -> Result<Summary, Error> {
    let c = &setup.loaded.config;
    let demo = &setup.demo;
    let param = setup.param();
    let dt = param.dt();
    let first = c.target.first();
    let (joint, position, half_window) = (setup.joint, first.position, first.half_window);
    let (reference, reference_dt) = setup.reference();
    let original = Timed { positions: reference, dt: reference_dt };
    let n = setup.target.crossing;
    let cmp = compare(original, timed(&executions.optimized.execution), joint, position, n, half_window)
        .map_err(core("measuring the trajectories"))?;
    let crossings = setup
        .targets
        .iter()
        .map(|t| t.crossing_on(reference, reference_dt))
        .collect::<Result<Vec<_>, _>>()
        .map_err(core("measuring the original trajectory"))?;
    let original_reward = Outcome::from_crossings(crossings, &setup.targets, c.task.beta).reward;
    let executed_initial = match &executions.initial {
        Scored { execution: e, outcome } if e.executed => {
            let m = trajectory_metrics(timed(e), reference, joint, position, n, half_window)
                .map_err(core("measuring the executed mu_0"))?;
            Some(metrics(&m, outcome.reward))
        }
        _ => None,
    };
    let measured_on = MeasuredOn {
        original: match first.reference {
            Reference::Recording => "the recording (the executed original trajectory) at its own rate".into(),
            Reference::Reproduction => {
                "the primitive's reproduction of the demonstration (mu_0) at the primitive's step".into()
            }
        },
        original_dt: reference_dt,
        optimized: setup.plant.describe("the final policy mean"),
        optimized_dt: executions.optimized.execution.dt,
    };
    let target_error = cmp.optimized.crossing_velocity.as_ref().map(|v| setup.target.joint_error(v));
    let every_joint = matches!(c.target.first().velocity, Some(crate::config::TargetVelocity::Every(_)));
    let velocity_error = every_joint.then(|| {
        let wanted = &setup.target.velocity;
        let gap =
            |v: &Vec<f64>| v.iter().zip(wanted.iter()).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        cmp.optimized.crossing_velocity.as_ref().map(|v| gap(v) / wanted.norm())
    });
    let best_sample = checkpoint.optimizer.best().map(|b| BestSample {
        reward: b.reward,
        iteration: b.iteration + 1,
        theta: Named::new(param.names(), &b.theta),
    });
    Ok(Summary {
        mode: c.optimizer.mode,
        method: c.optimizer.method,
        rollout: c.rollout.kind.clone(),
        seed: c.optimizer.seed,
        iterations: checkpoint.optimizer.iteration(),
        samples: c.optimizer.samples,
        demonstration: DemonstrationSummary {
            path: std::fs::canonicalize(&demo.path).unwrap_or_else(|_| demo.path.clone()),
            samples: demo.recording.len(),
            rate: demo.rate,
            joints: demo.names().to_vec(),
            resample: c.demonstration.resample,
            dt,
            fit_rank: demo.fit.rank,
            fit_rms_residual: demo.fit.rms_residual,
            read: demo.read.clone(),
        },
        target: target_summary(setup, 0),
        targets: target_reports(setup, executions)?,
        original: metrics(&cmp.original, original_reward),
        optimized: Optimized {
            metrics: metrics(&cmp.optimized, executions.optimized.outcome.reward),
            target_error,
            velocity_error,
            theta: Named::new(param.names(), theta),
            best_sample,
        },
        peak_speed_near_ratio: cmp.peak_speed_near_ratio.as_deref().map(finite),
        peak_speed_far_ratio: finite(&cmp.peak_speed_far_ratio),
        history: crate::files::HISTORY.into(),
        measured_on: Some(measured_on),
        executed_initial,
        initialization: Some(initialization(setup, checkpoint)),
        stop: stop_summary(setup, checkpoint),
        sections,
        warnings: setup.warnings.clone(),
        degenerate: degenerate(setup, &executions.initial.outcome, &checkpoint.records),
    })
}

/// The `stop` section of a run with `optimizer.stop` on.
fn stop_summary(setup: &Setup, checkpoint: &Checkpoint) -> Option<crate::stop::StopSummary> {
    let o = &setup.loaded.config.optimizer;
    let warm = checkpoint.warm_start.as_ref().map_or(0, |w| w.result.rollouts);
    let iterations = crate::stop::Iterations { asked: o.iterations, samples: o.samples, warm };
    o.stop
        .enabled()
        .then(|| crate::stop::StopSummary::of(&o.stop, setup.task.success(), &checkpoint.records, iterations))
}

/// Target `index` of the run as the summary describes it.
fn target_summary(setup: &Setup, index: usize) -> TargetSummary {
    let config = &setup.loaded.config.target.all()[index];
    let target = &setup.targets[index];
    TargetSummary {
        joint: config.joint,
        joint_name: setup.demo.names()[target.joint].clone(),
        position: config.position,
        ratio: config.ratio.unwrap_or_else(|| wanted_ratio(setup, index)),
        velocity: target.velocity.iter().copied().collect(),
        reference: config.reference,
        original_velocity: setup.original_velocities[index].clone(),
        crossing: target.crossing,
    }
}

/// A target given as a velocity: its joint's wanted velocity over the
/// original one on its reference (NaN where the original is 0).
fn wanted_ratio(setup: &Setup, index: usize) -> f64 {
    let target = &setup.targets[index];
    let original = match setup.loaded.config.target.all()[index].reference {
        Reference::Recording => &setup.original_velocities[index].recording,
        Reference::Reproduction => &setup.original_velocities[index].reproduction,
    };
    // The target was built on that reference's crossing, so it exists.
    original.as_ref().map_or(f64::NAN, |v| target.velocity[target.joint] / v[target.joint])
}

/// With several targets, each one's report; none for one target.
fn target_reports(setup: &Setup, executions: &Executions) -> Result<Vec<TargetReport>, Error> {
    if setup.targets.len() == 1 {
        return Ok(Vec::new());
    }
    let optimized = &executions.optimized.execution;
    let crossing = |q, dt, t: &phasemp_core::reward::Target| {
        t.crossing_on(q, dt).map_err(core("measuring a target's crossing"))
    };
    (0..setup.targets.len())
        .map(|index| {
            let t = &setup.targets[index];
            // Each target's own original: `target[k].reference`.
            let which = setup.loaded.config.target.all()[index].reference;
            let (reference, reference_dt) = crate::experiment::reference_trajectory(&setup.demo, which);
            let original = crossing(reference, reference_dt, t)?;
            let reached = crossing(&optimized.trajectory.positions, optimized.dt, t)?;
            Ok(TargetReport {
                target: target_summary(setup, index),
                original_crossing_time: original.map(|c| c.time),
                optimized_crossing_time: reached.as_ref().map(|c| c.time),
                target_error: reached.as_ref().map(|c| t.joint_error(c.velocity.as_slice())),
                optimized_crossing_velocity: reached.map(|c| c.velocity.iter().copied().collect()),
            })
        })
        .collect()
}

fn initialization(setup: &Setup, checkpoint: &Checkpoint) -> Initialization {
    let warm = checkpoint.warm_start.clone();
    let (mean, variance) = setup.initial_policy(warm.as_ref().map(|w| &w.result));
    Initialization {
        init: setup.loaded.config.optimizer.init,
        mean: Named::new(setup.param().names(), &mean),
        variance,
        step_size: match setup.loaded.config.optimizer.method {
            Method::Rwr => None,
            Method::Cmaes => Some(setup.loaded.config.optimizer.cmaes.sigma),
        },
        reward: setup.evaluate(&mean).reward,
        plan: setup.planned.as_ref().map(PlanSummary::of),
        warm_start: warm,
    }
}

/// An execution's positions with their step.
fn timed(e: &Execution) -> Timed<'_> {
    Timed { positions: &e.trajectory.positions, dt: e.dt }
}

fn metrics(m: &TrajectoryMetrics, reward: f64) -> Metrics {
    Metrics { trajectory: m.clone(), reward }
}

fn finite(v: &[f64]) -> Vec<Option<f64>> {
    v.iter().map(|x| x.is_finite().then_some(*x)).collect()
}

/// Reads a run directory's summary.
pub fn read(dir: &std::path::Path) -> Result<Summary, Error> {
    let path = dir.join(crate::files::SUMMARY);
    let text = crate::input::read_text(&path)
        .map_err(|e| crate::atomic::IoError::new(&path, "cannot read the run summary", e))?;
    serde_json::from_str(&text).map_err(|e| Error::run_file(&path, format!("not a run summary: {e}")))
}
