//! Shape with phase (docs/method.md §4.4): the multi-phase parameters plus
//! a small, bounded shape offset of chosen joints,
//!
//! ```text
//! q_t,j = (multi-phase position) + sum_k (phi_k(z_t) - phi_k(0)) d_k,j
//! ```
//!
//! with `phi` a coarse normalized Gaussian basis of `K` functions over the
//! phase range. The offset is zero at the start (the movement starts in
//! the demonstration's pose) and, because each `phi(z)` row sums to 1, it
//! moves a joint by at most `max_k d_k,j - min_k d_k,j <= 2 * bound`.
//! With `around_target`, one weight per joint times a bump around the
//! first target's crossing ([`ImpactBump`]) replaces the `K` functions.

use super::{MultiPhase, ParamError, Parameterization, check_theta_len, zero_based};
use crate::basis::{GaussianBasis, PHASE_RANGE};
use crate::rwr::Bounds;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Settings of the shape offset (`[shape]` in a config);
/// [`ShapeOffsetSettings::check`] adds it to a multi-phase mode.
///
/// ```
/// use nalgebra::DMatrix;
/// use phasemp_core::prelude::*;
/// use phasemp_core::params::ShapeOffsetSettings;
/// let demo = DMatrix::from_fn(200, 2, |t, d| (d as f64 + 1.0) * (t as f64 * 0.015).sin());
/// let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
/// let fitted = FittedDemo::new(primitive, 0.01, 200).unwrap();
/// let multi = MultiPhaseSettings::default().check(&fitted).unwrap();
/// let shape = ShapeOffsetSettings { joints: vec![2], ..Default::default() };
/// let mode = shape.check(multi).unwrap();
/// // alpha_2..alpha_9, T, lambda, then five offsets of joint 2.
/// assert_eq!(mode.dim(), 8 + 2 + 5);
/// let mut theta = mode.initial_mean();
/// theta[12] = 0.05; // the middle offset of joint 2
/// let q = mode.trajectory(&theta).unwrap();
/// let q0 = mode.trajectory(&mode.initial_mean()).unwrap();
/// assert_eq!(q.row(0), q0.row(0)); // the start pose is kept
/// assert_eq!(q.column(0), q0.column(0)); // joint 1 is not moved
/// assert!((q[(100, 1)] - q0[(100, 1)]).abs() <= 2.0 * shape.bound);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShapeOffsetSettings {
    /// The joints the offset moves, numbered from 1 as in configs; empty
    /// (the default): every joint.
    pub joints: Vec<usize>,
    /// Offset functions per joint `K` (default 5), centers evenly over the
    /// phase range, each with a standard deviation of one spacing.
    pub functions: usize,
    /// Every offset weight is kept in `[-bound, bound]`, rad (default 0.05),
    /// so the offset moves a joint by at most `2 * bound`.
    pub bound: f64,
    /// `Some(w)`: instead of the `K` functions, one weight per joint times
    /// a bump of half-width `w` (phase units of the range `[0, 100]`)
    /// around the phase where the first target is crossed
    /// ([`ImpactBump`]); the offset then moves a joint by at most `bound`.
    pub around_target: Option<f64>,
}

/// Most offset functions per joint: each adds a parameter per joint.
const MAX_SHAPE_FUNCTIONS: usize = 100;

impl Default for ShapeOffsetSettings {
    fn default() -> Self {
        Self { joints: Vec::new(), functions: 5, bound: 0.05, around_target: None }
    }
}

impl ShapeOffsetSettings {
    /// Whether these are the defaults.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The 0-based joints the offset moves, of a demonstration of `joints` joints.
    pub fn joints_of(&self, joints: usize) -> Result<Vec<usize>, ParamError> {
        if self.joints.is_empty() {
            return Ok((0..joints).collect());
        }
        zero_based(&self.joints, joints)
            .ok_or_else(|| ParamError::ShapeJoints { joints, given: self.joints.clone() })
    }

    /// Checks the settings that do not depend on the demonstration: the
    /// number of offset functions and their bound.
    pub fn check_values(&self) -> Result<(), ParamError> {
        // One function is a constant, which the start anchor cancels.
        if !(2..=MAX_SHAPE_FUNCTIONS).contains(&self.functions) {
            return Err(ParamError::BadSetting {
                what: "shape functions",
                value: self.functions as f64,
                expected: "an integer from 2 to 100",
            });
        }
        if !(self.bound.is_finite() && self.bound > 0.0) {
            return Err(ParamError::BadSetting {
                what: "shape bound",
                value: self.bound,
                expected: "a finite number > 0",
            });
        }
        Ok(())
    }

    /// `multi` with this offset: the `multi_phase_shape` mode (without
    /// `around_target`, which needs [`ShapeOffsetSettings::check_at`]).
    pub fn check(&self, multi: MultiPhase) -> Result<MultiPhaseShape, ParamError> {
        self.check_at(multi, None)
    }

    /// [`ShapeOffsetSettings::check`], with the first target (0-based joint,
    /// position) that `around_target` centres its bump on: the phase where
    /// `multi`'s initial mean first crosses it.
    pub fn check_at(
        &self,
        multi: MultiPhase,
        target: Option<(usize, f64)>,
    ) -> Result<MultiPhaseShape, ParamError> {
        self.check_values()?;
        let joints = self.joints_of(multi.joints())?;
        let offset = match self.around_target {
            Some(width) => Offset::Bump(ImpactBump::at_target(&multi, target, width)?),
            None => Offset::Basis(self.basis()?),
        };
        Ok(MultiPhaseShape { multi, offset, joints, bound: self.bound })
    }

    /// The `K` functions over the phase range and their values at the start.
    fn basis(&self) -> Result<(GaussianBasis, Vec<f64>), ParamError> {
        let spacing = PHASE_RANGE / (self.functions - 1) as f64;
        let basis = GaussianBasis::new(0.0, spacing, self.functions, spacing * spacing)?;
        let mut at_start = vec![0.0; self.functions];
        basis.row(0.0, &mut at_start);
        Ok((basis, at_start))
    }
}

/// The offset of `around_target`: one weight `a` per joint times
///
/// ```text
/// b(z) = (1 - u^2)^3,   u = (z - z_c) / w,   |u| < 1   (0 elsewhere)
/// ```
///
/// around the phase `z_c` where the initial mean first crosses the first
/// target: the joint is moved by `a` at the crossing (the putt's impact)
/// and by less around it, so `|a| <= bound` bounds the offset. It is twice
/// continuously differentiable and 0 outside `|u| < 1`, so the start and
/// the end of the movement are kept (docs/arm.md §5, aim).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpactBump {
    /// `z_c`, the bump's centre in phase.
    pub centre: f64,
    /// `w`, its half-width in phase.
    pub width: f64,
}

impl ImpactBump {
    /// `b(z)`.
    pub fn value(&self, z: f64) -> f64 {
        let u = (z - self.centre) / self.width;
        if u.abs() >= 1.0 { 0.0 } else { (1.0 - u * u).powi(3) }
    }

    /// The bump of half-width `width` around `target`'s first crossing by
    /// `multi`'s initial mean (its phase linearly interpolated).
    fn at_target(multi: &MultiPhase, target: Option<(usize, f64)>, width: f64) -> Result<Self, ParamError> {
        if !(width.is_finite() && width > 0.0 && width <= PHASE_RANGE) {
            return Err(ParamError::BadSetting {
                what: "shape.around_target",
                value: width,
                expected: "a half-width in phase from 0 (excluded) to 100",
            });
        }
        let no_crossing = |value: f64| ParamError::BadSetting {
            what: "shape.around_target's target",
            value,
            expected: "a target the initial mean crosses",
        };
        let (joint, position) = target.ok_or(no_crossing(f64::NAN))?;
        let mean = multi.initial_mean();
        let q = multi.trajectory(&mean)?;
        let z = multi.phase(&mean)?;
        if joint >= q.ncols() {
            return Err(no_crossing(joint as f64 + 1.0));
        }
        let column: Vec<f64> = q.column(joint).iter().copied().collect();
        let crossing =
            crate::crossing::first_crossing(&q, multi.dt(), joint, position)?.ok_or(no_crossing(position))?;
        let i = crossing.index;
        let (a, b) = (column[i], column[(i + 1).min(column.len() - 1)]);
        let u = if b == a { 0.0 } else { (position - a) / (b - a) };
        let centre = z[i] + u * (z[(i + 1).min(z.len() - 1)] - z[i]);
        Ok(Self { centre, width })
    }
}

/// What the offset weights multiply.
#[derive(Debug, Clone)]
enum Offset {
    /// `phi_k(z) - phi_k(0)` of `K` functions.
    Basis((GaussianBasis, Vec<f64>)),
    /// One bump around the target's crossing.
    Bump(ImpactBump),
}

impl Offset {
    /// Functions per joint.
    fn len(&self) -> usize {
        match self {
            Offset::Basis((basis, _)) => basis.len(),
            Offset::Bump(_) => 1,
        }
    }

    /// The functions' values at phase `z` into `row`.
    fn row(&self, z: f64, row: &mut [f64]) {
        match self {
            Offset::Basis((basis, at_start)) => {
                basis.row(z, row);
                row.iter_mut().zip(at_start).for_each(|(r, s)| *r -= s);
            }
            Offset::Bump(bump) => row[0] = bump.value(z),
        }
    }
}

/// The `multi_phase_shape` mode: `theta = [alpha_2..alpha_M, T, lambda,
/// d_1,j..d_K,j for each chosen joint j]`.
#[derive(Debug, Clone)]
pub struct MultiPhaseShape {
    multi: MultiPhase,
    offset: Offset,
    /// 0-based joints the offset moves.
    joints: Vec<usize>,
    bound: f64,
}

impl MultiPhaseShape {
    /// The multi-phase mode whose trajectories the offset moves.
    pub fn multi(&self) -> &MultiPhase {
        &self.multi
    }

    /// The 0-based joints the offset moves.
    pub fn offset_joints(&self) -> &[usize] {
        &self.joints
    }

    /// The bump of `around_target`, if that is the offset.
    pub fn bump(&self) -> Option<ImpactBump> {
        match self.offset {
            Offset::Bump(b) => Some(b),
            Offset::Basis(_) => None,
        }
    }

    /// The offset weights of `theta`, `K x` (chosen joints).
    pub fn offsets(&self, theta: &[f64]) -> Result<DMatrix<f64>, ParamError> {
        self.check_len(theta)?;
        let d = &theta[self.phase_len()..];
        if let Some(v) = d.iter().find(|v| !v.is_finite()) {
            return Err(ParamError::BadSetting { what: "shape offset", value: *v, expected: "finite" });
        }
        Ok(DMatrix::from_column_slice(self.offset.len(), self.joints.len(), d))
    }

    /// Entries of `theta` that are the multi-phase mode's.
    fn phase_len(&self) -> usize {
        self.multi.m() + 1
    }

    fn check_len(&self, theta: &[f64]) -> Result<(), ParamError> {
        check_theta_len(theta, self.phase_len() + self.offset.len() * self.joints.len(), || self.names())
    }
}

impl Parameterization for MultiPhaseShape {
    fn names(&self) -> Vec<String> {
        let mut names = self.multi.names();
        for &j in &self.joints {
            names.extend((1..=self.offset.len()).map(|k| format!("offset[{k},{}]", j + 1)));
        }
        names
    }

    fn bounds(&self) -> Bounds {
        let mut bounds = self.multi.bounds();
        let extra = self.dim() - bounds.lower.len();
        bounds.lower.extend(std::iter::repeat_n(-self.bound, extra));
        bounds.upper.extend(std::iter::repeat_n(self.bound, extra));
        bounds.integer.extend(std::iter::repeat_n(false, extra));
        bounds
    }

    fn initial_mean(&self) -> Vec<f64> {
        let mut mean = self.multi.initial_mean();
        mean.resize(self.dim(), 0.0);
        mean
    }

    fn dt(&self) -> f64 {
        self.multi.dt()
    }

    fn joints(&self) -> usize {
        self.multi.joints()
    }

    fn phase(&self, theta: &[f64]) -> Result<Vec<f64>, ParamError> {
        self.check_len(theta)?;
        self.multi.phase(&theta[..self.phase_len()])
    }

    fn trajectory(&self, theta: &[f64]) -> Result<DMatrix<f64>, ParamError> {
        let d = self.offsets(theta)?;
        let (z, lambda) = self.multi.phase_and_amplitude(&theta[..self.phase_len()])?;
        let mut q = self.multi.primitive().trajectory_with(&z, lambda, self.multi.amplitude())?;
        let mut row = vec![0.0; self.offset.len()];
        for (t, &zt) in z.iter().enumerate() {
            self.offset.row(zt, &mut row);
            for (c, &j) in self.joints.iter().enumerate() {
                q[(t, j)] += row.iter().zip(d.column(c).iter()).map(|(r, d)| r * d).sum::<f64>();
            }
        }
        Ok(q)
    }
}
