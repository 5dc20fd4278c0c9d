//! What a plant reports: an execution, what was measured on it, and the
//! rollouts it flagged.

use super::signal::{Signal, Signals};
use crate::trajectory::Trajectory;
use nalgebra::DMatrix;
use phasemp_core::crossing::Crossing;
use phasemp_core::prelude::*;
use serde::{Deserialize, Serialize};

/// How many rollouts a plant ran and flagged, by cause, in the plant's
/// order (the arm's: `tracked`, `flagged`, `saturated`, ...); written as a
/// JSON object in that order.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Flags(pub Vec<(String, u64)>);

impl Flags {
    /// The count of `cause`, 0 if the plant has no such cause.
    pub fn get(&self, cause: &str) -> u64 {
        self.0.iter().find(|(c, _)| c == cause).map_or(0, |(_, n)| *n)
    }

    /// These counts and `other`'s, cause by cause (in this order, then
    /// the causes only `other` has).
    pub fn plus(&self, other: &Flags) -> Flags {
        let mut sum = self.clone();
        for (cause, n) in &other.0 {
            match sum.0.iter_mut().find(|(c, _)| c == cause) {
                Some((_, m)) => *m += n,
                None => sum.0.push((cause.clone(), *n)),
            }
        }
        sum
    }
}

impl Serialize for Flags {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        self.0.iter().try_for_each(|(cause, n)| map.serialize_entry(cause, n))?;
        map.end()
    }
}

impl<'de> Deserialize<'de> for Flags {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Causes;
        impl<'de> serde::de::Visitor<'de> for Causes {
            type Value = Flags;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("counts by cause")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Flags, A::Error> {
                let mut counts = Vec::new();
                while let Some(entry) = map.next_entry()? {
                    counts.push(entry);
                }
                Ok(Flags(counts))
            }
        }
        d.deserialize_map(Causes)
    }
}

/// Why a rollout has no measurement: the reward is then 0
/// (docs/method.md §2.5).
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// The movement produced a NaN or infinite value.
    NonFinite,
    /// `theta` could not be turned into a movement, or the rollout failed.
    Failed(String),
}

impl Failure {
    /// The failure of `error`.
    pub fn failed(error: impl std::fmt::Display) -> Self {
        Failure::Failed(error.to_string())
    }

    /// The outcome of a rollout that failed so.
    pub fn outcome(&self) -> Outcome {
        match self {
            Failure::NonFinite => Outcome::non_finite(),
            Failure::Failed(message) => Outcome::failed(message),
        }
    }
}

/// What a plant measured on one execution: what a task rewards.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The crossing of every target of the run, in order (`None`: not
    /// crossed), or why there is none.
    pub crossings: Result<Vec<Option<Crossing>>, Failure>,
    /// The plant's signals.
    pub signals: Signals,
}

impl Measured {
    /// A rollout that failed before anything was measured.
    pub fn failed(failure: Failure) -> Self {
        Self { crossings: Err(failure), signals: Signals::default() }
    }

    /// The crossings of `targets` on `positions` (`T x D` at step `dt`),
    /// as every plant that records its joints measures them; non-finite
    /// positions are [`Failure::NonFinite`].
    pub fn on(positions: &DMatrix<f64>, dt: f64, targets: &[Target]) -> Self {
        Self { crossings: crossings_on(positions, dt, targets), signals: Signals::default() }
    }

    /// These measurements with `signal` among the signals.
    pub fn with<S: Signal>(mut self, signal: S) -> Self {
        self.signals = self.signals.with(signal);
        self
    }
}

/// The crossing of each of `targets` on `positions` at step `dt`.
fn crossings_on(
    positions: &DMatrix<f64>,
    dt: f64,
    targets: &[Target],
) -> Result<Vec<Option<Crossing>>, Failure> {
    if positions.iter().any(|x| !x.is_finite()) {
        return Err(Failure::NonFinite);
    }
    targets.iter().map(|t| t.crossing_on(positions, dt).map_err(Failure::failed)).collect()
}

/// One whole execution of a trajectory.
#[derive(Debug, Clone)]
pub struct Execution {
    /// The joint positions as executed, one row a sample, with their times.
    pub trajectory: Trajectory,
    /// The step of its samples, s: what velocities are measured with.
    pub dt: f64,
    /// True when the plant did not follow the desired trajectory exactly (a
    /// simulated or real robot): the run then writes the executions as
    /// files of their own and reports how the initial policy executed.
    pub executed: bool,
    /// More signals to write beside the positions in MCAP files, on topics
    /// of their own (the arm's motor angles and torques).
    pub channels: Vec<Channel>,
    /// What was measured on it, as on a rollout.
    pub measured: Measured,
}

impl Execution {
    /// The execution of a plant that records its joints: `trajectory` at
    /// step `dt`, measured against `targets`, with no channels or signals.
    pub fn recorded(trajectory: Trajectory, dt: f64, targets: &[Target]) -> Self {
        let measured = Measured::on(&trajectory.positions, dt, targets);
        Self { trajectory, dt, executed: true, channels: Vec::new(), measured }
    }
}

/// A signal an execution carries besides the joint positions.
#[derive(Debug, Clone)]
pub struct Channel {
    /// Its MCAP topic; the run's `output.topic` must differ.
    pub topic: &'static str,
    /// Its values (`JointState.position`), one row a sample.
    pub trajectory: Trajectory,
    /// `JointState.effort`, one row a sample, if any.
    pub effort: Option<DMatrix<f64>>,
}
