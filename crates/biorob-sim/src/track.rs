//! Tracking a desired joint trajectory with the simulated arm.

use phasemp_core::limits;
use serde::{Deserialize, Serialize};

use crate::arm::{Arm, ArmState, SolverSettings};
use crate::controller::{Command, Compensation, Controller};
use crate::desired::DesiredTrajectory;
use crate::error::SimError;
use crate::model::{ArmModel, Joints, NJ};

/// Where a rollout starts (always at rest).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum InitialState {
    /// At the desired trajectory's first pose (clamped into range), with the
    /// springs deflected by the true gravity so the arm is static.
    DesiredStart,
    /// At link angles `q`; motor angles `theta`, or the static-equilibrium
    /// ones when `None`.
    AtRest {
        /// Link angles, rad.
        q: Joints,
        /// Motor angles, rad.
        theta: Option<Joints>,
    },
}

/// When to end a rollout before the desired trajectory is over.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum StopCondition {
    /// Run to the end.
    Never,
    /// Stop `extra_samples` output samples after the first executed
    /// crossing of `position` by `joint` (docs/method.md §2.5: the first sample `t`
    /// with `(q_t - p)(q_{t+1} - p) <= 0` and `q_t != q_{t+1}`); the output
    /// then ends at sample `t + 1 + extra_samples`.
    AfterCrossing {
        /// Joint index, 0-based.
        joint: usize,
        /// Position, rad.
        position: f64,
        /// Samples to keep after the crossing.
        extra_samples: usize,
    },
    /// Stop at the first sample at or after this time, s.
    AtTime(f64),
}

/// Options of [`track`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackOptions {
    /// Initial state.
    pub initial: InitialState,
    /// Early stop.
    pub stop: StopCondition,
    /// Compensation terms of the controller.
    pub compensation: Compensation,
    /// Keep tracking (holding the last desired pose) this long after the
    /// desired trajectory ends, s.
    pub extra_time: f64,
    /// Rapier solver settings.
    pub solver: SolverSettings,
}

impl Default for TrackOptions {
    fn default() -> Self {
        TrackOptions {
            initial: InitialState::DesiredStart,
            stop: StopCondition::Never,
            compensation: Compensation::default(),
            extra_time: 0.0,
            solver: SolverSettings::default(),
        }
    }
}

/// What went wrong or was limited during a rollout (counts of control
/// ticks or physics steps, per joint).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackStatus {
    /// Physics steps over which the motor torque was at its limit, per joint.
    pub saturated_steps: [usize; NJ],
    /// Physics steps ending at or past a motor-side hard stop, per joint.
    pub motor_stop_steps: [usize; NJ],
    /// Physics steps ending at or past a spring deflection stop, per joint.
    pub spring_stop_steps: [usize; NJ],
    /// Physics steps ending past a link-side end stop, per joint.
    pub link_stop_steps: [usize; NJ],
    /// Ticks at which the desired link angle was outside the controller's
    /// range and was clamped, per joint.
    pub desired_clamped_ticks: [usize; NJ],
    /// A non-finite state appeared; the rollout ended there.
    pub non_finite: bool,
    /// The stop condition ended the rollout early.
    pub stopped_early: bool,
}

impl TrackStatus {
    /// True if the rollout saturated, hit a stop or range, or blew up: its
    /// result is not a clean tracking of the desired trajectory.
    pub fn flagged(&self) -> bool {
        let any = |a: &[usize; NJ]| a.iter().any(|&n| n > 0);
        self.non_finite
            || any(&self.saturated_steps)
            || any(&self.motor_stop_steps)
            || any(&self.spring_stop_steps)
            || any(&self.link_stop_steps)
            || any(&self.desired_clamped_ticks)
    }
}

/// What the motors spent over an execution, per joint, summed over every
/// physics step (docs/arm.md §4): the positive mechanical work
/// `sum max(tau thetadot, 0) dt` and the torque effort `sum tau^2 dt`, with
/// `tau` the applied motor torque and `thetadot` the rotor velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Energy {
    /// Positive mechanical work, J.
    pub positive_work: Joints,
    /// Torque effort, N^2 m^2 s.
    pub torque_squared: Joints,
}

impl Energy {
    /// Positive mechanical work of all joints, J.
    pub fn total_positive_work(&self) -> f64 {
        self.positive_work.iter().sum()
    }

    /// Torque effort of all joints, N^2 m^2 s.
    pub fn total_torque_squared(&self) -> f64 {
        self.torque_squared.iter().sum()
    }

    fn add_step(&mut self, torque: &Joints, thetadot: &Joints, dt: f64) {
        for j in 0..NJ {
            self.positive_work[j] += (torque[j] * thetadot[j]).max(0.0) * dt;
            self.torque_squared[j] += torque[j] * torque[j] * dt;
        }
    }
}

/// An executed trajectory, sampled by the sensors at `rate_hz`.
///
/// All per-sample arrays have the same length; sample `i` is at time
/// `time[i] = i / rate_hz`. Per-joint values are `[f64; 4]` arrays
/// (joint order 1..4).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Executed {
    /// Sensor rate, Hz.
    pub rate_hz: f64,
    /// Sample times, s.
    pub time: Vec<f64>,
    /// Link angles q, rad.
    pub link: Vec<Joints>,
    /// Motor angles theta, rad.
    pub motor: Vec<Joints>,
    /// Motor torques applied at that time, N m.
    pub torque: Vec<Joints>,
    /// Desired link angles at that time (before range clamping), rad.
    pub desired: Vec<Joints>,
    /// What the motors spent up to the last sample's physics step.
    pub energy: Energy,
    /// The motors' positive work so far at each sample (at the end of the
    /// physics step the sample falls in), per joint, J.
    pub work: Vec<Joints>,
    /// Flags.
    pub status: TrackStatus,
}

impl Executed {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// True when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// First crossing of `position` by `joint` under the rule of docs/method.md §2.5: the
    /// 0-based sample `t` with `(q_t - p)(q_{t+1} - p) <= 0`, `q_t != q_{t+1}`.
    pub fn crossing(&self, joint: usize, position: f64) -> Option<usize> {
        first_crossing(&self.link, joint, position)
    }

    /// Forward-difference velocities `(q_{t+1} - q_t) * rate` at sample `t`.
    pub fn velocity(&self, t: usize) -> Option<Joints> {
        let (a, b) = (self.link.get(t)?, self.link.get(t + 1)?);
        Some(std::array::from_fn(|j| (b[j] - a[j]) * self.rate_hz))
    }

    /// Empty, with room for `n` samples (no reallocation while tracking).
    fn with_capacity(rate_hz: f64, n: usize) -> Self {
        Executed {
            rate_hz,
            time: Vec::with_capacity(n),
            link: Vec::with_capacity(n),
            motor: Vec::with_capacity(n),
            torque: Vec::with_capacity(n),
            desired: Vec::with_capacity(n),
            work: Vec::with_capacity(n),
            ..Default::default()
        }
    }

    fn push(&mut self, t: f64, s: &ArmState, torque: &Joints, desired: &Joints) {
        self.time.push(t);
        self.link.push(s.q);
        self.motor.push(s.theta);
        self.torque.push(*torque);
        self.desired.push(*desired);
        self.work.push(self.energy.positive_work);
    }
}

/// First crossing of `p` by joint `j` in `q` (docs/method.md §2.5), 0-based; `None`
/// also for a joint index out of range.
pub fn first_crossing(q: &[Joints], j: usize, p: f64) -> Option<usize> {
    if j >= NJ {
        return None;
    }
    q.windows(2).position(|w| (w[0][j] - p) * (w[1][j] - p) <= 0.0 && w[0][j] != w[1][j])
}

/// Tracks `desired` with the arm of `model`, returning the executed
/// trajectory at the sensor rate. Deterministic: the same inputs give
/// bit-identical output.
pub fn track(
    model: &ArmModel,
    desired: &DesiredTrajectory,
    opts: &TrackOptions,
) -> Result<Executed, SimError> {
    track_until(model, desired, opts, |_| false)
}

/// Like [`track`], and also stops as soon as `stop(&executed_so_far)`
/// returns true (called after every new sample).
pub fn track_until(
    model: &ArmModel,
    desired: &DesiredTrajectory,
    opts: &TrackOptions,
    stop: impl FnMut(&Executed) -> bool,
) -> Result<Executed, SimError> {
    track_in_scene(model, desired, opts, &mut NoScene, stop)
}

/// More of the world than the arm (the golf ball and green): it is put into
/// the arm's Rapier world before the first step, acts before and is read
/// after every physics step, and may end the rollout.
pub(crate) trait Scene {
    /// Adds the scene's bodies to `arm`'s world; `desired_end` is when the
    /// desired trajectory ends, s.
    fn attach(&mut self, arm: &mut Arm, desired_end: f64) -> Result<(), SimError>;
    /// Applies the scene's forces for the next step.
    fn before_step(&mut self, arm: &mut Arm);
    /// Reads the world after the step that ended at time `t`.
    fn after_step(&mut self, arm: &mut Arm, t: f64);
    /// Records the scene at sensor time `t`, a fraction `u` of the way
    /// through the last step.
    fn sample(&mut self, t: f64, u: f64);
    /// True when the rollout may end at time `t`.
    fn finished(&self, t: f64) -> bool;
}

/// The arm alone.
struct NoScene;

impl Scene for NoScene {
    fn attach(&mut self, _: &mut Arm, _: f64) -> Result<(), SimError> {
        Ok(())
    }
    fn before_step(&mut self, _: &mut Arm) {}
    fn after_step(&mut self, _: &mut Arm, _: f64) {}
    fn sample(&mut self, _: f64, _: f64) {}
    fn finished(&self, _: f64) -> bool {
        false
    }
}

/// [`track_until`] with `scene` in the arm's world; the rollout also ends
/// when the scene is finished.
pub(crate) fn track_in_scene(
    model: &ArmModel,
    desired: &DesiredTrajectory,
    opts: &TrackOptions,
    scene: &mut impl Scene,
    mut stop: impl FnMut(&Executed) -> bool,
) -> Result<Executed, SimError> {
    let mut run = Rollout::new(model, desired, opts)?;
    scene.attach(&mut run.arm, desired.duration())?;
    run.run(scene, &mut stop);
    Ok(run.out)
}

/// Values an executed sample holds: its time, the link and motor angles,
/// the torques and the desired angles of every joint, and the work so far.
const VALUES_PER_SAMPLE: usize = 2 + 4 * NJ;

/// The sensor samples of a rollout that ends at `t_end` s, if the
/// executed trajectory they make fits [`limits::MAX_VALUES`]: a slow rate
/// or a long trajectory is an error naming them, not an allocation that
/// fails (aborting the process) or a rollout that never ends.
fn sensor_samples(desired: &DesiredTrajectory, t_end: f64, rate: f64) -> Result<usize, SimError> {
    // `as` saturates: an infinite or huge count becomes usize::MAX, refused below.
    let n = ((t_end * rate + 1e-9).floor() as usize).saturating_add(1);
    let sizes = [("sensor samples", n), ("values per sample", VALUES_PER_SAMPLE)];
    limits::check("the executed trajectory", &sizes).map_err(|e| {
        SimError::InvalidInput(format!(
            "a desired trajectory of {} samples at rate {} Hz lasts {} s: {e}",
            desired.positions().len(),
            desired.rate_hz(),
            desired.duration()
        ))
    })?;
    Ok(n)
}

struct Rollout<'a> {
    model: &'a ArmModel,
    desired: &'a DesiredTrajectory,
    opts: &'a TrackOptions,
    arm: Arm,
    ctrl: Controller<'a>,
    out: Executed,
    steps_per_tick: u64,
    n_samples: usize,
    crossing: Option<usize>,
}

impl<'a> Rollout<'a> {
    fn new(
        model: &'a ArmModel,
        desired: &'a DesiredTrajectory,
        opts: &'a TrackOptions,
    ) -> Result<Self, SimError> {
        validate_options(opts)?;
        model.validate_controller()?;
        let c = &model.controller;
        let steps_per_tick = (1.0 / (c.ctrl_rate_hz * model.timestep)).round() as u64;
        let t_end = desired.duration() + opts.extra_time;
        let n_samples = sensor_samples(desired, t_end, c.sensor_rate_hz)?;
        let mut arm = Arm::new(model, &opts.solver)?;
        let ctrl = Controller::new(model, opts.compensation);
        arm.set_state(&initial_state(model, &ctrl, desired, &opts.initial))?;
        let out = Executed::with_capacity(c.sensor_rate_hz, n_samples);
        Ok(Rollout { model, desired, opts, arm, ctrl, out, steps_per_tick, n_samples, crossing: None })
    }

    fn run(&mut self, scene: &mut impl Scene, stop: &mut impl FnMut(&Executed) -> bool) {
        let dt = self.model.timestep;
        let rate = self.model.controller.sensor_rate_hz;
        let mut prev = self.arm.state();
        let mut cmd = self.tick(&prev, 0);
        let first_torque = self.ctrl.applied_torque(&cmd, &prev);
        self.out.push(0.0, &prev, &first_torque, &self.desired.at(0.0).0);
        scene.sample(0.0, 0.0);
        let mut step: u64 = 0;
        while self.out.len() < self.n_samples {
            if step > 0 && step.is_multiple_of(self.steps_per_tick) {
                cmd = self.tick(&prev, step);
            }
            scene.before_step(&mut self.arm);
            self.arm.step();
            step += 1;
            let next = self.arm.state();
            if !next.is_finite() {
                self.out.status.non_finite = true;
                return;
            }
            scene.after_step(&mut self.arm, step as f64 * dt);
            self.check_stops(&next);
            let torque = self.ctrl.applied_torque(&cmd, &next);
            self.out.energy.add_step(&torque, &next.thetadot, dt);
            for (n, sat) in self.out.status.saturated_steps.iter_mut().zip(self.ctrl.saturated(&cmd, &next)) {
                *n += sat as usize;
            }
            let (t0, t1) = ((step - 1) as f64 * dt, step as f64 * dt);
            while self.out.len() < self.n_samples {
                let t = self.out.len() as f64 / rate;
                if t > t1 + 1e-12 {
                    break;
                }
                let u = ((t - t0) / dt).clamp(0.0, 1.0);
                let s = lerp_state(&prev, &next, u);
                self.out.push(t, &s, &torque, &self.desired.at(t).0);
                scene.sample(t, u);
                if self.should_stop(stop) || scene.finished(t) {
                    self.out.status.stopped_early = true;
                    return;
                }
            }
            prev = next;
        }
    }

    /// One control tick at physics step `step`: new motor commands.
    fn tick(&mut self, s: &ArmState, step: u64) -> Command {
        let t = step as f64 * self.model.timestep;
        let (q_d, qd_d) = self.desired.at(t);
        let cmd = self.ctrl.command(&q_d, &qd_d, s);
        for j in 0..NJ {
            // Targets are finite: the controller parameters were validated
            // and the state is checked after every step.
            let _ = self.arm.set_drive(j, self.ctrl.drive(j, &cmd));
            self.out.status.desired_clamped_ticks[j] += cmd.clamped[j] as usize;
        }
        cmd
    }

    fn check_stops(&mut self, s: &ArmState) {
        const MARGIN: f64 = 1e-3;
        for j in 0..NJ {
            let p = &self.model.joints[j];
            let phi = s.q[j] - s.theta[j];
            let at = |x: f64, r: [f64; 2]| x <= r[0] + MARGIN || x >= r[1] - MARGIN;
            self.out.status.motor_stop_steps[j] += at(s.theta[j], p.motor_range) as usize;
            self.out.status.spring_stop_steps[j] += at(phi, p.spring_range) as usize;
            let past = s.q[j] < p.link_range[0] || s.q[j] > p.link_range[1];
            self.out.status.link_stop_steps[j] += past as usize;
        }
    }

    fn should_stop(&mut self, stop: &mut impl FnMut(&Executed) -> bool) -> bool {
        let n = self.out.len();
        let built_in = match self.opts.stop {
            StopCondition::Never => false,
            StopCondition::AtTime(t) => self.out.time[n - 1] >= t,
            StopCondition::AfterCrossing { joint, position, extra_samples } => {
                if self.crossing.is_none() && n >= 2 {
                    let w = &self.out.link[n - 2..];
                    if first_crossing(w, joint, position).is_some() {
                        self.crossing = Some(n - 2);
                    }
                }
                self.crossing.is_some_and(|c| n > c + 1 + extra_samples)
            }
        };
        built_in || stop(&self.out)
    }
}

fn validate_options(opts: &TrackOptions) -> Result<(), SimError> {
    if !(opts.extra_time.is_finite() && opts.extra_time >= 0.0) {
        return Err(SimError::InvalidInput("extra_time must be finite and >= 0".into()));
    }
    if let StopCondition::AfterCrossing { joint, position, .. } = opts.stop
        && (joint >= NJ || !position.is_finite())
    {
        return Err(SimError::InvalidInput(format!(
            "stop condition needs a joint index below {NJ} and a finite position"
        )));
    }
    if let InitialState::AtRest { q, theta } = &opts.initial {
        let finite = q.iter().chain(theta.iter().flatten()).all(|x| x.is_finite());
        if !finite {
            return Err(SimError::InvalidInput("initial state must be finite".into()));
        }
    }
    Ok(())
}

/// The static-equilibrium motor angles at link angles `q`:
/// `theta = q + g_true(q) / k`.
pub fn equilibrium_motor_angles(model: &ArmModel, q: &Joints) -> Joints {
    let g = model.gravity_torque_true(q);
    std::array::from_fn(|j| q[j] + g[j] / model.joints[j].stiffness)
}

fn initial_state(
    model: &ArmModel,
    ctrl: &Controller,
    desired: &DesiredTrajectory,
    init: &InitialState,
) -> ArmState {
    let (q, theta) = match init {
        InitialState::DesiredStart => (ctrl.clamp_desired(&desired.positions()[0]).0, None),
        InitialState::AtRest { q, theta } => (*q, *theta),
    };
    let theta = theta.unwrap_or_else(|| equilibrium_motor_angles(model, &q));
    ArmState::at_rest(q, theta)
}

fn lerp_state(a: &ArmState, b: &ArmState, u: f64) -> ArmState {
    let l = |x: &Joints, y: &Joints| -> Joints { std::array::from_fn(|j| x[j] + (y[j] - x[j]) * u) };
    ArmState {
        q: l(&a.q, &b.q),
        qdot: l(&a.qdot, &b.qdot),
        theta: l(&a.theta, &b.theta),
        thetadot: l(&a.thetadot, &b.thetadot),
    }
}
