//! The phase: the multi-parameter phase of eqs. (4)-(6) and the uniform
//! (single-parameter) phase (SPEC 2.4).

use crate::basis::{BasisError, GaussianBasis, PHASE_RANGE};
use thiserror::Error;

/// Errors from computing a phase.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PhaseError {
    /// The phase-rate basis could not be built (bad `T`, `M` or `k_phi`).
    #[error(transparent)]
    Basis(#[from] BasisError),
    /// A phase weight was not a finite number > 0.
    #[error("phase weight alpha_{index} is {value}, expected a finite number > 0", index = .index + 1)]
    BadAlpha {
        /// 0-based index of the weight.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The time step was not a finite number > 0.
    #[error("time step dt must be finite and > 0, got {0}")]
    BadTimeStep(f64),
}

/// The multi-parameter phase `z_norm` (SPEC 2.4) of a movement of `t_steps`
/// samples: `zdot = Phi alpha` on the phase-rate basis with variance factor
/// `k_phi`, Euler-integrated from `z_1 = 0` with step `dt`, normalized so that
/// the last sample is exactly `Z = 100`.
///
/// `dt` cancels in the normalization, so the integration runs in units of
/// `dt` and the result does not depend on it (bit for bit); it is still
/// validated, since it is part of the model.
///
/// ```
/// let z = phasemp_core::phase::phase(&[1.0, 1.0, 1.0], 5, 0.01, 1.0).unwrap();
/// let uniform = phasemp_core::phase::uniform_phase(5).unwrap();
/// for (a, b) in z.iter().zip(&uniform) {
///     assert!((a - b).abs() < 1e-12);
/// }
/// ```
pub fn phase(alpha: &[f64], t_steps: usize, dt: f64, k_phi: f64) -> Result<Vec<f64>, PhaseError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(PhaseError::BadTimeStep(dt));
    }
    let mut z = Vec::new();
    PhaseWorkspace::default().phase_into(alpha, t_steps, k_phi, &mut z)?;
    Ok(z)
}

/// The phase rate `zdot_t = sum_m phi_m(t) alpha_m` at `t = 1..T-1` (eq. 4).
pub fn phase_rate(alpha: &[f64], t_steps: usize, k_phi: f64) -> Result<Vec<f64>, PhaseError> {
    let basis = GaussianBasis::phase_rate(t_steps, alpha.len(), k_phi)?;
    check_alpha(alpha)?;
    let mut rate = vec![0.0; t_steps - 1];
    PhaseWorkspace::default().rate_into(&basis, alpha, &mut rate);
    Ok(rate)
}

/// The uniform phase `z_t = Z (t-1)/(T-1)`, `t = 1..T` (SPEC 2.4, last item).
pub fn uniform_phase(t_steps: usize) -> Result<Vec<f64>, PhaseError> {
    if t_steps < 2 {
        return Err(BasisError::TooFewSteps(t_steps).into());
    }
    let last = (t_steps - 1) as f64;
    let mut z: Vec<f64> = (0..t_steps).map(|i| PHASE_RANGE * i as f64 / last).collect();
    z[t_steps - 1] = PHASE_RANGE;
    Ok(z)
}

fn check_alpha(alpha: &[f64]) -> Result<(), PhaseError> {
    match alpha.iter().position(|a| !(a.is_finite() && *a > 0.0)) {
        Some(index) => Err(PhaseError::BadAlpha { index, value: alpha[index] }),
        None => Ok(()),
    }
}

/// Scratch buffers for computing phases repeatedly without allocating
/// (one per thread in a rollout loop).
#[derive(Debug, Default, Clone)]
pub struct PhaseWorkspace {
    values: Vec<f64>,
    ratios: Vec<f64>,
}

impl PhaseWorkspace {
    /// Computes the normalized phase of `t_steps` samples into `z`.
    pub fn phase_into(
        &mut self,
        alpha: &[f64],
        t_steps: usize,
        k_phi: f64,
        z: &mut Vec<f64>,
    ) -> Result<(), PhaseError> {
        let basis = GaussianBasis::phase_rate(t_steps, alpha.len(), k_phi)?;
        check_alpha(alpha)?;
        z.clear();
        z.resize(t_steps, 0.0);
        self.rate_into(&basis, alpha, &mut z[1..]);
        integrate_and_normalize(z);
        Ok(())
    }

    /// Writes `zdot_t` for `t = 1..T-1` into `rate` (length `T-1`).
    ///
    /// Rows of the phase-rate basis are not built one by one (two `exp`
    /// calls a row would dominate a rollout). Along `t` each unnormalized
    /// Gaussian obeys `b(t+1) = b(t) r(t)`, `r(t+1) = r(t) exp(-1/h)`, so a
    /// block of rows costs a few multiplications per function. Every block
    /// restarts from an exactly evaluated row, which bounds both the rounding
    /// drift (~1e-12 relative) and the dynamic range inside the block.
    fn rate_into(&mut self, basis: &GaussianBasis, alpha: &[f64], rate: &mut [f64]) {
        let m = basis.len();
        let t_steps = rate.len() + 1;
        let h = basis.variance();
        let block = recurrence_block_len(h, t_steps);
        self.values.resize(m, 0.0);
        self.ratios.resize(m, 0.0);
        let decay = (-1.0 / h).exp();
        let spacing_factor = if m > 1 { ((basis.center(1) - basis.center(0)) / h).exp() } else { 1.0 };
        let mut start = 1;
        while start < t_steps {
            let end = (start + block).min(t_steps);
            let t0 = start as f64;
            basis.unnormalized_row(t0, &mut self.values);
            // r_k(t0) = exp(-(2 (t0 - c_k) + 1) / (2h)), and r_{k+1}/r_k = exp(s/h).
            let mut r = (-(2.0 * (t0 - basis.center(0)) + 1.0) / (2.0 * h)).exp();
            for ratio in self.ratios.iter_mut() {
                *ratio = r;
                r *= spacing_factor;
            }
            for t in start..end {
                let (mut num, mut den) = (0.0, 0.0);
                for (b, a) in self.values.iter().zip(alpha) {
                    num += b * a;
                    den += b;
                }
                rate[t - 1] = num / den;
                if t + 1 < end {
                    for (b, r) in self.values.iter_mut().zip(self.ratios.iter_mut()) {
                        *b *= *r;
                        *r *= decay;
                    }
                }
            }
            start = end;
        }
    }
}

/// Rows per exactly-restarted block of the rate recurrence. Inside a block an
/// unnormalized Gaussian changes by at most `exp(len * T/h)` relative to the
/// row's largest value at the block start; keeping that below `exp(300)`
/// rules out overflow, and 128 rows bound the accumulated rounding.
fn recurrence_block_len(h: f64, t_steps: usize) -> usize {
    let safe = (300.0 * h / t_steps as f64).floor();
    if safe >= 128.0 {
        128
    } else if safe >= 1.0 {
        safe as usize
    } else {
        1
    }
}

/// Euler integration in units of `dt` (which cancels) and normalization (6).
/// Expects `z[0] = 0` and `z[1..]` holding the rates.
fn integrate_and_normalize(z: &mut [f64]) {
    let n = z.len();
    z[0] = 0.0;
    for i in 1..n {
        z[i] += z[i - 1];
    }
    let scale = PHASE_RANGE / z[n - 1];
    z.iter_mut().for_each(|v| *v *= scale);
    z[n - 1] = PHASE_RANGE;
}
