//! The fixed path `q(z)` (`lambda Psi(z) w`, or about the start pose as the
//! mode's amplitude says, docs/method.md §2.2) and its analytic derivatives
//! `q'(z)`, `q''(z)` with respect to the phase, at one phase and on the
//! planning grid `z_0 = 0 < ... < z_{G-1} = Z`.

use super::PlanError;
use crate::basis::{BasisError, PHASE_RANGE};
use crate::primitive::{Amplitude, Primitive, PrimitiveError};

/// The path `q(z)`, `q'(z)` and `q''(z)` (per phase unit) of the primitive
/// with amplitude `lambda` applied as `amplitude` says, at phase `z`, each
/// of length `D`, from the analytic derivatives of the
/// normalized Gaussian basis: with `u_k = -(z - c_k)/h` and
/// `ubar = sum_k psi_k u_k`, `psi_k' = psi_k (u_k - ubar)` and
/// `psi_k'' = psi_k' (u_k - ubar) - psi_k sum_j psi_j' u_j`.
pub fn path_derivatives(
    primitive: &Primitive,
    z: f64,
    lambda: f64,
    amplitude: &Amplitude,
) -> Result<[Vec<f64>; 3], PrimitiveError> {
    if !lambda.is_finite() {
        return Err(PrimitiveError::BadAmplitude(lambda));
    }
    if !z.is_finite() {
        return Err(BasisError::BadPoint { index: 0, value: z }.into());
    }
    let basis = primitive.basis();
    let n = basis.len();
    let mut psi = vec![0.0; n];
    basis.row(z, &mut psi);
    let h = basis.variance();
    let u: Vec<f64> = (0..n).map(|k| -(z - basis.center(k)) / h).collect();
    let ubar: f64 = psi.iter().zip(&u).map(|(p, u)| p * u).sum();
    let d1: Vec<f64> = psi.iter().zip(&u).map(|(p, u)| p * (u - ubar)).collect();
    let s1: f64 = d1.iter().zip(&u).map(|(p, u)| p * u).sum();
    let d2: Vec<f64> = (0..n).map(|k| d1[k] * (u[k] - ubar) - psi[k] * s1).collect();
    let w = primitive.weights();
    let unscaled = |row: &[f64], d: usize| (0..n).map(|k| row[k] * w[(k, d)]).sum::<f64>();
    let joints = 0..w.ncols();
    let position = joints.clone().map(|d| amplitude.apply(d, lambda, unscaled(&psi, d), 1.0)).collect();
    let derivative = |row: &[f64]| {
        joints.clone().map(|d| amplitude.of(d, lambda) * unscaled(row, d)).collect::<Vec<f64>>()
    };
    Ok([position, derivative(&d1), derivative(&d2)])
}

/// The path and its derivatives on the grid.
pub(super) struct Path {
    pub(super) z: Vec<f64>,
    pub(super) dz: f64,
    pub(super) q: Vec<Vec<f64>>,
    pub(super) d1: Vec<Vec<f64>>,
    pub(super) d2: Vec<Vec<f64>>,
}

impl Path {
    pub(super) fn new(
        primitive: &Primitive,
        grid: usize,
        lambda: f64,
        amplitude: &Amplitude,
    ) -> Result<Self, PlanError> {
        let dz = PHASE_RANGE / (grid - 1) as f64;
        let z: Vec<f64> =
            (0..grid).map(|i| if i + 1 == grid { PHASE_RANGE } else { i as f64 * dz }).collect();
        let (mut q, mut d1, mut d2) = (Vec::new(), Vec::new(), Vec::new());
        for &zi in &z {
            let [a, b, c] = path_derivatives(primitive, zi, lambda, amplitude)?;
            q.push(a);
            d1.push(b);
            d2.push(c);
        }
        Ok(Self { z, dz, q, d1, d2 })
    }
}
