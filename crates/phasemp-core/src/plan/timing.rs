//! The timing program: the QP in the squared phase rate `x = b / b_0` on
//! the grid (objective, held points of the velocity targets, rate, speed
//! and acceleration limits), the phase of each target's crossing along the
//! path, the checks that name the target a failure comes from, and the
//! solve with Clarabel.

use super::path::{Path, path_derivatives};
use super::qp::{Constraints, Quadratic, is_infeasible, solve_clarabel};
use super::target::goal;
use super::{PlanError, PlanSettings, is_positive};
use crate::basis::PHASE_RANGE;
use crate::crossing::CrossingCounter;
use crate::primitive::{Amplitude, Primitive};
use crate::reward::Target;
use clarabel::solver::SolverStatus;
use std::collections::BTreeMap;

/// What one target fixes: the grid points where its joint's velocity is held.
struct Hold {
    /// Grid indices of the window.
    indices: Vec<usize>,
}

/// The timing program's data.
pub(super) struct Program<'a> {
    pub(super) path: &'a Path,
    pub(super) settings: &'a PlanSettings,
    /// Amplitude of the path (the problem's) and what it scales (the mode's).
    pub(super) lambda: f64,
    pub(super) amplitude: &'a Amplitude,
    /// Original phase rate `zdot_0`.
    pub(super) rate0: f64,
    pub(super) dt: f64,
    pub(super) joints: usize,
}

impl Program<'_> {
    fn b0(&self) -> f64 {
        self.rate0 * self.rate0
    }

    /// The phase of target `c`'s crossing along the path (its first, or
    /// the one it names, counted on the grid), and the direction check there.
    pub(super) fn crossing(&self, primitive: &Primitive, index: usize, c: &Target) -> Result<f64, PlanError> {
        let path = self.path;
        let j = c.joint;
        let mut counter = CrossingCounter::new(c.position, c.crossing)?;
        let interval = path.q.iter().find_map(|q| counter.push(q[j]));
        let Some(i) = interval else {
            return Err(PlanError::NoCrossing { index, target: Box::new(c.clone()) });
        };
        // Bisection on the continuous path within the grid interval.
        let (mut lo, mut hi) = (path.z[i], path.z[i + 1]);
        let below = path.q[i][j] < c.position;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let q = path_derivatives(primitive, mid, self.lambda, self.amplitude)?[0][j];
            if (q < c.position) == below {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let z_star = 0.5 * (lo + hi);
        let slope = path_derivatives(primitive, z_star, self.lambda, self.amplitude)?[1][j];
        if !is_positive(slope * goal(c)) {
            return Err(PlanError::WrongDirection {
                index,
                target: Box::new(c.clone()),
                phase: z_star,
                slope,
            });
        }
        Ok(z_star)
    }

    /// The window of grid points around `z_star` where a target holds its
    /// joint at `velocity`.
    fn hold(&self, index: usize, c: &Target, z_star: f64, velocity: f64) -> Result<Hold, PlanError> {
        let path = self.path;
        let j = c.joint;
        let bracket = ((z_star / path.dz).floor() as usize).min(path.z.len() - 2);
        // Phase rate at the target, from the slope at the bracketing points.
        let slope = 0.5 * (path.d1[bracket][j] + path.d1[bracket + 1][j]);
        let half = self.settings.hold_steps * self.dt * (velocity / slope).abs();
        let first = ((z_star - half) / path.dz).floor().max(0.0) as usize;
        let last = (((z_star + half) / path.dz).ceil() as usize).min(path.z.len() - 1);
        let indices: Vec<usize> = (first.min(bracket)..=last.max(bracket + 1)).collect();
        for &i in &indices {
            let slope = path.d1[i][j];
            if !is_positive(slope * velocity) {
                return Err(PlanError::WrongDirection {
                    index,
                    target: Box::new(c.clone()),
                    phase: path.z[i],
                    slope,
                });
            }
        }
        Ok(Hold { indices })
    }

    /// Solves the timing program for targets with velocities `goals`; `b` on the grid.
    pub(super) fn solve(
        &self,
        targets: &[Target],
        crossings: &[f64],
        goals: &[f64],
    ) -> Result<Vec<f64>, PlanError> {
        let b0 = self.b0();
        let min_x = self.settings.min_rate_ratio * self.settings.min_rate_ratio;
        // Held values x_i = b_i / b0, by grid index, with the target that fixed them.
        let mut held: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
        for (index, ((c, &z_star), &v)) in targets.iter().zip(crossings).zip(goals).enumerate() {
            let hold = self.hold(index, c, z_star, v)?;
            for &i in &hold.indices {
                let x = (v / self.path.d1[i][c.joint]).powi(2) / b0;
                if !x.is_finite() {
                    return Err(PlanError::BadConstraint {
                        index,
                        target: Box::new(c.clone()),
                        reason: format!("needs a phase rate of {} times the original", x.sqrt()),
                    });
                }
                if x < min_x {
                    return Err(PlanError::BelowMinimumRate {
                        index,
                        target: Box::new(c.clone()),
                        rate: (x * b0).sqrt(),
                        min_rate: self.rate0 * self.settings.min_rate_ratio,
                    });
                }
                if let Some(&(other, first)) = held.get(&i)
                    && (other / x - 1.0).abs() > 1e-9
                {
                    return Err(PlanError::Conflict {
                        first,
                        second: index,
                        phase: self.path.z[i],
                        first_rate: (other * b0).sqrt(),
                        second_rate: (x * b0).sqrt(),
                    });
                }
                held.entry(i).or_insert((x, index));
            }
            self.check_limits_at_hold(index, c, &hold, &held)?;
        }
        let solution = self.solve_qp(&held);
        match solution {
            Ok(x) => Ok(x.iter().map(|x| x.max(min_x) * b0).collect()),
            Err(status) if is_infeasible(status) => {
                // Name the first target that is infeasible on its own with the limits.
                let mut culprit = None;
                for index in 0..targets.len() {
                    let alone: BTreeMap<usize, (f64, usize)> =
                        held.iter().filter(|(_, (_, k))| *k == index).map(|(i, v)| (*i, *v)).collect();
                    if self.solve_qp(&alone).is_err_and(is_infeasible) {
                        culprit = Some(index);
                        break;
                    }
                }
                Err(PlanError::Infeasible { target: culprit, status: format!("{status:?}") })
            }
            Err(status) => Err(PlanError::Solver { stage: "timing", status: format!("{status:?}") }),
        }
    }

    /// Speed and acceleration limits that the held points alone already break.
    fn check_limits_at_hold(
        &self,
        index: usize,
        c: &Target,
        hold: &Hold,
        held: &BTreeMap<usize, (f64, usize)>,
    ) -> Result<(), PlanError> {
        let path = self.path;
        let b0 = self.b0();
        if let Some(limits) = &self.settings.speed_limits {
            for &i in &hold.indices {
                let b = held[&i].0 * b0;
                for (d, &limit) in limits.iter().enumerate() {
                    let required = path.d1[i][d].abs() * b.sqrt();
                    if required > limit * (1.0 + 1e-9) {
                        return Err(PlanError::SpeedLimit {
                            index,
                            target: Box::new(c.clone()),
                            joint: d,
                            limit,
                            required,
                        });
                    }
                }
            }
        }
        if let Some(limits) = &self.settings.accel_limits {
            for w in hold.indices.windows(2) {
                let (i, k) = (w[0], w[1]);
                let (bi, bk) = (held[&i].0 * b0, held[&k].0 * b0);
                for (d, &limit) in limits.iter().enumerate() {
                    let a = path.d2[i][d] * bi + path.d1[i][d] * (bk - bi) / (2.0 * path.dz);
                    if a.abs() > limit * (1.0 + 1e-9) {
                        return Err(PlanError::AccelLimit {
                            index,
                            target: Box::new(c.clone()),
                            joint: d,
                            limit,
                            required: a.abs(),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// The QP in `x = b / b0` with the held points fixed; the solver's
    /// status when it has no solution.
    fn solve_qp(&self, held: &BTreeMap<usize, (f64, usize)>) -> Result<Vec<f64>, SolverStatus> {
        let path = self.path;
        let s = self.settings;
        let g = path.z.len();
        let b0 = self.b0();
        let dz = path.dz;
        let tau = dz / self.rate0;
        let mut obj = Quadratic::new(g);
        let mut row: Vec<(usize, f64)> = Vec::with_capacity(2);
        for i in 0..g {
            if s.rate_weight > 0.0 {
                obj.add_square(&[(i, 1.0)], 1.0, s.rate_weight * tau);
            }
            obj.q[i] -= 0.5 * s.duration_weight * tau;
            if i + 1 == g {
                continue;
            }
            if s.smooth_weight > 0.0 {
                let k = PHASE_RANGE / (2.0 * dz);
                obj.add_square(&[(i, -k), (i + 1, k)], 0.0, s.smooth_weight * tau);
            }
            if s.accel_weight > 0.0 {
                for d in 0..self.joints {
                    // a - a0 = b0 [q'' (x_i - 1) + q' (x_{i+1} - x_i) / (2 dz)]
                    let (q1, q2) = (path.d1[i][d], path.d2[i][d]);
                    let k = q1 / (2.0 * dz);
                    row.clear();
                    row.push((i, b0 * (q2 - k)));
                    row.push((i + 1, b0 * k));
                    obj.add_square(&row, b0 * q2, s.accel_weight * tau);
                }
            }
        }
        let mut cons = Constraints::default();
        for (&i, &(x, _)) in held {
            cons.equality(&[(i, 1.0)], x);
        }
        let min_x = s.min_rate_ratio * s.min_rate_ratio;
        for i in 0..g {
            cons.inequality(&[(i, -1.0)], -min_x);
        }
        if let Some(limits) = &s.speed_limits {
            for i in 0..g {
                for (d, &limit) in limits.iter().enumerate() {
                    let k = b0 * path.d1[i][d] * path.d1[i][d];
                    if limit.is_finite() && k > 0.0 {
                        cons.inequality(&[(i, k)], limit * limit);
                    }
                }
            }
        }
        if let Some(limits) = &s.accel_limits {
            for i in 0..g - 1 {
                for (d, &limit) in limits.iter().enumerate() {
                    if !limit.is_finite() {
                        continue;
                    }
                    let (q1, q2) = (path.d1[i][d], path.d2[i][d]);
                    let k = q1 / (2.0 * dz);
                    let (a, c) = (b0 * (q2 - k), b0 * k);
                    cons.inequality(&[(i, a), (i + 1, c)], limit);
                    cons.inequality(&[(i, -a), (i + 1, -c)], limit);
                }
            }
        }
        solve_clarabel(obj, cons, g)
    }
}
