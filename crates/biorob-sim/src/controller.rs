//! The joint controller of docs/arm.md §2.
//!
//! `tau = Kp_m (theta_des - theta) - Kd_m thetadot + Kp_q (q_des - q)
//!      + Kd_q (qdot_des - qdot) + g(q_des) + tau_s sign(qdot_des)`,
//! `theta_des = q_des + g(q_des) / k`, saturated at the joint's max torque.
//!
//! Stable implementation: the motor-side PD (`Kp_m`, `Kd_m`) is a
//! force-based motor in the rotor's backward-Euler step (docs/arm.md §1,
//! "the rotors"), evaluated at the end of each physics step with its force
//! capped at the torque limit. The link-side PD, the
//! gravity and the stiction terms are sampled once per control tick from
//! the sensed state and folded into the motor's position target
//! (`target = theta_des + u_ff / Kp_m`), so the motor applies exactly the
//! formula above with `theta`, `thetadot` taken implicitly.

use serde::{Deserialize, Serialize};

use crate::arm::{ArmState, MotorDrive};
use crate::model::{ArmModel, Joints, NJ};

/// Which compensation terms the controller uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Compensation {
    /// Gravity feed-forward and spring pre-deflection `g(q_des)/k`.
    pub gravity: bool,
    /// Stiction feed-forward `tau_s sign(qdot_des)`.
    pub stiction: bool,
}

impl Default for Compensation {
    fn default() -> Self {
        Compensation { gravity: true, stiction: true }
    }
}

/// One control tick's output.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Command {
    /// Motor position target per joint (the folded PD target).
    pub target: Joints,
    /// Which desired link angles were clamped into the controller's range.
    pub clamped: [bool; NJ],
}

/// The controller: model parameters plus the compensation switches.
pub(crate) struct Controller<'a> {
    model: &'a ArmModel,
    comp: Compensation,
}

impl<'a> Controller<'a> {
    pub fn new(model: &'a ArmModel, comp: Compensation) -> Self {
        Controller { model, comp }
    }

    /// Desired link angles clamped into the controller's range.
    pub fn clamp_desired(&self, q_des: &Joints) -> (Joints, [bool; NJ]) {
        let c = &self.model.controller;
        let q = std::array::from_fn(|j| q_des[j].clamp(c.q_min[j], c.q_max[j]));
        let clamped = std::array::from_fn(|j| q[j] != q_des[j]);
        (q, clamped)
    }

    /// Computes the motor targets for desired `(q_des, qdot_des)` and the
    /// sensed state `s`.
    pub fn command(&self, q_des: &Joints, qdot_des: &Joints, s: &ArmState) -> Command {
        let c = &self.model.controller;
        let (q_d, clamped) = self.clamp_desired(q_des);
        let g = if self.comp.gravity { self.model.gravity_torque_estimate(&q_d) } else { [0.0; NJ] };
        let target = std::array::from_fn(|j| {
            let theta_des = q_d[j] + g[j] / c.est_spring_stiffness[j];
            let qd = if clamped[j] { 0.0 } else { qdot_des[j] };
            let stiction =
                if self.comp.stiction { c.est_stiction[j] * dead_sign(qd, c.stiction_deadband) } else { 0.0 };
            let u_ff = c.kp_link[j] * (q_d[j] - s.q[j]) + c.kd_link[j] * (qd - s.qdot[j]) + g[j] + stiction;
            theta_des + u_ff / c.kp_motor[j]
        });
        Command { target, clamped }
    }

    /// The Rapier drive of joint `j` realising `cmd`.
    pub fn drive(&self, j: usize, cmd: &Command) -> MotorDrive {
        let c = &self.model.controller;
        MotorDrive::Pd {
            target: cmd.target[j],
            kp: c.kp_motor[j],
            kd: c.kd_motor[j],
            max_torque: self.model.joints[j].max_torque,
        }
    }

    /// The torque the implicit motor applied over a step that ended in
    /// state `s` (its force law evaluated at the end of the step).
    pub fn applied_torque(&self, cmd: &Command, s: &ArmState) -> Joints {
        let raw = self.raw_torque(cmd, s);
        std::array::from_fn(|j| {
            raw[j].clamp(-self.model.joints[j].max_torque, self.model.joints[j].max_torque)
        })
    }

    /// Which motors were at their torque limit over a step ending in `s`.
    pub fn saturated(&self, cmd: &Command, s: &ArmState) -> [bool; NJ] {
        let raw = self.raw_torque(cmd, s);
        std::array::from_fn(|j| raw[j].abs() >= self.model.joints[j].max_torque)
    }

    fn raw_torque(&self, cmd: &Command, s: &ArmState) -> Joints {
        let c = &self.model.controller;
        std::array::from_fn(|j| c.kp_motor[j] * (cmd.target[j] - s.theta[j]) - c.kd_motor[j] * s.thetadot[j])
    }
}

/// `sign(x)` with `|x| <= deadband` counted as zero.
fn dead_sign(x: f64, deadband: f64) -> f64 {
    if x > deadband {
        1.0
    } else if x < -deadband {
        -1.0
    } else {
        0.0
    }
}
