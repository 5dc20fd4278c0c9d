//! The arm in Rapier: a multibody built from the model file, with the
//! state accessors and per-joint motor drive the controller needs.
//!
//! Rapier (f32, glam types) stays inside this module; everything public is
//! `f64` arrays.

use rapier3d::prelude::*;
use rapier3d_mjcf::MjcfMultibodyOptions;

use crate::error::SimError;
use crate::model::{ArmModel, Joints, NJ};

/// Solver settings of the Rapier world (not physics: the physics is in the
/// model file).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Rapier substeps per physics step (`num_solver_iterations`).
    pub substeps: usize,
    /// Gauss-Seidel iterations per substep (`num_internal_pgs_iterations`).
    pub pgs_iterations: usize,
    /// Physics steps per Rapier step of the links (docs/arm.md §1, "the
    /// link step"): the rotors and the controller keep the physics step,
    /// the links take one Rapier step of `links_every` physics steps,
    /// except while a scene needs every step (the golf ball in contact).
    pub links_every: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings { substeps: 1, pgs_iterations: 4, links_every: 2 }
    }
}

/// State of the arm: link angles `q`, motor angles `theta` and their rates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmState {
    /// Link angles q, rad.
    pub q: Joints,
    /// Link velocities, rad/s.
    pub qdot: Joints,
    /// Motor (rotor) angles theta, rad.
    pub theta: Joints,
    /// Motor velocities, rad/s.
    pub thetadot: Joints,
}

impl ArmState {
    /// At rest with the given link and motor angles.
    pub fn at_rest(q: Joints, theta: Joints) -> Self {
        ArmState { q, theta, ..Default::default() }
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        [self.q, self.qdot, self.theta, self.thetadot].iter().all(|a| a.iter().all(|x| x.is_finite()))
    }
}

/// How a rotor is driven during the next steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MotorDrive {
    /// No motor torque (friction, damping and stops still act).
    Off,
    /// Rotor held still (velocity zero) by an unbounded motor.
    Locked,
    /// Implicit PD: `clamp(kp (target - theta) - kd thetadot, +-max_torque)`,
    /// evaluated at the end of the step (Rapier's force-based motor).
    Pd {
        /// Position target, rad.
        target: f64,
        /// Stiffness, N m/rad.
        kp: f64,
        /// Damping, N m s/rad.
        kd: f64,
        /// Saturation, N m.
        max_torque: f64,
    },
}

/// A Rapier world holding one arm: the links as a Rapier multibody, the
/// rotors as states of their own (docs/arm.md §1).
pub struct Arm {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    multibodies: MultibodyJointSet,
    impulse_joints: ImpulseJointSet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    gravity: Vector,
    dt: f64,
    mb: MultibodyIndex,
    /// Link ids (in the multibody) of the links' hinges, whose coordinate
    /// is the link angle `q`.
    link: [usize; NJ],
    /// Generalized-coordinate indices of those hinges.
    link_dof: [usize; NJ],
    rotors: [Rotor; NJ],
    drives: [MotorDrive; NJ],
    stops: LinkStops,
    steps: u64,
    /// The state at the end of the last step (or set): the rotors' part is
    /// the arm's own, the links' is read from the multibody at the end of a
    /// link step and predicted inside one.
    current: ArmState,
    /// Physics steps per link step ([`SolverSettings::links_every`]).
    links_every: usize,
    /// True while every physics step must also step the links.
    every_step: bool,
    span: LinkSpan,
}

/// The link step in progress: the physics steps taken since the links'
/// last Rapier step, and what predicts the links inside it (docs/arm.md
/// §1, "the link step").
#[derive(Clone, Copy, Debug, Default)]
struct LinkSpan {
    /// Physics steps taken in this link step.
    taken: usize,
    /// The links' rates at its start (Rapier's own).
    start_qdot: Joints,
    /// The predicted change of the link rates per physics step: the last
    /// link step's mean change (zero after a set state).
    rate_change: Joints,
    /// Sums over the physics steps taken: the rotors' rates, and the
    /// springs' deflections `q - theta` at each step's end (`q` predicted).
    rotor_rates: Joints,
    deflections: Joints,
}

impl LinkSpan {
    /// A link step from links at rates `qdot`, predicted to keep them.
    fn starting_at(qdot: Joints) -> Self {
        LinkSpan { start_qdot: qdot, ..LinkSpan::default() }
    }

    /// The links' rates predicted for the end of the next physics step.
    fn predicted_rates(&self) -> Joints {
        let steps = (self.taken + 1) as f64;
        std::array::from_fn(|j| self.start_qdot[j] + steps * self.rate_change[j])
    }

    /// Counts one physics step that ended with the links predicted at
    /// `q_end` and the rotors at `theta`, turning at `thetadot`.
    fn add_step(&mut self, q_end: &Joints, theta: &Joints, thetadot: &Joints) {
        self.taken += 1;
        for j in 0..NJ {
            self.rotor_rates[j] += thetadot[j];
            self.deflections[j] += q_end[j] - theta[j];
        }
    }

    /// The springs' rest angles for one backward-Euler step over the whole
    /// link step, ending at `q_end`, that gives the links the springs'
    /// impulse of its physics steps: `sum_k -k (q_k - theta_k) dt =
    /// -k (q_end - rest) n dt` (with one step, the rotors' angles `theta`).
    fn rest_angles(&self, q_end: &Joints, theta: &Joints) -> Joints {
        if self.taken == 1 {
            return *theta;
        }
        let n = self.taken as f64;
        std::array::from_fn(|j| q_end[j] - self.deflections[j] / n)
    }

    /// The rotors' mean rates over the physics steps taken.
    fn mean_rotor_rates(&self) -> Joints {
        let n = self.taken as f64;
        self.rotor_rates.map(|sum| sum / n)
    }

    /// The next link step, from the links' rates `qdot` Rapier ended this
    /// one with.
    fn next(&self, qdot: Joints) -> LinkSpan {
        let n = self.taken as f64;
        let rate_change = std::array::from_fn(|j| (qdot[j] - self.start_qdot[j]) / n);
        LinkSpan { start_qdot: qdot, rate_change, ..LinkSpan::default() }
    }
}

impl Arm {
    /// Builds the arm of `model`, at rest with all angles zero.
    pub fn new(model: &ArmModel, solver: &SolverSettings) -> Result<Self, SimError> {
        if solver.substeps == 0 || solver.pgs_iterations == 0 || solver.links_every == 0 {
            return Err(SimError::InvalidInput(
                "solver substeps, iterations and physics steps per link step must be >= 1".into(),
            ));
        }
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibodies = MultibodyJointSet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let handles = model.robot.clone().insert_using_multibody_joints(
            &mut bodies,
            &mut colliders,
            &mut multibodies,
            &mut impulse_joints,
            MjcfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let find = |name: &str| -> Result<MultibodyJointHandle, SimError> {
            let idx = model.robot.joints.iter().position(|j| j.name.as_deref() == Some(name));
            idx.and_then(|i| handles.joints[i].joint).ok_or_else(|| {
                SimError::model(model.path(), format!("joint {name} missing from the Rapier multibody"))
            })
        };
        let mut link = [0; NJ];
        let mut mb = None;
        for (j, l) in link.iter_mut().enumerate() {
            let (mi, li) = link_of(&multibodies, find(&format!("spring{}", j + 1))?);
            if mb.is_some_and(|m| m != mi) {
                return Err(SimError::model(model.path(), "the arm's joints must form one multibody"));
            }
            mb = Some(mi);
            *l = li;
        }
        let mb = mb.expect("NJ > 0");
        let params = IntegrationParameters {
            dt: model.timestep as Real,
            num_solver_iterations: solver.substeps,
            num_internal_pgs_iterations: solver.pgs_iterations,
            // No body of the arm's world enables CCD (the golf ball moves
            // 2 mm per step at most, a tenth of its radius): without CCD
            // substeps Rapier skips its per-body fast-motion walk, and the
            // step is otherwise the same.
            max_ccd_substeps: 0,
            ..IntegrationParameters::default()
        };
        let g = model.gravity;
        let mut arm = Arm {
            bodies,
            colliders,
            multibodies,
            impulse_joints,
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            pipeline: PhysicsPipeline::new(),
            params,
            dt: model.timestep,
            gravity: Vector::new(g[0] as Real, g[1] as Real, g[2] as Real),
            mb,
            link,
            link_dof: [0; NJ],
            rotors: std::array::from_fn(|j| Rotor::new(model, j)),
            drives: [MotorDrive::Off; NJ],
            stops: LinkStops::default(),
            steps: 0,
            current: ArmState::default(),
            links_every: solver.links_every,
            every_step: false,
            span: LinkSpan::default(),
        };
        arm.setup_dofs();
        arm.stops = LinkStops::new(model, &arm);
        arm.current = arm.read_state(&[0.0; NJ], &[0.0; NJ]);
        Ok(arm)
    }

    /// Resolves DoF indices and removes Rapier's default per-DoF damping:
    /// the spring damping is applied with the rotor's rate
    /// ([`Arm::apply_link_torques`]).
    fn setup_dofs(&mut self) {
        let link = self.link;
        // The root is fixed: forward kinematics drops its six free DoFs,
        // which renumbers the others, so resolve indices only afterwards.
        let bodies = &self.bodies;
        let multibody = self.multibodies.get_multibody_mut(self.mb).expect("arm multibody");
        multibody.forward_kinematics(bodies, false);
        let link_dof = link.map(|l| multibody.link(l).expect("link").assembly_id());
        multibody.damping_mut().fill(0.0);
        self.link_dof = link_dof;
    }

    fn multibody(&self) -> &Multibody {
        self.multibodies.get_multibody(self.mb).expect("arm multibody")
    }

    fn multibody_mut(&mut self) -> &mut Multibody {
        self.multibodies.get_multibody_mut(self.mb).expect("arm multibody")
    }

    /// Simulated time since construction or the last [`Arm::set_state`], s.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.timestep()
    }

    /// The physics time step, s.
    pub fn timestep(&self) -> f64 {
        self.dt
    }

    /// Puts the arm in `state` (time is reset to zero); the state must be
    /// finite.
    pub fn set_state(&mut self, state: &ArmState) -> Result<(), SimError> {
        if !state.is_finite() {
            return Err(SimError::InvalidInput("arm state must be finite".into()));
        }
        let (dof, current) = (self.link_dof, self.link_angles());
        let mb = self.multibody_mut();
        let mut disp = vec![0.0; mb.ndofs()];
        for j in 0..NJ {
            disp[dof[j]] = (state.q[j] - current[j]) as Real;
        }
        mb.apply_displacements(&disp);
        let mut v = mb.generalized_velocity_mut();
        v.fill(0.0);
        for j in 0..NJ {
            v[dof[j]] = state.qdot[j] as Real;
        }
        let bodies = &mut self.bodies;
        let mb = self.multibodies.get_multibody_mut(self.mb).expect("arm multibody");
        mb.forward_kinematics(bodies, false);
        mb.update_rigid_bodies(bodies, false);
        self.steps = 0;
        self.current = self.read_state(&state.theta, &state.thetadot);
        self.span = LinkSpan::starting_at(self.current.qdot);
        Ok(())
    }

    fn link_angles(&self) -> Joints {
        let mb = self.multibody();
        self.link.map(|l| mb.link(l).expect("link").joint.coords()[3] as f64)
    }

    /// The current state.
    pub fn state(&self) -> ArmState {
        self.current
    }

    /// The links' state from the multibody, with the rotors' given.
    fn read_state(&self, theta: &Joints, thetadot: &Joints) -> ArmState {
        let v = self.multibody().generalized_velocity();
        ArmState {
            q: self.link_angles(),
            qdot: self.link_dof.map(|d| v[d] as f64),
            theta: *theta,
            thetadot: *thetadot,
        }
    }

    /// Sets how rotor `j` (0-based) is driven until changed.
    pub fn set_drive(&mut self, j: usize, drive: MotorDrive) -> Result<(), SimError> {
        if j >= NJ {
            return Err(SimError::InvalidInput(format!("joint index {j} out of range")));
        }
        if let MotorDrive::Pd { target, kp, kd, max_torque } = drive
            && ![target, kp, kd, max_torque].iter().all(|x| x.is_finite())
        {
            return Err(SimError::InvalidInput("motor drive parameters must be finite".into()));
        }
        self.drives[j] = drive;
        Ok(())
    }

    /// The world's bodies and colliders, for a scene that adds its own
    /// (it must not move the arm's links: [`Arm::state`] is read once per
    /// step).
    pub(crate) fn world_mut(&mut self) -> (&mut RigidBodySet, &mut ColliderSet) {
        (&mut self.bodies, &mut self.colliders)
    }

    /// The Rapier body of link `j` (0-based), whose frame is the model
    /// file's frame of that link.
    pub(crate) fn link_body(&self, j: usize) -> RigidBodyHandle {
        self.stops.link_body[j]
    }

    /// True while the colliders `a` and `b` touch: a contact point within
    /// [`TOUCH`] (Rapier's contacts act a little before the surfaces meet).
    pub(crate) fn touching(&self, a: ColliderHandle, b: ColliderHandle) -> bool {
        touching(&self.narrow_phase, a, b)
    }

    /// While `on`, every physics step also steps the links (a scene in
    /// contact with them); turned on, it first ends the link step in
    /// progress where the arm is now, so that Rapier's world catches up
    /// before the scene changes it.
    pub(crate) fn step_links_every_step(&mut self, on: bool) {
        if on && !self.every_step && self.span.taken > 0 {
            self.end_link_step();
        }
        self.every_step = on;
    }

    /// Advances the physics by one time step: the rotors first, each
    /// against its link's rate and angle predicted to the end of the step
    /// (backward Euler couples the two); then, at the end of a link step,
    /// the links through Rapier, each spring pulling towards its rotor
    /// (docs/arm.md §1, "the rotors" and "the link step").
    pub fn step(&mut self) {
        let s = self.current;
        let dt = self.dt;
        let qdot_end = self.span.predicted_rates();
        let q_end: Joints = std::array::from_fn(|j| s.q[j] + dt * qdot_end[j]);
        let thetadot: Joints = std::array::from_fn(|j| {
            let link = LinkMotion { q: s.q[j], qdot_end: qdot_end[j] };
            self.rotors[j].rate_after_step(s.theta[j], s.thetadot[j], link, &self.drives[j], dt)
        });
        let theta: Joints = std::array::from_fn(|j| s.theta[j] + dt * thetadot[j]);
        self.span.add_step(&q_end, &theta, &thetadot);
        self.steps += 1;
        self.current = ArmState { q: q_end, qdot: qdot_end, theta, thetadot };
        if self.span.taken >= self.links_every || self.every_step {
            self.end_link_step();
        }
    }

    /// Ends the link step at the physics steps taken: one Rapier step of
    /// the links over them, from their simulated state at its start to
    /// where they are predicted now (`current`); the springs pull towards
    /// [`LinkSpan::rest_angles`], the spring damping acts against the
    /// rotors' mean rate. The links' state becomes Rapier's.
    fn end_link_step(&mut self) {
        let (span, predicted) = (self.span, self.current);
        self.pull_springs_to(&span.rest_angles(&predicted.q, &predicted.theta));
        let start = ArmState { q: self.link_angles(), qdot: span.start_qdot, ..ArmState::default() };
        self.apply_link_torques(&start, &predicted.qdot, &span.mean_rotor_rates());
        self.params.dt = (span.taken as f64 * self.dt) as Real;
        self.pipeline.step(
            self.gravity,
            &self.params,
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
        self.current = self.read_state(&predicted.theta, &predicted.thetadot);
        self.span = span.next(self.current.qdot);
    }

    /// Each link's spring rest angle becomes `rest`: Rapier integrates
    /// `-k (q - rest)` implicitly in `q`.
    fn pull_springs_to(&mut self, rest: &Joints) {
        let (link, rotors) = (self.link, self.rotors);
        let mb = self.multibody_mut();
        for j in 0..NJ {
            let joint = &mut mb.link_mut(link[j]).expect("link").joint;
            joint.set_spring(3, rotors[j].stiffness as Real, rest[j] as Real);
        }
    }
}

/// One rotor: a 1-DoF state (its angle `theta` relative to the link it
/// hangs from) turned by its motor and coupled to its own link through the
/// series spring. With the rotor bodies massless (docs/arm.md §1), the
/// kinetic energy splits into the links' and `I_r thetadot^2 / 2`, so the
/// rotor's equation is its own: `I_r thetaddot = tau - b_m thetadot
/// - k (theta - q) - b_s (thetadot - qdot) - friction`.
#[derive(Clone, Copy, Debug)]
struct Rotor {
    /// Inertia about its axis, kg m^2.
    inertia: f64,
    /// Motor viscous friction, N m s/rad.
    damping: f64,
    /// Motor Coulomb friction, N m.
    friction: f64,
    /// Motor-side stops, rad.
    range: [f64; 2],
    /// Spring stiffness, N m/rad.
    stiffness: f64,
    /// Spring damping, N m s/rad.
    spring_damping: f64,
    /// Deflection stops (on `q - theta`), rad.
    spring_range: [f64; 2],
}

impl Rotor {
    fn new(model: &ArmModel, j: usize) -> Self {
        let p = &model.joints[j];
        Rotor {
            inertia: model.rotor_inertia[j],
            damping: p.motor_damping,
            friction: p.motor_friction,
            range: p.motor_range,
            stiffness: p.stiffness,
            spring_damping: p.spring_damping,
            spring_range: p.spring_range,
        }
    }

    /// The rotor's rate at the end of a step of `dt` from angle `theta`
    /// and rate `thetadot`, by backward Euler in every force on it (spring,
    /// damping, the implicit PD motor, friction that truly sticks), its
    /// link's end rate predicted; then kept inside its stops.
    fn rate_after_step(
        &self,
        theta: f64,
        thetadot: f64,
        link: LinkMotion,
        drive: &MotorDrive,
        dt: f64,
    ) -> f64 {
        let q_end = link.q + dt * link.qdot_end;
        // The force on the rotor at end rate w, friction and motor aside,
        // is `free - stiff * w`.
        let stiff = self.inertia / dt + self.damping + self.spring_damping + self.stiffness * dt;
        let free = self.inertia * thetadot / dt
            + self.stiffness * (q_end - theta)
            + self.spring_damping * link.qdot_end;
        let motor = match *drive {
            MotorDrive::Locked => return 0.0,
            MotorDrive::Off => ImplicitPd { torque: 0.0, slope: 0.0, max: 0.0 },
            MotorDrive::Pd { target, kp, kd, max_torque } => {
                ImplicitPd { torque: kp * (target - theta), slope: kp * dt + kd, max: max_torque }
            }
        };
        let w = motor.rate_with_friction(free, stiff, self.friction);
        self.within_stops(theta, q_end, w, dt)
    }

    /// `w` limited so that the end angle stays within the deflection stops
    /// (against the predicted link angle) and, first, the motor stops.
    fn within_stops(&self, theta: f64, q_end: f64, w: f64, dt: f64) -> f64 {
        let [dlo, dhi] = self.spring_range;
        let [lo, hi] = self.range;
        let end = (theta + dt * w).clamp(q_end - dhi, q_end - dlo).clamp(lo, hi);
        if end == theta + dt * w { w } else { (end - theta) / dt }
    }
}

/// A link's angle at the start of a step and its rate predicted for the end.
#[derive(Clone, Copy, Debug)]
struct LinkMotion {
    q: f64,
    qdot_end: f64,
}

/// A force-based PD motor evaluated at the end of the step: at end rate
/// `w` it applies `clamp(torque - slope * w, +-max)`.
struct ImplicitPd {
    torque: f64,
    slope: f64,
    max: f64,
}

impl ImplicitPd {
    fn at(&self, w: f64) -> f64 {
        (self.torque - self.slope * w).clamp(-self.max, self.max)
    }

    /// The end rate `w` with `free + motor(w) - stiff * w` balanced by the
    /// Coulomb friction `friction`: zero while the friction can hold it.
    fn rate_with_friction(&self, free: f64, stiff: f64, friction: f64) -> f64 {
        let at_rest = free + self.at(0.0);
        if at_rest.abs() <= friction {
            return 0.0;
        }
        self.rate_with_force(free - friction * at_rest.signum(), stiff)
    }

    /// The end rate `w` with `free + motor(w) = stiff * w`; the left side
    /// falls and the right rises with `w`, so one of the motor's three
    /// pieces (within its limit, at `+max`, at `-max`) holds the root.
    fn rate_with_force(&self, free: f64, stiff: f64) -> f64 {
        let w = (free + self.torque) / (stiff + self.slope);
        let torque = self.torque - self.slope * w;
        if torque > self.max {
            (free + self.max) / stiff
        } else if torque < -self.max {
            (free - self.max) / stiff
        } else {
            w
        }
    }
}

/// Link-side end stops as penalty torques between link `j-1` and link `j`
/// (the file's stops are tendons on `q = theta + phi`, which here is the
/// link hinge's own angle; the penalty keeps the file's stiffness and
/// damping). Explicit but stable at the file's stiffness: it acts on the
/// link-side inertia (>= 0.1 kg m^2), not on the light rotor.
#[derive(Clone, Debug, Default)]
struct LinkStops {
    range: [[f64; 2]; NJ],
    stiffness: f64,
    damping: f64,
    link_body: Vec<RigidBodyHandle>,
    parent_body: Vec<Option<RigidBodyHandle>>,
    axis: Vec<Vector>,
}

impl LinkStops {
    fn new(model: &ArmModel, arm: &Arm) -> Self {
        let mb = arm.multibody();
        let body = |l: usize| mb.link(l).expect("link").rigid_body_handle();
        let link_body: Vec<_> = arm.link.iter().map(|&l| body(l)).collect();
        let parent_body = (0..NJ).map(|j| (j > 0).then(|| link_body[j - 1])).collect();
        let axis =
            model.joints.iter().map(|p| Vector::new(p.axis[0] as Real, p.axis[1] as Real, p.axis[2] as Real));
        LinkStops {
            range: std::array::from_fn(|j| model.joints[j].link_range),
            stiffness: model.link_stop_stiffness,
            damping: model.link_stop_damping,
            link_body,
            parent_body,
            axis: axis.collect(),
        }
    }

    /// Penalty torque on joint `j` at link angle `q` and rate `qdot`.
    fn torque(&self, j: usize, q: f64, qdot: f64) -> f64 {
        let [lo, hi] = self.range[j];
        if q > hi {
            (-self.stiffness * (q - hi) - self.damping * qdot).min(0.0)
        } else if q < lo {
            (self.stiffness * (lo - q) - self.damping * qdot).max(0.0)
        } else {
            0.0
        }
    }
}

impl Arm {
    /// The explicit torques on each link hinge for the next link step,
    /// applied between link `j-1` and link `j`: the link stop at its start
    /// `s`, and the spring damping `-b_s (qdot - thetadot)` with the link's
    /// rate `qdot_end` predicted for its end and the rotor's rate in it.
    fn apply_link_torques(&mut self, s: &ArmState, qdot_end: &Joints, thetadot: &Joints) {
        for (j, rate) in thetadot.iter().enumerate() {
            let stop = self.stops.torque(j, s.q[j], s.qdot[j]);
            let tau = stop - self.rotors[j].spring_damping * (qdot_end[j] - rate);
            let link = &mut self.bodies[self.stops.link_body[j]];
            link.reset_torques(false);
            if tau == 0.0 {
                continue;
            }
            let axis = *link.rotation() * self.stops.axis[j] * tau as Real;
            link.add_torque(axis, true);
            if let Some(p) = self.stops.parent_body[j] {
                self.bodies[p].add_torque(-axis, true);
            }
        }
    }
}

/// Two colliders closer than this touch, m.
pub(crate) const TOUCH: f64 = 1e-3;

/// True while the colliders `a` and `b` have a contact point within [`TOUCH`].
pub(crate) fn touching(narrow_phase: &NarrowPhase, a: ColliderHandle, b: ColliderHandle) -> bool {
    let pair = narrow_phase.contact_pair(a, b);
    pair.and_then(|p| p.find_deepest_contact()).is_some_and(|(_, c)| (c.dist as f64) <= TOUCH)
}

fn link_of(set: &MultibodyJointSet, h: MultibodyJointHandle) -> (MultibodyIndex, usize) {
    let (mb, link) = set.get(h).expect("inserted joint");
    let rb = mb.link(link).expect("link").rigid_body_handle();
    let id = set.rigid_body_link(rb).expect("link id");
    (id.multibody, link)
}
