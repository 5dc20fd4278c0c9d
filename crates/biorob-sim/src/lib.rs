//! The BioRob-like elastic 4-joint arm (SPEC section 4) simulated in Rapier,
//! its PD controller with gravity and stiction compensation, trajectory
//! tracking, and the synthetic putt demonstration with its "original
//! trajectory" (SPEC section 5).

pub mod arm;
pub mod error;
mod gravity;
pub mod model;

pub use arm::{Arm, ArmState, MotorDrive, SolverSettings};
pub use error::SimError;
pub use model::{ArmModel, ControllerParams, JointParams, Joints, NJ, default_model_path};
