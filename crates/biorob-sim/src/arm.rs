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
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings { substeps: 1, pgs_iterations: 4 }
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

/// A Rapier world holding one arm.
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
    /// Link ids (in the multibody) of the rotor and spring joints.
    motor_link: [usize; NJ],
    spring_link: [usize; NJ],
    /// Generalized-coordinate indices of the rotor and spring DoFs.
    motor_dof: [usize; NJ],
    spring_dof: [usize; NJ],
    stops: LinkStops,
    steps: u64,
    /// The state at the end of the last step (or set), read from the
    /// multibody once per step: the link stops, the tracker and the scene
    /// all need it.
    current: ArmState,
}

impl Arm {
    /// Builds the arm of `model`, at rest with all angles zero.
    pub fn new(model: &ArmModel, solver: &SolverSettings) -> Result<Self, SimError> {
        if solver.substeps == 0 || solver.pgs_iterations == 0 {
            return Err(SimError::InvalidInput("solver substeps and iterations must be >= 1".into()));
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
        let mut motor_link = [0; NJ];
        let mut spring_link = [0; NJ];
        let mut mb = None;
        for j in 0..NJ {
            let (mi, ml) = link_of(&multibodies, find(&format!("motor{}", j + 1))?);
            let (si, sl) = link_of(&multibodies, find(&format!("spring{}", j + 1))?);
            if mb.is_some_and(|m| m != mi) || mi != si {
                return Err(SimError::model(model.path(), "the arm's joints must form one multibody"));
            }
            mb = Some(mi);
            motor_link[j] = ml;
            spring_link[j] = sl;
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
            motor_link,
            spring_link,
            motor_dof: [0; NJ],
            spring_dof: [0; NJ],
            stops: LinkStops::default(),
            steps: 0,
            current: ArmState::default(),
        };
        arm.setup_dofs(model);
        arm.stops = LinkStops::new(model, &arm);
        arm.current = arm.read_state();
        Ok(arm)
    }

    /// Resolves DoF indices and replaces Rapier's default per-DoF damping
    /// with exactly the file's values (zero where the file has none).
    fn setup_dofs(&mut self, model: &ArmModel) {
        let (ml, sl) = (self.motor_link, self.spring_link);
        // The root is fixed: forward kinematics drops its six free DoFs,
        // which renumbers the others, so resolve indices only afterwards.
        let bodies = &self.bodies;
        let multibody = self.multibodies.get_multibody_mut(self.mb).expect("arm multibody");
        multibody.forward_kinematics(bodies, false);
        let dof = |mb: &Multibody, l: usize| mb.link(l).expect("link").assembly_id();
        let motor_dof = ml.map(|l| dof(multibody, l));
        let spring_dof = sl.map(|l| dof(multibody, l));
        let damping = multibody.damping_mut();
        damping.fill(0.0);
        for j in 0..NJ {
            damping[motor_dof[j]] = model.joints[j].motor_damping as Real;
            damping[spring_dof[j]] = model.joints[j].spring_damping as Real;
        }
        self.motor_dof = motor_dof;
        self.spring_dof = spring_dof;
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
        let (md, sd) = (self.motor_dof, self.spring_dof);
        let mb = self.multibody_mut();
        let n = mb.ndofs();
        let mut disp = vec![0.0; n];
        for j in 0..NJ {
            disp[md[j]] = state.theta[j] as Real;
            disp[sd[j]] = (state.q[j] - state.theta[j]) as Real;
        }
        let current = self.coords();
        for j in 0..NJ {
            disp[md[j]] -= current.0[j] as Real;
            disp[sd[j]] -= current.1[j] as Real;
        }
        let mb = self.multibody_mut();
        mb.apply_displacements(&disp);
        let mut v = mb.generalized_velocity_mut();
        v.fill(0.0);
        for j in 0..NJ {
            v[md[j]] = state.thetadot[j] as Real;
            v[sd[j]] = (state.qdot[j] - state.thetadot[j]) as Real;
        }
        let bodies = &mut self.bodies;
        let mb = self.multibodies.get_multibody_mut(self.mb).expect("arm multibody");
        mb.forward_kinematics(bodies, false);
        mb.update_rigid_bodies(bodies, false);
        self.steps = 0;
        self.current = self.read_state();
        Ok(())
    }

    /// Rotor angles and spring deflections.
    fn coords(&self) -> (Joints, Joints) {
        let mb = self.multibody();
        let angle = |l: usize| mb.link(l).expect("link").joint.coords()[3] as f64;
        (self.motor_link.map(angle), self.spring_link.map(angle))
    }

    /// The current state.
    pub fn state(&self) -> ArmState {
        self.current
    }

    /// The state as the multibody holds it.
    fn read_state(&self) -> ArmState {
        let (theta, phi) = self.coords();
        let v = self.multibody().generalized_velocity();
        let thetadot = self.motor_dof.map(|d| v[d] as f64);
        let phidot = self.spring_dof.map(|d| v[d] as f64);
        ArmState {
            q: std::array::from_fn(|j| theta[j] + phi[j]),
            qdot: std::array::from_fn(|j| thetadot[j] + phidot[j]),
            theta,
            thetadot,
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
        let link = self.motor_link[j];
        let theta = self.current.theta[j];
        let mb = self.multibody_mut();
        let data = &mut mb.link_mut(link).expect("link").joint.data;
        match drive {
            MotorDrive::Off => {
                data.motor_axes.remove(JointAxesMask::ANG_X);
            }
            MotorDrive::Locked => {
                data.set_motor(JointAxis::AngX, theta as Real, 0.0, 0.0, 0.0);
                data.set_motor_max_force(JointAxis::AngX, Real::MAX);
            }
            MotorDrive::Pd { target, kp, kd, max_torque } => {
                data.set_motor(JointAxis::AngX, target as Real, 0.0, kp as Real, kd as Real);
                data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
                data.set_motor_max_force(JointAxis::AngX, max_torque as Real);
            }
        }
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

    /// Advances the physics by one time step.
    pub fn step(&mut self) {
        self.apply_link_stops();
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
        self.steps += 1;
        self.current = self.read_state();
    }
}

/// Link-side end stops as penalty torques between link `j-1` and link `j`
/// (Rapier's multibody cannot limit the sum `q = theta + phi` of two joint
/// coordinates). Explicit but stable at the file's stiffness: it acts on
/// the link-side inertia (>= 0.1 kg m^2), not on the light rotor.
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
        let link_body: Vec<_> = arm.spring_link.iter().map(|&l| body(l)).collect();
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
    fn apply_link_stops(&mut self) {
        let s = self.current;
        for j in 0..NJ {
            let tau = self.stops.torque(j, s.q[j], s.qdot[j]);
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
