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
}

/// Most offset functions per joint: each adds a parameter per joint.
const MAX_SHAPE_FUNCTIONS: usize = 100;

impl Default for ShapeOffsetSettings {
    fn default() -> Self {
        Self { joints: Vec::new(), functions: 5, bound: 0.05 }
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

    /// `multi` with this offset: the `multi_phase_shape` mode.
    pub fn check(&self, multi: MultiPhase) -> Result<MultiPhaseShape, ParamError> {
        self.check_values()?;
        let joints = self.joints_of(multi.joints())?;
        let spacing = PHASE_RANGE / (self.functions - 1) as f64;
        let basis = GaussianBasis::new(0.0, spacing, self.functions, spacing * spacing)?;
        let mut at_start = vec![0.0; self.functions];
        basis.row(0.0, &mut at_start);
        Ok(MultiPhaseShape { multi, basis, joints, bound: self.bound, at_start })
    }
}

/// The `multi_phase_shape` mode: `theta = [alpha_2..alpha_M, T, lambda,
/// d_1,j..d_K,j for each chosen joint j]`.
#[derive(Debug, Clone)]
pub struct MultiPhaseShape {
    multi: MultiPhase,
    basis: GaussianBasis,
    /// 0-based joints the offset moves.
    joints: Vec<usize>,
    bound: f64,
    /// `phi(0)`: the offset is measured from the start.
    at_start: Vec<f64>,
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

    /// The offset weights of `theta`, `K x` (chosen joints).
    pub fn offsets(&self, theta: &[f64]) -> Result<DMatrix<f64>, ParamError> {
        self.check_len(theta)?;
        let d = &theta[self.phase_len()..];
        if let Some(v) = d.iter().find(|v| !v.is_finite()) {
            return Err(ParamError::BadSetting { what: "shape offset", value: *v, expected: "finite" });
        }
        Ok(DMatrix::from_column_slice(self.basis.len(), self.joints.len(), d))
    }

    /// Entries of `theta` that are the multi-phase mode's.
    fn phase_len(&self) -> usize {
        self.multi.m() + 1
    }

    fn check_len(&self, theta: &[f64]) -> Result<(), ParamError> {
        check_theta_len(theta, self.phase_len() + self.basis.len() * self.joints.len(), || self.names())
    }
}

impl Parameterization for MultiPhaseShape {
    fn names(&self) -> Vec<String> {
        let mut names = self.multi.names();
        for &j in &self.joints {
            names.extend((1..=self.basis.len()).map(|k| format!("offset[{k},{}]", j + 1)));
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
        let mut row = vec![0.0; self.basis.len()];
        for (t, &zt) in z.iter().enumerate() {
            self.basis.row(zt, &mut row);
            row.iter_mut().zip(&self.at_start).for_each(|(r, s)| *r -= s);
            for (c, &j) in self.joints.iter().enumerate() {
                q[(t, j)] += row.iter().zip(d.column(c).iter()).map(|(r, d)| r * d).sum::<f64>();
            }
        }
        Ok(q)
    }
}
