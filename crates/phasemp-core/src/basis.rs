//! Normalized Gaussian basis functions (docs/method.md §2.1), the shape basis over phase
//! (2.2) and the phase-rate basis over time steps (2.4).
//!
//! All bases here have equally spaced centers. That lets a whole row
//! `psi_1(x)..psi_K(x)` be built from two `exp` calls: starting from the
//! center nearest to `x` (whose unnormalized value is scaled to 1, which is
//! also what keeps the row finite far from every center), the ratio between
//! neighbouring Gaussians changes by the constant factor `exp(-s^2/h)`.

use crate::limits::{self, LimitError};
use nalgebra::DMatrix;
use thiserror::Error;

/// The phase range `Z` (docs/method.md §1).
pub const PHASE_RANGE: f64 = 100.0;

/// Errors from building or evaluating a basis.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BasisError {
    /// The number of basis functions was zero.
    #[error("number of basis functions must be at least 1, got 0")]
    NoFunctions,
    /// The variance was zero, negative or not finite.
    #[error("basis variance must be finite and > 0, got {0}")]
    BadVariance(f64),
    /// A center or the spacing was not finite.
    #[error("basis centers must be finite (first center {first}, spacing {spacing})")]
    BadCenters {
        /// First center.
        first: f64,
        /// Spacing between centers.
        spacing: f64,
    },
    /// A point at which the basis is evaluated was not finite.
    #[error("evaluation point {index} is {value}, expected a finite number")]
    BadPoint {
        /// Index of the offending point.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// `T` was too small for a phase-rate basis.
    #[error("number of time steps T must be at least 2, got {0}")]
    TooFewSteps(usize),
    /// The phase-rate variance factor was zero, negative or not finite.
    #[error("phase-rate variance factor k_phi must be finite and > 0, got {0}")]
    BadVarianceFactor(f64),
    /// The basis would be evaluated at more points than [`limits`] allows.
    #[error(transparent)]
    TooLarge(#[from] LimitError),
}

/// Normalized Gaussian basis with `count` equally spaced centers
/// `first + k * spacing` and a common variance.
///
/// ```
/// use phasemp_core::basis::GaussianBasis;
/// let basis = GaussianBasis::shape(20, 100.0).unwrap();
/// let mut row = vec![0.0; 20];
/// basis.row(42.0, &mut row);
/// assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "BasisSpec", into = "BasisSpec")]
pub struct GaussianBasis {
    first: f64,
    spacing: f64,
    count: usize,
    variance: f64,
    /// `exp(-s^2/h)`: how the ratio of neighbouring Gaussians changes per center.
    step: f64,
    /// `s^2 / (2h)`.
    half: f64,
}

/// The serialized form of a basis: just what defines it.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct BasisSpec {
    first: f64,
    spacing: f64,
    count: usize,
    variance: f64,
}

impl TryFrom<BasisSpec> for GaussianBasis {
    type Error = BasisError;
    fn try_from(s: BasisSpec) -> Result<Self, BasisError> {
        Self::new(s.first, s.spacing, s.count, s.variance)
    }
}

impl From<GaussianBasis> for BasisSpec {
    fn from(b: GaussianBasis) -> Self {
        Self { first: b.first, spacing: b.spacing, count: b.count, variance: b.variance }
    }
}

impl GaussianBasis {
    /// A basis with `count` centers `first, first + spacing, ...` and `variance`.
    pub fn new(first: f64, spacing: f64, count: usize, variance: f64) -> Result<Self, BasisError> {
        if count == 0 {
            return Err(BasisError::NoFunctions);
        }
        if !(variance.is_finite() && variance > 0.0) {
            return Err(BasisError::BadVariance(variance));
        }
        if !(first.is_finite() && spacing.is_finite()) {
            return Err(BasisError::BadCenters { first, spacing });
        }
        let ratio = spacing * spacing / variance;
        Ok(Self { first, spacing, count, variance, step: (-ratio).exp(), half: ratio / 2.0 })
    }

    /// The shape basis of docs/method.md §2.2: `n` centers `(k-1) Z/(n-1)` over the
    /// phase range, variance `h_psi` in phase units. `n = 1` is one center at 0.
    pub fn shape(n: usize, variance: f64) -> Result<Self, BasisError> {
        Self::new(0.0, evenly_spaced(PHASE_RANGE, n), n, variance)
    }

    /// The phase-rate basis of docs/method.md §2.4 for a movement of `t_steps` samples:
    /// `m` centers `(k-1) T/(m-1)` over `[0, T]`, variance `k_phi * T`.
    ///
    /// It is there to be evaluated at every step, a matrix of `T x m`
    /// values at most, so a `T x m` beyond [`limits::MAX_VALUES`] is an error.
    pub fn phase_rate(t_steps: usize, m: usize, k_phi: f64) -> Result<Self, BasisError> {
        if t_steps < 2 {
            return Err(BasisError::TooFewSteps(t_steps));
        }
        limits::check("the phase-rate basis", &[("T", t_steps), ("m", m)])?;
        if !(k_phi.is_finite() && k_phi > 0.0) {
            return Err(BasisError::BadVarianceFactor(k_phi));
        }
        let t = t_steps as f64;
        Self::new(0.0, evenly_spaced(t, m), m, k_phi * t)
    }

    /// Number of basis functions.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Always false: a basis has at least one function.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The variance `h`.
    pub fn variance(&self) -> f64 {
        self.variance
    }

    /// Center of function `k` (0-based).
    pub fn center(&self, k: usize) -> f64 {
        self.first + k as f64 * self.spacing
    }

    /// Writes `psi_1(x)..psi_K(x)` into `out` (length `len()`); they sum to 1.
    ///
    /// `x` must be finite (the matrix builders check this); the row is
    /// finite for any finite `x`, however far from the centers.
    pub fn row(&self, x: f64, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.count);
        let mut sum = 0.0;
        self.for_each_unnormalized(x, |k, b| {
            out[k] = b;
            sum += b;
        });
        let inv = 1.0 / sum;
        out.iter_mut().for_each(|v| *v *= inv);
    }

    /// Calls `f(k, b_k)` for every function with its unnormalized value
    /// scaled so that the largest (the nearest center's) is exactly 1: first
    /// the nearest center, then upwards, then downwards. Every evaluation in
    /// the crate goes through this one order, so that sums agree to the bit.
    ///
    /// Upwards `b_{k+1} = b_k r_k` with `r_k = exp(s (x - c_k)/h - s^2/(2h))`
    /// and `r_{k+1} = r_k exp(-s^2/h)`; downwards likewise with
    /// `r'_{k*} = exp(-s^2/h) / r_{k*}`: one `exp` a row (two when that
    /// quotient would underflow to 0/0). Away from the nearest center every
    /// factor is below 1, so nothing overflows.
    #[inline]
    pub(crate) fn for_each_unnormalized(&self, x: f64, mut f: impl FnMut(usize, f64)) {
        let k_star = self.nearest_center(x);
        f(k_star, 1.0);
        if self.count == 1 {
            return;
        }
        let offset = (x - self.center(k_star)) * self.spacing / self.variance;
        let up = (offset - self.half).exp();
        let (mut ratio, mut value) = (up, 1.0);
        for k in k_star + 1..self.count {
            value *= ratio;
            ratio *= self.step;
            f(k, value);
        }
        // r'_{k*} = exp(-offset - s^2/(2h)): the quotient keeps full precision
        // only while both terms are normal numbers; a narrow basis (neighbours
        // hundreds of variances apart) underflows them, and 0 / 0 was NaN.
        let normal = up >= f64::MIN_POSITIVE && self.step >= f64::MIN_POSITIVE;
        let down = if normal { self.step / up } else { (-offset - self.half).exp() };
        let (mut ratio, mut value) = (down, 1.0);
        for k in (0..k_star).rev() {
            value *= ratio;
            ratio *= self.step;
            f(k, value);
        }
    }

    fn nearest_center(&self, x: f64) -> usize {
        if self.count == 1 || self.spacing == 0.0 {
            return 0;
        }
        let k = ((x - self.first) / self.spacing).round();
        if k <= 0.0 {
            0
        } else if k >= (self.count - 1) as f64 {
            self.count - 1
        } else {
            k as usize
        }
    }

    /// The basis matrix: row `i` is `psi(points[i])`.
    pub fn matrix(&self, points: &[f64]) -> Result<DMatrix<f64>, BasisError> {
        check_points(points)?;
        // One row more for the row buffer, so that no points still counts it.
        limits::check("a basis matrix", &[("points + 1", points.len() + 1), ("functions", self.count)])?;
        let mut m = DMatrix::zeros(points.len(), self.count);
        let mut row = vec![0.0; self.count];
        for (i, &x) in points.iter().enumerate() {
            self.row(x, &mut row);
            for (k, &v) in row.iter().enumerate() {
                m[(i, k)] = v;
            }
        }
        Ok(m)
    }
}

/// Spacing of `count` centers spread evenly over `[0, range]` (0 for one center).
fn evenly_spaced(range: f64, count: usize) -> f64 {
    if count > 1 { range / (count - 1) as f64 } else { 0.0 }
}

fn check_points(points: &[f64]) -> Result<(), BasisError> {
    match points.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(BasisError::BadPoint { index, value: points[index] }),
        None => Ok(()),
    }
}

/// The shape basis matrix `Psi` of eq. (2): `len(z) x n`, evaluated at phases `z`.
pub fn shape_basis(z: &[f64], n: usize, variance: f64) -> Result<DMatrix<f64>, BasisError> {
    limits::check("the shape basis matrix", &[("len(z) + 1", z.len() + 1), ("n", n)])?;
    GaussianBasis::shape(n, variance)?.matrix(z)
}

/// The phase-rate basis matrix `Phi` of eq. (5): `(T-1) x m`, evaluated at
/// time steps `t = 1..T-1`.
pub fn phase_rate_basis(t_steps: usize, m: usize, k_phi: f64) -> Result<DMatrix<f64>, BasisError> {
    let basis = GaussianBasis::phase_rate(t_steps, m, k_phi)?;
    let steps: Vec<f64> = (1..t_steps).map(|t| t as f64).collect();
    basis.matrix(&steps)
}
