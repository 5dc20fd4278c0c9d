//! The robot over ROS 2: a node with a FollowJointTrajectory action client
//! and a joint-state subscription (ros2-client on RustDDS, the action's
//! services laid out as the robot's middleware lays them out), and the three steps of a rollout:
//! the move to the start pose, settling there, and the trajectory with its
//! joint states recorded.

use crate::msg::{
    Float64, FollowJointTrajectoryFeedback, FollowJointTrajectoryGoal, FollowJointTrajectoryResult,
    JointState, JointTrajectory, JointTrajectoryPoint,
};
use crate::options::{Checked, Rmw};
use crate::points::{Points, Recording};
use futures::future::{Either, select};
use ros2_client::action::{ActionClient, ActionClientQosPolicies, GoalStatusEnum};
use ros2_client::{
    ActionTypeName, Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile,
    ServiceMapping, Subscription,
};
use std::future::Future;
use std::time::{Duration, Instant};

/// Why a step on the robot failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    /// The move to the start pose would leave the limits: nothing was sent.
    #[error(transparent)]
    Limits(#[from] crate::safety::Violation),
    /// The controller rejected the goal.
    #[error("the controller rejected the goal of {what}")]
    Rejected {
        /// "the move to the start pose" or "the trajectory".
        what: &'static str,
    },
    /// The goal ended other than successfully.
    #[error(
        "the controller ended {what} with status {status}, error_code {code} ({}): {message:?}",
        code_name(.code)
    )]
    Ended {
        /// What the goal was.
        what: &'static str,
        /// The goal's final status (`ABORTED`, `CANCELED`, ...).
        status: &'static str,
        /// The result's `error_code`.
        code: i32,
        /// The result's `error_string`.
        message: String,
    },
    /// No joint state with the robot's joints for the timeout: the run stops.
    #[error(
        "no joint states with the joints {joints} on {topic} for {seconds} s (during {during}): stopping the run"
    )]
    Silent {
        /// The topic.
        topic: String,
        /// The joints.
        joints: String,
        /// The timeout.
        seconds: f64,
        /// What was waited for.
        during: &'static str,
    },
    /// The action server did not appear or did not answer: the run stops.
    #[error("the action server {action} {problem}: stopping the run")]
    Server {
        /// The action.
        action: String,
        /// What it did not do.
        problem: String,
    },
    /// No value on the measurement's topic in time: the run stops.
    #[error(
        "no measurement (std_msgs/msg/Float64) on {topic} within {seconds} s of the trajectory's end \
         (rollout.options.measure_timeout): stopping the run"
    )]
    NoMeasurement {
        /// The topic.
        topic: String,
        /// The timeout.
        seconds: f64,
    },
    /// The DDS layer failed: the run stops.
    #[error("ROS 2 ({what}): {message}")]
    Dds {
        /// What was being done.
        what: &'static str,
        /// The error.
        message: String,
    },
}

impl RobotError {
    /// True for the errors that stop the run (the robot cannot be relied
    /// on any more), false for a failed rollout.
    pub fn stops_run(&self) -> bool {
        matches!(
            self,
            RobotError::Silent { .. }
                | RobotError::Server { .. }
                | RobotError::NoMeasurement { .. }
                | RobotError::Dds { .. }
        )
    }
}

fn code_name(code: &i32) -> &'static str {
    FollowJointTrajectoryResult::code_name(*code)
}

fn dds(what: &'static str) -> impl FnOnce(String) -> RobotError {
    move |message| RobotError::Dds { what, message }
}

type Client =
    ActionClient<FollowJointTrajectoryGoal, FollowJointTrajectoryResult, FollowJointTrajectoryFeedback>;

/// The connection to the robot.
pub(crate) struct Robot {
    settings: Checked,
    client: Client,
    states: Subscription<JointState>,
    /// `measure_topic`'s subscription.
    measurements: Option<Subscription<Float64>>,
    /// Found the action server already.
    connected: bool,
    /// When a joint state with the robot's joints last came.
    heard: Instant,
    /// The node, last: dropping it ends its spinner.
    node: Node,
}

/// How long the first goal waits after the server was found.
const DISCOVERY_GRACE: Duration = Duration::from_millis(500);

/// How often the robot is polled while waiting.
const POLL: Duration = Duration::from_millis(1);

impl Robot {
    /// A node on the settings' domain with the action client and the
    /// joint-state subscription; waits for nothing.
    pub fn open(settings: &Checked) -> Result<Self, RobotError> {
        let context = Context::with_options(ContextOptions::new().domain_id(settings.domain_id))
            .map_err(|e| dds("creating the DDS participant")(e.to_string()))?;
        let name = format!("phasemp_{}", std::process::id());
        let node_name = NodeName::new("/", &name).map_err(|e| dds("naming the node")(e.to_string()))?;
        let options = NodeOptions::new().enable_rosout(false).start_parameter_services(false);
        let mut node =
            context.new_node(node_name, options).map_err(|e| dds("creating the node")(format!("{e:?}")))?;
        let spinner = node.spinner().map_err(|e| dds("starting the node")(e.to_string()))?;
        std::thread::Builder::new()
            .name("ros2-spinner".into())
            .spawn(move || futures::executor::block_on(spinner.spin()))
            .map_err(|e| dds("starting the node's thread")(e.to_string()))?;
        let client = action_client(&mut node, &settings.action, settings.rmw)?;
        let states = joint_states(&mut node, &settings.joint_states)?;
        let measurements = match &settings.measure_topic {
            Some(topic) => Some(measurements(&mut node, topic)?),
            None => None,
        };
        let settings = settings.clone();
        Ok(Self { settings, client, states, measurements, connected: false, heard: Instant::now(), node })
    }

    /// Runs `points`: to its start pose, settled there, then the trajectory
    /// with the joint states recorded from the goal until its result.
    pub fn execute(&mut self, points: &Points) -> Result<(Recording, Option<f64>), RobotError> {
        self.connect()?;
        let start: Vec<f64> = points.positions.row(0).iter().copied().collect();
        let mut scratch = Recording::new(&self.settings.joints);
        self.wait("the first joint state", &mut scratch, self.settings.server_timeout, |_, r| {
            Ok((!r.is_empty()).then_some(()))
        })?;
        let here = scratch.last().map(<[f64]>::to_vec).expect("waited for a joint state");
        let to_start = crate::points::rest_to_rest(&here, &start, self.settings.move_time, 33);
        self.settings.limits.check(&to_start, &self.settings.joints, "the move to the start pose")?;
        let stop = Points {
            times: vec![self.settings.move_time],
            positions: nalgebra::DMatrix::from_row_slice(1, start.len(), &start),
            velocities: nalgebra::DMatrix::zeros(1, start.len()),
        };
        self.follow(&stop, "the move to the start pose", &mut scratch)?;
        let settle = self.settings.settle_time;
        let settled = Instant::now();
        self.wait("settling at the start pose", &mut scratch, settle + 1.0, |_, _| {
            Ok((settled.elapsed().as_secs_f64() >= settle).then_some(()))
        })?;
        let mut recording = Recording::new(&self.settings.joints);
        // A value measured before this trajectory is not its own.
        while self.next_measurement().is_some() {}
        self.follow(points, "the trajectory", &mut recording)?;
        let measured = self.measurement(&mut scratch)?;
        Ok((recording, measured))
    }

    /// The value measured on `measure_topic` after the trajectory, waited
    /// for up to `measure_timeout` s (joint states meanwhile into
    /// `scratch`); `None` without a topic.
    fn measurement(&mut self, scratch: &mut Recording) -> Result<Option<f64>, RobotError> {
        let Some(topic) = self.settings.measure_topic.clone() else { return Ok(None) };
        let seconds = self.settings.measure_timeout;
        let deadline = Instant::now() + Duration::from_secs_f64(seconds);
        loop {
            self.drain(scratch);
            if let Some(value) = self.next_measurement() {
                return Ok(Some(value));
            }
            if Instant::now() > deadline {
                return Err(RobotError::NoMeasurement { topic, seconds });
            }
            std::thread::sleep(POLL);
        }
    }

    /// The next value that came on `measure_topic`, if any.
    fn next_measurement(&mut self) -> Option<f64> {
        match self.measurements.as_ref()?.take() {
            Ok(Some((value, _))) => Some(value.data),
            _ => None,
        }
    }

    /// Waits for the action server (once).
    fn connect(&mut self) -> Result<(), RobotError> {
        if self.connected {
            return Ok(());
        }
        let timeout = Duration::from_secs_f64(self.settings.server_timeout);
        let found = within(
            async {
                futures::join!(
                    self.client.goal_client().wait_for_service(&self.node),
                    self.client.result_client().wait_for_service(&self.node)
                )
            },
            timeout,
        );
        if found.is_none() {
            return Err(RobotError::Server {
                action: self.settings.action.clone(),
                problem: format!("was not found within {} s (server_timeout)", self.settings.server_timeout),
            });
        }
        // Our side has matched the server's endpoints; its side matches ours
        // from the same discovery traffic a moment later, and a request it
        // has not matched yet would wait for a retransmission.
        std::thread::sleep(DISCOVERY_GRACE);
        self.connected = true;
        self.heard = Instant::now();
        Ok(())
    }

    /// Sends `points` as a goal and waits for its result, every joint state
    /// meanwhile into `recording`.
    fn follow(
        &mut self,
        points: &Points,
        what: &'static str,
        recording: &mut Recording,
    ) -> Result<(), RobotError> {
        let goal = goal_of(points, &self.settings.joints);
        let (request, goal_id) =
            self.client.send_goal(goal).map_err(|e| dds("sending a goal")(e.to_string()))?;
        let timeout = self.settings.server_timeout;
        let response = self.wait("the goal's acceptance", recording, timeout, |robot, _| {
            robot
                .client
                .receive_goal_response(request)
                .map_err(|e| dds("receiving the goal response")(e.to_string()))
        })?;
        if !response.accepted {
            return Err(RobotError::Rejected { what });
        }
        let request =
            self.client.request_result(goal_id).map_err(|e| dds("requesting the result")(e.to_string()))?;
        let (status, result) =
            self.wait("the goal's result", recording, points.duration() + timeout, |robot, _| {
                robot.client.receive_result(request).map_err(|e| dds("receiving the result")(e.to_string()))
            })?;
        if status == GoalStatusEnum::Succeeded && result.error_code == FollowJointTrajectoryResult::SUCCESSFUL
        {
            return Ok(());
        }
        Err(RobotError::Ended {
            what,
            status: status_name(status),
            code: result.error_code,
            message: result.error_string,
        })
    }

    /// Polls `ready` until it gives a value, for at most `timeout` seconds,
    /// recording the joint states meanwhile; silence for the joint-state
    /// timeout stops the wait with [`RobotError::Silent`].
    fn wait<T>(
        &mut self,
        during: &'static str,
        recording: &mut Recording,
        timeout: f64,
        mut ready: impl FnMut(&Self, &Recording) -> Result<Option<T>, RobotError>,
    ) -> Result<T, RobotError> {
        let deadline = Instant::now() + Duration::from_secs_f64(timeout);
        loop {
            self.drain(recording);
            if self.heard.elapsed().as_secs_f64() > self.settings.joint_state_timeout {
                return Err(RobotError::Silent {
                    topic: self.settings.joint_states.clone(),
                    joints: self.settings.joints.join(", "),
                    seconds: self.settings.joint_state_timeout,
                    during,
                });
            }
            if let Some(value) = ready(self, recording)? {
                return Ok(value);
            }
            if Instant::now() > deadline {
                return Err(RobotError::Server {
                    action: self.settings.action.clone(),
                    problem: format!("gave no answer for {during} within {timeout} s"),
                });
            }
            std::thread::sleep(POLL);
        }
    }

    /// Takes every joint state that came, into `recording`.
    fn drain(&mut self, recording: &mut Recording) {
        loop {
            match self.states.take() {
                Ok(Some((state, _))) => {
                    if recording.push(&state) {
                        self.heard = Instant::now();
                    }
                }
                Ok(None) => break,
                // A sample that does not decode is skipped like one that
                // lacks a joint.
                Err(_) => {
                    recording.skipped += 1;
                    break;
                }
            }
        }
    }
}

/// The goal of `points` for the robot joints `joints`: a zero stamp (start
/// at once), one point per row.
fn goal_of(points: &Points, joints: &[String]) -> FollowJointTrajectoryGoal {
    let row = |m: &nalgebra::DMatrix<f64>, k: usize| m.row(k).iter().copied().collect::<Vec<f64>>();
    let points = (0..points.times.len())
        .map(|k| JointTrajectoryPoint {
            positions: row(&points.positions, k),
            velocities: row(&points.velocities, k),
            time_from_start: crate::msg::Duration::from_seconds(points.times[k]),
            ..Default::default()
        })
        .collect();
    let trajectory = JointTrajectory { joint_names: joints.to_vec(), points, ..Default::default() };
    FollowJointTrajectoryGoal { trajectory, ..Default::default() }
}

fn status_name(status: GoalStatusEnum) -> &'static str {
    match status {
        GoalStatusEnum::Unknown => "UNKNOWN",
        GoalStatusEnum::Accepted => "ACCEPTED",
        GoalStatusEnum::Executing => "EXECUTING",
        GoalStatusEnum::Canceling => "CANCELING",
        GoalStatusEnum::Succeeded => "SUCCEEDED",
        GoalStatusEnum::Canceled => "CANCELED",
        GoalStatusEnum::Aborted => "ABORTED",
    }
}

/// The action client, with the services and topics reliable and volatile
/// as rclcpp's action defaults (a volatile status reader also matches the
/// server's transient-local status writer).
fn action_client(node: &mut Node, action: &str, rmw: Rmw) -> Result<Client, RobotError> {
    let name = Name::parse(action).map_err(|e| dds("parsing the action name")(format!("{e:?}")))?;
    let reliable = QosProfile::subscription_default()
        .reliability(ros2_client::qos::Reliability::Reliable {
            when_full: ros2_client::qos::WhenFull::DEFAULT,
        })
        .history(ros2_client::qos::History::KeepLast { depth: 10 });
    let qos = ActionClientQosPolicies {
        goal_service: reliable.clone(),
        result_service: reliable.clone(),
        cancel_service: reliable.clone(),
        feedback_subscription: reliable.clone(),
        status_subscription: reliable,
    };
    let kind = ActionTypeName::new("control_msgs", "FollowJointTrajectory");
    let mapping = match rmw {
        Rmw::Cyclonedds => ServiceMapping::Cyclone,
        Rmw::Fastrtps => ServiceMapping::Enhanced,
    };
    node.create_action_client(mapping, &name, &kind, qos)
        .map_err(|e| dds("creating the action client")(e.to_string()))
}

/// The joint-state subscription: best effort, so that it matches a
/// publisher of either reliability, with room for a second of states.
fn joint_states(node: &mut Node, topic: &str) -> Result<Subscription<JointState>, RobotError> {
    let name = Name::parse(topic).map_err(|e| dds("parsing the joint-state topic")(format!("{e:?}")))?;
    let qos = QosProfile::subscription_default().history(ros2_client::qos::History::KeepLast { depth: 1000 });
    let topic = node
        .create_topic(&name, MessageTypeName::new("sensor_msgs", "JointState"), &qos)
        .map_err(|e| dds("creating the joint-state topic")(e.to_string()))?;
    node.create_subscription(&topic, Some(qos))
        .map_err(|e| dds("subscribing to the joint states")(e.to_string()))
}

/// The measurement's subscription: reliable, as a measurement lost would
/// stop the run.
fn measurements(node: &mut Node, topic: &str) -> Result<Subscription<Float64>, RobotError> {
    let name = Name::parse(topic).map_err(|e| dds("parsing the measurement topic")(format!("{e:?}")))?;
    let qos = QosProfile::subscription_default()
        .reliability(ros2_client::qos::Reliability::Reliable {
            when_full: ros2_client::qos::WhenFull::DEFAULT,
        })
        .history(ros2_client::qos::History::KeepLast { depth: 10 });
    let topic = node
        .create_topic(&name, MessageTypeName::new("std_msgs", "Float64"), &qos)
        .map_err(|e| dds("creating the measurement topic")(e.to_string()))?;
    node.create_subscription(&topic, Some(qos))
        .map_err(|e| dds("subscribing to the measurements")(e.to_string()))
}

/// `future`'s output, or `None` after `timeout`.
fn within<F: Future>(future: F, timeout: Duration) -> Option<F::Output> {
    let (fire, expired) = futures::channel::oneshot::channel::<()>();
    std::thread::spawn(move || {
        std::thread::sleep(timeout);
        let _ = fire.send(());
    });
    futures::executor::block_on(async move {
        let future = std::pin::pin!(future);
        match select(future, expired).await {
            Either::Left((output, _)) => Some(output),
            Either::Right(_) => None,
        }
    })
}
