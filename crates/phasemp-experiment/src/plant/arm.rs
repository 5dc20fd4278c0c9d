//! The simulated elastic arm (the paper's Sec. V-B, docs/arm.md): the
//! trajectory is decompressed to the robot rate, tracked by the arm's PD
//! controller, and measured on the executed link angles at the sensor rate.

use super::{Channel, Execution, ModelFile, Plant, PlantContext};
use crate::arm::{MOTOR_TOPIC, executed_trajectories, file_digest, load_model};
use crate::config::RewardKind;
use crate::error::Error;
use crate::experiment::AnyParam;
use biorob_sim::{ArmRollout, ArmRolloutSettings, DesiredTrajectory, Executed, FlagCounts, NJ, SimError};
use phasemp_core::prelude::*;
use std::sync::Arc;

/// The arm of a model file, tracking each rollout until a few samples
/// after the target crossing (or, with an energy term, to the end).
pub struct Arm {
    parts: ArmParts,
}

/// What the arm plants share: the rollouts, the model file, the joint
/// names and the energy term.
pub(super) struct ArmParts {
    pub rollout: ArmRollout<AnyParam>,
    pub model: ModelFile,
    pub names: Vec<String>,
    pub energy: EnergyTerm,
}

/// The reward's energy factor `exp(-weight W / W_0)` (docs/arm.md §5).
#[derive(Debug, Clone, Copy)]
pub(super) struct EnergyTerm {
    pub weight: f64,
    /// The original movement's positive work `W_0`, J.
    pub baseline: f64,
}

impl EnergyTerm {
    /// The factor for an execution that spent `executed.energy`.
    pub fn factor(&self, executed: &Executed) -> f64 {
        if self.weight == 0.0 {
            return 1.0;
        }
        (-self.weight * executed.energy.total_positive_work() / self.baseline).exp()
    }
}

/// Builds the `arm` plant: the model of `rollout.model` (default
/// `../data/biorob.xml` next to the config), the demonstration's rate as
/// the robot rate; the demonstration must have the arm's joints.
pub fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    if context.loaded.config.reward.kind == RewardKind::Putt {
        let message = "is \"putt\", which needs the ball and the green: rollout.kind = \"putt\"";
        return Err(context.loaded.error_at("reward.kind", message).into());
    }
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
        let weight = c.reward.energy_weight;
        // The energy term needs the whole movement, not just its crossing.
        let early_stop = if weight > 0.0 { None } else { ArmRolloutSettings::default().early_stop };
        let settings = ArmRolloutSettings::default()
            .with_desired_rate(demo.rate)
            .with_beta(c.reward.beta)
            .with_early_stop(early_stop);
        let rollout =
            ArmRollout::with_targets(context.param.clone(), arm_model, context.targets.to_vec(), settings)
                .map_err(|e| Error::Sim { what: "building the arm rollouts".into(), source: e })?;
        let mut parts = ArmParts {
            rollout,
            model,
            names: demo.names().to_vec(),
            energy: EnergyTerm { weight, baseline: 1.0 },
        };
        if weight > 0.0 {
            let original =
                parts.execute_arm(&context.param.initial_mean(), "the original movement (mu_0)")?;
            parts.energy.baseline = baseline_work(&original)?;
        }
        Ok(parts)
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

    /// An execution of the run's outputs from what the arm did.
    pub fn execution(&self, executed: &Executed, outcome: Outcome) -> Execution {
        let (link, motor, torque) = executed_trajectories(&self.names, executed);
        let motor = Channel { topic: MOTOR_TOPIC, trajectory: motor, effort: Some(torque) };
        Execution {
            trajectory: link,
            dt: 1.0 / executed.rate_hz,
            executed: true,
            channels: vec![motor],
            outcome,
            energy: Some(executed.energy),
            motors: Some(motors_table(&self.names, executed)),
            putt: None,
        }
    }
}

/// Each motor's torque, then its positive work so far, one row a sample.
fn motors_table(names: &[String], executed: &Executed) -> crate::trajectory::Trajectory {
    let tau = names.iter().map(|n| format!("tau_{n}"));
    let work = names.iter().map(|n| format!("work_{n}"));
    let columns = |i: usize, c: usize| if c < NJ { executed.torque[i][c] } else { executed.work[i][c - NJ] };
    crate::trajectory::Trajectory {
        names: tau.chain(work).collect(),
        times: executed.time.clone(),
        positions: nalgebra::DMatrix::from_fn(executed.len(), 2 * NJ, columns),
    }
}

/// The original movement's positive work, which the energy term divides by.
pub(super) fn baseline_work(original: &Executed) -> Result<f64, Error> {
    let w = original.energy.total_positive_work();
    if w.is_finite() && w > 0.0 {
        Ok(w)
    } else {
        let e =
            SimError::InvalidInput(format!("the original movement's positive work is {w} J, expected > 0"));
        Err(sim_error("measuring the energy term's baseline")(e))
    }
}

pub(super) fn sim_error(what: &str) -> impl Fn(SimError) -> Error + '_ {
    move |e| Error::Sim { what: what.to_string(), source: e.into() }
}

impl Evaluator for Arm {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        let p = &self.parts;
        let run = match p.rollout.run(theta) {
            Ok(Some(run)) => run,
            Ok(None) => return Outcome::non_finite(),
            Err(e) if e.is_non_finite() => return Outcome::non_finite(),
            Err(e) => return Outcome::failed(e),
        };
        let mut outcome = run.outcome;
        outcome.reward *= p.energy.factor(&run.executed);
        outcome
    }
}

impl Plant for Arm {
    /// `theta` executed by the arm over its whole desired trajectory.
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let p = &self.parts;
        let executed = p.execute_arm(theta, what)?;
        let mut outcome = p.rollout.outcome_of(&executed);
        outcome.reward *= p.energy.factor(&executed);
        Ok(p.execution(&executed, outcome))
    }

    fn describe(&self, what: &str) -> String {
        format!(
            "{what} executed by the arm ({}.csv), link angles at the sensor rate",
            crate::run::files::EXECUTED_OPTIMIZED
        )
    }

    fn take_flags(&self) -> Option<FlagCounts> {
        Some(self.parts.rollout.take_flag_counts())
    }

    fn model_file(&self) -> Option<&ModelFile> {
        Some(&self.parts.model)
    }
}
