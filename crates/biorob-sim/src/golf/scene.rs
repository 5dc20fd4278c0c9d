//! The ball and green in the arm's world, the head's box on the link that
//! carries it: a [`Scene`] for the tracker.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::ColliderHandle;

use super::Putt;
use super::ball::{BallOnGreen, State};
use crate::arm::Arm;
use crate::error::SimError;
use crate::model::ArmModel;
use crate::track::Scene;

/// A putt executed by the arm.
pub(super) struct PuttScene<'a> {
    model: &'a ArmModel,
    putt: &'a Putt,
    full_movement: bool,
    ball: Option<BallOnGreen<'a>>,
    head: Option<ColliderHandle>,
    desired_end: f64,
}

impl<'a> PuttScene<'a> {
    pub fn new(model: &'a ArmModel, putt: &'a Putt, full_movement: bool) -> Self {
        PuttScene { model, putt, full_movement, ball: None, head: None, desired_end: 0.0 }
    }

    pub fn result(&self) -> super::PuttResult {
        self.ball.as_ref().expect("attached").result()
    }

    fn touching(&self, arm: &Arm) -> bool {
        let (ball, head) = (self.ball.as_ref().expect("attached"), self.head.expect("attached"));
        arm.touching(head, ball.collider)
    }
}

impl<'a> Scene for PuttScene<'a> {
    fn attach(&mut self, arm: &mut Arm, desired_end: f64) -> Result<(), SimError> {
        self.desired_end = desired_end;
        let golf = &self.putt.golf;
        let head_pose = self.model.putter_head_pose(&arm.state().q).expect("a Putt has a golf model");
        let centre = Vector3::from(self.putt.layout().ball);
        let gap = box_sphere_gap(&head_pose, golf.head.half_extents, &centre, golf.ball.radius);
        if gap <= 0.0 {
            return Err(SimError::InvalidInput(format!(
                "the ball starts inside the putter head ({:.1} mm of overlap at the start pose)",
                -gap * 1e3
            )));
        }
        let link = arm.link_body(golf.head.link);
        let dt = arm.timestep();
        let (bodies, colliders) = arm.world_mut();
        self.ball = Some(BallOnGreen::insert(bodies, colliders, self.putt, dt));
        self.head = Some(colliders.insert_with_parent(BallOnGreen::head_collider(self.putt), link, bodies));
        Ok(())
    }

    fn before_step(&mut self, arm: &mut Arm) {
        let ball = self.ball.as_ref().expect("attached");
        ball.before_step(arm.world_mut().0);
    }

    fn after_step(&mut self, arm: &mut Arm, t: f64) {
        let touching = self.touching(arm);
        let ball = self.ball.as_mut().expect("attached");
        ball.after_step(arm.world_mut().0, touching, t);
    }

    fn sample(&mut self, t: f64, u: f64) {
        if let Some(ball) = &mut self.ball {
            ball.sample(t, u);
        }
    }

    fn finished(&self, t: f64) -> bool {
        let ball_done = match self.ball.as_ref().map(|b| b.state) {
            Some(State::Done(_)) => true,
            Some(State::Resting) => t >= self.desired_end,
            _ => false,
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
