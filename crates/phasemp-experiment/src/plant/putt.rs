//! The putting plant (docs/arm.md §5): the simulated arm putts a ball on
//! a green towards a hole. `[rollout.options]` places the hole and sets the
//! green ([`GreenSettings`]). Each execution reports the ball's roll (the
//! [`PuttResult`] signal), which the putt task rewards
//! (`task.kind = "putt"`); the velocity task rewards the crossing as on
//! the `arm` plant (the ball then shows where that speed sends it).

use super::arm::{ArmParts, sim_error};
use super::extension::{Column, Extension, FinishedRun, Iteration, SweepColumn};
use super::putt_goal::PuttGoal;
use super::signal::{MotorEnergy, Signal};
use super::{Execution, Flags, Measured, ModelFile, Plant, PlantContext, WarmGoal};
use crate::atomic::{self, Durability};
use crate::config::Init;
use crate::error::Error;
use crate::formats;
use crate::mcap_io::PointTopic;
use crate::trajectory::Trajectory;
use biorob_sim::golf::{GreenSettings, Putt, PuttResult, track_putt};
use biorob_sim::{ArmModel, DesiredTrajectory, Executed, Joints, SimError, TrackOptions};
use phasemp_core::params::Parameterization;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The arm putting a ball.
pub struct Putting {
    parts: ArmParts,
    putt: Putt,
    /// `optimizer.init = "convex"`: what the warm start aims at.
    goal: Option<PuttGoal>,
    /// The task rewards the whole movement: rollouts run to its end.
    whole: bool,
}

impl Signal for PuttResult {
    const NAME: &'static str = "ball";
    const DESCRIPTION: &'static str = "the ball's roll on a green";
}

/// Builds the `putt` plant. The ball lies where the putter's face meets it
/// when the target joint first crosses the target position in the
/// recording (the demonstration, the executed original trajectory), and
/// the hole on the line along which the original movement (`mu_0`)
/// executed by the arm sends the ball.
pub fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    Ok(Box::new(build_putting(context)?))
}

/// [`build`], the plant as its own type (the Python package's
/// `Putt.from_config` reads its putt).
pub fn build_putting(context: &PlantContext) -> Result<Putting, Error> {
    let loaded = context.loaded;
    let green: GreenSettings = context.options()?;
    let parts = ArmParts::build(context, Some(("rollout.options.max_roll_time", green.max_roll_time)))?;
    let model = parts.rollout.model().clone();
    let recording = context
        .demo
        .recording
        .positions
        .row_iter()
        .map(|r| std::array::from_fn(|j| r[j]))
        .collect::<Vec<_>>();
    let target = context.single_target("putt")?;
    let (rate, joint, position) = (context.demo.rate, target.joint, target.position);
    let putt =
        place(&model, green, &recording, rate, joint, position, target.crossing).map_err(|e| match e {
            PlaceError::Option { field, message } => {
                loaded.error_at(&format!("rollout.options.{field}"), message).into()
            }
            PlaceError::Sim(e) => sim_error("placing the ball")(e),
        })?;
    let mut plant = Putting { parts, putt, goal: None, whole: context.whole };
    let mu0 = context.param.initial_mean();
    let (executed, result) = plant.putt_of(&mu0, "the original movement (mu_0)", true)?;
    plant.putt = plant.putt.aimed_along(&result);
    if loaded.config.optimizer.init == Init::Convex {
        let measured = plant.parts.measured(&executed);
        let crossing = match &measured.crossings {
            Ok(c) => c.first().cloned().flatten().map(|c| c.velocity.iter().copied().collect::<Vec<_>>()),
            Err(_) => None,
        };
        let goal = crossing
            .ok_or_else(|| "the original movement (mu_0) does not cross the target on the arm".to_string())
            .and_then(|c| PuttGoal::of(&model, &plant.putt, &executed, &result, &c, joint));
        let goal = goal.map_err(|why| {
            loaded.error_at("optimizer.init", format!("is \"convex\", but the putt's warm start needs {why}"))
        })?;
        plant.goal = Some(goal);
    }
    Ok(plant)
}

/// Why a putt cannot be placed.
#[derive(Debug, thiserror::Error)]
pub enum PlaceError {
    /// An option of the green (`[rollout.options]`) is out of range.
    #[error("{field}: {message}")]
    Option {
        /// The option.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// The ball cannot be placed (e.g. the joint never crosses the position).
    #[error("placing the ball: {0}")]
    Sim(#[from] SimError),
}

/// The putt the plant plays before it aims: `green` checked against
/// `model`'s hole, the ball where the putter's face meets it when `joint`
/// (0-based) passes `position` for the `crossing`-th time in `reference`
/// (link angles at `rate` Hz), the hole `green.hole_distance` along the
/// face's normal. The Python package's `Putt` is built by it.
pub fn place(
    model: &ArmModel,
    green: GreenSettings,
    reference: &[Joints],
    rate: f64,
    joint: usize,
    position: f64,
    crossing: usize,
) -> Result<Putt, PlaceError> {
    if let Some(golf) = model.golf()
        && let Err((field, message)) = green.problem(golf.ball.hole_diameter / 2.0)
    {
        return Err(PlaceError::Option { field, message });
    }
    Ok(Putt::at_crossing(model, green, reference, rate, joint, position, crossing)?)
}

impl Putting {
    /// The putt it plays: the ball placed and the hole aimed as [`build`]
    /// does.
    pub fn putt(&self) -> &Putt {
        &self.putt
    }

    /// The arm it putts with.
    pub fn model(&self) -> &ArmModel {
        self.parts.rollout.model()
    }

    /// How the arm tracks its desired trajectories.
    pub fn track_options(&self) -> &TrackOptions {
        &self.parts.rollout.settings().track
    }

    /// The desired trajectory of `theta` the arm tracks; errors name it
    /// `what`.
    pub fn desired(&self, theta: &[f64], what: &str) -> Result<DesiredTrajectory, Error> {
        self.parts.desired(theta, what)
    }
}

impl Putting {
    /// `theta` executed with the ball; `full`: to the end of the movement.
    fn putt_of(&self, theta: &[f64], what: &str, full: bool) -> Result<(Executed, PuttResult), Error> {
        let desired = self.parts.desired(theta, what)?;
        let model = self.parts.rollout.model();
        let options = &self.parts.rollout.settings().track;
        track_putt(model, &desired, options, &self.putt, full).map_err(sim_error(what))
    }

    /// What the arm measured, and the ball's roll.
    fn measured(&self, executed: &Executed, result: PuttResult) -> Measured {
        self.parts.measured(executed).with(result)
    }
}

impl Plant for Putting {
    fn rollout(&self, theta: &[f64]) -> Measured {
        match self.putt_of(theta, "a sample", self.whole) {
            Ok((executed, result)) => {
                self.parts.rollout.record_flags(&executed.status);
                self.measured(&executed, result)
            }
            Err(e) => Measured::failed(super::Failure::failed(e)),
        }
    }

    /// `theta` putted by the arm: the whole movement, then until the ball
    /// has stopped, dropped or left the green.
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let (executed, result) = self.putt_of(theta, what, true)?;
        let mut execution = self.parts.execution(&executed);
        execution.measured = execution.measured.with(result);
        Ok(execution)
    }

    fn describe(&self, what: &str) -> String {
        format!(
            "{what} putted by the arm ({}.csv), link angles at the sensor rate",
            crate::files::EXECUTED_OPTIMIZED
        )
    }

    fn signals(&self) -> Vec<&'static str> {
        vec![MotorEnergy::NAME, PuttResult::NAME]
    }

    fn take_flags(&self) -> Option<Flags> {
        Some(self.parts.take_flags())
    }

    fn model_file(&self) -> Option<&ModelFile> {
        Some(&self.parts.model)
    }

    fn extension(&self) -> Option<&dyn Extension> {
        Some(self)
    }

    fn warm_goal(&self) -> Option<&dyn WarmGoal> {
        self.goal.as_ref().map(|g| g as &dyn WarmGoal)
    }
}

/// The MCAP topic of the ball's centre (`geometry_msgs/msg/PointStamped`).
pub const BALL_TOPIC: &str = "/ball";
/// Prefix of the ball's paths, `ball_executed_optimized.csv` and
/// `ball_executed_initial.csv`.
pub const BALL: &str = "ball";
/// The ball's path for every iteration's policy mean and the best sample.
pub const BALL_LEARNING: &str = "ball_learning.csv";

/// The columns of `sweep.csv` the putt's summary section gives.
pub const SWEEP_COLUMNS: [SweepColumn; 2] = [
    SweepColumn { header: "holed", section: "putt", pointer: "/optimized/holed" },
    SweepColumn { header: "final_distance", section: "putt", pointer: "/optimized/final_distance" },
];

/// What the putt adds to the arm's outputs: `putt` in `summary.json` (the
/// green and where the two putts sent the ball), the ball's path of each
/// execution (`ball_<execution>.csv`, and `/ball` in its MCAP file) and of
/// every iteration's policy mean (`ball_learning.csv`).
impl Extension for Putting {
    fn summary(&self, run: &FinishedRun) -> Result<Vec<(&'static str, serde_json::Value)>, Error> {
        let mut sections = self.parts.summary(run)?;
        let ball = |e: &Execution| e.measured.signals.get::<PuttResult>().map(PuttFigures::of);
        if let (Some(original), Some(optimized)) = (ball(run.initial.1), ball(run.optimized.1)) {
            let green = self.putt.green().clone();
            let summary = PuttSummary { green, layout: self.putt.layout().clone(), original, optimized };
            sections.push(("putt", super::arm::json(&summary)));
        }
        Ok(sections)
    }

    fn write(&self, run: &FinishedRun, dir: &Path) -> Result<Vec<String>, Error> {
        self.parts.write(run, dir)?;
        for (stem, execution) in [run.optimized, run.initial] {
            if let Some(ball) = execution.measured.signals.get::<PuttResult>() {
                write_ball(&dir.join(format!("{BALL}_{stem}.csv")), &ball.path, run.durability)?;
            }
        }
        self.write_learning(run, &dir.join(BALL_LEARNING))
    }

    fn points<'a>(&'a self, execution: &'a Execution) -> Vec<PointTopic<'a>> {
        let ball = execution.measured.signals.get::<PuttResult>();
        ball.map(|b| PointTopic { name: BALL_TOPIC, frame_id: "world", samples: &b.path })
            .into_iter()
            .collect()
    }

    fn history(&self, iterations: &[Iteration]) -> Vec<Column> {
        self.parts.history(iterations)
    }
}

impl Putting {
    /// The ball's path for the policy mean after every iteration and for
    /// the best sample, as CSV: `putt,time,x,y,z` with `putt` =
    /// `iteration_<k>` (1-based) or `best`. A mean the arm cannot putt
    /// (e.g. its start pose puts the head inside the ball; its samples were
    /// failed rollouts alike) has no rows: the returned warnings name each.
    fn write_learning(&self, run: &FinishedRun, path: &Path) -> Result<Vec<String>, Error> {
        use rayon::prelude::*;
        let mut putts: Vec<(String, &[f64])> = run
            .iterations
            .iter()
            .enumerate()
            .map(|(k, i)| (format!("iteration_{}", k + 1), i.mean))
            .collect();
        if let Some(best) = run.best {
            putts.push(("best".into(), best));
        }
        let results: Vec<_> =
            putts.par_iter().map(|(_, theta)| self.putt_of(theta, "a policy mean", false)).collect();
        let mut warnings = Vec::new();
        let mut csv = String::from("putt,time,x,y,z\n");
        for ((name, _), result) in putts.iter().zip(results) {
            match result {
                Ok((_, ball)) => {
                    for [t, x, y, z] in &ball.path {
                        csv.push_str(&format!("{name},{t},{x},{y},{z}\n"));
                    }
                }
                Err(e) => warnings.push(format!("{BALL_LEARNING}: no ball path for {name}: {e}")),
            }
        }
        atomic::write_bytes_with(path, run.durability, csv.as_bytes())?;
        Ok(warnings)
    }
}

/// The ball's path as CSV: time, x, y, z of its centre in the world (m).
fn write_ball(path: &Path, samples: &[[f64; 4]], durability: Durability) -> Result<(), Error> {
    let names = ["x", "y", "z"].map(String::from).to_vec();
    let times = samples.iter().map(|s| s[0]).collect();
    let positions = nalgebra::DMatrix::from_fn(samples.len(), 3, |i, j| samples[i][j + 1]);
    formats::write_with(path, BALL_TOPIC, &Trajectory { names, times, positions }, durability)?;
    Ok(())
}

/// The green and two putts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PuttSummary {
    /// The green and the hole's distance (`[rollout.options]`).
    pub green: GreenSettings,
    /// Where the ball lies, the putt's line and the hole.
    pub layout: biorob_sim::golf::PuttLayout,
    /// The original movement's putt (`mu_0` executed).
    pub original: PuttFigures,
    /// The final policy mean's putt.
    pub optimized: PuttFigures,
}

/// What one putt did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PuttFigures {
    /// How it ended.
    pub end: biorob_sim::golf::PuttEnd,
    /// True if the ball dropped.
    pub holed: bool,
    /// Final distance from the ball's centre to the hole's centre, m (0 if holed).
    pub final_distance: f64,
    /// Angle from the putt's line to the ball's travel, rad (positive left).
    pub aim_error: Option<f64>,
    /// The ball's largest speed, m/s.
    pub launch_speed: f64,
    /// When the head struck the ball, s.
    pub impact_time: Option<f64>,
}

impl PuttFigures {
    fn of(r: &PuttResult) -> Self {
        Self {
            end: r.end,
            holed: r.holed(),
            final_distance: r.final_distance,
            aim_error: r.aim_error,
            launch_speed: r.launch_speed,
            impact_time: r.impact_time,
        }
    }
}
