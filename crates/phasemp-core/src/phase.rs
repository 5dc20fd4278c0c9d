//! The phase: the multi-parameter phase of eqs. (4)-(6) and the uniform
//! (single-parameter) phase (docs/method.md §2.4).

use crate::basis::{BasisError, GaussianBasis, PHASE_RANGE, phase_rate_basis};
use crate::limits;
use nalgebra::DMatrix;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, RwLock};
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
    /// The number of weights did not match the basis.
    #[error("{got} phase weights for {expected} phase basis functions")]
    AlphaLength {
        /// Weights given.
        got: usize,
        /// Basis functions.
        expected: usize,
    },
    /// The time step was not a finite number > 0.
    #[error("time step dt must be finite and > 0, got {0}")]
    BadTimeStep(f64),
    /// The integrated phase rate is not a finite number > 0 (weights so
    /// large that their sum overflows), so the phase cannot be normalized.
    #[error("the integrated phase rate is {0}, expected a finite number > 0 (phase weights too large)")]
    NonFinite(f64),
}

/// The multi-parameter phase `z_norm` (docs/method.md §2.4) of a movement of `t_steps`
/// samples: `zdot = Phi alpha` on the phase-rate basis with variance factor
/// `k_phi`, Euler-integrated from `z_1 = 0` with step `dt`, normalized so that
/// the last sample is exactly `Z = 100`.
///
/// `dt` cancels in the normalization, so the result does not depend on it
/// (bit for bit); it is still validated, since it is part of the model.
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
    let basis = phase_rate_basis(t_steps, alpha.len(), k_phi)?;
    check_alpha(alpha)?;
    phase_from_basis(&basis, alpha)
}

/// The phase rate `zdot_t = sum_m phi_m(t) alpha_m` at `t = 1..T-1` (eq. 4).
pub fn phase_rate(alpha: &[f64], t_steps: usize, k_phi: f64) -> Result<Vec<f64>, PhaseError> {
    let basis = phase_rate_basis(t_steps, alpha.len(), k_phi)?;
    check_alpha(alpha)?;
    let mut rate = vec![0.0; t_steps - 1];
    accumulate_rate(&basis, alpha, &mut rate);
    Ok(rate)
}

/// The uniform phase `z_t = Z (t-1)/(T-1)`, `t = 1..T` (docs/method.md §2.4, last item).
pub fn uniform_phase(t_steps: usize) -> Result<Vec<f64>, PhaseError> {
    if t_steps < 2 {
        return Err(BasisError::TooFewSteps(t_steps).into());
    }
    limits::check("the uniform phase", &[("T", t_steps)]).map_err(BasisError::from)?;
    let last = (t_steps - 1) as f64;
    let mut z: Vec<f64> = (0..t_steps).map(|i| PHASE_RANGE * i as f64 / last).collect();
    z[t_steps - 1] = PHASE_RANGE;
    Ok(z)
}

/// Checks that every phase weight is finite and > 0.
pub fn check_alpha(alpha: &[f64]) -> Result<(), PhaseError> {
    match alpha.iter().position(|a| !(a.is_finite() && *a > 0.0)) {
        Some(index) => Err(PhaseError::BadAlpha { index, value: alpha[index] }),
        None => Ok(()),
    }
}

/// The phase from a phase-rate basis matrix `Phi` (`(T-1) x M`) and checked
/// weights: `zdot = Phi alpha`, integrated and normalized.
///
/// The Euler step `dt` cancels in the normalization (6), so the integration
/// runs in units of `dt`: the result does not depend on it, bit for bit.
fn phase_from_basis(basis: &DMatrix<f64>, alpha: &[f64]) -> Result<Vec<f64>, PhaseError> {
    Ok(RunningPhase::integrate(&BlockedBasis::new(basis), alpha, &mut Vec::new())?.to_vec())
}

/// The phase as the running sums `s_t` of its rate (`s_1 = 0`,
/// `s_{t+1} = s_t + zdot_t`, in units of `dt`) and the scale `Z / s_T` of the
/// normalization (6): `z_t = s_t Z / s_T`, the last exactly `Z`.
///
/// A rollout needs `z_t` only up to its crossing, so it reads them one at a
/// time from here instead of normalizing all `T`; [`phase`] reads them all,
/// with the same arithmetic.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RunningPhase<'a> {
    sums: &'a [f64],
    scale: f64,
}

impl<'a> RunningPhase<'a> {
    /// Integrates `zdot = Phi alpha` into `sums` (reused, so that a rollout
    /// does not allocate). The rates are `>= 0`, so a finite, positive total
    /// makes every `z_t` finite.
    pub(crate) fn integrate(
        basis: &BlockedBasis,
        alpha: &[f64],
        sums: &'a mut Vec<f64>,
    ) -> Result<Self, PhaseError> {
        running_sums(basis, alpha, sums);
        let total = sums[sums.len() - 1];
        if !(total.is_finite() && total > 0.0) {
            return Err(PhaseError::NonFinite(total));
        }
        Ok(Self { sums, scale: PHASE_RANGE / total })
    }

    /// Number of samples `T`.
    pub(crate) fn len(&self) -> usize {
        self.sums.len()
    }

    /// Every `z_t`.
    pub(crate) fn to_vec(self) -> Vec<f64> {
        (0..self.len()).map(|t| self.at(t)).collect()
    }

    /// `z_t` (0-based `t`).
    #[inline]
    pub(crate) fn at(&self, t: usize) -> f64 {
        if t + 1 == self.sums.len() { PHASE_RANGE } else { self.sums[t] * self.scale }
    }
}

/// Rows of `Phi` whose rates are summed together: few enough that the block
/// stays in registers, many enough to vectorize.
const RATE_BLOCK: usize = 8;

/// `sums = [0, r_1, r_1 + r_2, ...]` with `r = Phi alpha` (`sums` gets `T`
/// entries).
///
/// Each rate is `0 + alpha_1 phi_1 + alpha_2 phi_2 + ...` in that order, as in
/// [`accumulate_rate`], and the running sum is one register: a block of rates
/// is computed column by column (contiguous, so it vectorizes) and then
/// added up, which lets the sequential additions overlap the products.
fn running_sums(basis: &BlockedBasis, alpha: &[f64], sums: &mut Vec<f64>) {
    sums.clear();
    sums.resize(basis.rows + 1, 0.0);
    let mut total = 0.0;
    for (block, phi) in sums[1..].chunks_mut(RATE_BLOCK).zip(basis.blocks()) {
        let mut rate = [0.0; RATE_BLOCK];
        for (column, a) in phi.chunks_exact(RATE_BLOCK).zip(alpha) {
            for (r, phi) in rate.iter_mut().zip(column) {
                *r += a * phi;
            }
        }
        for (s, r) in block.iter_mut().zip(&rate) {
            total += r;
            *s = total;
        }
    }
}

/// `Phi` laid out for [`running_sums`]: blocks of `RATE_BLOCK` rows one
/// after another, each block column by column, the last padded with zeros.
///
/// The phase then reads `Phi` as one stream rather than `M` streams beside
/// the one it writes: with columns a whole matrix height apart, how fast
/// that went depended on where the allocator had put them (up to 2x at
/// some `T`), since loads that share their low 12 address bits with a
/// recent store wait for it.
#[derive(Debug)]
pub(crate) struct BlockedBasis {
    rows: usize,
    columns: usize,
    data: Vec<f64>,
}

impl BlockedBasis {
    /// The blocked layout of `phi`.
    fn new(phi: &DMatrix<f64>) -> Self {
        let (rows, columns) = phi.shape();
        let mut data = vec![0.0; rows.div_ceil(RATE_BLOCK) * RATE_BLOCK * columns];
        for (k, column) in phi.as_slice().chunks_exact(rows.max(1)).enumerate() {
            for (b, rows) in column.chunks(RATE_BLOCK).enumerate() {
                let start = Self::index(columns, b * RATE_BLOCK, k);
                data[start..start + rows.len()].copy_from_slice(rows);
            }
        }
        Self { rows, columns, data }
    }

    /// The blocked layout of [`phase_rate_basis`]`(t_steps, m, k_phi)`,
    /// built row by row in place: the same values without the matrix and
    /// its copy (a new `T`'s phase at `T` = 400-800, `M` = 9: 47 -> 42 us).
    fn phase_rate(t_steps: usize, m: usize, k_phi: f64) -> Result<Self, BasisError> {
        let basis = GaussianBasis::phase_rate(t_steps, m, k_phi)?;
        let rows = t_steps - 1;
        let mut data = vec![0.0; rows.div_ceil(RATE_BLOCK) * RATE_BLOCK * m];
        let mut row = vec![0.0; m];
        for t in 0..rows {
            basis.row((t + 1) as f64, &mut row);
            let start = Self::index(m, t, 0);
            let block = data[start..].iter_mut().step_by(RATE_BLOCK);
            block.zip(&row).for_each(|(d, v)| *d = *v);
        }
        Ok(Self { rows, columns: m, data })
    }

    /// Where element `(t, k)` is in `data`.
    fn index(columns: usize, t: usize, k: usize) -> usize {
        (t / RATE_BLOCK * columns + k) * RATE_BLOCK + t % RATE_BLOCK
    }

    /// The blocks of `RATE_BLOCK` rows, each `RATE_BLOCK * M` values.
    fn blocks(&self) -> std::slice::ChunksExact<'_, f64> {
        self.data.chunks_exact(RATE_BLOCK * self.columns)
    }

    /// The matrix again.
    fn to_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.rows, self.columns, |t, k| self.data[Self::index(self.columns, t, k)])
    }
}

/// `rate += Phi alpha`, column by column (contiguous in memory, so it vectorizes).
fn accumulate_rate(basis: &DMatrix<f64>, alpha: &[f64], rate: &mut [f64]) {
    let rows = basis.nrows();
    for (column, a) in basis.as_slice().chunks_exact(rows).zip(alpha) {
        for (r, phi) in rate.iter_mut().zip(column) {
            *r += a * phi;
        }
    }
}

/// Phase-rate basis matrices by `T`, for one `M` and `k_phi`.
///
/// `Phi` depends only on `T`, and rollouts revisit the same few hundred
/// values of `T`, so caching it turns the phase from ~T exponentials into
/// one matrix-vector product. Cached and fresh matrices are computed the
/// same way, so results do not depend on what is cached (nor on threads).
#[derive(Debug)]
pub struct PhaseCache {
    m: usize,
    k_phi: f64,
    capacity: usize,
    bases: RwLock<Stored>,
}

#[derive(Debug, Default)]
struct Stored {
    bases: HashMap<usize, Arc<BlockedBasis>>,
    elements: usize,
}

impl PhaseCache {
    /// Matrices of bases with `m` functions and variance factor `k_phi`,
    /// keeping at most `capacity` matrix elements (8 bytes each, up to 7
    /// rows of padding a matrix included) in all.
    pub fn new(m: usize, k_phi: f64, capacity: usize) -> Self {
        Self { m, k_phi, capacity, bases: RwLock::new(Stored::default()) }
    }

    /// Whether this caches the bases of `m` functions with variance factor `k_phi`.
    pub(crate) fn is_for(&self, m: usize, k_phi: f64) -> bool {
        self.m == m && self.k_phi.to_bits() == k_phi.to_bits()
    }

    /// `Phi` for `t_steps` samples.
    pub fn basis(&self, t_steps: usize) -> Result<Arc<DMatrix<f64>>, PhaseError> {
        Ok(Arc::new(self.blocked(t_steps)?.to_matrix()))
    }

    /// `Phi` for `t_steps` samples as the phase reads it, kept if it fits.
    fn blocked(&self, t_steps: usize) -> Result<Arc<BlockedBasis>, PhaseError> {
        if let Some(b) = self.bases.read().unwrap_or_else(|e| e.into_inner()).bases.get(&t_steps) {
            return Ok(Arc::clone(b));
        }
        let basis = Arc::new(BlockedBasis::phase_rate(t_steps, self.m, self.k_phi)?);
        self.store(t_steps, Arc::clone(&basis));
        Ok(basis)
    }

    /// Stores the bases of `steps`, in their order, until `stop` is set or
    /// the cache is full: the work of a run's first iterations, which meet
    /// most of their `T` for the first time, done ahead on a core that
    /// would idle (while the demonstration is read). What is cached never
    /// changes a result, so neither does when `stop` comes. A `T` whose
    /// basis cannot be built ends the warm-up: the rollout that needs it
    /// reports why.
    pub fn warm(&self, steps: impl IntoIterator<Item = usize>, stop: &AtomicBool) {
        for t_steps in steps {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            if self.bases.read().unwrap_or_else(|e| e.into_inner()).bases.contains_key(&t_steps) {
                continue;
            }
            let Ok(basis) = BlockedBasis::phase_rate(t_steps, self.m, self.k_phi) else { return };
            if !self.store(t_steps, Arc::new(basis)) {
                return;
            }
        }
    }

    /// Keeps `basis` for `t_steps` if it fits; whether it did.
    fn store(&self, t_steps: usize, basis: Arc<BlockedBasis>) -> bool {
        let mut stored = self.bases.write().unwrap_or_else(|e| e.into_inner());
        let fits = stored.elements + basis.data.len() <= self.capacity;
        if fits && !stored.bases.contains_key(&t_steps) {
            stored.elements += basis.data.len();
            stored.bases.insert(t_steps, basis);
        }
        fits
    }

    /// The phase for weights `alpha` (length `M`) and `t_steps` samples.
    pub fn phase(&self, alpha: &[f64], t_steps: usize) -> Result<Vec<f64>, PhaseError> {
        Ok(self.running(alpha, t_steps, &mut Vec::new())?.to_vec())
    }

    /// The phase of [`PhaseCache::phase`] as a [`RunningPhase`] over `sums`.
    pub(crate) fn running<'a>(
        &self,
        alpha: &[f64],
        t_steps: usize,
        sums: &'a mut Vec<f64>,
    ) -> Result<RunningPhase<'a>, PhaseError> {
        if alpha.len() != self.m {
            return Err(PhaseError::AlphaLength { got: alpha.len(), expected: self.m });
        }
        check_alpha(alpha)?;
        RunningPhase::integrate(self.blocked(t_steps)?.as_ref(), alpha, sums)
    }
}

impl Clone for PhaseCache {
    fn clone(&self) -> Self {
        Self::new(self.m, self.k_phi, self.capacity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_blocked_basis_built_in_place_is_the_matrix_bit_for_bit() {
        for (t_steps, m, k_phi) in [(2, 1, 1.0), (9, 3, 0.5), (17, 9, 1.0), (500, 9, 1.0), (1001, 20, 0.01)] {
            let built = BlockedBasis::phase_rate(t_steps, m, k_phi).unwrap();
            let copied = BlockedBasis::new(&phase_rate_basis(t_steps, m, k_phi).unwrap());
            assert_eq!((built.rows, built.columns), (copied.rows, copied.columns));
            let bits = |b: &BlockedBasis| b.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&built), bits(&copied), "T = {t_steps}, M = {m}");
        }
        assert!(BlockedBasis::phase_rate(1, 9, 1.0).is_err());
    }

    fn cached(cache: &PhaseCache) -> Vec<usize> {
        let mut steps: Vec<usize> = cache.bases.read().unwrap().bases.keys().copied().collect();
        steps.sort();
        steps
    }

    #[test]
    fn warming_stores_the_steps_until_stopped_or_full_and_changes_no_phase() {
        let go = AtomicBool::new(false);
        let warm = PhaseCache::new(4, 1.0, 1 << 20);
        warm.warm([50, 51, 49, 50], &go);
        assert_eq!(cached(&warm), [49, 50, 51]);
        let cold = PhaseCache::new(4, 1.0, 0);
        let alpha = [1.0, 0.5, 2.0, 1.5];
        for t in [49, 50, 51, 52] {
            let bits =
                |c: &PhaseCache| c.phase(&alpha, t).unwrap().iter().map(|z| z.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&warm), bits(&cold), "T = {t}");
        }
        let stop = AtomicBool::new(true);
        warm.warm([60], &stop);
        assert!(!cached(&warm).contains(&60));
        // 49 to 51 rows, each padded to 56, 4 columns: room for two of them.
        let small = PhaseCache::new(4, 1.0, 2 * 56 * 4);
        small.warm([50, 51, 52, 40], &go);
        assert_eq!(cached(&small), [50, 51]);
        // A T without a basis ends the warm-up.
        let ended = PhaseCache::new(4, 1.0, 1 << 20);
        ended.warm([30, 1, 31], &go);
        assert_eq!(cached(&ended), [30]);
    }
}
