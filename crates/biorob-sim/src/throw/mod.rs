//! The throwing task (docs/arm.md §6): the ball sits at the end of the
//! club (the putter head's centre, on the arm's last link) and is released
//! when the joint of interest passes the release position; from then it
//! flies under gravity in a Rapier world of its own until its centre comes
//! down to the floor's height plus its radius: where it lands. The target
//! is on the floor, measured from the release point's foot.
//!
//! ```no_run
//! use biorob_sim::throw::{Throw, ThrowSettings, track_throw};
//! use biorob_sim::{ArmModel, DemoConfig, TrackOptions, demonstration};
//! let model = ArmModel::load_default()?;
//! let demo = demonstration(&DemoConfig::default())?;
//! // Released when joint 1 passes -0.1 rad, aimed at a point 1.5 m along
//! // the line the release sends the ball.
//! let settings = ThrowSettings { joint: 0, position: -0.1, ..ThrowSettings::default() };
//! let throw = Throw::new(&model, settings)?;
//! let (_, flight) = track_throw(&model, &demo, &TrackOptions::default(), &throw, false)?;
//! let throw = throw.aimed_along(&flight, 0.4, 0.0);
//! # Ok::<(), biorob_sim::SimError>(())
//! ```

use serde::{Deserialize, Serialize};

use crate::desired::DesiredTrajectory;
use crate::error::SimError;
use crate::model::{ArmModel, BallParams, NJ};
use crate::track::{Executed, TrackOptions, track_in_scene};

mod flight;
pub mod lab;
mod scene;

use scene::ThrowScene;

/// When the ball is released, where the floor is and how long the ball
/// may fly. `Default`: at the first crossing of 0.1 rad by joint 1 (the
/// forward swing of the shipped putt, the club's end rising), onto a floor
/// 1 m below the green's plane (the putter head never rises 4 cm above the
/// green: onto the green the ball would drop within 3 cm), up to 3 s of
/// flight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThrowSettings {
    /// The joint whose crossing releases the ball, 0-based.
    pub joint: usize,
    /// The release position of that joint, rad.
    pub position: f64,
    /// Which crossing releases it (from 1; docs/method.md §2.5).
    pub crossing: usize,
    /// The floor's height in the world frame, m (the green's plane is 0).
    pub floor_height: f64,
    /// How long the ball may fly before the throw counts as not landed, s.
    pub max_flight_time: f64,
}

/// The longest flight a throw may be given, s: a ball thrown at 100 m/s
/// lands within 21 s on level ground; the flight is sampled every physics
/// step until then.
pub const MAX_FLIGHT_TIME: f64 = 60.0;

impl Default for ThrowSettings {
    fn default() -> Self {
        ThrowSettings { joint: 0, position: 0.1, crossing: 1, floor_height: -1.0, max_flight_time: 3.0 }
    }
}

impl ThrowSettings {
    /// The first setting out of range: its field name and what is wrong.
    pub fn problem(&self) -> Result<(), (&'static str, String)> {
        if self.joint >= NJ {
            return Err((
                "joint",
                format!("is {}, expected a joint of the arm (0 to {})", self.joint, NJ - 1),
            ));
        }
        if !self.position.is_finite() {
            return Err(("position", format!("is {}, expected a finite angle", self.position)));
        }
        if self.crossing == 0 {
            return Err(("crossing", "is 0, expected a crossing number from 1".into()));
        }
        if !self.floor_height.is_finite() {
            return Err(("floor_height", format!("is {}, expected a finite height in m", self.floor_height)));
        }
        if !(self.max_flight_time.is_finite() && self.max_flight_time > 0.0) {
            return Err(("max_flight_time", format!("is {}, expected a time > 0 s", self.max_flight_time)));
        }
        // The flight is sampled every step until it lands or this time runs out.
        if self.max_flight_time > MAX_FLIGHT_TIME {
            let message = format!("is {} s, expected at most {MAX_FLIGHT_TIME} s", self.max_flight_time);
            return Err(("max_flight_time", message));
        }
        Ok(())
    }
}

/// Where the throw is aimed, in the world frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThrowLayout {
    /// The release point the target is measured from, m.
    pub origin: [f64; 3],
    /// Unit horizontal direction of the throw's line.
    pub direction: [f64; 2],
    /// The target on the floor, m.
    pub target: [f64; 2],
}

/// Everything one throw needs: the model's ball, the release, the target.
#[derive(Clone, Debug, PartialEq)]
pub struct Throw {
    ball: BallParams,
    settings: ThrowSettings,
    layout: ThrowLayout,
    gravity: [f64; 3],
    dt: f64,
}

impl Throw {
    /// A throw of the model's ball released as `settings` say, aimed at
    /// the point under the head at the start until [`Throw::aimed_along`]
    /// places the target.
    pub fn new(model: &ArmModel, settings: ThrowSettings) -> Result<Self, SimError> {
        let golf = model.golf().ok_or_else(|| {
            SimError::model(model.path(), "throws need a putter_head geom and the ball_* numerics")
        })?;
        settings.problem().map_err(|(field, m)| SimError::InvalidInput(format!("{field} {m}")))?;
        let layout = ThrowLayout { origin: [0.0; 3], direction: [1.0, 0.0], target: [0.0, 0.0] };
        Ok(Throw {
            ball: golf.ball.clone(),
            settings,
            layout,
            gravity: model.gravity(),
            dt: model.timestep(),
        })
    }

    /// The same throw with the target `distance` m from `flight`'s release
    /// point (on the floor, below it) along the horizontal direction the
    /// ball left in, and `lateral` m to the left of that line. Unchanged if
    /// the ball was not released or left straight up.
    pub fn aimed_along(&self, flight: &Flight, distance: f64, lateral: f64) -> Self {
        let Some(release) = &flight.release else { return self.clone() };
        let [vx, vy, _] = release.velocity;
        let norm = vx.hypot(vy);
        if !(norm.is_finite() && norm > 0.0) {
            return self.clone();
        }
        let d = [vx / norm, vy / norm];
        let o = release.position;
        let target = [o[0] + distance * d[0] - lateral * d[1], o[1] + distance * d[1] + lateral * d[0]];
        Throw { layout: ThrowLayout { origin: o, direction: d, target }, ..self.clone() }
    }

    /// The layout.
    pub fn layout(&self) -> &ThrowLayout {
        &self.layout
    }

    /// The release settings.
    pub fn settings(&self) -> &ThrowSettings {
        &self.settings
    }

    /// The ball.
    pub fn ball(&self) -> &BallParams {
        &self.ball
    }

    /// The height of the ball's centre when it lands, m.
    pub fn landing_height(&self) -> f64 {
        self.settings.floor_height + self.ball.radius
    }

    /// The horizontal distance from `p` to the target, m.
    pub fn distance_to_target(&self, p: [f64; 3]) -> f64 {
        let t = self.layout.target;
        (p[0] - t[0]).hypot(p[1] - t[1])
    }
}

/// The ball as it left the club.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Release {
    /// When, s.
    pub time: f64,
    /// Its centre, m.
    pub position: [f64; 3],
    /// Its velocity: the club end's, m/s.
    pub velocity: [f64; 3],
}

/// How a throw ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlightEnd {
    /// The ball came down to the floor.
    Landed,
    /// The joint never passed the release position: the ball stayed on the club.
    NotReleased,
    /// The ball was still in the air when its flight time ran out.
    StillFlying,
    /// The ball's state stopped being finite.
    NonFinite,
}

/// What one throw did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Flight {
    /// How it ended.
    pub end: FlightEnd,
    /// The release, if the ball left the club.
    pub release: Option<Release>,
    /// Where the ball's centre landed (at the landing height), m.
    pub landing: Option<[f64; 3]>,
    /// When it landed, s.
    pub landing_time: Option<f64>,
    /// Horizontal distance from the landing point to the target, m;
    /// infinite when it did not land.
    pub distance: f64,
    /// The ball's centre from the release to the landing, every physics
    /// step: time (s), x, y, z (m).
    pub path: Vec<[f64; 4]>,
}

impl Flight {
    /// A throw whose ball never left the club.
    pub(crate) fn not_released() -> Self {
        Flight {
            end: FlightEnd::NotReleased,
            release: None,
            landing: None,
            landing_time: None,
            distance: f64::INFINITY,
            path: Vec::new(),
        }
    }

    /// True if the ball landed.
    pub fn landed(&self) -> bool {
        self.end == FlightEnd::Landed
    }

    /// The throw reward `exp(-beta_distance d)` of the landing point's
    /// distance `d` to the target; 0 when the ball did not land.
    pub fn reward(&self, beta_distance: f64) -> f64 {
        if self.landed() { (-beta_distance * self.distance).exp() } else { 0.0 }
    }
}

/// Tracks `desired` with the ball at the end of the club: it is released
/// when the joint passes the release position and flies to its landing.
/// The rollout ends at the release, or with `full_movement` not before
/// the desired trajectory is over (its energy is then that of the whole
/// movement); a ball never released ends it with the movement.
pub fn track_throw(
    model: &ArmModel,
    desired: &DesiredTrajectory,
    opts: &TrackOptions,
    throw: &Throw,
    full_movement: bool,
) -> Result<(Executed, Flight), SimError> {
    let mut scene = ThrowScene::new(model, throw, full_movement);
    let executed = track_in_scene(model, desired, opts, &mut scene, |_| false)?;
    Ok((executed, scene.finish()))
}
