//! The ROS 2 plant's tests that need no robot: its options, the limit
//! checks, the points sent and the resampling of what was recorded. The
//! plant over the wire is tested against a fake robot in
//! `tests/python/test_ros2_plant.py`, inside a network namespace of its own.

mod helpers;
mod options;
mod points;
mod safety;
