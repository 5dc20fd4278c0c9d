//! The simulated elastic arm (the paper's Sec. V-B, docs/arm.md): the
//! trajectory is decompressed to the robot rate, tracked by the arm's PD
//! controller, and measured on the executed link angles at the sensor rate.

use super::extension::{Column, Extension, FinishedRun, Iteration, SweepColumn};
use super::signal::{MotorEnergy, Signal};
use super::{Channel, Execution, Failure, Flags, Measured, ModelFile, Plant, PlantContext};
use crate::arm::{MOTOR_TOPIC, executed_trajectories, file_digest, load_model};
use crate::error::Error;
use crate::mode::AnyParam;
use crate::trajectory::Trajectory;
use biorob_sim::{ArmRollout, ArmRolloutSettings, DesiredTrajectory, Executed, NJ, SimError};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// The arm of a model file, tracking each rollout until a few samples
/// after the last target's crossing (or, for a task that rewards the whole
/// movement, to the end).
pub struct Arm {
    parts: ArmParts,
}

/// What the arm plants share: the rollouts, the model file and the joint
/// names.
pub(super) struct ArmParts {
    pub rollout: ArmRollout<AnyParam>,
    pub model: ModelFile,
    pub names: Vec<String>,
}

/// Builds the `arm` plant: the model of `rollout.model` (default
/// `../data/biorob.xml` next to the config), the demonstration's rate as
/// the robot rate; the demonstration must have the arm's joints.
pub fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    context.no_options()?;
    Ok(Box::new(Arm { parts: ArmParts::build(context)? }))
}

impl ArmParts {
    pub fn build(context: &PlantContext) -> Result<Self, Error> {
        let (loaded, demo) = (context.loaded, context.demo);
        let c = &loaded.config;
        if c.output.topic == MOTOR_TOPIC {
            let message = format!("{MOTOR_TOPIC} carries the motor angles of arm runs; choose another topic");
            return Err(loaded.error_at("output.topic", message).into());
        }
        let joints = demo.names().len();
        if joints != NJ {
            let names = demo.names().join(", ");
            let (has, key) = if c.demonstration.joints.is_empty() {
                (format!("{} has {joints} ({names})", demo.path.display()), "rollout.kind")
            } else {
                (
                    format!("demonstration.joints selects {joints} of {} ({names})", demo.path.display()),
                    "demonstration.joints",
                )
            };
            let message = format!(
                "\"{}\" rollouts need the arm's {NJ} joints, but {has}; choose them, in the arm's order, with demonstration.joints",
                c.rollout.kind
            );
            return Err(loaded.error_at(key, message).into());
        }
        let path = loaded.model_path();
        let arm_model = Arc::new(load_model(&path)?);
        let model = ModelFile { digest: file_digest(&path)?, path };
        let early_stop = if context.whole { None } else { ArmRolloutSettings::default().early_stop };
        let settings = ArmRolloutSettings::default().with_desired_rate(demo.rate).with_early_stop(early_stop);
        let rollout =
            ArmRollout::with_targets(context.param.clone(), arm_model, context.targets.to_vec(), settings)
                .map_err(|e| Error::Sim { what: "building the arm rollouts".into(), source: e })?;
        Ok(ArmParts { rollout, model, names: demo.names().to_vec() })
    }

    /// `theta`'s desired trajectory; errors name it `what`.
    pub fn desired(&self, theta: &[f64], what: &str) -> Result<DesiredTrajectory, Error> {
        let failed = |e: biorob_sim::RolloutError| Error::Sim {
            what: format!("executing {what} on the arm"),
            source: e,
        };
        self.rollout.desired(theta).map_err(failed)?.ok_or_else(|| {
            failed(SimError::InvalidInput("its desired trajectory is not finite".into()).into())
        })
    }

    /// `theta` tracked by the arm over its whole desired trajectory.
    fn execute_arm(&self, theta: &[f64], what: &str) -> Result<Executed, Error> {
        let desired = self.desired(theta, what)?;
        let options = &self.rollout.settings().track;
        biorob_sim::track(self.rollout.model(), &desired, options).map_err(sim_error(what))
    }

    /// The crossings of every target on the executed link angles at the
    /// sensor rate, and the motors' energy.
    pub fn measured(&self, executed: &Executed) -> Measured {
        if executed.status.non_finite {
            return Measured::failed(Failure::NonFinite);
        }
        let link = biorob_sim::rollout::link_matrix(executed);
        Measured::on(&link, 1.0 / executed.rate_hz, self.rollout.targets()).with(motor_energy(executed))
    }

    /// An execution of the run's outputs from what the arm did.
    pub fn execution(&self, executed: &Executed) -> Execution {
        let (link, motor, torque) = executed_trajectories(&self.names, executed);
        let motor = Channel { topic: MOTOR_TOPIC, trajectory: motor, effort: Some(torque) };
        Execution {
            trajectory: link,
            dt: 1.0 / executed.rate_hz,
            executed: true,
            channels: vec![motor],
            measured: self.measured(executed).with(MotorTable(motors_table(&self.names, executed))),
        }
    }
}

/// One row a sample: each motor's torque (`tau_<joint>`, N m), then its
/// positive work so far (`work_<joint>`, J); the run writes it as
/// `motors_<execution>.csv`. Reported by whole executions only.
#[derive(Debug, Clone)]
pub struct MotorTable(pub Trajectory);

impl Signal for MotorTable {
    const NAME: &'static str = "motor_table";
    const DESCRIPTION: &'static str = "the motors' torques and work, sample by sample";
}

/// Prefix of the motors' torques and work, `motors_executed_optimized.csv`
/// and `motors_executed_initial.csv`.
pub const MOTORS: &str = "motors";

/// Each motor's torque, then its positive work so far, one row a sample.
fn motors_table(names: &[String], executed: &Executed) -> Trajectory {
    let tau = names.iter().map(|n| format!("tau_{n}"));
    let work = names.iter().map(|n| format!("work_{n}"));
    let columns = |i: usize, c: usize| if c < NJ { executed.torque[i][c] } else { executed.work[i][c - NJ] };
    Trajectory {
        names: tau.chain(work).collect(),
        times: executed.time.clone(),
        positions: nalgebra::DMatrix::from_fn(executed.len(), 2 * NJ, columns),
    }
}

/// What the arm's motors spent on `executed`.
fn motor_energy(executed: &Executed) -> MotorEnergy {
    let e = &executed.energy;
    MotorEnergy { positive_work: e.positive_work.to_vec(), torque_squared: e.torque_squared.to_vec() }
}

pub(super) fn sim_error(what: &str) -> impl Fn(SimError) -> Error + '_ {
    move |e| Error::Sim { what: what.to_string(), source: e.into() }
}

impl Plant for Arm {
    fn rollout(&self, theta: &[f64]) -> Measured {
        let p = &self.parts;
        match p.rollout.run(theta) {
            Ok(Some(run)) => p.measured(&run.executed),
            Ok(None) => Measured::failed(Failure::NonFinite),
            Err(e) if e.is_non_finite() => Measured::failed(Failure::NonFinite),
            Err(e) => Measured::failed(Failure::failed(e)),
        }
    }

    /// `theta` executed by the arm over its whole desired trajectory.
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let p = &self.parts;
        Ok(p.execution(&p.execute_arm(theta, what)?))
    }

    fn describe(&self, what: &str) -> String {
        format!(
            "{what} executed by the arm ({}.csv), link angles at the sensor rate",
            crate::files::EXECUTED_OPTIMIZED
        )
    }

    fn signals(&self) -> Vec<&'static str> {
        vec![MotorEnergy::NAME]
    }

    fn take_flags(&self) -> Option<Flags> {
        Some(self.parts.take_flags())
    }

    fn model_file(&self) -> Option<&ModelFile> {
        Some(&self.parts.model)
    }

    fn extension(&self) -> Option<&dyn Extension> {
        Some(&self.parts)
    }
}

impl ArmParts {
    /// The tracker's flag counts since the last call, reset.
    pub fn take_flags(&self) -> Flags {
        let f = self.rollout.take_flag_counts();
        let causes = [
            ("tracked", f.tracked),
            ("flagged", f.flagged),
            ("saturated", f.saturated),
            ("hit_stop", f.hit_stop),
            ("desired_clamped", f.desired_clamped),
            ("non_finite", f.non_finite),
        ];
        Flags(causes.into_iter().map(|(c, n)| (c.to_string(), n as u64)).collect())
    }
}

/// The causes `history.csv` counts per iteration, after `arm_`.
const HISTORY_CAUSES: [&str; 5] = ["flagged", "saturated", "hit_stop", "desired_clamped", "non_finite"];

/// What the arm adds to a run: `arm_flags` (the rollouts of all iterations
/// the tracker flagged, by cause) and `energy` in `summary.json`,
/// `motors_<execution>.csv`, and `arm_<cause>` columns in `history.csv`.
impl Extension for ArmParts {
    fn summary(&self, run: &FinishedRun) -> Result<Vec<(&'static str, serde_json::Value)>, Error> {
        let mut sections = Vec::new();
        let flagged = run.iterations.iter().filter_map(|i| i.flags);
        if let Some(first) = flagged.clone().next() {
            let total = flagged.skip(1).fold(first.clone(), |sum, f| sum.plus(f));
            sections.push(("arm_flags", json(&total)));
        }
        let energy = |e: &Execution| e.measured.signals.get::<MotorEnergy>().cloned();
        if let (Some(o), Some(p)) = (energy(run.initial.1), energy(run.optimized.1)) {
            sections.push(("energy", json(&EnergySummary::of(&o, &p))));
        }
        Ok(sections)
    }

    fn write(&self, run: &FinishedRun, dir: &Path) -> Result<Vec<String>, Error> {
        for (stem, execution) in [run.optimized, run.initial] {
            if let Some(MotorTable(table)) = execution.measured.signals.get::<MotorTable>() {
                let path = dir.join(format!("{MOTORS}_{stem}.csv"));
                crate::formats::write_with(&path, run.topic, table, run.durability)?;
            }
        }
        Ok(Vec::new())
    }

    fn history(&self, iterations: &[Iteration]) -> Vec<Column> {
        if iterations.iter().all(|i| i.flags.is_none()) {
            return Vec::new();
        }
        let count = |i: &Iteration, cause: &str| i.flags.map_or(0, |f| f.get(cause)).to_string();
        HISTORY_CAUSES
            .iter()
            .map(|cause| Column {
                header: format!("arm_{cause}"),
                values: iterations.iter().map(|i| count(i, cause)).collect(),
            })
            .collect()
    }
}

/// `value` as JSON (the summary's sections are plain data).
pub(super) fn json(value: &impl serde::Serialize) -> serde_json::Value {
    serde_json::to_value(value).expect("summary sections serialize")
}

/// The motors' energy of two executions (docs/arm.md §5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnergySummary {
    /// The original movement, `mu_0` executed.
    pub original: EnergyFigures,
    /// The final policy mean executed.
    pub optimized: EnergyFigures,
    /// Optimized over original positive work.
    pub positive_work_ratio: Option<f64>,
    /// Optimized over original torque effort.
    pub torque_squared_ratio: Option<f64>,
}

impl EnergySummary {
    fn of(o: &MotorEnergy, p: &MotorEnergy) -> Self {
        let ratio = |a: f64, b: f64| (a != 0.0).then_some(b / a);
        EnergySummary {
            original: EnergyFigures::of(o),
            optimized: EnergyFigures::of(p),
            positive_work_ratio: ratio(o.total_positive_work(), p.total_positive_work()),
            torque_squared_ratio: ratio(o.total_torque_squared(), p.total_torque_squared()),
        }
    }
}

/// What the motors spent on one execution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnergyFigures {
    /// Positive mechanical work `sum max(tau thetadot, 0) dt`, J.
    pub positive_work: f64,
    /// Torque effort `sum tau^2 dt`, N^2 m^2 s.
    pub torque_squared: f64,
    /// The positive work per joint, J.
    pub positive_work_per_joint: Vec<f64>,
    /// The torque effort per joint, N^2 m^2 s.
    pub torque_squared_per_joint: Vec<f64>,
}

impl EnergyFigures {
    fn of(e: &MotorEnergy) -> Self {
        Self {
            positive_work: e.total_positive_work(),
            torque_squared: e.total_torque_squared(),
            positive_work_per_joint: e.positive_work.clone(),
            torque_squared_per_joint: e.torque_squared.clone(),
        }
    }
}

/// The columns of `sweep.csv` the arm's summary sections give.
pub const SWEEP_COLUMNS: [SweepColumn; 1] =
    [SweepColumn { header: "positive_work", section: "energy", pointer: "/optimized/positive_work" }];
