//! phasemp's ROS 2 plant, `rollout.kind = "ros2"`: every rollout executed
//! on a robot arm through the FollowJointTrajectory action of its
//! trajectory controller, and measured on the joint states the robot
//! published meanwhile (docs/robot.md).
//!
//! It speaks ROS 2 with ros2-client on RustDDS, so nothing of ROS needs to
//! be installed; the action's services are laid out as the robot's
//! middleware lays them out (`rollout.options.rmw`: rmw_cyclonedds or
//! rmw_fastrtps). It is a crate of its own so that the Python
//! package does not link a DDS implementation; the command registers it
//! with [`register`].
//!
//! Each rollout ([`plant`]): the trajectory is checked against the joint
//! limits ([`safety`]) and sent as points at a chosen rate ([`points`]);
//! the robot moves to its start pose, settles, executes it, and the joint
//! states it published meanwhile, by `header.stamp`, are resampled to a
//! regular grid and measured ([`robot`]). The messages are [`msg`], the
//! settings [`options`].

pub mod msg;
pub mod options;
pub mod plant;
pub mod points;
pub mod robot;
pub mod safety;

use phasemp_experiment::registry::Registry;

/// The plant's `rollout.kind`.
pub const KIND: &str = "ros2";

/// `registry` and the ROS 2 plant.
pub fn register(registry: Registry) -> Registry {
    registry.with_plant(KIND, plant::build)
}
