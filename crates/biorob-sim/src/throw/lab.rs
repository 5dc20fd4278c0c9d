//! The flight without the arm: the ball launched by hand from a point with
//! a velocity, in the same Rapier world and at the same step as a throw's
//! flight, to check it against the closed-form projectile.
//!
//! ```no_run
//! use biorob_sim::ArmModel;
//! use biorob_sim::throw::{Throw, ThrowSettings, lab::launch};
//! let model = ArmModel::load_default()?;
//! let throw = Throw::new(&model, ThrowSettings::default())?;
//! let flight = launch(&throw, [0.0, 0.0, 0.5], [2.0, 0.0, 1.0]);
//! // z = z0 + v_z t - g t^2 / 2 reaches the landing height at t, x = v_x t.
//! println!("landed at {:?}", flight.landing);
//! # Ok::<(), biorob_sim::SimError>(())
//! ```

use super::{Flight, Release, Throw, flight};

/// The flight of `throw`'s ball released at `position` (m) with
/// `velocity` (m/s) at time 0.
pub fn launch(throw: &Throw, position: [f64; 3], velocity: [f64; 3]) -> Flight {
    flight::fly(throw, Release { time: 0.0, position, velocity })
}
