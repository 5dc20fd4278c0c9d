//! `rollout.kind = "ros2"`: the plant that executes every rollout on a
//! robot arm through ROS 2 and measures the crossings on the joint states
//! the robot reported.

use crate::msg::FollowJointTrajectoryResult;
use crate::options::{Checked, Ros2Options};
use crate::points::{Points, RecordingError};
use crate::robot::{Robot, RobotError};
use crate::safety::Violation;
use nalgebra::DMatrix;
use phasemp_core::prelude::*;
use phasemp_experiment::error::Error;
use phasemp_experiment::mode::AnyParam;
use phasemp_experiment::plant::Signal;
use phasemp_experiment::plant::extension::{Column, FinishedRun, Iteration};
use phasemp_experiment::plant::{
    Execution, Extension, Failure, Flags, GoalForm, Measured, Plant, PlantContext,
};
use phasemp_experiment::task::measured::Measurement;
use phasemp_experiment::trajectory::Trajectory;
use std::sync::Mutex;

/// The causes the plant counts rollouts by, in `records.jsonl` and the
/// summary's `robot` section; a goal that ended with an error code is also
/// counted under `error_code <code>`.
pub mod causes {
    /// Executed and measured.
    pub const EXECUTED: &str = "executed";
    /// Not sent: a position outside its limits.
    pub const POSITION_LIMIT: &str = "position_limit";
    /// Not sent: a speed above its limit.
    pub const VELOCITY_LIMIT: &str = "velocity_limit";
    /// The controller rejected the goal.
    pub const REJECTED: &str = "rejected";
    /// The controller aborted the goal (a path or goal tolerance).
    pub const ABORTED: &str = "aborted";
    /// Failed otherwise (canceled, or too few joint states to measure).
    pub const FAILED: &str = "failed";
    /// Joint-state messages skipped: lacking a joint, or not after the one
    /// before.
    pub const SKIPPED_STATES: &str = "skipped_joint_states";
    /// The fixed causes, in their order.
    pub const ALL: [&str; 7] =
        [EXECUTED, POSITION_LIMIT, VELOCITY_LIMIT, REJECTED, ABORTED, FAILED, SKIPPED_STATES];
    /// The prefix of the causes by error code.
    pub const ERROR_CODE: &str = "error_code ";
}

/// Why a rollout on the robot has no measurement.
#[derive(Debug, thiserror::Error)]
enum RolloutError {
    /// `theta` gave no trajectory.
    #[error("{0}")]
    Trajectory(String),
    /// The trajectory leaves the limits: not sent.
    #[error("not sent: {0}")]
    Limits(#[from] Violation),
    /// The robot failed.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// What was recorded cannot be measured.
    #[error(transparent)]
    Recording(#[from] RecordingError),
}

/// One execution on the robot.
struct Run {
    /// The recorded positions, resampled by stamp.
    positions: DMatrix<f64>,
    /// Their step, s.
    dt: f64,
    /// The value measured after it on `measure_topic`.
    measured: Option<f64>,
}

impl Run {
    /// `measured` with this execution's measurement among its signals.
    fn with_measurement(&self, measured: Measured) -> Measured {
        match self.measured {
            Some(value) => measured.with(Measurement(value)),
            None => measured,
        }
    }
}

/// The robot plant.
pub struct Ros2Plant {
    param: AnyParam,
    targets: Vec<Target>,
    names: Vec<String>,
    settings: Checked,
    /// One rollout at a time: the robot is one. Opened by the first
    /// rollout, so that building the plant (`phasemp check`) sends nothing.
    robot: Mutex<Option<Robot>>,
    /// Rollouts by cause since the last [`Plant::take_flags`].
    counts: Mutex<Flags>,
    /// Why the robot cannot go on, once it cannot.
    fault: Mutex<Option<String>>,
}

/// Builds the plant from `[rollout.options]`; connects to nothing (the
/// first rollout opens the node and waits for the action server).
pub fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    let options: Ros2Options = context.options()?;
    let settings = options
        .check(context.demo.names())
        .map_err(|e| context.loaded.error_at(&format!("rollout.options.{}", e.key), e.message))?;
    Ok(Box::new(Ros2Plant {
        param: context.param.clone(),
        targets: context.targets.to_vec(),
        names: context.demo.names().to_vec(),
        settings,
        robot: Mutex::new(None),
        counts: Mutex::new(empty_flags()),
        fault: Mutex::new(None),
    }))
}

fn empty_flags() -> Flags {
    Flags(causes::ALL.iter().map(|c| (c.to_string(), 0)).collect())
}

impl Ros2Plant {
    /// `theta` executed on the robot: its recorded positions, their step,
    /// and the value measured after it (with a `measure_topic`).
    fn run(&self, theta: &[f64]) -> Result<Run, RolloutError> {
        let desired = self.param.trajectory(theta).map_err(|e| RolloutError::Trajectory(e.to_string()))?;
        let dt = self.param.dt();
        let spline = |e: phasemp_core::spline::SplineError| RolloutError::Trajectory(e.to_string());
        let points = Points::sampled(&desired, dt, self.settings.point_rate).map_err(spline)?;
        let dense = Points::at_samples(&desired, dt).map_err(spline)?;
        for p in [&dense, &points] {
            self.settings.limits.check(p, &self.settings.joints, "the trajectory")?;
        }
        let mut robot = self.robot.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let robot = match &mut *robot {
            Some(robot) => robot,
            empty => empty.insert(Robot::open(&self.settings)?),
        };
        let (recording, measured) = robot.execute(&points)?;
        self.count(causes::SKIPPED_STATES, recording.skipped as u64);
        let (positions, dt) = recording.resampled()?;
        Ok(Run { positions, dt, measured })
    }

    /// The run of `theta`, or why it failed, counted by cause; a failure
    /// that stops the run is kept as the plant's fault.
    fn counted(&self, theta: &[f64]) -> Result<Run, String> {
        if let Some(fault) = self.fault() {
            return Err(format!("not run: {fault}"));
        }
        let result = self.run(theta);
        match &result {
            Ok(_) => self.count(causes::EXECUTED, 1),
            Err(e) => self.count_failure(e),
        }
        result.map_err(|e| e.to_string())
    }

    fn count_failure(&self, e: &RolloutError) {
        let cause = match e {
            RolloutError::Limits(v) | RolloutError::Robot(RobotError::Limits(v)) => v.cause(),
            RolloutError::Robot(RobotError::Rejected { .. }) => causes::REJECTED,
            RolloutError::Robot(RobotError::Ended { status, code, .. }) => {
                let name = FollowJointTrajectoryResult::code_name(*code);
                self.count(&format!("{}{code} {name}", causes::ERROR_CODE), 1);
                if *status == "ABORTED" { causes::ABORTED } else { causes::FAILED }
            }
            RolloutError::Robot(r) if r.stops_run() => {
                self.set_fault(r.to_string());
                causes::FAILED
            }
            // A robot that published (almost) no joint state while it
            // executed a goal has gone silent: a fault, not a rollout's score.
            RolloutError::Recording(RecordingError::TooShort(_)) => {
                let silent = format!("{e} on {}: stopping the run", self.settings.joint_states);
                self.set_fault(silent);
                causes::FAILED
            }
            _ => causes::FAILED,
        };
        self.count(cause, 1);
    }

    fn count(&self, cause: &str, n: u64) {
        let mut counts = self.counts.lock().unwrap_or_else(|p| p.into_inner());
        *counts = counts.plus(&Flags(vec![(cause.to_string(), n)]));
    }

    fn set_fault(&self, message: String) {
        self.fault.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(message);
    }
}

/// The robot executes and records; the run's task rewards what it recorded.
impl Plant for Ros2Plant {
    fn rollout(&self, theta: &[f64]) -> Measured {
        match self.counted(theta) {
            Ok(run) => run.with_measurement(Measured::on(&run.positions, run.dt, &self.targets)),
            Err(e) => Measured::failed(Failure::Failed(e)),
        }
    }

    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let plant =
            |message: String| Error::Plant { what: format!("executing {what} on the robot"), message };
        if let Some(fault) = self.fault() {
            return Err(plant(fault));
        }
        let run = self.run(theta).map_err(|e| plant(e.to_string()))?;
        let times = (0..run.positions.nrows()).map(|i| i as f64 * run.dt).collect();
        let trajectory = Trajectory { names: self.names.clone(), times, positions: run.positions.clone() };
        let mut execution = Execution::recorded(trajectory, run.dt, &self.targets);
        execution.measured = run.with_measurement(execution.measured);
        Ok(execution)
    }

    fn describe(&self, what: &str) -> String {
        format!(
            "{what} executed by the robot through {} and recorded from {}",
            self.settings.action, self.settings.joint_states
        )
    }

    fn signals(&self) -> Vec<&'static str> {
        match self.settings.measure_topic {
            Some(_) => vec![Measurement::NAME],
            None => Vec::new(),
        }
    }

    fn take_flags(&self) -> Option<Flags> {
        let mut counts = self.counts.lock().unwrap_or_else(|p| p.into_inner());
        Some(std::mem::replace(&mut *counts, empty_flags()))
    }

    fn extension(&self) -> Option<&dyn Extension> {
        Some(self)
    }

    fn parallel(&self) -> bool {
        false
    }

    fn goal_form(&self) -> GoalForm {
        GoalForm { joint_names: Some(self.settings.joints.clone()), rate: Some(self.settings.point_rate) }
    }

    fn fault(&self) -> Option<String> {
        self.fault.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }
}

/// The `history.csv` columns: rollouts not sent, rejected and aborted per
/// iteration.
const HISTORY: [(&str, &[&str]); 3] = [
    ("robot_not_sent", &[causes::POSITION_LIMIT, causes::VELOCITY_LIMIT]),
    ("robot_rejected", &[causes::REJECTED]),
    ("robot_aborted", &[causes::ABORTED]),
];

/// What the robot adds to a run: the `robot` section of `summary.json` (the
/// rollouts of every iteration by cause, the error codes the controller
/// gave, the skipped joint states) and `robot_*` columns of `history.csv`.
impl Extension for Ros2Plant {
    fn summary(&self, run: &FinishedRun) -> Result<Vec<(&'static str, serde_json::Value)>, Error> {
        let total = run.iterations.iter().filter_map(|i| i.flags).fold(empty_flags(), |sum, f| sum.plus(f));
        let rollouts: serde_json::Map<String, serde_json::Value> =
            causes::ALL[..6].iter().map(|c| (c.to_string(), total.get(c).into())).collect();
        let codes: serde_json::Map<String, serde_json::Value> = total
            .0
            .iter()
            .filter_map(|(c, n)| {
                c.strip_prefix(causes::ERROR_CODE).map(|code| (code.to_string(), (*n).into()))
            })
            .collect();
        let section = serde_json::json!({
            "action": self.settings.action,
            "joint_states": self.settings.joint_states,
            "joints": self.settings.joints,
            "rollouts": rollouts,
            "error_codes": codes,
            "skipped_joint_states": total.get(causes::SKIPPED_STATES),
        });
        Ok(vec![("robot", section)])
    }

    fn history(&self, iterations: &[Iteration]) -> Vec<Column> {
        HISTORY
            .iter()
            .map(|(header, of)| Column {
                header: header.to_string(),
                values: iterations
                    .iter()
                    .map(|i| {
                        i.flags
                            .map_or(String::new(), |f| of.iter().map(|c| f.get(c)).sum::<u64>().to_string())
                    })
                    .collect(),
            })
            .collect()
    }
}
