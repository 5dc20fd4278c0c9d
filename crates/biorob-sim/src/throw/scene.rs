//! The ball on the club until the release: a [`Scene`] for the tracker.

use phasemp_core::crossing::CrossingCounter;
use rapier3d::prelude::{Real, Vector};

use super::{Flight, Release, Throw, flight};
use crate::arm::Arm;
use crate::error::SimError;
use crate::model::ArmModel;
use crate::track::Scene;

/// A throw executed by the arm. The ball moves with the head's centre and
/// is not simulated until the joint passes the release position; at the
/// end of that physics step it leaves with the velocity the link carrying
/// the head has at that point, and flies on alone.
pub(super) struct ThrowScene<'a> {
    model: &'a ArmModel,
    throw: &'a Throw,
    full_movement: bool,
    counter: Option<CrossingCounter>,
    flight: Option<Flight>,
    desired_end: f64,
}

impl<'a> ThrowScene<'a> {
    pub fn new(model: &'a ArmModel, throw: &'a Throw, full_movement: bool) -> Self {
        ThrowScene { model, throw, full_movement, counter: None, flight: None, desired_end: 0.0 }
    }

    /// What the throw did.
    pub fn finish(self) -> Flight {
        self.flight.unwrap_or_else(Flight::not_released)
    }

    /// The ball as it leaves the club now: the head's centre and the
    /// velocity of that point of the link's Rapier body. The body's
    /// velocity is the one the step integrated, at the release instant; a
    /// finite difference of the head's positions would be the mean over a
    /// step, half a step late, and on this arm the links take Rapier steps
    /// of 2 ms while the rotors take 1 ms ones.
    fn release(&self, arm: &mut Arm, t: f64) -> Release {
        // The link step in progress ends here, so that Rapier's bodies are
        // where the arm is now.
        arm.step_links_every_step(true);
        arm.step_links_every_step(false);
        let golf = self.model.golf().expect("a Throw has a golf model");
        let pose = self.model.putter_head_pose(&arm.state().q).expect("a Throw has a golf model");
        let p = pose.translation.vector;
        let body = arm.link_body(golf.head.link);
        let (bodies, _) = arm.world_mut();
        let v = bodies[body].velocity_at_point(Vector::new(p.x as Real, p.y as Real, p.z as Real));
        Release { time: t, position: [p.x, p.y, p.z], velocity: [v.x as f64, v.y as f64, v.z as f64] }
    }
}

impl Scene for ThrowScene<'_> {
    fn attach(&mut self, arm: &mut Arm, desired_end: f64) -> Result<(), SimError> {
        self.desired_end = desired_end;
        let s = self.throw.settings();
        let mut counter = CrossingCounter::new(s.position, s.crossing)
            .map_err(|e| SimError::InvalidInput(e.to_string()))?;
        counter.push(arm.state().q[s.joint]);
        self.counter = Some(counter);
        Ok(())
    }

    fn before_step(&mut self, _: &mut Arm) {}

    fn after_step(&mut self, arm: &mut Arm, t: f64) {
        if self.flight.is_some() {
            return;
        }
        let q = arm.state().q[self.throw.settings().joint];
        if self.counter.as_mut().expect("attached").push(q).is_some() {
            let release = self.release(arm, t);
            self.flight = Some(flight::fly(self.throw, release));
        }
    }

    fn sample(&mut self, _: f64, _: f64) {}

    fn finished(&self, t: f64) -> bool {
        self.flight.is_some() && (!self.full_movement || t >= self.desired_end)
    }
}
