//! The synthetic kinesthetic putt demonstration and the "original
//! trajectory" (docs/arm.md §3).
//!
//! Joint 1 follows minimum-jerk segments between keyframes; joints 2-4 hold
//! an address pose and move with joint 1 as `address + coupling * q1^2`
//! (the arm rises slightly at both ends of the swing, so their speed at the
//! crossing of 0.1 rad is near zero); every joint gets a small smoothed
//! tremor (seeded Gaussian noise through a 4th-order low-pass, scaled to a
//! given RMS).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::desired::DesiredTrajectory;
use crate::error::SimError;
use crate::model::{ArmModel, Joints, NJ};
use crate::track::{Executed, TrackOptions, track};

/// Configuration of the synthetic demonstration. `Default` is the putt of docs/arm.md §3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DemoConfig {
    /// Seed of the tremor noise.
    pub seed: u64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Number of samples.
    pub samples: usize,
    /// Joint 1 keyframes `[time s, angle rad]`, increasing in time; joint 1
    /// moves between consecutive keyframes along minimum-jerk segments and
    /// holds the first/last value outside them.
    pub joint1_keyframes: Vec<[f64; 2]>,
    /// Address pose of joints 2-4, rad.
    pub address: [f64; 3],
    /// Joints 2-4 move by `coupling * q1^2`, rad/rad^2.
    pub coupling: [f64; 3],
    /// RMS of the tremor per joint, rad.
    pub tremor_rms: Joints,
    /// Cut-off of the tremor's low-pass filter, Hz.
    pub tremor_cutoff_hz: f64,
}

impl Default for DemoConfig {
    fn default() -> Self {
        let end = 5958.0 / 480.0;
        DemoConfig {
            seed: 2011,
            rate_hz: 480.0,
            samples: 5959,
            joint1_keyframes: vec![
                [0.0, 0.0],
                [2.0, 0.0],
                [6.0, -0.35],
                [6.4, -0.35],
                [7.6, 0.40],
                [8.5, 0.40],
                [end, 0.0],
            ],
            address: [0.5, 0.6, 0.3],
            coupling: [0.15, -0.12, 0.2],
            tremor_rms: [0.0015; NJ],
            tremor_cutoff_hz: 2.0,
        }
    }
}

/// Most samples of a synthetic demonstration (about 35 minutes at 480 Hz):
/// checked before anything is allocated.
pub const MAX_DEMO_SAMPLES: usize = 1_000_000;

/// Highest `rate_hz`: the tremor's filter starts [`TREMOR_BURN_IN`] s early,
/// at the rate of the samples, so this bounds those samples to
/// [`MAX_DEMO_SAMPLES`] too.
pub const MAX_DEMO_RATE_HZ: f64 = MAX_DEMO_SAMPLES as f64 / TREMOR_BURN_IN;

/// Seconds of tremor generated and dropped before the first sample, so that
/// the low-pass filter has settled.
const TREMOR_BURN_IN: f64 = 2.0;

impl DemoConfig {
    fn validate(&self) -> Result<(), SimError> {
        let bad = |m: &str| Err(SimError::InvalidInput(format!("demo config: {m}")));
        let rate_ok = self.rate_hz.is_finite() && self.rate_hz > 0.0;
        if !rate_ok || !(2..=MAX_DEMO_SAMPLES).contains(&self.samples) {
            return bad(&format!(
                "rate_hz must be positive and samples from 2 to {MAX_DEMO_SAMPLES}, got {}",
                self.samples
            ));
        }
        if self.rate_hz > MAX_DEMO_RATE_HZ {
            return bad(&format!(
                "rate_hz is {}, expected at most {MAX_DEMO_RATE_HZ} Hz (the tremor's {TREMOR_BURN_IN} s of burn-in are generated at that rate)",
                self.rate_hz
            ));
        }
        let k = &self.joint1_keyframes;
        if k.is_empty() || k.iter().flatten().any(|x| !x.is_finite()) {
            return bad("joint1_keyframes must be non-empty and finite");
        }
        if k.windows(2).any(|w| w[1][0] <= w[0][0]) {
            return bad("joint1_keyframes times must increase");
        }
        let nyquist = self.rate_hz / 2.0;
        if !(self.tremor_cutoff_hz > 0.0 && self.tremor_cutoff_hz < nyquist) {
            return bad("tremor_cutoff_hz must be in (0, rate_hz/2)");
        }
        if self.tremor_rms.iter().chain(&self.address).chain(&self.coupling).any(|x| !x.is_finite())
            || self.tremor_rms.iter().any(|&x| x < 0.0)
        {
            return bad("address, coupling and tremor_rms must be finite, tremor_rms >= 0");
        }
        Ok(())
    }
}

/// The demonstration as a desired trajectory at `cfg.rate_hz`.
pub fn demonstration(cfg: &DemoConfig) -> Result<DesiredTrajectory, SimError> {
    cfg.validate()?;
    let tremor = tremor(cfg);
    let positions = (0..cfg.samples)
        .map(|i| {
            let t = i as f64 / cfg.rate_hz;
            let q1 = min_jerk_path(&cfg.joint1_keyframes, t);
            let mut q = [q1, 0.0, 0.0, 0.0];
            for d in 0..3 {
                q[d + 1] = cfg.address[d] + cfg.coupling[d] * q1 * q1;
            }
            std::array::from_fn(|j| q[j] + tremor[i][j])
        })
        .collect();
    DesiredTrajectory::new(cfg.rate_hz, positions)
}

/// The "original trajectory": the demonstration tracked by the arm with
/// default [`TrackOptions`], `cfg.samples` samples at the sensor rate.
pub fn original_trajectory(model: &ArmModel, cfg: &DemoConfig) -> Result<Executed, SimError> {
    let demo = demonstration(cfg)?;
    track(model, &demo, &TrackOptions::default())
}

/// Minimum-jerk interpolation through keyframes.
fn min_jerk_path(keys: &[[f64; 2]], t: f64) -> f64 {
    let last = keys[keys.len() - 1];
    if t <= keys[0][0] {
        return keys[0][1];
    }
    if t >= last[0] {
        return last[1];
    }
    let i = keys.windows(2).position(|w| t < w[1][0]).unwrap_or(keys.len() - 2);
    let ([t0, a], [t1, b]) = (keys[i], keys[i + 1]);
    let s = (t - t0) / (t1 - t0);
    a + (b - a) * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// Smoothed tremor per sample and joint.
fn tremor(cfg: &DemoConfig) -> Vec<Joints> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let burn_in = (TREMOR_BURN_IN * cfg.rate_hz) as usize;
    let n = cfg.samples + burn_in;
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(NJ);
    for _ in 0..NJ {
        let white: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
        let mut lp = Biquad::low_pass(cfg.tremor_cutoff_hz, cfg.rate_hz);
        let once: Vec<f64> = white.iter().map(|&x| lp.filter(x)).collect();
        let mut lp = Biquad::low_pass(cfg.tremor_cutoff_hz, cfg.rate_hz);
        let twice: Vec<f64> = once.iter().map(|&x| lp.filter(x)).skip(burn_in).collect();
        cols.push(twice);
    }
    for (c, &target) in cols.iter_mut().zip(&cfg.tremor_rms) {
        let rms = (c.iter().map(|x| x * x).sum::<f64>() / c.len() as f64).sqrt();
        let scale = if rms > 0.0 { target / rms } else { 0.0 };
        c.iter_mut().for_each(|x| *x *= scale);
    }
    (0..cfg.samples).map(|i| std::array::from_fn(|j| cols[j][i])).collect()
}

/// Second-order Butterworth low-pass (RBJ cookbook, Q = 1/sqrt 2).
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    x: [f64; 2],
    y: [f64; 2],
}

impl Biquad {
    fn low_pass(cutoff: f64, rate: f64) -> Self {
        let w = 2.0 * std::f64::consts::PI * cutoff / rate;
        let alpha = w.sin() / (2.0 * std::f64::consts::FRAC_1_SQRT_2);
        let cos = w.cos();
        let a0 = 1.0 + alpha;
        let b1 = (1.0 - cos) / a0;
        Biquad {
            b: [b1 / 2.0, b1, b1 / 2.0],
            a: [-2.0 * cos / a0, (1.0 - alpha) / a0],
            x: [0.0; 2],
            y: [0.0; 2],
        }
    }

    fn filter(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.b[1] * self.x[0] + self.b[2] * self.x[1]
            - self.a[0] * self.y[0]
            - self.a[1] * self.y[1];
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_demo_follows_spec_section_5() {
        let cfg = DemoConfig::default();
        let d = demonstration(&cfg).unwrap();
        let p = d.positions();
        assert_eq!(p.len(), 5959);
        let at = |t: f64| p[(t * 480.0).round() as usize];
        assert!(at(1.0)[0].abs() < 0.01);
        assert!((at(6.2)[0] + 0.35).abs() < 0.01);
        assert!((at(8.0)[0] - 0.40).abs() < 0.01);
        assert!(p[5958][0].abs() < 0.01);
        // The downswing passes 0.1 rad near its peak speed of about 1 rad/s.
        let c = crate::track::first_crossing(p, 0, 0.1).unwrap();
        let v = (p[c + 1][0] - p[c][0]) * 480.0;
        assert!(c as f64 / 480.0 > 6.4 && (c as f64 / 480.0) < 7.6);
        assert!(v > 0.9 && v < 1.4, "crossing speed {v}");
        // Joints 2-4 stay within a few hundredths of the address pose.
        for q in p {
            for d in 0..3 {
                assert!((q[d + 1] - cfg.address[d]).abs() < 0.05);
            }
        }
    }

    #[test]
    fn seeded_and_configurable() {
        let a = demonstration(&DemoConfig::default()).unwrap();
        let b = demonstration(&DemoConfig::default()).unwrap();
        assert_eq!(a, b);
        let c = demonstration(&DemoConfig { seed: 1, ..Default::default() }).unwrap();
        assert_ne!(a, c);
        let bad = DemoConfig { tremor_cutoff_hz: 1000.0, ..Default::default() };
        assert!(demonstration(&bad).is_err());
    }
}
