//! `summary.json`: what a run found, machine-readable.
//!
//! Metrics are measured at the primitive's step `dt` (the resampled
//! demonstration's), where the target and the rewards are defined:
//! `original` is the primitive's reproduction of the demonstration (the
//! optimizer's starting point `mu_0`), `optimized` the trajectory of the
//! final policy mean. Ratios are optimized over original (`null` where the
//! original is 0).

use crate::config::{Mode, RolloutKind};
use crate::error::{Error, core};
use crate::experiment::{Checkpoint, Setup};
use nalgebra::DMatrix;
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
    /// Rollout kind.
    pub rollout: RolloutKind,
    /// Seed of the sampling generator.
    pub seed: u64,
    /// Iterations run.
    pub iterations: usize,
    /// Samples per iteration.
    pub samples: usize,
    /// The demonstration and the fit.
    pub demonstration: DemonstrationSummary,
    /// The target.
    pub target: TargetSummary,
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
}

/// SPEC section 3 metrics of one trajectory, with its reward.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Time of the first crossing, s (`null`: never crosses).
    pub crossing_time: Option<f64>,
    /// Velocity of every joint there, rad/s.
    pub crossing_velocity: Option<Vec<f64>>,
    /// Duration, s.
    pub duration: f64,
    /// Per joint, peak |velocity| within the window around the crossing.
    pub peak_speed_near: Option<Vec<f64>>,
    /// Per joint, peak |velocity| outside it.
    pub peak_speed_far: Vec<f64>,
    /// Largest joint-space distance from this path to the original path, rad.
    pub path_deviation: f64,
    /// Mean squared acceleration, rad^2/s^4.
    pub mean_sq_accel: f64,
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

/// The summary of a finished run whose final mean is `theta` with
/// trajectory `optimized` (at the primitive's step).
pub fn build(
    setup: &Setup,
    checkpoint: &Checkpoint,
    theta: &[f64],
    optimized: &DMatrix<f64>,
) -> Result<Summary, Error> {
    let c = &setup.loaded.config;
    let demo = &setup.demo;
    let param = setup.param();
    let dt = param.dt();
    let (joint, position) = (setup.joint, c.target.position);
    let cmp = compare(
        Timed { positions: &demo.reproduction, dt },
        Timed { positions: optimized, dt },
        joint,
        position,
        c.target.half_window,
    )
    .map_err(core("measuring the trajectories"))?;
    let original_reward = setup.rollout.evaluate(&param.initial_mean()).reward;
    let optimized_reward = setup.rollout.evaluate(theta).reward;
    let wanted = setup.target.velocity[joint];
    let target_error =
        cmp.optimized.crossing_velocity.as_ref().map(|v| (v[joint] - wanted).abs() / wanted.abs());
    let best_sample = checkpoint.rwr.best().map(|b| BestSample {
        reward: b.reward,
        iteration: b.iteration + 1,
        theta: Named::new(param.names(), &b.theta),
    });
    Ok(Summary {
        mode: c.optimizer.mode,
        rollout: c.rollout.kind,
        seed: c.optimizer.seed,
        iterations: checkpoint.rwr.iteration(),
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
        },
        target: TargetSummary {
            joint: c.target.joint,
            joint_name: demo.names()[joint].clone(),
            position,
            ratio: c.target.ratio,
            velocity: setup.target.velocity.iter().copied().collect(),
        },
        original: metrics(&cmp.original, original_reward),
        optimized: Optimized {
            metrics: metrics(&cmp.optimized, optimized_reward),
            target_error,
            theta: Named::new(param.names(), theta),
            best_sample,
        },
        peak_speed_near_ratio: cmp.peak_speed_near_ratio.as_deref().map(finite),
        peak_speed_far_ratio: finite(&cmp.peak_speed_far_ratio),
        history: crate::run::files::HISTORY.into(),
    })
}

fn metrics(m: &TrajectoryMetrics, reward: f64) -> Metrics {
    Metrics {
        crossing_time: m.crossing_time,
        crossing_velocity: m.crossing_velocity.clone(),
        duration: m.duration,
        peak_speed_near: m.peak_speed_near.clone(),
        peak_speed_far: m.peak_speed_far.clone(),
        path_deviation: m.path_deviation,
        mean_sq_accel: m.mean_sq_accel,
        reward,
    }
}

fn finite(v: &[f64]) -> Vec<Option<f64>> {
    v.iter().map(|x| x.is_finite().then_some(*x)).collect()
}

/// Reads a run directory's summary.
pub fn read(dir: &std::path::Path) -> Result<Summary, Error> {
    let path = dir.join(crate::run::files::SUMMARY);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| crate::atomic::IoError::new(&path, "cannot read the run summary", e))?;
    serde_json::from_str(&text).map_err(|e| Error::run_file(&path, format!("not a run summary: {e}")))
}
