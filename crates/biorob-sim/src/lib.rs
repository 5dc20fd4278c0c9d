//! The BioRob-like elastic 4-joint arm (docs/arm.md §1-2) simulated in Rapier,
//! its PD controller with gravity and stiction compensation, trajectory
//! tracking, and the synthetic putt demonstration with its "original
//! trajectory" (docs/arm.md §3), and arm rollouts for reward-weighted
//! regression ([`rollout`], the paper's Sec. V-B; the experiment itself is
//! assembled by `phasemp-experiment`).
//!
//! Trajectories are `Vec<[f64; 4]>` (one `[f64; 4]` of joint values per
//! sample, joint order 1..4) at a stated rate.
//!
//! ```no_run
//! use biorob_sim::{ArmModel, DemoConfig, TrackOptions, demonstration, track};
//! let model = ArmModel::load_default()?;
//! let demo = demonstration(&DemoConfig::default())?;
//! let executed = track(&model, &demo, &TrackOptions::default())?;
//! assert_eq!(executed.link.len(), 5959);
//! # Ok::<(), biorob_sim::SimError>(())
//! ```

#![warn(missing_docs)]

pub mod arm;
pub mod controller;
pub mod demo;
pub mod desired;
pub mod error;
mod fuse;
pub mod golf;
mod gravity;
pub mod model;
pub mod rollout;
pub mod throw;
pub mod track;

pub use arm::{Arm, ArmState, MotorDrive, SolverSettings};
pub use controller::Compensation;
pub use demo::{DemoConfig, demonstration, original_trajectory};
pub use desired::DesiredTrajectory;
pub use error::SimError;
pub use model::{
    ArmModel, BallParams, ControllerParams, GolfModel, JointParams, Joints, NJ, PutterHead,
    default_model_path,
};
pub use rollout::{
    ArmRollout, ArmRolloutSettings, ArmRun, FlagCounts, RolloutError, executed_crossing, link_matrix,
};
pub use track::{
    Energy, Executed, InitialState, StopCondition, TrackOptions, TrackStatus, equilibrium_motor_angles,
    first_crossing, track, track_until,
};
