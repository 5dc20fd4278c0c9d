//! Desired joint trajectories sampled at a fixed rate, read at any time.

use crate::error::SimError;
use crate::model::{Joints, NJ};

/// A desired joint trajectory: `positions[i]` is the desired link angle of
/// every joint (rad) at time `i / rate_hz` (s).
///
/// Between samples it is read as a C1 cubic Hermite curve with
/// Catmull-Rom slopes (one-sided at the ends), so the controller gets a
/// smooth desired position and a consistent desired velocity; outside
/// `[0, duration]` it holds the end samples with zero velocity.
#[derive(Clone, Debug, PartialEq)]
pub struct DesiredTrajectory {
    rate_hz: f64,
    positions: Vec<Joints>,
    /// Slopes in rad per sample.
    slopes: Vec<Joints>,
}

impl DesiredTrajectory {
    /// Validates and wraps `positions` sampled at `rate_hz`. Needs at least
    /// two samples, a positive finite rate and finite positions.
    pub fn new(rate_hz: f64, positions: Vec<Joints>) -> Result<Self, SimError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(SimError::InvalidInput(format!("desired rate must be positive, got {rate_hz}")));
        }
        if positions.len() < 2 {
            return Err(SimError::InvalidInput("a desired trajectory needs at least 2 samples".into()));
        }
        if let Some(i) = positions.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(SimError::InvalidInput(format!("desired sample {i} is not finite")));
        }
        let slopes = catmull_rom_slopes(&positions);
        Ok(DesiredTrajectory { rate_hz, positions, slopes })
    }

    /// Sample rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The samples.
    pub fn positions(&self) -> &[Joints] {
        &self.positions
    }

    /// Duration `(T - 1) / rate_hz`, s.
    pub fn duration(&self) -> f64 {
        (self.positions.len() - 1) as f64 / self.rate_hz
    }

    /// Desired position (rad) and velocity (rad/s) at time `t` (s).
    pub fn at(&self, t: f64) -> (Joints, Joints) {
        let last = self.positions.len() - 1;
        let s = t * self.rate_hz;
        if s.is_nan() || s <= 0.0 {
            return (self.positions[0], [0.0; NJ]);
        }
        if s >= last as f64 {
            return (self.positions[last], [0.0; NJ]);
        }
        let i = (s.floor() as usize).min(last - 1);
        let u = s - i as f64;
        let (p0, p1) = (&self.positions[i], &self.positions[i + 1]);
        let (m0, m1) = (&self.slopes[i], &self.slopes[i + 1]);
        let (h00, h10, h01, h11) = hermite(u);
        let (d00, d10, d01, d11) = hermite_derivative(u);
        let pos = std::array::from_fn(|j| h00 * p0[j] + h10 * m0[j] + h01 * p1[j] + h11 * m1[j]);
        let vel =
            std::array::from_fn(|j| (d00 * p0[j] + d10 * m0[j] + d01 * p1[j] + d11 * m1[j]) * self.rate_hz);
        (pos, vel)
    }
}

fn catmull_rom_slopes(p: &[Joints]) -> Vec<Joints> {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b, w) = match i {
                0 => (0, 1, 1.0),
                _ if i == n - 1 => (n - 2, n - 1, 1.0),
                _ => (i - 1, i + 1, 0.5),
            };
            std::array::from_fn(|j| (p[b][j] - p[a][j]) * w)
        })
        .collect()
}

fn hermite(u: f64) -> (f64, f64, f64, f64) {
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2)
}

fn hermite_derivative(u: f64) -> (f64, f64, f64, f64) {
    let u2 = u * u;
    (6.0 * u2 - 6.0 * u, 3.0 * u2 - 4.0 * u + 1.0, -6.0 * u2 + 6.0 * u, 3.0 * u2 - 2.0 * u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_samples_and_linear_motion_exactly() {
        let pos: Vec<Joints> = (0..10).map(|i| [i as f64 * 0.1, 1.0, -(i as f64), 0.0]).collect();
        let d = DesiredTrajectory::new(100.0, pos).unwrap();
        let (p, v) = d.at(0.0355);
        assert!((p[0] - 0.355).abs() < 1e-12 && (v[0] - 10.0).abs() < 1e-9);
        assert!((p[2] + 3.55).abs() < 1e-12 && (v[2] + 100.0).abs() < 1e-9);
        assert_eq!(d.at(1.0).1, [0.0; NJ]);
        assert_eq!(d.at(-1.0).0, [0.0, 1.0, 0.0, 0.0]);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(DesiredTrajectory::new(100.0, vec![[0.0; NJ]]).is_err());
        assert!(DesiredTrajectory::new(0.0, vec![[0.0; NJ]; 3]).is_err());
        assert!(DesiredTrajectory::new(100.0, vec![[f64::NAN; NJ]; 3]).is_err());
    }
}
