//! The putt's warm start goal (docs/arm.md §5, the warm start): from the
//! hole's distance and the green, the launch speed the ball needs; from the
//! original putt's strike, the head speed that launches it; from the
//! original putt's head speed per velocity of the joint of interest, the
//! crossing velocity to plan for. The warm start then corrects on the
//! ball's measured launch speed.

use super::{Measured, WarmGoal};
use biorob_sim::ArmModel;
use biorob_sim::Executed;
use biorob_sim::golf::{Putt, PuttResult};
use serde::{Deserialize, Serialize};

/// How far past the hole's centre the warm start sends the ball, as a
/// fraction of the hole's distance, beyond the hole's radius: a ball that
/// stops short never drops, one that rolls over the hole slower than the
/// capture speed (1.31 m/s, 1.56 m of roll left on this green) does.
pub const PAST_THE_HOLE: f64 = 0.05;

/// Every step from the hole's distance to the crossing velocity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PuttEstimate {
    /// Where the ball should stop, m: the hole's distance plus its radius
    /// plus [`PAST_THE_HOLE`] of the distance.
    pub aim_distance: f64,
    /// The launch speed that rolls a ball without spin that far, m/s.
    pub launch_speed: f64,
    /// The original putt (`mu_0` executed): the ball's launch speed, m/s.
    pub original_launch_speed: f64,
    /// ... the head's speed just before it touched the ball, m/s.
    pub original_head_speed: f64,
    /// ... their ratio, ball over head.
    pub strike_ratio: f64,
    /// The free head's mass that ratio implies, kg (`null`: none does).
    pub effective_head_mass: Option<f64>,
    /// The head speed that launches the ball at `launch_speed`, m/s.
    pub head_speed: f64,
    /// The original putt's head speed per velocity of the joint of
    /// interest at its crossing, m/s per rad/s.
    pub head_speed_per_joint_velocity: f64,
    /// The velocity of the joint of interest to plan for, rad/s.
    pub joint_velocity: f64,
    /// That over the original putt's: every joint's crossing velocity is
    /// the original one times this.
    pub ratio: f64,
}

/// The putt's goal for the warm start: the launch speed of
/// [`PuttEstimate`], and the crossing velocity it was derived to need.
#[derive(Debug, Clone)]
pub struct PuttGoal {
    pub(crate) estimate: PuttEstimate,
    velocity: Vec<f64>,
    /// `R / D`, rad: the largest aim error whose line still crosses the hole.
    aim_allowance: f64,
}

impl PuttGoal {
    /// The goal of `putt` (aimed), from the original movement executed
    /// (`executed`, its ball `result`, its crossing velocity of every joint
    /// `crossing` of `joint`); why not, if that putt gives no estimate.
    pub(crate) fn of(
        model: &ArmModel,
        putt: &Putt,
        executed: &Executed,
        result: &PuttResult,
        crossing: &[f64],
        joint: usize,
    ) -> Result<Self, String> {
        let distance = putt.green().hole_distance;
        let aim_distance = distance * (1.0 + PAST_THE_HOLE) + putt.ball().hole_diameter / 2.0;
        let launch_speed = putt.launch_speed_for(aim_distance);
        let impact = result.impact_time.ok_or("the original movement (mu_0) does not strike the ball")?;
        let original_head_speed = head_speed_before(model, executed, impact)
            .ok_or("the head's speed before the original movement's strike is not measured")?;
        let original_launch_speed = result.launch_speed;
        let strike_ratio = original_launch_speed / original_head_speed;
        let head_speed = launch_speed / strike_ratio;
        let head_speed_per_joint_velocity = original_head_speed / crossing[joint].abs();
        let joint_velocity = crossing[joint].signum() * head_speed / head_speed_per_joint_velocity;
        let ratio = joint_velocity / crossing[joint];
        let finite =
            [strike_ratio, head_speed, joint_velocity, ratio].iter().all(|x| x.is_finite() && *x > 0.0);
        if !(finite && original_launch_speed > 0.0) {
            return Err(format!(
                "the original putt gives no estimate (launch {original_launch_speed} m/s, head \
                 {original_head_speed} m/s, joint {} at {} rad/s)",
                joint + 1,
                crossing[joint]
            ));
        }
        let estimate = PuttEstimate {
            aim_distance,
            launch_speed,
            original_launch_speed,
            original_head_speed,
            strike_ratio,
            effective_head_mass: putt.effective_head_mass(strike_ratio),
            head_speed,
            head_speed_per_joint_velocity,
            joint_velocity,
            ratio,
        };
        let aim_allowance = putt.ball().hole_diameter / 2.0 / distance;
        Ok(Self { estimate, velocity: crossing.iter().map(|v| v * ratio).collect(), aim_allowance })
    }
}

/// The head's speed over the sensor sample before `impact`, m/s.
fn head_speed_before(model: &ArmModel, executed: &Executed, impact: f64) -> Option<f64> {
    let k = executed.time.iter().rposition(|t| *t <= impact)?;
    let (a, b) = (executed.link.get(k.checked_sub(1)?)?, executed.link.get(k)?);
    let (pa, pb) = (model.putter_head_pose(a)?, model.putter_head_pose(b)?);
    Some((pb.translation.vector - pa.translation.vector).norm() * executed.rate_hz)
}

impl WarmGoal for PuttGoal {
    fn velocity(&self) -> (Vec<f64>, serde_json::Value) {
        (self.velocity.clone(), serde_json::to_value(&self.estimate).expect("estimates serialize"))
    }

    fn wanted(&self) -> f64 {
        self.estimate.launch_speed
    }

    fn measure(&self, measured: &Measured) -> Option<f64> {
        measured.signals.get::<PuttResult>().map(|r| r.launch_speed).filter(|v| *v > 0.0)
    }

    fn steer(&self, measured: &Measured) -> Option<f64> {
        measured.signals.get::<PuttResult>().and_then(|r| r.aim_error).filter(|a| a.is_finite())
    }

    /// A quarter of what the hole allows, `R / (4 D)`: the capture speed
    /// of a path `b` off the centre falls with `sqrt(1 - (b / R)^2)`, 3 %
    /// at `R / 4`.
    fn steer_tolerance(&self) -> f64 {
        self.aim_allowance / 4.0
    }
}
