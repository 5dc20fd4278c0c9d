//! The putting task (docs/arm.md §5): the simulated arm putts a ball on a
//! green towards a hole. `[rollout.options]` places the hole and sets the
//! green ([`GreenSettings`]); `reward.kind = "putt"` rewards the ball's
//! final distance to the hole, `"velocity"` the crossing velocity as on the
//! `arm` plant (the ball then shows where that speed sends it).

use super::arm::{ArmParts, baseline_work, sim_error};
use super::{Execution, ModelFile, Plant, PlantContext};
use crate::config::RewardKind;
use crate::error::Error;
use biorob_sim::golf::{GreenSettings, Putt, PuttResult, track_putt};
use biorob_sim::{Executed, FlagCounts};
use phasemp_core::prelude::*;

/// The arm putting a ball.
pub struct Putting {
    parts: ArmParts,
    putt: Putt,
    kind: RewardKind,
    beta_distance: f64,
}

/// Builds the `putt` plant. The ball lies where the putter's face meets it
/// when the target joint first crosses the target position in the
/// recording (the demonstration, the executed original trajectory), and
/// the hole on the line along which the original movement (`mu_0`)
/// executed by the arm sends the ball.
pub fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    let loaded = context.loaded;
    let c = &loaded.config;
    let green: GreenSettings = context.options()?;
    let parts = ArmParts::build(context)?;
    let model = parts.rollout.model().clone();
    if let Some(golf) = model.golf()
        && let Err((field, message)) = green.problem(golf.ball.hole_diameter / 2.0)
    {
        return Err(loaded.error_at(&format!("rollout.options.{field}"), message).into());
    }
    let recording = context
        .demo
        .recording
        .positions
        .row_iter()
        .map(|r| std::array::from_fn(|j| r[j]))
        .collect::<Vec<_>>();
    let target = context.single_target("putt")?;
    let (rate, joint, position) = (context.demo.rate, target.joint, target.position);
    let putt = Putt::at_crossing(&model, green, &recording, rate, joint, position, target.crossing)
        .map_err(sim_error("placing the ball"))?;
    let mut plant = Putting { parts, putt, kind: c.reward.kind, beta_distance: c.reward.beta_distance };
    let mu0 = context.param.initial_mean();
    let (original, result) = plant.putt_of(&mu0, "the original movement (mu_0)", true)?;
    plant.putt = plant.putt.aimed_along(&result);
    if plant.parts.energy.weight > 0.0 {
        plant.parts.energy.baseline = baseline_work(&original)?;
    }
    Ok(Box::new(plant))
}

impl Putting {
    /// `theta` executed with the ball; `full`: to the end of the movement.
    fn putt_of(&self, theta: &[f64], what: &str, full: bool) -> Result<(Executed, PuttResult), Error> {
        let desired = self.parts.desired(theta, what)?;
        let model = self.parts.rollout.model();
        let options = &self.parts.rollout.settings().track;
        track_putt(model, &desired, options, &self.putt, full).map_err(sim_error(what))
    }

    /// The crossing measured on the executed link angles, rewarded by the
    /// run's reward kind and energy term.
    fn outcome(&self, executed: &Executed, result: &PuttResult) -> Outcome {
        let mut outcome = self.parts.rollout.outcome_of(executed);
        if self.kind == RewardKind::Putt && outcome.status != Status::NonFinite {
            outcome.reward = result.reward(self.beta_distance);
        }
        outcome.reward *= self.parts.energy.factor(executed);
        outcome
    }
}

impl Evaluator for Putting {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        let full = self.parts.energy.weight > 0.0;
        match self.putt_of(theta, "a sample", full) {
            Ok((executed, result)) => {
                self.parts.rollout.record_flags(&executed.status);
                self.outcome(&executed, &result)
            }
            Err(e) => Outcome::failed(e),
        }
    }
}

impl Plant for Putting {
    /// `theta` putted by the arm: the whole movement, then until the ball
    /// has stopped, dropped or left the green.
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let (executed, result) = self.putt_of(theta, what, true)?;
        let outcome = self.outcome(&executed, &result);
        let mut execution = self.parts.execution(&executed, outcome);
        execution.putt = Some(result);
        Ok(execution)
    }

    fn describe(&self, what: &str) -> String {
        format!(
            "{what} putted by the arm ({}.csv), link angles at the sensor rate",
            crate::run::files::EXECUTED_OPTIMIZED
        )
    }

    fn take_flags(&self) -> Option<FlagCounts> {
        Some(self.parts.rollout.take_flag_counts())
    }

    fn model_file(&self) -> Option<&ModelFile> {
        Some(&self.parts.model)
    }

    fn putt(&self) -> Option<&Putt> {
        Some(&self.putt)
    }

    fn ball_path(&self, theta: &[f64]) -> Option<Result<Vec<[f64; 4]>, Error>> {
        Some(self.putt_of(theta, "a policy mean", false).map(|(_, r)| r.path))
    }
}
