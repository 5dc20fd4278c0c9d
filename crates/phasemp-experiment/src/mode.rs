//! The parameter mode of a run (docs/method.md §2.4, §4.4): what `theta`
//! is, built from the config and the fitted demonstration, and the phase
//! bases warmed while the demonstration is read.

use crate::config::{Init, LoadedConfig, Mode};
use crate::demonstration::Demonstration;
use crate::error::{Error, core};
use nalgebra::DMatrix;
use phasemp_core::crossing::Crossing;
use phasemp_core::params::ParamError;
use phasemp_core::phase::PhaseCache;
use phasemp_core::prelude::*;
use phasemp_core::rwr::Bounds;
use std::sync::Arc;

/// Any parameter mode behind one type (the core's rollouts are generic),
/// shared by the run and its plant.
#[derive(Clone)]
pub struct AnyParam(pub Arc<dyn Parameterization>);

impl Parameterization for AnyParam {
    fn names(&self) -> Vec<String> {
        self.0.names()
    }
    fn bounds(&self) -> Bounds {
        self.0.bounds()
    }
    fn initial_mean(&self) -> Vec<f64> {
        self.0.initial_mean()
    }
    fn dt(&self) -> f64 {
        self.0.dt()
    }
    fn joints(&self) -> usize {
        self.0.joints()
    }
    fn phase(&self, theta: &[f64]) -> Result<Vec<f64>, phasemp_core::params::ParamError> {
        self.0.phase(theta)
    }
    fn trajectory(&self, theta: &[f64]) -> Result<DMatrix<f64>, phasemp_core::params::ParamError> {
        self.0.trajectory(theta)
    }
    fn first_crossing(
        &self,
        theta: &[f64],
        joint: usize,
        position: f64,
    ) -> Result<Option<Crossing>, phasemp_core::params::ParamError> {
        self.0.first_crossing(theta, joint, position)
    }
    fn dim(&self) -> usize {
        self.0.dim()
    }
}

/// The multi-phase mode of `[phase]` with `t_min`/`t_max` resolved.
pub(crate) fn multi_phase_settings(loaded: &LoadedConfig) -> MultiPhaseSettings {
    let (t_min, t_max) = loaded.step_range();
    MultiPhaseSettings { t_min: Some(t_min), t_max: Some(t_max), ..loaded.config.phase.clone() }
}

/// The mode of `optimizer.mode`, its joint lists checked against the
/// demonstration; `cache` holds phase bases built beforehand.
pub(crate) fn param(
    loaded: &LoadedConfig,
    demo: &Demonstration,
    cache: Option<Arc<PhaseCache>>,
) -> Result<AnyParam, Error> {
    let fitted = &demo.fitted;
    // Joint lists are checked against the demonstration here, where it is known.
    let joints_error = |e: ParamError, what: &str| match e {
        ParamError::AmplitudeJoints { joints, .. } | ParamError::ShapeJoints { joints, .. } => {
            let names = demo.names().join(", ");
            let message =
                format!("expected joint numbers from 1 to {joints}, the demonstration's joints ({names})");
            let key = if matches!(e, ParamError::ShapeJoints { .. }) {
                "shape.joints"
            } else {
                "phase.amplitude_joints"
            };
            loaded.error_at(key, message).into()
        }
        e => core(what)(e),
    };
    let multi_phase = || {
        let settings = multi_phase_settings(loaded);
        let cache = cache.unwrap_or_else(|| Arc::new(settings.phase_cache()));
        settings.check_with_cache(fitted, cache).map_err(|e| joints_error(e, "building the multi-phase mode"))
    };
    let boxed: Box<dyn Parameterization> = match loaded.config.optimizer.mode {
        Mode::MultiPhase => Box::new(multi_phase()?),
        Mode::MultiPhaseShape => {
            // `shape.around_target` centres its bump on the first target.
            let t = loaded.config.target.first();
            let target = Some((t.joint.saturating_sub(1), t.position));
            Box::new(
                loaded
                    .config
                    .shape
                    .check_at(multi_phase()?, target)
                    .map_err(|e| joints_error(e, "building the multi-phase shape mode"))?,
            )
        }
        Mode::UniformPhase => {
            let (t_min, t_max) = loaded.step_range();
            let s = UniformPhaseSettings { t_min: Some(t_min), t_max: Some(t_max) };
            Box::new(s.check(fitted).map_err(core("building the uniform-phase mode"))?)
        }
        Mode::ShapeOnly => Box::new(ShapeOnly::new(fitted).map_err(core("building the shape-only mode"))?),
    };
    Ok(AnyParam(Arc::from(boxed)))
}

/// The phase bases a multi-phase run's first iterations are likely to
/// need, built while the demonstration is read (as many as fit in that
/// time). The paper's initialization samples `T` around `T0`
/// (`demonstration.resample`) with the variance `optimizer.variance.t`;
/// a rollout that meets a `T` for the first time builds its basis (one
/// exponential a row), which costs about a dozen rollouts. What is cached
/// changes no result.
pub(crate) struct WarmPhase {
    pub(crate) cache: Arc<PhaseCache>,
    t0: usize,
    /// Farthest `T` from `T0` built, each side.
    reach: usize,
    range: (usize, usize),
}

impl WarmPhase {
    /// Standard deviations of `T` around `T0` built: in the Sec. V-A runs
    /// every `T` the first iterations met was within 3.5 of them.
    const REACH: f64 = 3.0;

    /// The warm-up of `loaded`'s run: for the multi-phase modes with the
    /// paper's initialization (the convex warm start moves `T` first).
    pub(crate) fn of(loaded: &LoadedConfig) -> Option<Self> {
        let c = &loaded.config;
        let phase_mode = matches!(c.optimizer.mode, Mode::MultiPhase | Mode::MultiPhaseShape);
        if !phase_mode || c.optimizer.init != Init::Paper {
            return None;
        }
        // The variance is checked positive and finite; `as` saturates a
        // reach beyond usize, which `steps` clips to the range.
        let reach = (Self::REACH * c.optimizer.variance.t.sqrt()).round() as usize;
        Some(Self {
            cache: Arc::new(multi_phase_settings(loaded).phase_cache()),
            t0: c.demonstration.resample,
            reach,
            range: loaded.step_range(),
        })
    }

    /// `T0`, then outwards one step a side at a time, within the mode's range.
    pub(crate) fn steps(&self) -> impl Iterator<Item = usize> + '_ {
        let (lo, hi) = self.range;
        // However wide the distribution, no farther than the range reaches.
        let reach = self.reach.min(self.t0.abs_diff(lo).max(self.t0.abs_diff(hi)));
        (0..=reach)
            .flat_map(|d| [self.t0.checked_add(d), self.t0.checked_sub(d).filter(|_| d > 0)])
            .flatten()
            .filter(move |t| (lo..=hi).contains(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn loaded(extra: &str) -> LoadedConfig {
        let source = format!(
            "[demonstration]\nresample = 100\n[phase]\nt_min = 95\n[optimizer]\nmode = \"multi_phase\"\n{extra}"
        );
        LoadedConfig::parse(Path::new("experiments/test.toml"), source).unwrap()
    }

    #[test]
    fn the_warm_up_builds_t0_then_outwards_within_three_deviations_and_the_range() {
        let warm = WarmPhase::of(&loaded("[optimizer.variance]\nt = 4.0")).expect("a multi-phase run");
        // sd 2: T0 +- 6, with T >= 95.
        assert_eq!(warm.steps().collect::<Vec<_>>(), [100, 101, 99, 102, 98, 103, 97, 104, 96, 105, 95, 106]);
        // Every T of the range (95..=2000, 20 T0), once, for a variance that reaches past it.
        let wide = WarmPhase::of(&loaded("[optimizer.variance]\nt = 1e30")).unwrap();
        let mut steps: Vec<usize> = wide.steps().collect();
        steps.sort();
        assert_eq!(steps, (95..=2000).collect::<Vec<_>>());
        assert!(WarmPhase::of(&loaded("init = \"convex\"")).is_none());
        let uniform = "[demonstration]\nresample = 100\n[optimizer]\nmode = \"uniform_phase\"\n".to_string();
        assert!(WarmPhase::of(&LoadedConfig::parse(Path::new("u.toml"), uniform).unwrap()).is_none());
    }
}
