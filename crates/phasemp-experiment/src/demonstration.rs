//! The demonstration: the recording a config names, resampled
//! (docs/method.md §2.6) and fitted (§2.2-2.3).

use crate::config::LoadedConfig;
use crate::digest::Fnv;
use crate::error::{Error, core};
use crate::trajectory::{self, Trajectory};
use nalgebra::DMatrix;
use phasemp_core::prelude::*;
use std::path::PathBuf;

/// A demonstration loaded, resampled and fitted.
#[derive(Debug, Clone)]
pub struct Demonstration {
    /// The file it came from.
    pub path: PathBuf,
    /// The recording (selected joints), times from 0.
    pub recording: Trajectory,
    /// Its rate, Hz.
    pub rate: f64,
    /// Resampled to `T0` samples (docs/method.md §2.6).
    pub sampled: Sampled,
    /// The fit: the primitive, its rank and residual.
    pub fit: Fit,
    /// The fitted primitive with the step and `T0` of the resampled
    /// demonstration: what the modes, the plan and the warm start take.
    pub fitted: FittedDemo,
    /// The primitive on the uniform phase of `T0` samples: what the
    /// optimizer starts from (and what the target is measured on with
    /// `target.reference = "reproduction"`).
    pub reproduction: DMatrix<f64>,
}

impl Demonstration {
    /// Loads the configured demonstration and fits the configured primitive.
    pub fn load(loaded: &LoadedConfig) -> Result<Self, Error> {
        let d = &loaded.config.demonstration;
        let path = loaded.resolve(&d.path);
        let file = trajectory::read(&path, &d.topic)?;
        let mut recording = file.select(&d.joints, &path)?;
        crate::csv_io::check_writable(&recording, &path)?;
        let rate = recording.rate(&path)?;
        let start = recording.times[0];
        recording.times.iter_mut().for_each(|t| *t -= start);
        let sampled =
            compress(&recording.positions, rate, d.resample).map_err(core("resampling the demonstration"))?;
        let fit = Primitive::fit(&sampled.positions, &loaded.config.primitive)
            .map_err(core("fitting the primitive"))?;
        let fitted = FittedDemo::new(fit.primitive.clone(), sampled.dt, d.resample)
            .map_err(core("the fitted demonstration"))?;
        let z = uniform_phase(d.resample).map_err(core("the uniform phase"))?;
        let reproduction =
            fit.primitive.trajectory(&z, 1.0).map_err(core("reproducing the demonstration"))?;
        Ok(Self { path, recording, rate, sampled, fit, fitted, reproduction })
    }

    /// Joint names.
    pub fn names(&self) -> &[String] {
        &self.recording.names
    }

    /// A fingerprint of the recording, so a resumed run can tell that its
    /// demonstration changed.
    pub fn digest(&self) -> String {
        let mut h = Fnv::new();
        for n in &self.recording.names {
            h.eat(n.as_bytes());
            h.eat(&[0]);
        }
        for v in self.recording.times.iter().chain(self.recording.positions.iter()) {
            h.eat(&v.to_bits().to_le_bytes());
        }
        h.hex()
    }
}
