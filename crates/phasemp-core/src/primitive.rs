//! The movement primitive: shape weights over the shape basis (eqs. 1-2) and
//! their least-squares fit to a demonstration (eq. 3).

use crate::basis::{BasisError, GaussianBasis};
use crate::phase::uniform_phase;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors from fitting or evaluating a primitive.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PrimitiveError {
    /// The shape basis could not be built.
    #[error(transparent)]
    Basis(#[from] BasisError),
    /// The demonstration had fewer samples than basis functions.
    #[error("demonstration has {samples} samples, fewer than the {basis} shape basis functions")]
    TooFewSamples {
        /// Samples in the demonstration.
        samples: usize,
        /// Basis functions requested.
        basis: usize,
    },
    /// The demonstration had no joints.
    #[error("demonstration has no joints (0 columns)")]
    NoJoints,
    /// A demonstration value was NaN or infinite.
    #[error("demonstration sample {}, joint {} is {value}, expected a finite number", .sample + 1, .joint + 1)]
    NonFinite {
        /// 0-based sample index.
        sample: usize,
        /// 0-based joint index.
        joint: usize,
        /// The value.
        value: f64,
    },
    /// The ridge parameter was negative or not finite.
    #[error("ridge must be finite and >= 0, got {0}")]
    BadRidge(f64),
    /// The least-squares solve did not converge (a shape basis far narrower
    /// than the spacing of its centers).
    #[error(
        "the fit's SVD did not converge in {iterations} iterations: the shape basis is too narrow for its centers; raise primitive.variance or add a ridge"
    )]
    NoConvergence {
        /// Iterations tried.
        iterations: usize,
    },
    /// The weight matrix did not match the basis.
    #[error("weights have {rows} rows, expected one per basis function ({basis})")]
    WeightShape {
        /// Rows given.
        rows: usize,
        /// Basis functions.
        basis: usize,
    },
    /// The amplitude was not finite.
    #[error("amplitude lambda must be finite, got {0}")]
    BadAmplitude(f64),
    /// An amplitude for a joint the primitive does not have.
    #[error("the amplitude is for joint index {joint}, but the primitive has {joints} joints")]
    AmplitudeJoint {
        /// The 0-based joint.
        joint: usize,
        /// Joints of the primitive.
        joints: usize,
    },
    /// An amplitude made for a primitive with another number of joints.
    #[error("the amplitude was made for {got} joints, the primitive has {expected}")]
    AmplitudeLength {
        /// Joints of the amplitude.
        got: usize,
        /// Joints of the primitive.
        expected: usize,
    },
    /// The least-squares solve failed.
    #[error("least-squares solve failed: {0}")]
    Solve(String),
    /// The time step of a fitted demonstration was not a finite number > 0.
    #[error("time step dt must be finite and > 0, got {0}")]
    BadTimeStep(f64),
    /// A fitted demonstration had fewer than two samples.
    #[error("the demonstration has T0 = {0} samples, expected at least 2")]
    BadT0(usize),
}

/// Settings of the fit (eq. 3). Defaults are the paper's: `N = 20`,
/// `h_psi = 100`, ordinary least squares.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitSettings {
    /// Number of shape basis functions `N`.
    pub n: usize,
    /// Variance `h_psi` of the shape basis, in phase units.
    pub variance: f64,
    /// Ridge penalty on `||w||^2`; 0 is the paper's ordinary least squares.
    pub ridge: f64,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self { n: 20, variance: 100.0, ridge: 0.0 }
    }
}

/// A movement primitive: shape weights `w` (`N x D`) on a shape basis.
/// The trajectory at phases `z` is `lambda * Psi(z) w` (eq. 1-2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Primitive {
    basis: GaussianBasis,
    weights: DMatrix<f64>,
}

/// A fitted primitive and what the fit tells about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The primitive.
    pub primitive: Primitive,
    /// Numerical rank of the (ridge-augmented) basis matrix.
    pub rank: usize,
    /// Root-mean-square residual over all samples and joints.
    pub rms_residual: f64,
}

impl Primitive {
    /// A primitive from weights (`N x D`) on `basis`.
    pub fn new(basis: GaussianBasis, weights: DMatrix<f64>) -> Result<Self, PrimitiveError> {
        if weights.nrows() != basis.len() {
            return Err(PrimitiveError::WeightShape { rows: weights.nrows(), basis: basis.len() });
        }
        if weights.ncols() == 0 {
            return Err(PrimitiveError::NoJoints);
        }
        check_finite(&weights)?;
        Ok(Self { basis, weights })
    }

    /// Fits shape weights to `demo` (`T x D`, one row a sample) on the
    /// uniform phase of its `T` samples (docs/method.md §2.3).
    ///
    /// The solve is an SVD of `[Psi; sqrt(ridge) I]`: singular values below
    /// `max(T, N) * eps * s_max` are dropped, which gives the minimum-norm
    /// solution of a rank-deficient system rather than NaN.
    pub fn fit(demo: &DMatrix<f64>, settings: &FitSettings) -> Result<Fit, PrimitiveError> {
        let basis = GaussianBasis::shape(settings.n, settings.variance)?;
        check_demo(demo, settings)?;
        let z = uniform_phase(demo.nrows()).map_err(|e| PrimitiveError::Solve(e.to_string()))?;
        let psi = basis.matrix(&z)?;
        let (weights, rank) = least_squares(&psi, demo, settings.ridge)?;
        let residual = &psi * &weights - demo;
        let rms_residual = (residual.norm_squared() / residual.len() as f64).sqrt();
        let primitive = Self { basis, weights };
        Ok(Fit { primitive, rank, rms_residual })
    }

    /// The shape weights, `N x D`.
    pub fn weights(&self) -> &DMatrix<f64> {
        &self.weights
    }

    /// The shape basis.
    pub fn basis(&self) -> &GaussianBasis {
        &self.basis
    }

    /// Number of joints `D`.
    pub fn joints(&self) -> usize {
        self.weights.ncols()
    }

    /// The same primitive with other weights (same shape required).
    pub fn with_weights(&self, weights: DMatrix<f64>) -> Result<Self, PrimitiveError> {
        Self::new(self.basis.clone(), weights)
    }

    /// The trajectory `lambda * Psi(z) w`: `len(z) x D`.
    pub fn trajectory(&self, z: &[f64], lambda: f64) -> Result<DMatrix<f64>, PrimitiveError> {
        self.trajectory_with(z, lambda, &Amplitude::paper())
    }

    /// The trajectory with amplitude `lambda` applied as `amplitude` says
    /// (docs/method.md §2.2): `len(z) x D`.
    pub fn trajectory_with(
        &self,
        z: &[f64],
        lambda: f64,
        amplitude: &Amplitude,
    ) -> Result<DMatrix<f64>, PrimitiveError> {
        if !lambda.is_finite() {
            return Err(PrimitiveError::BadAmplitude(lambda));
        }
        if let Some(index) = z.iter().position(|v| !v.is_finite()) {
            return Err(BasisError::BadPoint { index, value: z[index] }.into());
        }
        amplitude.check(self.joints())?;
        let d = self.joints();
        let mut q = DMatrix::zeros(z.len(), d);
        let mut out = vec![0.0; d];
        for (t, &zt) in z.iter().enumerate() {
            self.position_into(zt, lambda, amplitude, &mut out);
            q.row_mut(t).copy_from_slice(&out);
        }
        Ok(q)
    }

    /// Position of every joint at phase `z` into `out` (length `D`). No
    /// validation: hot path.
    pub(crate) fn position_into(&self, z: f64, lambda: f64, amplitude: &Amplitude, out: &mut [f64]) {
        out.iter_mut().for_each(|o| *o = 0.0);
        let mut sum = 0.0;
        let w = &self.weights;
        self.basis.for_each_unnormalized(z, |k, b| {
            sum += b;
            for (d, o) in out.iter_mut().enumerate() {
                *o += b * w[(k, d)];
            }
        });
        out.iter_mut().enumerate().for_each(|(d, o)| *o = amplitude.apply(d, lambda, *o, sum));
    }

    /// Position of one joint at phase `z`, with the arithmetic of
    /// [`Primitive::position_into`] (so that both agree to the bit).
    pub(crate) fn joint_position(&self, z: f64, lambda: f64, amplitude: &Amplitude, joint: usize) -> f64 {
        let (mut dot, mut sum) = (0.0, 0.0);
        let n = self.basis.len();
        let column = &self.weights.as_slice()[joint * n..(joint + 1) * n];
        self.basis.for_each_unnormalized(z, |k, b| {
            sum += b;
            dot += b * column[k];
        });
        amplitude.apply(joint, lambda, dot, sum)
    }
}

/// What the amplitude `lambda` scales (docs/method.md §2.2): every joint's
/// position about 0 rad (the paper's `lambda Psi(z) w`), or about the pose
/// `q_0 = Psi(0) w` the primitive starts in (`q_0 + lambda (Psi(z) w - q_0)`,
/// so that `q(0) = q_0` whatever `lambda`); either for every joint or only
/// for chosen ones, the others keeping amplitude 1.
///
/// ```
/// use nalgebra::DMatrix;
/// use phasemp_core::primitive::{Amplitude, AmplitudeForm, FitSettings, Primitive};
/// let demo = DMatrix::from_fn(200, 2, |t, d| 0.3 + (d as f64 + 1.0) * (t as f64 * 0.015).sin());
/// let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
/// let about_start = Amplitude::new(AmplitudeForm::Start, None, &primitive).unwrap();
/// let z = [0.0, 50.0, 100.0];
/// let q = primitive.trajectory_with(&z, 2.0, &about_start).unwrap();
/// let q1 = primitive.trajectory(&z, 1.0).unwrap();
/// assert_eq!(q.row(0), q1.row(0)); // the start pose, exactly
/// let moved = 2.0 * (q1[(1, 1)] - q1[(0, 1)]);
/// assert!((q[(1, 1)] - q1[(0, 1)] - moved).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Amplitude {
    /// `q_0` for the start form; `None` for the paper's form.
    about: Option<Vec<f64>>,
    /// Per joint, whether `lambda` applies; `None`: every joint.
    scaled: Option<Vec<bool>>,
}

/// The pose [`Amplitude`] scales about.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AmplitudeForm {
    /// About 0 rad: `lambda Psi(z) w` (the paper's).
    #[default]
    Zero,
    /// About the start pose `q_0 = Psi(0) w`.
    Start,
}

impl AmplitudeForm {
    /// Whether this is the paper's form (the default).
    pub fn is_zero(&self) -> bool {
        *self == AmplitudeForm::Zero
    }
}

impl Amplitude {
    /// The paper's amplitude: every joint scaled about 0 rad.
    pub fn paper() -> Self {
        Self { about: None, scaled: None }
    }

    /// `form` for the 0-based `joints` (`None`: every joint) of `primitive`.
    pub fn new(
        form: AmplitudeForm,
        joints: Option<&[usize]>,
        primitive: &Primitive,
    ) -> Result<Self, PrimitiveError> {
        let d = primitive.joints();
        let scaled = match joints {
            None => None,
            Some(joints) => {
                if let Some(&joint) = joints.iter().find(|&&j| j >= d) {
                    return Err(PrimitiveError::AmplitudeJoint { joint, joints: d });
                }
                Some((0..d).map(|j| joints.contains(&j)).collect())
            }
        };
        let about = match form {
            AmplitudeForm::Zero => None,
            AmplitudeForm::Start => {
                let mut start = vec![0.0; d];
                primitive.position_into(0.0, 1.0, &Self::paper(), &mut start);
                Some(start)
            }
        };
        Ok(Self { about, scaled })
    }

    /// The amplitude of `joint`: `lambda`, or 1 for a joint it leaves alone.
    #[inline]
    pub fn of(&self, joint: usize, lambda: f64) -> f64 {
        match &self.scaled {
            Some(scaled) if !scaled[joint] => 1.0,
            _ => lambda,
        }
    }

    /// The start pose it scales about, if any.
    pub fn about(&self) -> Option<&[f64]> {
        self.about.as_deref()
    }

    /// The position of `joint` whose unscaled position is `dot / sum`.
    /// The paper's form keeps the paper's arithmetic, `lambda dot / sum`.
    #[inline]
    pub(crate) fn apply(&self, joint: usize, lambda: f64, dot: f64, sum: f64) -> f64 {
        let l = self.of(joint, lambda);
        match &self.about {
            None => l * dot / sum,
            Some(start) => start[joint] + l * (dot / sum - start[joint]),
        }
    }

    /// The position `p'` that the paper's form of the same joint and
    /// amplitude `l` must cross for this form to cross `p`:
    /// `q_0 + l (x - q_0) = p` exactly when `l x = p - (1 - l) q_0`.
    pub(crate) fn paper_position(&self, joint: usize, l: f64, p: f64) -> f64 {
        match &self.about {
            None => p,
            Some(start) => p - (1.0 - l) * start[joint],
        }
    }

    fn check(&self, joints: usize) -> Result<(), PrimitiveError> {
        let len = self.about.as_ref().map(Vec::len).or(self.scaled.as_ref().map(Vec::len));
        match len {
            Some(got) if got != joints => Err(PrimitiveError::AmplitudeLength { got, expected: joints }),
            _ => Ok(()),
        }
    }
}

/// A primitive with what it was fitted to: the step `dt` of the resampled
/// demonstration and its number of samples `T0` (docs/method.md §2.3,
/// §2.6). Modes, the plan and the warm start all need the three together:
/// `T0` and `dt` fix the uniform phase the optimizer starts from and the
/// original phase rate `Z / ((T0-1) dt)` (§2.7, §4.1).
///
/// ```
/// use nalgebra::DMatrix;
/// use phasemp_core::primitive::{FitSettings, FittedDemo, Primitive};
/// let demo = DMatrix::from_fn(200, 1, |t, _| (t as f64 * 0.015).sin());
/// let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
/// let fitted = FittedDemo::new(primitive, 0.01, demo.nrows()).unwrap();
/// assert_eq!((fitted.dt(), fitted.t0(), fitted.joints()), (0.01, 200, 1));
/// assert!(FittedDemo::new(fitted.primitive().clone(), 0.0, 200).is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FittedDemo {
    primitive: Primitive,
    dt: f64,
    t0: usize,
}

impl FittedDemo {
    /// `primitive` fitted on `t0` samples at step `dt`: `dt` finite and
    /// `> 0`, `t0 >= 2` (a phase needs two samples).
    pub fn new(primitive: Primitive, dt: f64, t0: usize) -> Result<Self, PrimitiveError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PrimitiveError::BadTimeStep(dt));
        }
        if t0 < 2 {
            return Err(PrimitiveError::BadT0(t0));
        }
        Ok(Self { primitive, dt, t0 })
    }

    /// The primitive.
    pub fn primitive(&self) -> &Primitive {
        &self.primitive
    }

    /// The step of the resampled demonstration, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Samples `T0` of the resampled demonstration.
    pub fn t0(&self) -> usize {
        self.t0
    }

    /// Number of joints `D`.
    pub fn joints(&self) -> usize {
        self.primitive.joints()
    }
}

fn check_demo(demo: &DMatrix<f64>, settings: &FitSettings) -> Result<(), PrimitiveError> {
    if demo.ncols() == 0 {
        return Err(PrimitiveError::NoJoints);
    }
    if demo.nrows() < settings.n.max(2) {
        return Err(PrimitiveError::TooFewSamples { samples: demo.nrows(), basis: settings.n });
    }
    if !(settings.ridge.is_finite() && settings.ridge >= 0.0) {
        return Err(PrimitiveError::BadRidge(settings.ridge));
    }
    check_finite(demo)
}

fn check_finite(m: &DMatrix<f64>) -> Result<(), PrimitiveError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(PrimitiveError::NonFinite { sample: i, joint: j, value });
            }
        }
    }
    Ok(())
}

/// Most iterations of the SVD in the fit: converging problems take well
/// under a hundred per singular value.
const MAX_SVD_ITERATIONS: usize = 100_000;

/// Solves `min ||A x - b||^2 + ridge ||x||^2` column by column; returns the
/// solution and the numerical rank.
fn least_squares(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    ridge: f64,
) -> Result<(DMatrix<f64>, usize), PrimitiveError> {
    let (a, b) = if ridge > 0.0 { ridge_augmented(a, b, ridge) } else { (a.clone(), b.clone()) };
    let size = a.nrows().max(a.ncols()) as f64;
    // nalgebra's own `svd` iterates without a limit, and some very narrow
    // bases (h_psi far below the center spacing) never converge: bound the
    // work and report it. The tolerance is the one `svd` uses.
    let svd = a
        .try_svd(true, true, 5.0 * f64::EPSILON, MAX_SVD_ITERATIONS)
        .ok_or(PrimitiveError::NoConvergence { iterations: MAX_SVD_ITERATIONS })?;
    let s_max = svd.singular_values.max();
    let tol = size * f64::EPSILON * s_max;
    let rank = svd.singular_values.iter().filter(|s| **s > tol).count();
    let x = svd.solve(&b, tol).map_err(|e| PrimitiveError::Solve(e.to_string()))?;
    Ok((x, rank))
}

fn ridge_augmented(a: &DMatrix<f64>, b: &DMatrix<f64>, ridge: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (rows, n) = a.shape();
    let mut aa = DMatrix::zeros(rows + n, n);
    aa.rows_mut(0, rows).copy_from(a);
    aa.rows_mut(rows, n).fill_diagonal(ridge.sqrt());
    let mut bb = DMatrix::zeros(rows + n, b.ncols());
    bb.rows_mut(0, rows).copy_from(b);
    (aa, bb)
}
