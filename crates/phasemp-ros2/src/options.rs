//! `[rollout.options]` of `rollout.kind = "ros2"`: where the robot is, how
//! each rollout is run, and the limits every trajectory is checked against.

use serde::Deserialize;

/// The settings of a robot run, as written in the config. Every key but
/// the limits has a default; [`Ros2Options::check`] turns them into
/// [`Checked`] settings for `joints` trajectory joints.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2Options {
    /// The FollowJointTrajectory action of the robot's trajectory controller.
    pub action: String,
    /// The robot's names of the trajectory's joints, in the trajectory's
    /// order; empty: the demonstration's joint names.
    pub joints: Vec<String>,
    /// The `sensor_msgs/msg/JointState` topic the execution is recorded from.
    pub joint_states: String,
    /// The ROS domain id (`ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// The robot's ROS middleware: how the action's services lie on DDS.
    pub rmw: Rmw,
    /// Seconds the move to the trajectory's start pose takes.
    pub move_time: f64,
    /// Seconds to wait at the start pose before the trajectory is sent.
    pub settle_time: f64,
    /// Trajectory points sent per second.
    pub point_rate: f64,
    /// `[lower, upper]` position limit of each joint, rad.
    pub position_limits: Vec<[f64; 2]>,
    /// Speed limit of each joint, rad/s.
    pub velocity_limits: Vec<f64>,
    /// Seconds without a joint state after which the run stops.
    pub joint_state_timeout: f64,
    /// Seconds to wait for the action server and each of its answers
    /// (beyond the movement's own duration).
    pub server_timeout: f64,
    /// A `std_msgs/msg/Float64` topic on which a value is measured after
    /// each execution (a camera node's distance), reported as the
    /// `measurement` signal for `task.kind = "measured"`; empty: none.
    pub measure_topic: String,
    /// Seconds after a trajectory's result within which its value must
    /// come on `measure_topic`.
    pub measure_timeout: f64,
}

impl Default for Ros2Options {
    fn default() -> Self {
        Self {
            action: "/arm_controller/follow_joint_trajectory".into(),
            joints: Vec::new(),
            joint_states: "/joint_states".into(),
            domain_id: 0,
            rmw: Rmw::Cyclonedds,
            move_time: 3.0,
            settle_time: 1.0,
            point_rate: 100.0,
            position_limits: Vec::new(),
            velocity_limits: Vec::new(),
            joint_state_timeout: 1.0,
            server_timeout: 10.0,
            measure_topic: String::new(),
            measure_timeout: 10.0,
        }
    }
}

/// The robot's ROS middleware (`RMW_IMPLEMENTATION`). Topics look the same
/// under every one; the services of an action do not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rmw {
    /// `rmw_cyclonedds_cpp`: each request and reply led by the client's
    /// GUID and the request's sequence number.
    Cyclonedds,
    /// `rmw_fastrtps_cpp` (ROS 2's default): the request's identity in the
    /// DDS sample's metadata (RPC over DDS, enhanced mapping).
    Fastrtps,
}

/// A bad option: the key (after `rollout.options.`; list items numbered
/// from 1, as the config's errors number them) and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("rollout.options.{key}: {message}")]
pub struct OptionsError {
    /// The key, e.g. `position_limits[2]` (the second joint's).
    pub key: String,
    /// What is wrong and what was expected.
    pub message: String,
}

fn bad(key: impl Into<String>, message: impl Into<String>) -> OptionsError {
    OptionsError { key: key.into(), message: message.into() }
}

/// Checked settings for a trajectory of a known number of joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    /// The action name.
    pub action: String,
    /// The robot's joint names, one per trajectory joint.
    pub joints: Vec<String>,
    /// The joint-state topic.
    pub joint_states: String,
    /// The domain id.
    pub domain_id: u16,
    /// The middleware.
    pub rmw: Rmw,
    /// Seconds.
    pub move_time: f64,
    /// Seconds.
    pub settle_time: f64,
    /// Hz.
    pub point_rate: f64,
    /// The limits.
    pub limits: crate::safety::Limits,
    /// Seconds.
    pub joint_state_timeout: f64,
    /// Seconds.
    pub server_timeout: f64,
    /// The measurement's topic, if any.
    pub measure_topic: Option<String>,
    /// Seconds.
    pub measure_timeout: f64,
}

/// The highest domain id whose ports the DDS port mapping can give.
const MAX_DOMAIN_ID: u16 = 232;

impl Ros2Options {
    /// These settings for a trajectory of the joints `names` (the
    /// demonstration's), or the first problem, naming its key.
    pub fn check(&self, names: &[String]) -> Result<Checked, OptionsError> {
        let joints = if self.joints.is_empty() { names.to_vec() } else { self.joints.clone() };
        if joints.len() != names.len() {
            return Err(bad(
                "joints",
                format!(
                    "names {} joints, but the demonstration has {} ({})",
                    joints.len(),
                    names.len(),
                    names.join(", ")
                ),
            ));
        }
        if let Some(i) = (1..joints.len()).find(|&i| joints[..i].contains(&joints[i])) {
            return Err(bad(format!("joints[{}]", i + 1), format!("{:?} is named twice", joints[i])));
        }
        if let Some(i) = joints.iter().position(|j| j.is_empty()) {
            return Err(bad(format!("joints[{}]", i + 1), "is empty; expected a joint name"));
        }
        check_name("action", &self.action)?;
        check_name("joint_states", &self.joint_states)?;
        if self.domain_id > MAX_DOMAIN_ID {
            return Err(bad("domain_id", format!("is {}, expected 0 to {MAX_DOMAIN_ID}", self.domain_id)));
        }
        positive("move_time", self.move_time)?;
        at_least_zero("settle_time", self.settle_time)?;
        positive("point_rate", self.point_rate)?;
        if self.point_rate > MAX_POINT_RATE {
            let message = format!(
                "is {} points/s, expected at most {MAX_POINT_RATE} (a trajectory controller's update rate)",
                self.point_rate
            );
            return Err(bad("point_rate", message));
        }
        positive("joint_state_timeout", self.joint_state_timeout)?;
        positive("server_timeout", self.server_timeout)?;
        positive("measure_timeout", self.measure_timeout)?;
        let measure_topic = (!self.measure_topic.is_empty()).then(|| self.measure_topic.clone());
        if let Some(topic) = &measure_topic {
            check_name("measure_topic", topic)?;
        }
        let limits = crate::safety::Limits::new(&self.position_limits, &self.velocity_limits, joints.len())?;
        Ok(Checked {
            action: self.action.clone(),
            joints,
            joint_states: self.joint_states.clone(),
            domain_id: self.domain_id,
            rmw: self.rmw,
            move_time: self.move_time,
            settle_time: self.settle_time,
            point_rate: self.point_rate,
            limits,
            joint_state_timeout: self.joint_state_timeout,
            server_timeout: self.server_timeout,
            measure_topic,
            measure_timeout: self.measure_timeout,
        })
    }
}

/// The most trajectory points a second: a JointTrajectoryController
/// samples its goal at its update rate, 100 Hz-1 kHz on real arms, so
/// more points carry nothing, and the count of a goal's points stays
/// bounded by the movement's duration.
const MAX_POINT_RATE: f64 = 10_000.0;

/// An absolute ROS name: `/` then segments of letters, digits and `_`.
fn check_name(key: &str, name: &str) -> Result<(), OptionsError> {
    let segments: Vec<&str> = name.strip_prefix('/').map(|n| n.split('/').collect()).unwrap_or_default();
    let valid = |s: &&str| {
        !s.is_empty()
            && !s.starts_with(|c: char| c.is_ascii_digit())
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    if segments.is_empty() || !segments.iter().all(valid) {
        return Err(bad(
            key,
            format!(
                "is {name:?}; expected an absolute ROS name such as \"/arm_controller/follow_joint_trajectory\""
            ),
        ));
    }
    Ok(())
}

fn positive(key: &str, value: f64) -> Result<(), OptionsError> {
    if value.is_finite() && value > 0.0 { Ok(()) } else { Err(bad(key, format!("is {value}, expected > 0"))) }
}

fn at_least_zero(key: &str, value: f64) -> Result<(), OptionsError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(bad(key, format!("is {value}, expected >= 0")))
    }
}
