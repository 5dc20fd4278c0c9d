//! The ball's flight: a dynamic ball body alone in a Rapier world under
//! the model's gravity, stepped at the arm's physics step from the release
//! until its centre comes down to the landing height.

use rapier3d::prelude::*;

use super::{Flight, FlightEnd, Release, Throw};

/// Flies the ball of `throw` from `release` to its landing (or until its
/// flight time runs out). Nothing else is in its world: once released,
/// nothing of the arm touches it, and its flight does not depend on the
/// arm's movement after the release.
pub(super) fn fly(throw: &Throw, release: Release) -> Flight {
    let mut world = FlightWorld::new(throw, &release);
    let h = throw.landing_height();
    let dt = throw.dt;
    let steps = (throw.settings.max_flight_time / dt).ceil() as usize;
    let [x, y, z] = release.position;
    let mut path = vec![[release.time, x, y, z]];
    let mut end = FlightEnd::StillFlying;
    let mut landing = None;
    if z <= h {
        // Released at or below the landing height: it lands where it leaves.
        end = FlightEnd::Landed;
        landing = Some((release.time, release.position));
    }
    for k in 1..=steps {
        if end != FlightEnd::StillFlying {
            break;
        }
        world.step(dt);
        let p = world.centre();
        let t = release.time + k as f64 * dt;
        if !p.iter().all(|c| c.is_finite()) {
            end = FlightEnd::NonFinite;
            break;
        }
        let [_, px, py, pz] = *path.last().expect("the release is the first sample");
        if p[2] <= h {
            // Where the centre crosses the landing height, between the two
            // step ends (the chord is within g dt^2 / 8 of the parabola).
            let u = (pz - h) / (pz - p[2]);
            let at = [px + u * (p[0] - px), py + u * (p[1] - py), h];
            landing = Some((t - dt + u * dt, at));
            path.push([t - dt + u * dt, at[0], at[1], at[2]]);
            end = FlightEnd::Landed;
        } else {
            path.push([t, p[0], p[1], p[2]]);
        }
    }
    let distance = landing.map_or(f64::INFINITY, |(_, p)| throw.distance_to_target(p));
    Flight {
        end,
        release: Some(release),
        landing: landing.map(|(_, p)| p),
        landing_time: landing.map(|(t, _)| t),
        distance: if distance.is_finite() { distance } else { f64::INFINITY },
        path,
    }
}

/// A Rapier world holding the ball alone.
struct FlightWorld {
    gravity: Vector,
    ball: RigidBodyHandle,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    impulse_joints: ImpulseJointSet,
    multibodies: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    pipeline: PhysicsPipeline,
}

impl FlightWorld {
    /// The ball at `release`'s point with its velocity, under the throw's
    /// gravity.
    fn new(throw: &Throw, release: &Release) -> Self {
        let v = |a: [f64; 3]| Vector::new(a[0] as Real, a[1] as Real, a[2] as Real);
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let body = RigidBodyBuilder::dynamic()
            .translation(v(release.position))
            .linvel(v(release.velocity))
            .can_sleep(false);
        let ball = bodies.insert(body);
        let collider = ColliderBuilder::ball(throw.ball.radius as Real).mass(throw.ball.mass as Real);
        colliders.insert_with_parent(collider, ball, &mut bodies);
        FlightWorld {
            gravity: v(throw.gravity),
            ball,
            bodies,
            colliders,
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibodies: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            pipeline: PhysicsPipeline::new(),
        }
    }

    /// The ball's centre, m.
    fn centre(&self) -> [f64; 3] {
        let p = self.bodies[self.ball].translation();
        [p.x as f64, p.y as f64, p.z as f64]
    }

    /// One step of `dt` seconds.
    fn step(&mut self, dt: f64) {
        let params = IntegrationParameters { dt: dt as Real, ..IntegrationParameters::default() };
        self.pipeline.step(
            self.gravity,
            &params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibodies,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }
}
