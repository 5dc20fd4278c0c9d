//! Shared helpers.

use phasemp_ros2::msg::{Header, JointState, Time};

/// The names `a`, `b`, ... as strings.
pub fn names(names: &[&str]) -> Vec<String> {
    names.iter().map(|n| n.to_string()).collect()
}

/// A joint state of `names` at `positions`, stamped `seconds`.
pub fn state(seconds: f64, names: &[&str], positions: &[f64]) -> JointState {
    let nanos = (seconds * 1e9).round() as i64;
    let stamp = Time { sec: (nanos / 1_000_000_000) as i32, nanosec: (nanos % 1_000_000_000) as u32 };
    JointState {
        header: Header { stamp, frame_id: String::new() },
        name: self::names(names),
        position: positions.to_vec(),
        velocity: Vec::new(),
        effort: Vec::new(),
    }
}
