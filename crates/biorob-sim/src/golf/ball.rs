//! The ball on the green, whatever world it is in: the rolling resistance
//! before each step, and after it the capture, stop and edge rules and the
//! record of its path (docs/arm.md §5).

use nalgebra::Vector3;
use rapier3d::prelude::*;

use super::{GREEN_BEHIND, Putt, PuttEnd, PuttResult, to_pose};

const BALL: Group = Group::GROUP_1;
const HEAD: Group = Group::GROUP_2;
const GREEN: Group = Group::GROUP_3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum State {
    Resting,
    Rolling,
    Done(PuttEnd),
}

/// A ball and the green in a Rapier world, and what it has done so far.
pub(super) struct BallOnGreen<'a> {
    putt: &'a Putt,
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
    pub state: State,
    over_hole: bool,
    dt: f64,
    prev: Vector3<f64>,
    next: Vector3<f64>,
    impact_time: Option<f64>,
    launch_speed: f64,
    path: Vec<[f64; 4]>,
}

impl<'a> BallOnGreen<'a> {
    /// Inserts the green (a fixed box whose top is the plane `z = 0`) and the
    /// ball at rest at the layout's position, held fixed until
    /// [`BallOnGreen::release`] (a ball at rest far from the head has
    /// nothing to compute). The ball's friction and restitution are 1 under
    /// the `Min` rule, so each contact takes the other surface's: the
    /// green's friction and no bounce, the head's friction and the
    /// putter-ball restitution.
    pub fn insert(bodies: &mut RigidBodySet, colliders: &mut ColliderSet, putt: &'a Putt, dt: f64) -> Self {
        let (body, collider) = insert_ball(bodies, colliders, putt, RigidBodyBuilder::fixed());
        let at = Vector3::from(putt.layout().ball);
        BallOnGreen {
            putt,
            body,
            collider,
            state: State::Resting,
            over_hole: false,
            dt,
            prev: at,
            next: at,
            impact_time: None,
            launch_speed: 0.0,
            path: Vec::new(),
        }
    }

    /// Lets the ball move: from now on it is simulated.
    pub fn release(&mut self, bodies: &mut RigidBodySet) {
        bodies[self.body].set_body_type(RigidBodyType::Dynamic, true);
    }

    /// True once [`BallOnGreen::release`]d.
    pub fn released(&self, bodies: &RigidBodySet) -> bool {
        bodies[self.body].is_dynamic()
    }

    /// Moves the ball, as it is now, and a green into `to`, and takes it out
    /// of `from`.
    pub fn move_to(&mut self, from: &mut RigidBodySet, to: &mut BallWorld) {
        let old = &mut from[self.body];
        let builder =
            RigidBodyBuilder::dynamic().pose(*old.position()).linvel(old.linvel()).angvel(old.angvel());
        old.set_enabled(false);
        let (body, collider) = insert_ball(&mut to.bodies, &mut to.colliders, self.putt, builder);
        self.body = body;
        self.collider = collider;
    }

    /// The putter head's box as a collider that touches only the ball
    /// (massless: the body it is attached to keeps its own mass).
    pub fn head_collider(putt: &Putt) -> ColliderBuilder {
        let head = &putt.golf.head;
        let [hx, hy, hz] = head.half_extents.map(|x| x as Real);
        ColliderBuilder::cuboid(hx, hy, hz)
            .position(to_pose(&head.pose))
            .density(0.0)
            .friction(head.friction as Real)
            .restitution(putt.ball().restitution as Real)
            .collision_groups(InteractionGroups::new(HEAD, BALL, InteractionTestMode::And))
    }

    /// Sets the ball rolling with these velocities (m/s, rad/s).
    pub fn launch(&mut self, bodies: &mut RigidBodySet, linvel: [f64; 3], angvel: [f64; 3]) {
        let v = |a: [f64; 3]| Vector::new(a[0] as Real, a[1] as Real, a[2] as Real);
        self.release(bodies);
        let body = &mut bodies[self.body];
        body.set_linvel(v(linvel), true);
        body.set_angvel(v(angvel), true);
        self.state = State::Rolling;
        self.impact_time = Some(0.0);
    }

    /// A constant rolling resistance `m a` against the ball's horizontal
    /// velocity, with the torque `I a / r` against its spin, so that a
    /// rolling ball keeps rolling and slows at exactly `a`.
    pub fn before_step(&self, bodies: &mut RigidBodySet) {
        let body = &mut bodies[self.body];
        body.reset_forces(false);
        body.reset_torques(false);
        if self.state != State::Rolling {
            return;
        }
        let ball = self.putt.ball();
        let a = self.putt.green().deceleration();
        let v = body.linvel();
        let flat = Vector::new(v.x, v.y, 0.0);
        if flat.length() > 0.0 {
            body.add_force(-flat.normalize() * (ball.mass * a) as Real, false);
        }
        let w = body.angvel();
        if w.length() > 0.0 {
            let inertia = 0.4 * ball.mass * ball.radius * ball.radius;
            body.add_torque(-w.normalize() * (inertia * a / ball.radius) as Real, false);
        }
    }

    /// Reads the ball after the step that ended at `t`; `touching`: the
    /// head is in contact with it.
    pub fn after_step(&mut self, bodies: &mut RigidBodySet, touching: bool, t: f64) {
        if let State::Done(_) = self.state {
            return;
        }
        let p = bodies[self.body].translation();
        self.prev = self.next;
        self.next = Vector3::new(p.x as f64, p.y as f64, p.z as f64);
        if self.state == State::Resting && speed_of(&bodies[self.body]) > STRUCK {
            self.state = State::Rolling;
            self.impact_time = Some(t);
        }
        if self.state == State::Rolling
            && let Some(end) = self.roll_end(&bodies[self.body], touching)
        {
            self.finish(bodies, end);
        }
    }

    /// Whether the rolling ball has ended its putt, and how.
    fn roll_end(&mut self, body: &RigidBody, touching: bool) -> Option<PuttEnd> {
        let v = body.linvel();
        let (vx, vy) = (v.x as f64, v.y as f64);
        let speed = speed_of(body);
        self.launch_speed = self.launch_speed.max(speed);
        let (along, across) = self.putt.along_across([self.next.x, self.next.y]);
        let green = self.putt.green();
        if !(along.is_finite() && across.is_finite() && speed.is_finite()) {
            return Some(PuttEnd::NonFinite);
        }
        if along < -GREEN_BEHIND || along > green.length || across.abs() > green.width / 2.0 {
            return Some(PuttEnd::LeftGreen);
        }
        if self.passes_capture(speed, vx, vy) {
            return Some(PuttEnd::Holed);
        }
        if !touching && speed < green.deceleration() * self.dt {
            return Some(if self.over_hole { PuttEnd::Holed } else { PuttEnd::Stopped });
        }
        None
    }

    /// True when the ball's centre has just come over the hole slower than
    /// the capture speed of its path's offset from the hole's centre.
    fn passes_capture(&mut self, speed: f64, vx: f64, vy: f64) -> bool {
        let hole = self.putt.layout().hole;
        let (dx, dy) = (self.next.x - hole[0], self.next.y - hole[1]);
        let inside = dx * dx + dy * dy < (self.putt.ball().hole_diameter / 2.0).powi(2);
        let entering = inside && !self.over_hole;
        self.over_hole = inside;
        if !entering {
            return false;
        }
        let offset = if speed > 0.0 { (dx * vy - dy * vx).abs() / speed } else { 0.0 };
        speed < self.putt.capture_speed(offset)
    }

    /// Takes the ball out of the simulation where it ended.
    fn finish(&mut self, bodies: &mut RigidBodySet, end: PuttEnd) {
        self.state = State::Done(end);
        // Later samples record where it ended.
        self.prev = self.next;
        let body = &mut bodies[self.body];
        body.set_linvel(Vector::ZERO, false);
        body.set_angvel(Vector::ZERO, false);
        body.set_enabled(false);
    }

    /// Records the ball at sensor time `t`, a fraction `u` through the last
    /// step.
    pub fn sample(&mut self, t: f64, u: f64) {
        let p = self.prev + (self.next - self.prev) * u;
        self.path.push([t, p.x, p.y, p.z]);
    }

    /// The ball's centre at the end of the last step.
    pub fn centre(&self) -> Vector3<f64> {
        self.next
    }

    /// True once the putt has ended.
    pub fn done(&self) -> bool {
        matches!(self.state, State::Done(_))
    }

    /// What the putt did.
    pub fn result(&self) -> PuttResult {
        let end = match self.state {
            State::Done(end) => end,
            State::Resting => PuttEnd::NotStruck,
            State::Rolling => PuttEnd::StillRolling,
        };
        let p = self.next;
        let hole = self.putt.layout().hole;
        let to_hole = ((p.x - hole[0]).powi(2) + (p.y - hole[1]).powi(2)).sqrt();
        let distance = if end == PuttEnd::Holed { 0.0 } else { to_hole };
        let (along, across) = self.putt.along_across([p.x, p.y]);
        let moved = (along * along + across * across).sqrt() >= 0.01;
        PuttResult {
            end,
            final_position: [p.x, p.y, p.z],
            final_distance: if distance.is_finite() { distance } else { f64::INFINITY },
            aim_error: (moved && along.is_finite()).then(|| across.atan2(along)),
            impact_time: self.impact_time,
            launch_speed: self.launch_speed,
            path: self.path.clone(),
        }
    }
}

/// A resting ball moving faster than this has been struck, m/s (a ball at
/// rest on the green moves about 1e-6 m/s).
const STRUCK: f64 = 0.01;

/// The horizontal speed of a body, m/s.
fn speed_of(body: &RigidBody) -> f64 {
    let v = body.linvel();
    (v.x as f64).hypot(v.y as f64)
}

/// The green and the ball's body and collider, `builder` saying where and
/// how the body starts.
fn insert_ball(
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    putt: &Putt,
    builder: RigidBodyBuilder,
) -> (RigidBodyHandle, ColliderHandle) {
    let ball = putt.ball();
    let b = putt.layout().ball;
    let reach = (putt.green().length + putt.green().width + GREEN_BEHIND) as Real;
    let green = ColliderBuilder::cuboid(reach, reach, 0.05)
        .translation(Vector::new(b[0] as Real, b[1] as Real, -0.05))
        .friction(ball.green_friction as Real)
        .restitution(0.0)
        .collision_groups(InteractionGroups::new(GREEN, BALL, InteractionTestMode::And));
    colliders.insert(green);
    let at = Vector::new(b[0] as Real, b[1] as Real, b[2] as Real);
    let builder = if builder.body_type == RigidBodyType::Fixed { builder.translation(at) } else { builder };
    let body = bodies.insert(builder.can_sleep(false));
    let collider = ColliderBuilder::ball(ball.radius as Real)
        .mass(ball.mass as Real)
        .friction(1.0)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .restitution(1.0)
        .restitution_combine_rule(CoefficientCombineRule::Min)
        .collision_groups(InteractionGroups::new(BALL, HEAD | GREEN, InteractionTestMode::And));
    let collider = colliders.insert_with_parent(collider, body, bodies);
    (body, collider)
}

/// A Rapier world of its own for the ball and the green (and, in the lab, a
/// free head), stepped at the arm's 1 ms.
pub(super) struct BallWorld {
    gravity: Vector,
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    impulse_joints: ImpulseJointSet,
    multibodies: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    pipeline: PhysicsPipeline,
}

impl BallWorld {
    /// An empty world under the putt's gravity.
    pub fn new(putt: &Putt) -> Self {
        let g = putt.gravity;
        BallWorld {
            gravity: Vector::new(g[0] as Real, g[1] as Real, g[2] as Real),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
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

    /// One step of `dt` seconds.
    pub fn step(&mut self, dt: f64) {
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

    /// True while `a` and `b` are in contact.
    pub fn touching(&self, a: ColliderHandle, b: ColliderHandle) -> bool {
        crate::arm::touching(&self.narrow_phase, a, b)
    }
}
