//! Natural cubic spline resampling (docs/method.md §2.6, the paper's footnote 2):
//! compress a demonstration to `T0` samples, decompress an optimized
//! primitive to the robot's rate.

use nalgebra::DMatrix;
use thiserror::Error;

/// Errors from building or evaluating a spline.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SplineError {
    /// Fewer than two knots.
    #[error("a spline needs at least 2 samples, got {0}")]
    TooFewKnots(usize),
    /// Knot times and values disagree in length.
    #[error("{times} times but {values} rows of values")]
    LengthMismatch {
        /// Number of times.
        times: usize,
        /// Number of value rows.
        values: usize,
    },
    /// Knot times were not strictly increasing and finite.
    #[error("times must be finite and strictly increasing, but time {index} is {value} after {previous}")]
    NotIncreasing {
        /// 0-based index of the offending time.
        index: usize,
        /// Its value.
        value: f64,
        /// The time before it.
        previous: f64,
    },
    /// A value was NaN or infinite.
    #[error("value at sample {sample}, column {column} is {value}, expected a finite number")]
    NonFinite {
        /// 0-based sample.
        sample: usize,
        /// 0-based column.
        column: usize,
        /// The value.
        value: f64,
    },
    /// An evaluation time was outside the knots' range or not finite.
    #[error("evaluation time {value} (index {index}) is outside the spline's range [{start}, {end}]")]
    OutOfRange {
        /// 0-based index of the evaluation time.
        index: usize,
        /// The time.
        value: f64,
        /// First knot time.
        start: f64,
        /// Last knot time.
        end: f64,
    },
    /// A rate, sample count or time step was invalid.
    #[error("{what} must be {expected}, got {value}")]
    BadArgument {
        /// The argument.
        what: &'static str,
        /// What was expected.
        expected: &'static str,
        /// What was given.
        value: f64,
    },
}

/// A natural cubic spline (zero second derivative at both ends) through
/// knots `(x_i, y_i)`, with one column of `y` per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct NaturalCubicSpline {
    x: Vec<f64>,
    y: DMatrix<f64>,
    /// Second derivatives at the knots, same shape as `y`.
    m: DMatrix<f64>,
}

impl NaturalCubicSpline {
    /// Builds the spline through `x` (strictly increasing) and `y` (one row per knot).
    ///
    /// ```
    /// use nalgebra::DMatrix;
    /// use phasemp_core::spline::NaturalCubicSpline;
    /// let y = DMatrix::from_column_slice(3, 1, &[0.0, 1.0, 0.0]);
    /// let s = NaturalCubicSpline::new(&[0.0, 1.0, 2.0], &y).unwrap();
    /// assert!((s.eval(&[1.0]).unwrap()[(0, 0)] - 1.0).abs() < 1e-15);
    /// ```
    pub fn new(x: &[f64], y: &DMatrix<f64>) -> Result<Self, SplineError> {
        check_knots(x, y)?;
        let m = second_derivatives(x, y);
        Ok(Self { x: x.to_vec(), y: y.clone(), m })
    }

    /// The first and last knot times.
    pub fn range(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }

    /// Second derivatives at the knots (zero at both ends).
    pub fn second_derivatives(&self) -> &DMatrix<f64> {
        &self.m
    }

    /// Values at times `t` (each inside the knot range): `len(t) x D`.
    pub fn eval(&self, t: &[f64]) -> Result<DMatrix<f64>, SplineError> {
        self.check_times(t)?;
        let mut out = DMatrix::zeros(t.len(), self.y.ncols());
        for (row, &ti) in t.iter().enumerate() {
            let i = self.interval(ti);
            for d in 0..self.y.ncols() {
                out[(row, d)] = self.eval_on(i, d, ti);
            }
        }
        Ok(out)
    }

    /// First derivatives at times `t`: `len(t) x D`.
    pub fn derivative(&self, t: &[f64]) -> Result<DMatrix<f64>, SplineError> {
        self.check_times(t)?;
        let mut out = DMatrix::zeros(t.len(), self.y.ncols());
        for (row, &ti) in t.iter().enumerate() {
            let i = self.interval(ti);
            let h = self.x[i + 1] - self.x[i];
            let (a, b) = ((self.x[i + 1] - ti) / h, (ti - self.x[i]) / h);
            for d in 0..self.y.ncols() {
                let (y0, y1) = (self.y[(i, d)], self.y[(i + 1, d)]);
                let (m0, m1) = (self.m[(i, d)], self.m[(i + 1, d)]);
                out[(row, d)] =
                    (y1 - y0) / h + h / 6.0 * ((1.0 - 3.0 * a * a) * m0 - (1.0 - 3.0 * b * b) * m1);
            }
        }
        Ok(out)
    }

    fn check_times(&self, t: &[f64]) -> Result<(), SplineError> {
        let (start, end) = self.range();
        match t.iter().position(|&v| !(v >= start && v <= end)) {
            Some(index) => Err(SplineError::OutOfRange { index, value: t[index], start, end }),
            None => Ok(()),
        }
    }

    /// Index `i` of the knot interval `[x_i, x_{i+1}]` holding `t`.
    fn interval(&self, t: f64) -> usize {
        let upper = self.x.partition_point(|&x| x <= t);
        upper.clamp(1, self.x.len() - 1) - 1
    }

    fn eval_on(&self, i: usize, d: usize, t: f64) -> f64 {
        let h = self.x[i + 1] - self.x[i];
        let (a, b) = ((self.x[i + 1] - t) / h, (t - self.x[i]) / h);
        let (y0, y1) = (self.y[(i, d)], self.y[(i + 1, d)]);
        let (m0, m1) = (self.m[(i, d)], self.m[(i + 1, d)]);
        a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0
    }
}

fn check_knots(x: &[f64], y: &DMatrix<f64>) -> Result<(), SplineError> {
    if x.len() < 2 {
        return Err(SplineError::TooFewKnots(x.len()));
    }
    if x.len() != y.nrows() {
        return Err(SplineError::LengthMismatch { times: x.len(), values: y.nrows() });
    }
    if !x[0].is_finite() {
        return Err(SplineError::NotIncreasing { index: 0, value: x[0], previous: f64::NEG_INFINITY });
    }
    for i in 1..x.len() {
        if !(x[i].is_finite() && x[i] > x[i - 1]) {
            return Err(SplineError::NotIncreasing { index: i, value: x[i], previous: x[i - 1] });
        }
    }
    for column in 0..y.ncols() {
        for sample in 0..y.nrows() {
            let value = y[(sample, column)];
            if !value.is_finite() {
                return Err(SplineError::NonFinite { sample, column, value });
            }
        }
    }
    Ok(())
}

/// Second derivatives of the natural spline: the tridiagonal system
/// `h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (slope_i - slope_{i-1})`
/// with `M_0 = M_{n-1} = 0`, solved by the Thomas algorithm (the matrix is
/// strictly diagonally dominant, so no pivoting is needed). The elimination
/// factors depend only on `x` and are shared by all columns.
fn second_derivatives(x: &[f64], y: &DMatrix<f64>) -> DMatrix<f64> {
    let n = x.len();
    let mut m = DMatrix::zeros(n, y.ncols());
    if n < 3 {
        return m;
    }
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    // Forward elimination on the interior unknowns 1..n-2.
    let mut diag = vec![0.0; n];
    let mut factor = vec![0.0; n];
    diag[1] = 2.0 * (h[0] + h[1]);
    for i in 2..n - 1 {
        factor[i] = h[i - 1] / diag[i - 1];
        diag[i] = 2.0 * (h[i - 1] + h[i]) - factor[i] * h[i - 1];
    }
    for d in 0..y.ncols() {
        let rhs =
            |i: usize| 6.0 * ((y[(i + 1, d)] - y[(i, d)]) / h[i] - (y[(i, d)] - y[(i - 1, d)]) / h[i - 1]);
        let mut r = vec![0.0; n];
        r[1] = rhs(1);
        for i in 2..n - 1 {
            r[i] = rhs(i) - factor[i] * r[i - 1];
        }
        m[(n - 2, d)] = r[n - 2] / diag[n - 2];
        for i in (1..n - 2).rev() {
            m[(i, d)] = (r[i] - h[i] * m[(i + 1, d)]) / diag[i];
        }
    }
    m
}

/// The most samples `compress` and `decompress` produce: a guard against
/// a rate or length that would exhaust memory.
pub const MAX_SAMPLES: usize = 100_000_000;

/// A trajectory sampled at a fixed step: `positions` is `T x D`, sample `t`
/// (0-based) at time `t * dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled {
    /// Time step in seconds.
    pub dt: f64,
    /// Positions, one row a sample.
    pub positions: DMatrix<f64>,
}

/// Compresses a recording of `n` samples at `rate` Hz to `t0` samples equally
/// spaced from its first to its last sample (docs/method.md §2.6):
/// `dt = (n-1)/rate / (t0-1)`.
pub fn compress(recording: &DMatrix<f64>, rate: f64, t0: usize) -> Result<Sampled, SplineError> {
    check_rate(rate)?;
    if !(2..=MAX_SAMPLES).contains(&t0) {
        return Err(SplineError::BadArgument { what: "T0", expected: "from 2 to 10^8", value: t0 as f64 });
    }
    let n = recording.nrows();
    let times: Vec<f64> = (0..n).map(|i| i as f64 / rate).collect();
    let spline = NaturalCubicSpline::new(&times, recording)?;
    let duration = (n - 1) as f64 / rate;
    let dt = duration / (t0 - 1) as f64;
    let positions = spline.eval(&equally_spaced(t0, dt, duration))?;
    Ok(Sampled { dt, positions })
}

/// Compresses a recording sampled at `times` (s, strictly increasing, not
/// necessarily equally spaced) to `t0` samples equally spaced from its
/// first to its last time: the natural spline through every sample at its
/// own time (docs/method.md §2.6), so that a real robot's jitter and dropped
/// messages move no sample. `dt = (t_last - t_first) / (t0 - 1)`; sample
/// `k` is at `t_first + k dt`.
pub fn compress_at(times: &[f64], recording: &DMatrix<f64>, t0: usize) -> Result<Sampled, SplineError> {
    if !(2..=MAX_SAMPLES).contains(&t0) {
        return Err(SplineError::BadArgument { what: "T0", expected: "from 2 to 10^8", value: t0 as f64 });
    }
    let spline = NaturalCubicSpline::new(times, recording)?;
    let (start, end) = spline.range();
    let dt = (end - start) / (t0 - 1) as f64;
    let mut at: Vec<f64> = (0..t0).map(|k| (start + k as f64 * dt).min(end)).collect();
    at[t0 - 1] = end;
    Ok(Sampled { dt, positions: spline.eval(&at)? })
}

/// Decompresses a primitive's `T` samples at step `dt` to `rate` Hz: the
/// spline through them at times `(t-1) dt`, evaluated at `k / rate` for every
/// such time in `[0, (T-1) dt]` (docs/method.md §2.6).
pub fn decompress(samples: &Sampled, rate: f64) -> Result<DMatrix<f64>, SplineError> {
    check_rate(rate)?;
    let dt = samples.dt;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SplineError::BadArgument { what: "dt", expected: "finite and > 0", value: dt });
    }
    let t = samples.positions.nrows();
    let knots = equally_spaced(t, dt, (t.max(1) - 1) as f64 * dt);
    let spline = NaturalCubicSpline::new(&knots, &samples.positions)?;
    let duration = knots[t - 1];
    // A relative slack so that an exact multiple of 1/rate is not lost to rounding.
    let count = (duration * rate * (1.0 + 1e-12)).floor() + 1.0;
    if count > MAX_SAMPLES as f64 {
        return Err(SplineError::BadArgument {
            what: "decompressed samples",
            expected: "at most 10^8",
            value: count,
        });
    }
    let count = count as usize;
    let times: Vec<f64> = (0..count).map(|k| (k as f64 / rate).min(duration)).collect();
    spline.eval(&times)
}

/// `count` times `k * dt`, the last set exactly to `end`.
fn equally_spaced(count: usize, dt: f64, end: f64) -> Vec<f64> {
    let mut t: Vec<f64> = (0..count).map(|k| k as f64 * dt).collect();
    if let Some(last) = t.last_mut() {
        *last = end;
    }
    t
}

fn check_rate(rate: f64) -> Result<(), SplineError> {
    if rate.is_finite() && rate > 0.0 {
        Ok(())
    } else {
        Err(SplineError::BadArgument { what: "rate", expected: "finite and > 0 (Hz)", value: rate })
    }
}
