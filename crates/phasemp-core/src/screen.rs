//! A pre-filter for crossing scans.
//!
//! A rollout needs positions only up to the first crossing, and only the
//! sign of `q_t - p` decides where that is. The crossing joint's unscaled
//! position `qt(z) = sum_n psi_n(z) w_n` is tabulated on a fine phase grid;
//! between grid points, linear interpolation is within `K dz^2 / 8` of `qt`,
//! with `K` a bound on `|qt''|`. That settles the sign for almost every
//! sample; samples closer to `p` than the bound are evaluated exactly, so
//! the crossing found is the one of the exact scan, to the bit.
//!
//! `K` is the largest second difference of the table times a safety factor
//! of 4. The basis Gaussians are at least [`MIN_SIGMA_CELLS`] grid cells
//! wide (otherwise the screen is off and every sample is exact), so `qt''`
//! cannot vary between grid points by anything near that factor.
//!
//! The fitted weights of the paper's basis are large and alternating (its
//! columns overlap strongly), so a bound from the weights themselves would
//! be useless; the table sees the smooth function they add up to.

use crate::basis::PHASE_RANGE;
use crate::primitive::Primitive;

/// Grid intervals over the phase range.
const INTERVALS: usize = 8192;

/// Screening is off for bases narrower than this many grid cells (one sigma).
const MIN_SIGMA_CELLS: f64 = 50.0;

/// Safety factor on the curvature seen by the table.
const CURVATURE_SAFETY: f64 = 4.0;

/// Position tables of every joint of one primitive.
#[derive(Debug, Clone)]
pub(crate) struct Screen {
    /// `qt` at `z = k Z / INTERVALS`, one table per joint (empty: screen off).
    tables: Vec<Vec<f64>>,
    /// Per joint, the bound on `|qt - interpolation|` plus rounding slack.
    reach: Vec<f64>,
}

/// The sign of `q - p` as far as the table can tell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Side {
    Below,
    Above,
    Unknown,
}

impl Screen {
    pub(crate) fn new(primitive: &Primitive) -> Self {
        let spacing = PHASE_RANGE / INTERVALS as f64;
        if primitive.basis().variance().sqrt() < MIN_SIGMA_CELLS * spacing {
            return Self { tables: Vec::new(), reach: Vec::new() };
        }
        let joints = primitive.joints();
        let mut tables = vec![Vec::with_capacity(INTERVALS + 1); joints];
        let mut q = vec![0.0; joints];
        for k in 0..=INTERVALS {
            primitive.position_into(k as f64 * spacing, 1.0, &mut q);
            for (table, v) in tables.iter_mut().zip(&q) {
                table.push(*v);
            }
        }
        let reach = tables
            .iter()
            .enumerate()
            .map(|(d, table)| {
                let curvature =
                    table.windows(3).map(|w| (w[2] - 2.0 * w[1] + w[0]).abs()).fold(0.0f64, f64::max)
                        / (spacing * spacing);
                // Evaluating `qt` rounds with an error of about N eps max|w|
                // (the weights cancel), in the table and in exact samples alike.
                let largest = primitive.weights().column(d).amax();
                let rounding = 1e-9 * (1.0 + largest);
                CURVATURE_SAFETY * curvature * spacing * spacing / 8.0 + rounding
            })
            .collect();
        Self { tables, reach }
    }

    /// The screen of `joint` against `p` for amplitude `lambda`.
    pub(crate) fn level(&self, joint: usize, lambda: f64, p: f64) -> Level<'_> {
        match self.tables.get(joint) {
            Some(table) => {
                let margin = lambda.abs() * self.reach[joint] + 1e-12 * p.abs();
                Level { table, lambda, p, margin }
            }
            None => Level { table: &[], lambda, p, margin: 0.0 },
        }
    }
}

/// One joint's table against one position and amplitude, with the margin
/// worked out once per rollout rather than once per sample.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Level<'a> {
    /// Empty when the screen is off.
    table: &'a [f64],
    lambda: f64,
    p: f64,
    margin: f64,
}

impl Level<'_> {
    /// Which side of `p` the position `lambda * qt(z)` is on.
    #[inline]
    pub(crate) fn side(&self, z: f64) -> Side {
        if self.table.is_empty() {
            return Side::Unknown;
        }
        let x = (z * (INTERVALS as f64 / PHASE_RANGE)).clamp(0.0, INTERVALS as f64);
        let k = (x as usize).min(INTERVALS - 1);
        let frac = x - k as f64;
        let interpolated = self.table[k] + (self.table[k + 1] - self.table[k]) * frac;
        let d = self.lambda * interpolated - self.p;
        if d > self.margin {
            Side::Above
        } else if d < -self.margin {
            Side::Below
        } else {
            Side::Unknown
        }
    }
}
