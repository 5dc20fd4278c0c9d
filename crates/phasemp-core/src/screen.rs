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
//!
//! Blocks of [`BLOCK_CELLS`] cells keep the smallest and largest table value
//! in them: a block whose whole range, widened by the same bound, is on one
//! side of `p` settles every sample that falls in it with two comparisons,
//! so that a scan passes the long stretches away from `p` quickly.

use crate::basis::PHASE_RANGE;
use crate::primitive::{Amplitude, Primitive};

/// Grid intervals over the phase range.
const INTERVALS: usize = 8192;

/// Screening is off for bases narrower than this many grid cells (one sigma).
const MIN_SIGMA_CELLS: f64 = 50.0;

/// Safety factor on the curvature seen by the table.
const CURVATURE_SAFETY: f64 = 4.0;

/// Grid cells per block.
const BLOCK_CELLS: usize = 64;

/// Blocks over the phase range.
const BLOCKS: usize = INTERVALS / BLOCK_CELLS;

/// Position tables of every joint of one primitive.
#[derive(Debug, Clone)]
pub(crate) struct Screen {
    /// `qt` at `z = k Z / INTERVALS`, one table per joint (empty: screen off).
    tables: Vec<Vec<f64>>,
    /// Per joint, the bound on `|qt - interpolation|` plus rounding slack.
    reach: Vec<f64>,
    /// Per joint and block, the smallest and largest table value over the
    /// block's cells (both ends of each).
    ranges: Vec<Vec<(f64, f64)>>,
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
            return Self { tables: Vec::new(), reach: Vec::new(), ranges: Vec::new() };
        }
        let joints = primitive.joints();
        let mut tables = vec![Vec::with_capacity(INTERVALS + 1); joints];
        let mut q = vec![0.0; joints];
        for k in 0..=INTERVALS {
            primitive.position_into(k as f64 * spacing, 1.0, &Amplitude::paper(), &mut q);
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
        let ranges = tables.iter().map(|table| block_ranges(table)).collect();
        Self { tables, reach, ranges }
    }

    /// The screen of `joint` against `p` for amplitude `lambda`.
    pub(crate) fn level(&self, joint: usize, lambda: f64, p: f64) -> Level<'_> {
        match (self.tables.get(joint), self.ranges.get(joint)) {
            (Some(table), Some(ranges)) => {
                let margin = lambda.abs() * self.reach[joint] + 1e-12 * p.abs();
                Level { table, ranges, lambda, p, margin }
            }
            _ => Level { table: &[], ranges: &[], lambda, p, margin: 0.0 },
        }
    }
}

/// The smallest and largest of `table[k * BLOCK_CELLS..=(k + 1) * BLOCK_CELLS]`, block by block.
fn block_ranges(table: &[f64]) -> Vec<(f64, f64)> {
    (0..BLOCKS)
        .map(|k| {
            let block = &table[k * BLOCK_CELLS..=(k + 1) * BLOCK_CELLS];
            block.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)))
        })
        .collect()
}

/// One joint's table against one position and amplitude, with the margin
/// worked out once per rollout rather than once per sample.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Level<'a> {
    /// Empty when the screen is off.
    table: &'a [f64],
    ranges: &'a [(f64, f64)],
    lambda: f64,
    p: f64,
    margin: f64,
}

/// Phases whose grid coordinate is in `lo..hi`: all on `side`, which is
/// not [`Side::Unknown`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Run {
    pub(crate) side: Side,
    lo: f64,
    hi: f64,
}

impl Run {
    /// Whether the position at phase `z` is certainly on the run's side.
    #[inline]
    pub(crate) fn contains(&self, z: f64) -> bool {
        let x = z * CELLS_PER_PHASE;
        self.lo <= x && x < self.hi
    }
}

/// Grid cells per unit of phase.
const CELLS_PER_PHASE: f64 = INTERVALS as f64 / PHASE_RANGE;

impl Level<'_> {
    /// Which side of `p` the position `lambda * qt(z)` is on.
    #[inline]
    pub(crate) fn side(&self, z: f64) -> Side {
        if self.table.is_empty() {
            return Side::Unknown;
        }
        let x = (z * CELLS_PER_PHASE).clamp(0.0, INTERVALS as f64);
        let k = (x as usize).min(INTERVALS - 1);
        let frac = x - k as f64;
        let interpolated = self.table[k] + (self.table[k + 1] - self.table[k]) * frac;
        self.side_of(self.lambda * interpolated - self.p)
    }

    /// The side of `p` that `lambda * qt` is on, given `lambda * q - p = d`
    /// for a `q` within the reach of `qt`.
    #[inline]
    fn side_of(&self, d: f64) -> Side {
        if d > self.margin {
            Side::Above
        } else if d < -self.margin {
            Side::Below
        } else {
            Side::Unknown
        }
    }

    /// The side of every position in block `k`: the side of both ends of its
    /// range, when they agree (`lambda * q - p` is monotone in `q`).
    fn block_side(&self, k: usize) -> Side {
        let (lo, hi) = self.ranges[k];
        match (self.side_of(self.lambda * lo - self.p), self.side_of(self.lambda * hi - self.p)) {
            (a, b) if a == b => a,
            _ => Side::Unknown,
        }
    }

    /// The run of blocks certified on one side from the block of phase `z`
    /// on, or `None` if that block is not certified.
    pub(crate) fn run(&self, z: f64) -> Option<Run> {
        if self.table.is_empty() || z.is_nan() {
            return None;
        }
        let x = (z * CELLS_PER_PHASE).clamp(0.0, INTERVALS as f64);
        let first = (x as usize).min(INTERVALS - 1) / BLOCK_CELLS;
        let side = self.block_side(first);
        if side == Side::Unknown {
            return None;
        }
        let end = (first + 1..BLOCKS).find(|&k| self.block_side(k) != side).unwrap_or(BLOCKS);
        // The grid is clamped at both ends, so the first and last blocks
        // reach out to every phase beyond them.
        let lo = if first == 0 { f64::NEG_INFINITY } else { (first * BLOCK_CELLS) as f64 };
        let hi = if end == BLOCKS { f64::INFINITY } else { (end * BLOCK_CELLS) as f64 };
        Some(Run { side, lo, hi })
    }
}
