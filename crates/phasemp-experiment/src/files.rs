//! The names of the files in a run's directory.

/// Machine-readable summary.
pub const SUMMARY: &str = "summary.json";
/// Per-iteration history.
pub const HISTORY: &str = "history.csv";
/// The demonstration as used (selected joints, robot rate).
pub const ORIGINAL: &str = "original";
/// The optimized trajectory decompressed to the robot rate.
pub const OPTIMIZED: &str = "optimized";
/// The optimized movement as the robot takes it: `goal.mcap` (one
/// `trajectory_msgs/msg/JointTrajectory`) and `goal.yaml` (the goal of
/// `ros2 action send_goal`), see [`crate::goal`].
pub const GOAL: &str = "goal";
/// Phase before and after, `curve,time,z`.
pub const PHASE: &str = "phase.csv";
/// Executing plants: the optimized trajectory as the plant executed it
/// (the MCAP adds the plant's channels and the extensions' topics).
pub const EXECUTED_OPTIMIZED: &str = "executed_optimized";
/// Executing plants: the initial policy mean `mu_0` (the primitive's
/// reproduction of the original) as the plant executed it.
pub const EXECUTED_INITIAL: &str = "executed_initial";

/// The iteration records' file inside a run's working directory.
pub const RECORDS: &str = "records.jsonl";

/// Checkpoint file name inside a run's working directory.
pub const CHECKPOINT: &str = "checkpoint.json";
/// Resolved config file name inside a run directory.
pub const CONFIG: &str = "config.toml";
