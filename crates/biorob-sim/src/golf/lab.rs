//! The ball and the green without the arm: launch the ball by hand, or
//! strike it with a free putter head of known mass, to check the contact,
//! the rolling and the hole against their closed forms.
//!
//! ```no_run
//! use biorob_sim::ArmModel;
//! use biorob_sim::golf::{GreenSettings, Putt, lab::BallLab};
//! let model = ArmModel::load_default()?;
//! let putt = Putt::from_layout(&model, GreenSettings::default(), [0.0, 0.0], [1.0, 0.0])?;
//! let mut lab = BallLab::new(&putt);
//! lab.launch_rolling(1.0);
//! let result = lab.run(10.0);
//! // A rolling ball stops after v^2 / (2 a).
//! let a = putt.green().deceleration();
//! println!("{:.3} m, expected {:.3} m", result.final_position[0], 1.0 / (2.0 * a));
//! # Ok::<(), biorob_sim::SimError>(())
//! ```

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

use super::ball::{BallOnGreen, BallWorld};
use super::{Putt, PuttResult};

/// A Rapier world holding only the green, the ball and, optionally, a free
/// putter head; stepped at 1 ms with Rapier's default solver settings.
pub struct BallLab<'a> {
    putt: &'a Putt,
    world: BallWorld,
    ball: BallOnGreen<'a>,
    head: Option<(RigidBodyHandle, ColliderHandle)>,
    time: f64,
}

const DT: f64 = 1e-3;

impl<'a> BallLab<'a> {
    /// The green with the ball at rest at `putt`'s layout.
    pub fn new(putt: &'a Putt) -> Self {
        let mut world = BallWorld::new(putt);
        let mut ball = BallOnGreen::insert(&mut world.bodies, &mut world.colliders, putt, DT);
        ball.release(&mut world.bodies);
        BallLab { putt, world, ball, head: None, time: 0.0 }
    }
    /// Sets the ball rolling along the putt at `speed` m/s, spinning at
    /// `speed / r` (no skid).
    pub fn launch_rolling(&mut self, speed: f64) {
        self.launch_rolling_along(speed, 0.0);
    }

    /// Sets the ball rolling at `speed` m/s without skid, `angle` rad to
    /// the left of the putt's line.
    pub fn launch_rolling_along(&mut self, speed: f64, angle: f64) {
        let [dx, dy] = self.putt.layout().direction;
        let (s, c) = angle.sin_cos();
        let d = [c * dx - s * dy, s * dx + c * dy];
        let spin = speed / self.putt.ball().radius;
        // Rolling along d: the angular velocity is z x d times v / r.
        self.ball.launch(
            &mut self.world.bodies,
            [speed * d[0], speed * d[1], 0.0],
            [-spin * d[1], spin * d[0], 0.0],
        );
    }

    /// Sets the ball sliding along the putt at `speed` m/s without spin.
    pub fn launch_sliding(&mut self, speed: f64) {
        let d = self.putt.layout().direction;
        self.ball.launch(&mut self.world.bodies, [speed * d[0], speed * d[1], 0.0], [0.0; 3]);
    }

    /// A free putter head (the model's box and contact, `mass` kg, no
    /// gravity) `gap` metres behind the ball, moving along the putt at
    /// `speed` m/s with its face square to the putt and centred on the
    /// ball.
    pub fn add_head(&mut self, mass: f64, speed: f64, gap: f64) {
        self.add_sliding_head(mass, speed, 0.0, gap);
    }

    /// As [`BallLab::add_head`], the head also sliding `across` m/s along
    /// its face, horizontally (positive to the left of the putt): the
    /// strike of a face that moves across the ball (docs/arm.md §5, aim).
    pub fn add_sliding_head(&mut self, mass: f64, speed: f64, across: f64, gap: f64) {
        let d = self.putt.layout().direction;
        let v = [speed * d[0] - across * d[1], speed * d[1] + across * d[0]];
        let b = self.putt.layout().ball;
        let [_, hy, _] = self.putt.golf.head.half_extents;
        let back = hy + self.putt.ball().radius + gap;
        let ex = Vector3::new(0.0, 0.0, -1.0);
        let ey = Vector3::new(d[0], d[1], 0.0);
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[ex, ey, ex.cross(&ey)]));
        let q = UnitQuaternion::from_rotation_matrix(&rotation);
        let q = q.quaternion();
        let pose = Pose::from_parts(
            Vector::new((b[0] - back * d[0]) as Real, (b[1] - back * d[1]) as Real, b[2] as Real),
            Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real),
        );
        let body = RigidBodyBuilder::dynamic()
            .pose(pose)
            .linvel(Vector::new(v[0] as Real, v[1] as Real, 0.0))
            .gravity_scale(0.0)
            .can_sleep(false);
        let w = &mut self.world;
        let body = w.bodies.insert(body);
        let head = BallOnGreen::head_collider(self.putt).position(Pose::IDENTITY).mass(mass as Real);
        let collider = w.colliders.insert_with_parent(head, body, &mut w.bodies);
        self.head = Some((body, collider));
    }

    /// The free head's velocity along the putt, m/s.
    pub fn head_speed(&self) -> Option<f64> {
        let d = self.putt.layout().direction;
        let v = self.world.bodies[self.head?.0].linvel();
        Some(v.x as f64 * d[0] + v.y as f64 * d[1])
    }

    /// The ball's horizontal speed now, m/s.
    pub fn ball_speed(&self) -> f64 {
        let v = self.world.bodies[self.ball.body].linvel();
        ((v.x as f64).powi(2) + (v.y as f64).powi(2)).sqrt()
    }

    /// One 1 ms step.
    pub fn step(&mut self) {
        self.ball.before_step(&mut self.world.bodies);
        self.world.step(DT);
        self.time += DT;
        let touching = self.head.is_some_and(|(_, h)| self.world.touching(h, self.ball.collider));
        self.ball.after_step(&mut self.world.bodies, touching, self.time);
    }

    /// Steps until the ball's putt has ended or `seconds` have passed, and
    /// returns what it did.
    pub fn run(&mut self, seconds: f64) -> PuttResult {
        let steps = (seconds / DT).round() as usize;
        for _ in 0..steps {
            if self.ball.done() {
                break;
            }
            self.step();
        }
        self.ball.result()
    }
}
