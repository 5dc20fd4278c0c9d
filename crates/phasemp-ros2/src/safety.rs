//! The limits every trajectory is checked against before it is sent: a
//! position range and a speed limit per joint. A trajectory that leaves
//! them is not sent; the rollout scores 0 and is counted by its
//! [`Violation::cause`].

use crate::options::OptionsError;
use crate::points::Points;

/// Position and velocity limits, one of each per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// `[lower, upper]`, rad.
    pub position: Vec<[f64; 2]>,
    /// The speed limit, rad/s.
    pub velocity: Vec<f64>,
}

/// What a violation exceeded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// Below the lower position limit.
    Lower,
    /// Above the upper position limit.
    Upper,
    /// Faster than the speed limit.
    Speed,
}

/// The first point of a trajectory that leaves the limits.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what} leaves the limits at {time:.4} s: joint {} ({joint}) has a {}", .index + 1, describe(.bound, .value, .limit))]
pub struct Violation {
    /// What was checked: "the trajectory", "the move to the start pose".
    pub what: &'static str,
    /// 0-based joint index.
    pub index: usize,
    /// The robot's joint name.
    pub joint: String,
    /// Seconds from the start of what was checked.
    pub time: f64,
    /// Which limit.
    pub bound: Bound,
    /// The value, rad or rad/s.
    pub value: f64,
    /// The limit it exceeded.
    pub limit: f64,
}

fn describe(bound: &Bound, value: &f64, limit: &f64) -> String {
    match bound {
        Bound::Lower => format!("position {value:.6} rad below the lower limit {limit} rad"),
        Bound::Upper => format!("position {value:.6} rad above the upper limit {limit} rad"),
        Bound::Speed => format!("speed {:.6} rad/s above the limit {limit} rad/s", value.abs()),
    }
}

impl Violation {
    /// The cause it is counted under: `position_limit` or `velocity_limit`.
    pub fn cause(&self) -> &'static str {
        match self.bound {
            Bound::Lower | Bound::Upper => crate::plant::causes::POSITION_LIMIT,
            Bound::Speed => crate::plant::causes::VELOCITY_LIMIT,
        }
    }
}

impl Limits {
    /// The limits of `joints` joints from the config's lists.
    pub fn new(position: &[[f64; 2]], velocity: &[f64], joints: usize) -> Result<Self, OptionsError> {
        let bad = |key: String, message: String| OptionsError { key, message };
        if position.len() != joints {
            return Err(bad(
                "position_limits".into(),
                format!("has {} [lower, upper] pairs, expected one per joint ({joints})", position.len()),
            ));
        }
        if velocity.len() != joints {
            return Err(bad(
                "velocity_limits".into(),
                format!("has {} values, expected one per joint ({joints})", velocity.len()),
            ));
        }
        for (i, [lower, upper]) in position.iter().enumerate() {
            if !(lower.is_finite() && upper.is_finite() && lower < upper) {
                return Err(bad(
                    format!("position_limits[{}]", i + 1),
                    format!("is [{lower}, {upper}], expected finite limits with lower < upper"),
                ));
            }
        }
        if let Some(i) = velocity.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(bad(
                format!("velocity_limits[{}]", i + 1),
                format!("is {}, expected > 0", velocity[i]),
            ));
        }
        Ok(Self { position: position.to_vec(), velocity: velocity.to_vec() })
    }

    /// The first sample of `points` (in time, then joint order) outside the
    /// limits; `names` are the robot's joint names, one per column.
    pub fn check(&self, points: &Points, names: &[String], what: &'static str) -> Result<(), Violation> {
        for (k, &time) in points.times.iter().enumerate() {
            for (j, joint) in names.iter().enumerate() {
                let (q, v) = (points.positions[(k, j)], points.velocities[(k, j)]);
                if let Some((bound, value, limit)) = exceeded(q, v, self.position[j], self.velocity[j]) {
                    let joint = joint.clone();
                    return Err(Violation { what, index: j, joint, time, bound, value, limit });
                }
            }
        }
        Ok(())
    }
}

/// The limit position `q` or velocity `v` exceeds, with the value and the
/// limit; a NaN exceeds them all.
fn exceeded(q: f64, v: f64, [lower, upper]: [f64; 2], speed: f64) -> Option<(Bound, f64, f64)> {
    if q.is_nan() || q < lower {
        Some((Bound::Lower, q, lower))
    } else if q > upper {
        Some((Bound::Upper, q, upper))
    } else if v.is_nan() || v.abs() > speed {
        Some((Bound::Speed, v, speed))
    } else {
        None
    }
}
