//! The ROS 2 messages the plant exchanges with the robot, as serde structs
//! that ros2-client serializes as CDR: the fields in exactly the order of
//! the interface definitions of ROS 2 Jazzy (`builtin_interfaces`,
//! `std_msgs`, `sensor_msgs`, `geometry_msgs`, `trajectory_msgs` and
//! control_msgs 5.x's `FollowJointTrajectory.action`), since CDR carries no
//! field names. Constants of the definitions are associated constants.

use ros2_client::Message;
use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, below 1e9.
    pub nanosec: u32,
}

impl Time {
    /// The time in seconds.
    pub fn seconds(&self) -> f64 {
        f64::from(self.sec) + 1e-9 * f64::from(self.nanosec)
    }
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, below 1e9.
    pub nanosec: u32,
}

impl Duration {
    /// `seconds` (at least 0) rounded to the nanosecond.
    pub fn from_seconds(seconds: f64) -> Self {
        let nanos = (seconds.max(0.0) * 1e9).round() as i64;
        Self { sec: (nanos / 1_000_000_000) as i32, nanosec: (nanos % 1_000_000_000) as u32 }
    }

    /// The duration in seconds.
    pub fn seconds(&self) -> f64 {
        f64::from(self.sec) + 1e-9 * f64::from(self.nanosec)
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// The stamp the plant records the sample at.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad, in the order of `name`.
    pub position: Vec<f64>,
    /// Velocities (may be empty).
    pub velocity: Vec<f64>,
    /// Efforts (may be empty).
    pub effort: Vec<f64>,
}
impl Message for JointState {}

/// `std_msgs/msg/Float64`: what a camera node measured after an execution.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64 {
    /// The value.
    pub data: f64,
}
impl Message for Float64 {}

/// `trajectory_msgs/msg/JointTrajectoryPoint`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    /// Positions, rad, in the order of the trajectory's joint names.
    pub positions: Vec<f64>,
    /// Velocities, rad/s.
    pub velocities: Vec<f64>,
    /// Accelerations (left empty: the controller interpolates).
    pub accelerations: Vec<f64>,
    /// Efforts (left empty).
    pub effort: Vec<f64>,
    /// When the point is to be reached.
    pub time_from_start: Duration,
}

/// `trajectory_msgs/msg/JointTrajectory`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    /// A zero stamp: start at once.
    pub header: Header,
    /// The robot's joint names.
    pub joint_names: Vec<String>,
    /// The points.
    pub points: Vec<JointTrajectoryPoint>,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear.
    pub linear: Vector3,
    /// Angular.
    pub angular: Vector3,
}

/// `trajectory_msgs/msg/MultiDOFJointTrajectoryPoint`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiDofJointTrajectoryPoint {
    /// Transforms.
    pub transforms: Vec<Transform>,
    /// Velocities.
    pub velocities: Vec<Twist>,
    /// Accelerations.
    pub accelerations: Vec<Twist>,
    /// When the point is to be reached.
    pub time_from_start: Duration,
}

/// `trajectory_msgs/msg/MultiDOFJointTrajectory` (sent empty: an arm has
/// no planar or floating joints).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiDofJointTrajectory {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// Points.
    pub points: Vec<MultiDofJointTrajectoryPoint>,
}

/// `control_msgs/msg/JointTolerance`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTolerance {
    /// Joint name.
    pub name: String,
    /// Position tolerance.
    pub position: f64,
    /// Velocity tolerance.
    pub velocity: f64,
    /// Acceleration tolerance.
    pub acceleration: f64,
}

/// `control_msgs/msg/JointComponentTolerance`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointComponentTolerance {
    /// Joint name.
    pub joint_name: String,
    /// Which component (`X_AXIS` = 1 ... `ROTATION` = 5).
    pub component: u16,
    /// Position tolerance.
    pub position: f64,
    /// Velocity tolerance.
    pub velocity: f64,
    /// Acceleration tolerance.
    pub acceleration: f64,
}

/// `control_msgs/action/FollowJointTrajectory` goal. Empty tolerances and a
/// zero `goal_time_tolerance` leave the controller's own.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowJointTrajectoryGoal {
    /// The trajectory.
    pub trajectory: JointTrajectory,
    /// Empty.
    pub multi_dof_trajectory: MultiDofJointTrajectory,
    /// Empty.
    pub path_tolerance: Vec<JointTolerance>,
    /// Empty.
    pub component_path_tolerance: Vec<JointComponentTolerance>,
    /// Empty.
    pub goal_tolerance: Vec<JointTolerance>,
    /// Empty.
    pub component_goal_tolerance: Vec<JointComponentTolerance>,
    /// Zero.
    pub goal_time_tolerance: Duration,
}
impl Message for FollowJointTrajectoryGoal {}

/// `control_msgs/action/FollowJointTrajectory` result.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowJointTrajectoryResult {
    /// [`Self::SUCCESSFUL`] or why the goal failed.
    pub error_code: i32,
    /// The controller's description of the error.
    pub error_string: String,
}
impl Message for FollowJointTrajectoryResult {}

impl FollowJointTrajectoryResult {
    /// The goal was executed.
    pub const SUCCESSFUL: i32 = 0;

    /// The name of `code` in the action definition.
    pub fn code_name(code: i32) -> &'static str {
        match code {
            0 => "SUCCESSFUL",
            -1 => "INVALID_GOAL",
            -2 => "INVALID_JOINTS",
            -3 => "OLD_HEADER_TIMESTAMP",
            -4 => "PATH_TOLERANCE_VIOLATED",
            -5 => "GOAL_TOLERANCE_VIOLATED",
            _ => "an unknown code",
        }
    }
}

/// `control_msgs/action/FollowJointTrajectory` feedback (not read: the
/// plant records the joint states instead).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowJointTrajectoryFeedback {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// Desired.
    pub desired: JointTrajectoryPoint,
    /// Actual.
    pub actual: JointTrajectoryPoint,
    /// Error.
    pub error: JointTrajectoryPoint,
    /// Multi-DOF joint names.
    pub multi_dof_joint_names: Vec<String>,
    /// Multi-DOF desired.
    pub multi_dof_desired: MultiDofJointTrajectoryPoint,
    /// Multi-DOF actual.
    pub multi_dof_actual: MultiDofJointTrajectoryPoint,
    /// Multi-DOF error.
    pub multi_dof_error: MultiDofJointTrajectoryPoint,
}
impl Message for FollowJointTrajectoryFeedback {}
