//! The putting task (docs/arm.md §5): a golf ball on a flat green in the
//! arm's Rapier world, struck by the putter head through Rapier's contact,
//! slowed by a constant rolling resistance, and captured by the hole when it
//! passes over it slowly enough.
//!
//! ```no_run
//! use biorob_sim::golf::{GreenSettings, Putt, track_putt};
//! use biorob_sim::{ArmModel, DemoConfig, TrackOptions, demonstration, track};
//! let model = ArmModel::load_default()?;
//! let demo = demonstration(&DemoConfig::default())?;
//! let recording = track(&model, &demo, &TrackOptions::default())?;
//! // The ball lies where the head meets it when joint 1 passes 0.1 rad.
//! let green = GreenSettings { hole_distance: 1.5, ..GreenSettings::default() };
//! let putt = Putt::new(&model, green, &recording.link, recording.rate_hz, 0, 0.1)?;
//! let (_, result) = track_putt(&model, &demo, &TrackOptions::default(), &putt, false)?;
//! println!("holed {}, {:.2} m from the hole", result.holed(), result.final_distance);
//! # Ok::<(), biorob_sim::SimError>(())
//! ```

use nalgebra::{Isometry3, Point3, Vector2, Vector3};
use rapier3d::math::{Pose, Real, Rotation, Vector};
use serde::{Deserialize, Serialize};

use crate::desired::DesiredTrajectory;
use crate::error::SimError;
use crate::model::{ArmModel, BallParams, GolfModel, Joints};
use crate::track::{Executed, TrackOptions, track_in_scene};
use phasemp_core::crossing::CrossingCounter;

mod ball;
pub mod lab;
mod scene;

use scene::PuttScene;

/// The Stimpmeter's release speed, m/s: a green "runs `S` metres" when a
/// ball leaving the Stimpmeter at this speed rolls `S` metres, so its
/// rolling deceleration is `STIMP_SPEED^2 / (2 S)`.
pub const STIMP_SPEED: f64 = 1.83;

/// How far the green reaches behind the ball, m.
pub(crate) const GREEN_BEHIND: f64 = 1.0;

/// Where the hole is and how the green runs. `Default`: a hole 2 m away on
/// a 10-foot green (Stimpmeter 3.05 m) 8 m long and 4 m wide.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GreenSettings {
    /// Distance from the ball to the hole's centre along the putt, m.
    pub hole_distance: f64,
    /// Stimpmeter reading of the green, m.
    pub stimpmeter: f64,
    /// How far the green reaches along the putt from the ball, m (1 m of
    /// green lies behind the ball).
    pub length: f64,
    /// Width of the green across the putt, m (centred on the putt's line).
    pub width: f64,
    /// How long the ball may keep rolling after the desired trajectory
    /// ends, s.
    pub max_roll_time: f64,
}

impl Default for GreenSettings {
    fn default() -> Self {
        GreenSettings { hole_distance: 2.0, stimpmeter: 3.05, length: 8.0, width: 4.0, max_roll_time: 10.0 }
    }
}

impl GreenSettings {
    /// The rolling deceleration `STIMP_SPEED^2 / (2 S)`, m/s^2.
    pub fn deceleration(&self) -> f64 {
        STIMP_SPEED * STIMP_SPEED / (2.0 * self.stimpmeter)
    }

    /// Checks the settings for a hole of radius `hole_radius`.
    pub fn check(&self, hole_radius: f64) -> Result<(), SimError> {
        self.problem(hole_radius).map_err(|(field, m)| SimError::InvalidInput(format!("{field} {m}")))
    }

    /// The first setting out of range for a hole of radius `hole_radius`:
    /// its field name and what is wrong.
    pub fn problem(&self, hole_radius: f64) -> Result<(), (&'static str, String)> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let need = |ok: bool, field: &'static str, m: String| if ok { Ok(()) } else { Err((field, m)) };
        need(
            positive(self.stimpmeter),
            "stimpmeter",
            format!("is {}, expected a distance > 0 m", self.stimpmeter),
        )?;
        need(positive(self.length), "length", format!("is {}, expected a length > 0 m", self.length))?;
        need(positive(self.width), "width", format!("is {}, expected a width > 0 m", self.width))?;
        need(
            positive(self.hole_distance),
            "hole_distance",
            format!("is {}, expected a distance > 0 m", self.hole_distance),
        )?;
        need(
            self.hole_distance + hole_radius <= self.length && 2.0 * hole_radius <= self.width,
            "hole_distance",
            format!(
                "is {} m: the hole (radius {hole_radius} m) lies beyond the green ({} m long, {} m wide)",
                self.hole_distance, self.length, self.width
            ),
        )?;
        need(
            self.max_roll_time.is_finite() && self.max_roll_time >= 0.0,
            "max_roll_time",
            format!("is {}, expected a time >= 0 s", self.max_roll_time),
        )
    }
}

/// Where the ball lies and where the putt goes, in the world frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PuttLayout {
    /// The ball's centre at rest, m.
    pub ball: [f64; 3],
    /// Unit horizontal direction of the putt: the face's normal at impact.
    pub direction: [f64; 2],
    /// The hole's centre on the green, m.
    pub hole: [f64; 2],
    /// When the reference trajectory meets the ball, s.
    pub impact_time: f64,
    /// The head's speed there in the reference trajectory, m/s.
    pub head_speed: f64,
}

/// Everything one putt needs: the model's ball and head, the green, and the
/// layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Putt {
    golf: GolfModel,
    green: GreenSettings,
    layout: PuttLayout,
    /// The model's gravity, m/s^2.
    gravity: [f64; 3],
}

impl Putt {
    /// Places the ball where the putter head's face meets it when `joint`
    /// first crosses `position` in `reference` (link angles at `rate_hz`,
    /// the original trajectory): the crossing becomes the impact. The hole
    /// lies `green.hole_distance` further along the face's normal.
    pub fn new(
        model: &ArmModel,
        green: GreenSettings,
        reference: &[Joints],
        rate_hz: f64,
        joint: usize,
        position: f64,
    ) -> Result<Self, SimError> {
        Self::at_crossing(model, green, reference, rate_hz, joint, position, 1)
    }

    /// As [`Putt::new`], the ball placed at the `n`-th crossing (from 1;
    /// docs/method.md §2.5) of `position` in `reference`.
    pub fn at_crossing(
        model: &ArmModel,
        green: GreenSettings,
        reference: &[Joints],
        rate_hz: f64,
        joint: usize,
        position: f64,
        n: usize,
    ) -> Result<Self, SimError> {
        let golf = golf_of(model)?;
        green.check(golf.ball.hole_diameter / 2.0)?;
        if joint >= reference.first().map_or(0, |q| q.len()) {
            return Err(SimError::InvalidInput(format!("joint {} is not a joint of the arm", joint + 1)));
        }
        let mut counter =
            CrossingCounter::new(position, n).map_err(|e| SimError::InvalidInput(e.to_string()))?;
        let t = reference.iter().find_map(|q| counter.push(q[joint])).ok_or_else(|| {
            let times =
                if n == 1 { "never crosses".to_string() } else { format!("crosses fewer than {n} times") };
            SimError::InvalidInput(format!(
                "the reference trajectory {times} {position} rad with joint {}",
                joint + 1
            ))
        })?;
        let (a, b) = (reference[t], reference[t + 1]);
        let u = (position - a[joint]) / (b[joint] - a[joint]);
        let at = |u: f64| -> Joints { std::array::from_fn(|j| a[j] + (b[j] - a[j]) * u) };
        let head = |q: &Joints| model.putter_head_pose(q).expect("a model with a golf part");
        let (pose, next) = (head(&at(u)), head(&b));
        let velocity = (next.translation.vector - head(&a).translation.vector) * rate_hz;
        let layout = layout_at(&golf, &green, &pose, &velocity)?;
        let layout = PuttLayout { impact_time: (t as f64 + u) / rate_hz, ..layout };
        Ok(Putt { golf, green, layout, gravity: model.gravity() })
    }

    /// A putt with the ball at rest at `ball` (horizontal position, m) on
    /// the green, putted along `direction` (normalized here) towards a hole
    /// `green.hole_distance` away; for checks without the arm
    /// ([`lab::BallLab`]).
    pub fn from_layout(
        model: &ArmModel,
        green: GreenSettings,
        ball: [f64; 2],
        direction: [f64; 2],
    ) -> Result<Self, SimError> {
        let golf = golf_of(model)?;
        green.check(golf.ball.hole_diameter / 2.0)?;
        let norm = direction[0].hypot(direction[1]);
        if !(norm.is_finite() && norm > 0.0) {
            return Err(SimError::InvalidInput(
                "the putt direction must be a non-zero horizontal vector".into(),
            ));
        }
        let d = [direction[0] / norm, direction[1] / norm];
        let layout = PuttLayout {
            ball: [ball[0], ball[1], golf.ball.radius],
            direction: d,
            hole: [ball[0] + green.hole_distance * d[0], ball[1] + green.hole_distance * d[1]],
            impact_time: 0.0,
            head_speed: 0.0,
        };
        Ok(Putt { golf, green, layout, gravity: model.gravity() })
    }

    /// The same putt with the hole (and the green) turned about the ball to
    /// the line `result`'s ball travelled along, e.g. the original putt's:
    /// the face's normal is only where a square strike would send it.
    /// Unchanged if that ball moved less than a centimetre.
    pub fn aimed_along(&self, result: &PuttResult) -> Self {
        let Some(aim) = result.aim_error else { return self.clone() };
        let [dx, dy] = self.layout.direction;
        let (s, c) = aim.sin_cos();
        let d = [c * dx - s * dy, s * dx + c * dy];
        let b = self.layout.ball;
        let distance = self.green.hole_distance;
        let layout = PuttLayout {
            direction: d,
            hole: [b[0] + distance * d[0], b[1] + distance * d[1]],
            ..self.layout.clone()
        };
        Putt { layout, ..self.clone() }
    }

    /// The layout.
    pub fn layout(&self) -> &PuttLayout {
        &self.layout
    }

    /// The green.
    pub fn green(&self) -> &GreenSettings {
        &self.green
    }

    /// The ball and hole.
    pub fn ball(&self) -> &BallParams {
        &self.golf.ball
    }

    /// The capture speed of a ball whose path passes `offset` metres from
    /// the hole's centre (docs/arm.md §5): the centred capture speed scaled
    /// by the chord it crosses, `v_c sqrt(1 - (offset / R)^2)`, 0 outside.
    pub fn capture_speed(&self, offset: f64) -> f64 {
        let r = self.golf.ball.hole_diameter / 2.0;
        let f = 1.0 - (offset / r).powi(2);
        if f > 0.0 { self.golf.ball.capture_speed * f.sqrt() } else { 0.0 }
    }

    /// How far a ball launched at `speed` m/s without spin travels
    /// (docs/arm.md §5, the warm start): it skids until friction `mu m g`
    /// has spun it up, at `t* = v0 / (7/2 mu g)` with `v1 = v0 - (mu g + a)
    /// t*`, then rolls `v1^2 / (2 a)`: `c v0^2` in all, for the constant
    /// `c` of [`Putt::sliding_coefficient`].
    pub fn sliding_distance(&self, speed: f64) -> f64 {
        self.sliding_coefficient() * speed * speed
    }

    /// The launch speed, m/s, that sends a ball without spin `distance`
    /// metres: `sqrt(distance / c)` (the inverse of
    /// [`Putt::sliding_distance`]).
    pub fn launch_speed_for(&self, distance: f64) -> f64 {
        (distance.max(0.0) / self.sliding_coefficient()).sqrt()
    }

    /// `c` with `d = c v0^2` for a ball launched without spin:
    /// `(1 - (mu g + a) / (7 mu g)) / (7/2 mu g) + ((5/2 mu g - a) / (7/2
    /// mu g))^2 / (2 a)`.
    fn sliding_coefficient(&self) -> f64 {
        let a = self.green.deceleration();
        let mu_g = self.golf.ball.green_friction * self.gravity[2].abs();
        let skid = (1.0 - (mu_g + a) / (7.0 * mu_g)) / (3.5 * mu_g);
        let roll = ((2.5 * mu_g - a) / (3.5 * mu_g)).powi(2) / (2.0 * a);
        skid + roll
    }

    /// The head speed, m/s, at which a head of `head_mass` kg launches the
    /// ball at `ball_speed`: a central strike with restitution `e` gives the
    /// ball `(1 + e) M / (M + m)` times the head's speed.
    pub fn head_speed_for(&self, ball_speed: f64, head_mass: f64) -> f64 {
        let (m, e) = (self.golf.ball.mass, self.golf.ball.restitution);
        ball_speed * (head_mass + m) / ((1.0 + e) * head_mass)
    }

    /// The head mass, kg, that a strike launching the ball at `ratio` times
    /// the head's speed implies: `M = m k / (1 + e - k)`, the inverse of
    /// [`Putt::head_speed_for`]'s ratio (`None` for a ratio no free head
    /// gives, `k >= 1 + e`: the arm behind the head pushes on).
    pub fn effective_head_mass(&self, ratio: f64) -> Option<f64> {
        let (m, e) = (self.golf.ball.mass, self.golf.ball.restitution);
        (ratio > 0.0 && ratio < 1.0 + e).then(|| m * ratio / (1.0 + e - ratio))
    }

    /// `p` in the putt's frame: along the putt from the ball, and across it
    /// (positive to the left), m.
    pub fn along_across(&self, p: [f64; 2]) -> (f64, f64) {
        let (b, d) = (self.layout.ball, self.layout.direction);
        let (dx, dy) = (p[0] - b[0], p[1] - b[1]);
        (dx * d[0] + dy * d[1], -dx * d[1] + dy * d[0])
    }
}

fn golf_of(model: &ArmModel) -> Result<GolfModel, SimError> {
    model.golf().cloned().ok_or_else(|| {
        SimError::model(model.path(), "putts need a putter_head geom and the ball_* and hole_* numerics")
    })
}

/// The ball against the head's face at `pose` (moving with `velocity`),
/// resting on the green, and the hole along the face's normal.
fn layout_at(
    golf: &GolfModel,
    green: &GreenSettings,
    pose: &Isometry3<f64>,
    velocity: &Vector3<f64>,
) -> Result<PuttLayout, SimError> {
    let [hx, hy, hz] = golf.head.half_extents;
    let r = golf.ball.radius;
    let mut normal = pose.rotation * Vector3::y();
    if normal.dot(velocity) < 0.0 {
        normal = -normal;
    }
    let flat = Vector2::new(normal.x, normal.y);
    if flat.norm() < 0.5 || velocity.norm() == 0.0 {
        return Err(SimError::InvalidInput(
            "the putter face is not moving across the green at the impact".into(),
        ));
    }
    let d = flat.normalize();
    let c = pose.translation.vector;
    let ball = Vector3::new(c.x + (hy + r) * d.x, c.y + (hy + r) * d.y, r);
    let local = pose.inverse() * Point3::from(ball);
    if local.x.abs() > hx || local.z.abs() > hz {
        return Err(SimError::InvalidInput(format!(
            "the putter face misses the ball at the impact: its centre passes {:.3} m above the green, the ball's at {r:.3} m",
            c.z
        )));
    }
    let hole = [ball.x + green.hole_distance * d.x, ball.y + green.hole_distance * d.y];
    Ok(PuttLayout {
        ball: [ball.x, ball.y, ball.z],
        direction: [d.x, d.y],
        hole,
        impact_time: 0.0,
        head_speed: velocity.norm(),
    })
}

/// How a putt ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PuttEnd {
    /// The ball dropped into the hole.
    Holed,
    /// The ball came to rest on the green.
    Stopped,
    /// The ball's centre left the green.
    LeftGreen,
    /// The putter never touched the ball.
    NotStruck,
    /// The ball still rolled when the rollout's time ran out.
    StillRolling,
    /// The ball's state stopped being finite.
    NonFinite,
}

/// What one putt did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PuttResult {
    /// How it ended.
    pub end: PuttEnd,
    /// Where the ball's centre ended (where it dropped, if holed), m.
    pub final_position: [f64; 3],
    /// Horizontal distance from the ball's centre to the hole's centre, m;
    /// 0 when holed.
    pub final_distance: f64,
    /// Signed angle from the putt's line to the ball's travel (positive to
    /// the left), rad; `None` if the ball moved less than a centimetre.
    pub aim_error: Option<f64>,
    /// When the head first touched the ball, s.
    pub impact_time: Option<f64>,
    /// The ball's largest horizontal speed, m/s.
    pub launch_speed: f64,
    /// The ball's centre at every sensor sample: time (s), x, y, z (m).
    pub path: Vec<[f64; 4]>,
}

impl PuttResult {
    /// True if the ball dropped.
    pub fn holed(&self) -> bool {
        self.end == PuttEnd::Holed
    }

    /// The putt reward: 1 when holed, else `exp(-beta_distance d)` for the
    /// final distance `d` to the hole (docs/arm.md §5).
    pub fn reward(&self, beta_distance: f64) -> f64 {
        if self.holed() { 1.0 } else { (-beta_distance * self.final_distance).exp() }
    }
}

/// Tracks `desired` with the ball on the green: the rollout ends once the
/// ball has stopped, dropped or left the green, and, with
/// `full_movement`, not before the desired trajectory is over (its energy
/// is then that of the whole movement). `opts.extra_time` is replaced by
/// the green's `max_roll_time`.
pub fn track_putt(
    model: &ArmModel,
    desired: &DesiredTrajectory,
    opts: &TrackOptions,
    putt: &Putt,
    full_movement: bool,
) -> Result<(Executed, PuttResult), SimError> {
    let opts = TrackOptions { extra_time: putt.green.max_roll_time, ..opts.clone() };
    let mut scene = PuttScene::new(model, putt, full_movement);
    let executed = track_in_scene(model, desired, &opts, &mut scene, |_| false)?;
    Ok((executed, scene.finish()))
}

fn to_pose(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    let rotation = Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real);
    Pose::from_parts(Vector::new(t.x as Real, t.y as Real, t.z as Real), rotation)
}
