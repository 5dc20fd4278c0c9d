//! Velocity targets as the plan reads them: a [`Target`] constrains only
//! its own joint's velocity `velocity[joint]` (docs/method.md §4.1; the
//! fixed path sets the other joints' velocities), its validation, how
//! errors name it, and the velocities measured on time samples by the rule
//! of docs/method.md §2.5 with the relative error to the targets.

use super::PlanError;
use crate::reward::Target;
use nalgebra::DMatrix;
use std::fmt;

/// The velocity the plan asks of `t`'s joint, `velocity[joint]`; NaN where
/// the joint has no entry (only in errors about such a target).
pub(super) fn goal(t: &Target) -> f64 {
    t.velocity.get(t.joint).copied().unwrap_or(f64::NAN)
}

/// How an error names a target: `joint j through p rad at v rad/s`, with
/// the velocity of its joint (what the plan constrains), joints counted from 1.
pub(super) struct Named<'a>(pub(super) &'a Target);

impl fmt::Display for Named<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.0;
        write!(f, "joint {} through {} rad", t.joint + 1, t.position)?;
        if t.crossing != 1 {
            write!(f, " (crossing {})", t.crossing)?;
        }
        match t.velocity.get(t.joint) {
            Some(v) => write!(f, " at {v} rad/s"),
            None => Ok(()),
        }
    }
}

/// Why `t` cannot be a plan target for `joints` joints, if it cannot.
fn problem_with(t: &Target, joints: usize) -> Option<String> {
    if t.joint >= joints {
        return Some(format!("joint index {} out of range for {joints} joints", t.joint));
    }
    if t.velocity.len() != joints {
        return Some(format!("velocity has {} entries, expected one per joint ({joints})", t.velocity.len()));
    }
    if !t.position.is_finite() {
        return Some("position is not finite".into());
    }
    if t.crossing == 0 {
        return Some("crossing is counted from 1 (the first), got 0".into());
    }
    if let Some(d) = (0..joints).find(|&d| !t.velocity[d].is_finite()) {
        // The plan reads only the joint's own entry, but a target is one
        // type for the plan and the reward, which reads them all.
        return Some(if d == t.joint {
            "velocity is not finite".into()
        } else {
            format!("velocity of joint {} is not finite", d + 1)
        });
    }
    (goal(t) == 0.0).then(|| "a zero velocity would stop the phase (not a retiming)".into())
}

pub(super) fn check_targets(targets: &[Target], joints: usize) -> Result<(), PlanError> {
    match targets.iter().enumerate().find_map(|(i, t)| problem_with(t, joints).map(|r| (i, r))) {
        Some((index, reason)) => {
            Err(PlanError::BadConstraint { index, target: Box::new(targets[index].clone()), reason })
        }
        None => Ok(()),
    }
}

pub(super) fn velocity_error_of(achieved: &[Option<f64>], targets: &[Target]) -> f64 {
    achieved
        .iter()
        .zip(targets)
        .map(|(a, t)| a.map_or(f64::INFINITY, |a| (a / goal(t) - 1.0).abs()))
        .fold(0.0, f64::max)
}

pub(super) fn velocity_error(achieved: &[Option<f64>], targets: &[Target]) -> f64 {
    let e = velocity_error_of(achieved, targets);
    if e.is_nan() { f64::INFINITY } else { e }
}

pub(super) fn measure(
    trajectory: &DMatrix<f64>,
    dt: f64,
    targets: &[Target],
) -> Result<Vec<Option<f64>>, PlanError> {
    targets.iter().map(|t| Ok(t.crossing_on(trajectory, dt)?.map(|x| x.velocity[t.joint]))).collect()
}
