//! The throwing plant (docs/arm.md §6): the simulated arm throws a ball
//! from the end of its club at a target on the floor. The ball is released
//! when the target joint passes the target position (the run's target,
//! at its crossing); `[rollout.options]` places the target along the line
//! the original movement throws along ([`ThrowOptions`]). Each execution
//! reports the motors' energy and the ball's flight (the [`Flight`]
//! signal), which the throw task rewards (`task.kind = "throw"`).

use super::arm::{ArmParts, json, sim_error};
use super::extension::{Column, Extension, FinishedRun, Iteration, SweepColumn};
use super::signal::{MotorEnergy, Signal};
use super::{Execution, Failure, Flags, Measured, ModelFile, Plant, PlantContext};
use crate::atomic::Durability;
use crate::error::Error;
use crate::formats;
use crate::mcap_io::PointTopic;
use crate::trajectory::Trajectory;
use biorob_sim::throw::{Flight, FlightEnd, Release, Throw, ThrowLayout, ThrowSettings, track_throw};
use biorob_sim::{ArmModel, DesiredTrajectory, Executed, SimError, TrackOptions};
use phasemp_core::params::Parameterization;
use serde::{Deserialize, Serialize};
use std::path::Path;

impl Signal for Flight {
    const NAME: &'static str = "flight";
    const DESCRIPTION: &'static str = "the ball's flight from the club to the floor";
}

/// `[rollout.options]` of the throw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThrowOptions {
    /// Distance of the target from the original movement's release point
    /// (on the floor below it) along the line it throws along, m.
    pub target_distance: f64,
    /// Offset of the target to the left of that line, m.
    pub lateral_offset: f64,
    /// The floor's height in the world frame, m (the green's plane is 0).
    pub floor_height: f64,
    /// How long the ball may fly before the throw counts as not landed, s.
    pub max_flight_time: f64,
}

impl Default for ThrowOptions {
    fn default() -> Self {
        let sim = ThrowSettings::default();
        Self {
            target_distance: 0.4,
            lateral_offset: 0.0,
            floor_height: sim.floor_height,
            max_flight_time: sim.max_flight_time,
        }
    }
}

impl ThrowOptions {
    /// The first option out of range: its key and what is wrong.
    pub fn problem(&self) -> Result<(), (&'static str, String)> {
        if !(self.target_distance.is_finite() && self.target_distance > 0.0) {
            return Err((
                "target_distance",
                format!("is {}, expected a distance > 0 m", self.target_distance),
            ));
        }
        if !self.lateral_offset.is_finite() {
            return Err((
                "lateral_offset",
                format!("is {}, expected a finite offset in m", self.lateral_offset),
            ));
        }
        if !self.floor_height.is_finite() {
            return Err(("floor_height", format!("is {}, expected a finite height in m", self.floor_height)));
        }
        if !(self.max_flight_time.is_finite() && self.max_flight_time > 0.0) {
            return Err(("max_flight_time", format!("is {}, expected a time > 0 s", self.max_flight_time)));
        }
        let most = biorob_sim::throw::MAX_FLIGHT_TIME;
        if self.max_flight_time > most {
            return Err((
                "max_flight_time",
                format!("is {} s, expected at most {most} s", self.max_flight_time),
            ));
        }
        Ok(())
    }
}

/// The arm throwing a ball.
pub struct Throwing {
    parts: ArmParts,
    throw: Throw,
    options: ThrowOptions,
    /// The task rewards the whole movement: rollouts run to its end.
    whole: bool,
}

/// Builds the `throw` plant: the ball leaves the club when the target
/// joint passes the target position (its `target.crossing`-th crossing),
/// and the target lies `target_distance` along the horizontal direction in
/// which the original movement (`mu_0`) executed by the arm releases it.
pub fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    Ok(Box::new(build_throwing(context)?))
}

/// [`build`], the plant as its own type (the Python package's
/// `Throw.from_config` reads its throw).
pub fn build_throwing(context: &PlantContext) -> Result<Throwing, Error> {
    let loaded = context.loaded;
    let options: ThrowOptions = context.options()?;
    if let Err((key, message)) = options.problem() {
        return Err(loaded.error_at(&format!("rollout.options.{key}"), message).into());
    }
    let parts = ArmParts::build(context, None)?;
    let target = context.single_target("throw")?;
    let throw = set_up(parts.rollout.model(), &options, target.joint, target.position, target.crossing)
        .map_err(sim_error("setting up the throw"))?;
    let mut plant = Throwing { parts, throw, options, whole: context.whole };
    let what = "the original movement (mu_0)";
    let (_, flight) = plant.throw_of(&context.param.initial_mean(), what, true)?;
    if flight.release.is_none() {
        let message = format!(
            "is {} rad, which {what} executed by the arm never passes with joint {}: it never releases the ball",
            target.position,
            target.joint + 1
        );
        return Err(loaded.error_at("target.position", message).into());
    }
    plant.throw = plant.throw.aimed_along(&flight, options.target_distance, options.lateral_offset);
    Ok(plant)
}

/// The throw the plant plays before it aims: the ball released when
/// `joint` (0-based) passes `position` for the `crossing`-th time, onto
/// the floor of `options` (checked with [`ThrowOptions::problem`] first).
/// The Python package's `Throw` is built by it.
pub fn set_up(
    model: &ArmModel,
    options: &ThrowOptions,
    joint: usize,
    position: f64,
    crossing: usize,
) -> Result<Throw, SimError> {
    let settings = ThrowSettings {
        joint,
        position,
        crossing,
        floor_height: options.floor_height,
        max_flight_time: options.max_flight_time,
    };
    Throw::new(model, settings)
}

impl Throwing {
    /// The throw it plays: the release set up and the target aimed as
    /// [`build`] does.
    pub fn throw(&self) -> &Throw {
        &self.throw
    }

    /// Its `[rollout.options]`.
    pub fn options(&self) -> &ThrowOptions {
        &self.options
    }

    /// The arm it throws with.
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

impl Throwing {
    /// `theta` executed with the ball; `full`: to the end of the movement.
    fn throw_of(&self, theta: &[f64], what: &str, full: bool) -> Result<(Executed, Flight), Error> {
        let desired = self.parts.desired(theta, what)?;
        let model = self.parts.rollout.model();
        let options = &self.parts.rollout.settings().track;
        track_throw(model, &desired, options, &self.throw, full).map_err(sim_error(what))
    }

    /// The landing distances to the target of `thetas`' throws (`None`
    /// where the ball did not land or the throw failed), in order.
    fn distances(&self, thetas: &[&[f64]]) -> Vec<Option<f64>> {
        use rayon::prelude::*;
        thetas
            .par_iter()
            .map(|theta| {
                let flight = self.throw_of(theta, "a policy mean", false).ok()?.1;
                flight.landed().then_some(flight.distance)
            })
            .collect()
    }
}

impl Plant for Throwing {
    fn rollout(&self, theta: &[f64]) -> Measured {
        match self.throw_of(theta, "a sample", self.whole) {
            Ok((executed, flight)) => {
                self.parts.rollout.record_flags(&executed.status);
                self.parts.measured(&executed).with(flight)
            }
            Err(e) => Measured::failed(Failure::failed(e)),
        }
    }

    /// `theta` executed by the arm over its whole desired trajectory, the
    /// ball thrown on the way.
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let (executed, flight) = self.throw_of(theta, what, true)?;
        let mut execution = self.parts.execution(&executed);
        execution.measured = execution.measured.with(flight);
        Ok(execution)
    }

    fn describe(&self, what: &str) -> String {
        format!(
            "{what} throwing the ball by the arm ({}.csv), link angles at the sensor rate",
            crate::files::EXECUTED_OPTIMIZED
        )
    }

    fn signals(&self) -> Vec<&'static str> {
        vec![MotorEnergy::NAME, Flight::NAME]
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
}

/// The MCAP topic of the ball's centre in flight (`geometry_msgs/msg/PointStamped`).
pub const FLIGHT_TOPIC: &str = "/flight";
/// Prefix of the flights, `flight_executed_optimized.csv` and
/// `flight_executed_initial.csv`.
pub const FLIGHT: &str = "flight";
/// The `history.csv` column of the policy mean's landing distance to the
/// target, m.
pub const HISTORY_DISTANCE: &str = "throw_distance";

/// The columns of `sweep.csv` the throw's summary section gives.
pub const SWEEP_COLUMNS: [SweepColumn; 2] = [
    SweepColumn { header: "landed", section: "throw", pointer: "/optimized/landed" },
    SweepColumn { header: "landing_distance", section: "throw", pointer: "/optimized/distance" },
];

/// What the throw adds to the arm's outputs: `throw` in `summary.json`
/// (the target and what the two throws did), each execution's flight
/// (`flight_<execution>.csv`, and `/flight` in its MCAP file), and the
/// policy mean's landing distance in `history.csv`.
impl Extension for Throwing {
    fn summary(&self, run: &FinishedRun) -> Result<Vec<(&'static str, serde_json::Value)>, Error> {
        let mut sections = self.parts.summary(run)?;
        let flight = |e: &Execution| e.measured.signals.get::<Flight>().map(ThrowFigures::of);
        if let (Some(original), Some(optimized)) = (flight(run.initial.1), flight(run.optimized.1)) {
            let layout = self.throw.layout().clone();
            let summary = ThrowSummary { options: self.options, layout, original, optimized };
            sections.push(("throw", json(&summary)));
        }
        Ok(sections)
    }

    fn write(&self, run: &FinishedRun, dir: &Path) -> Result<Vec<String>, Error> {
        self.parts.write(run, dir)?;
        for (stem, execution) in [run.optimized, run.initial] {
            if let Some(flight) = execution.measured.signals.get::<Flight>() {
                write_flight(&dir.join(format!("{FLIGHT}_{stem}.csv")), &flight.path, run.durability)?;
            }
        }
        Ok(Vec::new())
    }

    fn points<'a>(&'a self, execution: &'a Execution) -> Vec<PointTopic<'a>> {
        let flight = execution.measured.signals.get::<Flight>();
        flight
            .map(|f| PointTopic { name: FLIGHT_TOPIC, frame_id: "world", samples: &f.path })
            .into_iter()
            .collect()
    }

    fn history(&self, iterations: &[Iteration]) -> Vec<Column> {
        let mut columns = self.parts.history(iterations);
        let means: Vec<&[f64]> = iterations.iter().map(|i| i.mean).collect();
        let values = self.distances(&means).into_iter().map(|d| d.map_or(String::new(), |d| d.to_string()));
        columns.push(Column { header: HISTORY_DISTANCE.into(), values: values.collect() });
        columns
    }
}

/// The flight as CSV: time, x, y, z of the ball's centre in the world (m).
fn write_flight(path: &Path, samples: &[[f64; 4]], durability: Durability) -> Result<(), Error> {
    let names = ["x", "y", "z"].map(String::from).to_vec();
    let times = samples.iter().map(|s| s[0]).collect();
    let positions = nalgebra::DMatrix::from_fn(samples.len(), 3, |i, j| samples[i][j + 1]);
    formats::write_with(path, FLIGHT_TOPIC, &Trajectory { names, times, positions }, durability)?;
    Ok(())
}

/// The target and two throws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThrowSummary {
    /// `[rollout.options]`.
    pub options: ThrowOptions,
    /// The throw's line and the target.
    pub layout: ThrowLayout,
    /// The original movement's throw (`mu_0` executed).
    pub original: ThrowFigures,
    /// The final policy mean's throw.
    pub optimized: ThrowFigures,
}

/// What one throw did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThrowFigures {
    /// How it ended.
    pub end: FlightEnd,
    /// True if the ball landed.
    pub landed: bool,
    /// The ball as it left the club.
    pub release: Option<Release>,
    /// Where its centre landed, m.
    pub landing: Option<[f64; 3]>,
    /// When it landed, s.
    pub landing_time: Option<f64>,
    /// Horizontal distance from the landing point to the target, m.
    pub distance: Option<f64>,
}

impl ThrowFigures {
    fn of(f: &Flight) -> Self {
        Self {
            end: f.end,
            landed: f.landed(),
            release: f.release.clone(),
            landing: f.landing,
            landing_time: f.landing_time,
            distance: f.landed().then_some(f.distance),
        }
    }
}
