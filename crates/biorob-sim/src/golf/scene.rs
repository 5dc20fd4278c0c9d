//! The ball and green in the arm's world, the head's box on the link that
//! carries it: a [`Scene`] for the tracker.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::ColliderHandle;

use super::Putt;
use super::ball::{BallOnGreen, BallWorld, State};
use crate::arm::Arm;
use crate::error::SimError;
use crate::model::ArmModel;
use crate::track::Scene;

/// The ball is released (simulated) once the head's box comes this close, m.
const APPROACH: f64 = 0.02;
/// After the strike, the ball rolls on in a world of its own once it is
/// this far from the head's box, out of contact, m.
const SEPARATED: f64 = 0.05;

/// A putt executed by the arm. The ball is held fixed until the head comes
/// near, is simulated with the arm through the strike, and rolls on in a
/// world of its own once clear of the head (the arm then no longer touches
/// it, and a rollout without an energy term need not simulate the arm).
pub(super) struct PuttScene<'a> {
    model: &'a ArmModel,
    putt: &'a Putt,
    full_movement: bool,
    ball: Option<BallOnGreen<'a>>,
    head: Option<ColliderHandle>,
    alone: Option<BallWorld>,
    desired_end: f64,
    dt: f64,
    time: f64,
    rate: f64,
    samples: usize,
}

impl<'a> PuttScene<'a> {
    pub fn new(model: &'a ArmModel, putt: &'a Putt, full_movement: bool) -> Self {
        PuttScene {
            model,
            putt,
            full_movement,
            ball: None,
            head: None,
            alone: None,
            desired_end: 0.0,
            dt: model.timestep(),
            time: 0.0,
            rate: model.controller.sensor_rate_hz,
            samples: 0,
        }
    }

    /// What the putt did, after rolling the ball on to its end if the
    /// rollout stopped first.
    pub fn finish(mut self) -> super::PuttResult {
        let end = self.desired_end + self.putt.green().max_roll_time;
        let mut ball = self.ball.take().expect("attached");
        if let Some(world) = &mut self.alone {
            while !ball.done() && self.time + self.dt <= end + 1e-9 {
                let t0 = self.time;
                roll_alone(&mut ball, world, self.dt, t0 + self.dt);
                self.time = t0 + self.dt;
                while (self.samples as f64) / self.rate <= self.time + 1e-12 {
                    let t = self.samples as f64 / self.rate;
                    ball.sample(t, ((t - t0) / self.dt).clamp(0.0, 1.0));
                    self.samples += 1;
                }
            }
            if ball.done() {
                // One sample more, at rest where it ended.
                ball.sample(self.samples as f64 / self.rate, 1.0);
            }
        }
        ball.result()
    }

    /// The gap between the head's box and the ball, from the arm's link
    /// angles.
    fn gap(&self, arm: &Arm, centre: &Vector3<f64>) -> f64 {
        let golf = &self.putt.golf;
        let pose = self.model.putter_head_pose(&arm.state().q).expect("a Putt has a golf model");
        box_sphere_gap(&pose, golf.head.half_extents, centre, golf.ball.radius)
    }
}

/// One step of the ball in its own world (none once its putt has ended).
fn roll_alone(ball: &mut BallOnGreen, world: &mut BallWorld, dt: f64, t: f64) {
    if ball.done() {
        return;
    }
    ball.before_step(&mut world.bodies);
    world.step(dt);
    ball.after_step(&mut world.bodies, false, t);
}

impl<'a> Scene for PuttScene<'a> {
    fn attach(&mut self, arm: &mut Arm, desired_end: f64) -> Result<(), SimError> {
        self.desired_end = desired_end;
        let centre = Vector3::from(self.putt.layout().ball);
        let gap = self.gap(arm, &centre);
        if gap <= 0.0 {
            return Err(SimError::InvalidInput(format!(
                "the ball starts inside the putter head ({:.1} mm of overlap at the start pose)",
                -gap * 1e3
            )));
        }
        let link = arm.link_body(self.putt.golf.head.link);
        let dt = arm.timestep();
        let (bodies, colliders) = arm.world_mut();
        self.ball = Some(BallOnGreen::insert(bodies, colliders, self.putt, dt));
        let head = BallOnGreen::head_collider(self.putt).enabled(false);
        self.head = Some(colliders.insert_with_parent(head, link, bodies));
        Ok(())
    }

    fn before_step(&mut self, arm: &mut Arm) {
        if self.alone.is_some() {
            return;
        }
        let centre = self.ball.as_ref().expect("attached").centre();
        let near = self.gap(arm, &centre) < APPROACH;
        let released = self.ball.as_ref().expect("attached").released(arm.world_mut().0);
        // From the release on, the links take Rapier steps of one physics
        // step, like the ball: the link step in progress ends before the
        // ball moves.
        arm.step_links_every_step(released || near);
        let head = self.head.expect("attached");
        let (bodies, colliders) = arm.world_mut();
        let ball = self.ball.as_mut().expect("attached");
        if !released && near {
            ball.release(bodies);
            colliders[head].set_enabled(true);
        }
        ball.before_step(bodies);
    }

    fn after_step(&mut self, arm: &mut Arm, t: f64) {
        self.time = t;
        if let Some(world) = &mut self.alone {
            return roll_alone(self.ball.as_mut().expect("attached"), world, self.dt, t);
        }
        let head = self.head.expect("attached");
        let ball = self.ball.as_ref().expect("attached");
        if !ball.released(arm.world_mut().0) {
            return;
        }
        let touching = arm.touching(head, ball.collider);
        let ball = self.ball.as_mut().expect("attached");
        ball.after_step(arm.world_mut().0, touching, t);
        let centre = ball.centre();
        let struck = ball.state == State::Rolling;
        if struck && !touching && self.gap(arm, &centre) > SEPARATED {
            let mut world = BallWorld::new(self.putt);
            let (bodies, colliders) = arm.world_mut();
            let ball = self.ball.as_mut().expect("attached");
            ball.move_to(bodies, &mut world);
            colliders[head].set_enabled(false);
            self.alone = Some(world);
            arm.step_links_every_step(false);
        }
    }

    fn sample(&mut self, t: f64, u: f64) {
        if let Some(ball) = &mut self.ball {
            ball.sample(t, u);
            self.samples += 1;
        }
    }

    fn finished(&self, t: f64) -> bool {
        let ball_done = match self.ball.as_ref().map(|b| b.state) {
            Some(State::Done(_)) => true,
            Some(State::Resting) => t >= self.desired_end,
            // Rolling alone: the rest of the roll needs no arm.
            _ => self.alone.is_some(),
        };
        ball_done && (!self.full_movement || t >= self.desired_end)
    }
}

/// Distance between a box (half extents `half`, at `pose`) and a sphere;
/// negative when they overlap.
pub(super) fn box_sphere_gap(
    pose: &Isometry3<f64>,
    half: [f64; 3],
    centre: &Vector3<f64>,
    radius: f64,
) -> f64 {
    let local = pose.inverse() * Point3::from(*centre);
    let outside = Vector3::from_fn(|i, _| (local[i].abs() - half[i]).max(0.0));
    if outside.norm() > 0.0 {
        outside.norm() - radius
    } else {
        let depth = (0..3).map(|i| half[i] - local[i].abs()).fold(f64::INFINITY, f64::min);
        -depth - radius
    }
}
