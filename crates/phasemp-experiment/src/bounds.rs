//! What a config's settings make a run allocate and compute, bounded before
//! any of it is, so that a setting too large for the machine is a config
//! error naming its key, its value and the size it implies, and not an
//! allocation failure (which aborts the process), a rollout that fails
//! after the run started, or a computation that runs for hours.
//!
//! [`check`] bounds what the settings alone imply (the fit, the plan, the
//! phase and shape bases of a rollout at `T = phase.t_max`) and is part of
//! reading a config; [`check_run`] bounds what they imply once the
//! demonstration is read (a rollout's arrays times the rollouts in flight,
//! the decompressed optimized trajectory), and [`check_arm`] the arm's
//! executed trajectories at its sensor rate. `phasemp check` reads the
//! config and builds the run's setup as `optimize` does, so it runs the same
//! checks: what it passes, `optimize` can start.
//!
//! Every array is also counted against the core's per-array limit
//! ([`phasemp_core::limits`]) with the same sizes the allocation counts, so
//! no array is refused later that the bound let through.

use crate::config::{ConfigError, LoadedConfig, Mode};
use phasemp_core::limits;

/// What the bounds need of the demonstration once it is read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recorded {
    /// Its joints.
    pub joints: usize,
    /// The recording's rate, Hz.
    pub rate: f64,
    /// The step of its `T0` resampled samples, s.
    pub dt: f64,
}

/// Most work units of the fit's SVD, `(T0 + N) N^2` for `T0` samples of `N`
/// basis functions: 2^31, just above a fit of 1000 functions to 1000
/// samples (the paper's, 20 to 500, is 2e5). The SVD's time grows at least
/// as that product, so this bounds the time the fit, and with it `check`,
/// takes.
pub const MAX_FIT_WORK: f64 = (1u64 << 31) as f64;

/// Most grid points times solves of the convex plan, `plan.grid` times
/// `plan.refine_iterations + 1`: 2^20, 150 times the default (1001 points,
/// 7 solves). Each solve's time grows with the grid.
pub const MAX_PLAN_WORK: f64 = (1u64 << 20) as f64;

/// Values an executed arm sample holds (`biorob_sim::track`): its time, the
/// link and motor angles, the torques and the desired angles of the 4
/// joints, and the work so far.
const ARM_VALUES_PER_SAMPLE: usize = 2 + 4 * biorob_sim::NJ;

/// What the settings alone imply: the fit's size and work, the plan's
/// work, the phase and shape bases of a rollout at `T = phase.t_max`, and
/// that the optimizer's start lies inside the feasible set.
pub fn check(loaded: &LoadedConfig) -> Result<(), ConfigError> {
    let c = &loaded.config;
    check_fit(loaded)?;
    check_plan(loaded)?;
    let t_max = rollout_steps(loaded);
    let (m, n) = (c.phase.m, c.primitive.n);
    if c.optimizer.mode.has_phase_parameters() {
        let sizes = [("phase.t_max", t_max), ("phase.m", m)];
        core_limit(loaded, ("phase.t_max", t_max), "the phase-rate basis", &sizes)?;
    }
    let sizes = [("phase.t_max + 1", t_max.saturating_add(1)), ("primitive.n", n)];
    core_limit(loaded, ("phase.t_max", t_max), "the shape basis of a rollout", &sizes)?;
    check_start(loaded)
}

/// What the settings imply once the demonstration is read: the arrays a
/// movement of `T = phase.t_max` steps holds at most (a rollout holds
/// fewer: it stops at the crossing), for every rollout in flight, and the optimized
/// trajectory decompressed to the recording's rate, together within
/// `output.memory_limit`.
pub fn check_run(loaded: &LoadedConfig, demo: Recorded) -> Result<(), ConfigError> {
    let c = &loaded.config;
    let t_max = rollout_steps(loaded);
    let joints = demo.joints;
    // The phase-rate basis, the phase, the shape basis, the trajectory and its velocities.
    let phase_basis = if c.optimizer.mode.has_phase_parameters() { c.phase.m } else { 0 };
    let per_step = phase_basis + 1 + c.primitive.n + 2 * joints;
    let rollout = bytes(t_max as f64 * per_step as f64);
    let decompressed = decompressed_samples(demo, t_max);
    let sizes = [("samples", decompressed), ("joints + 1", joints + 1)];
    core_limit(loaded, ("phase.t_max", t_max), "the decompressed optimized trajectory", &sizes)?;
    let in_flight = in_flight(loaded);
    let total = in_flight as f64 * rollout + bytes(decompressed as f64 * (joints + 1) as f64);
    if total > c.output.memory_limit as f64 {
        let message = format!(
            "is {t_max}: a movement of T = phase.t_max steps holds up to {} ({t_max} steps of {per_step} values: the phase and shape bases, the trajectory and its velocities), optimizer.samples = {in_flight} rollouts at once at most, and the optimized trajectory decompressed to {} Hz holds {} ({decompressed} samples of {joints} joints and the time); {} in all, more than output.memory_limit = {}",
            size(rollout),
            demo.rate,
            size(bytes(decompressed as f64 * (joints + 1) as f64)),
            size(total),
            size(c.output.memory_limit as f64),
        );
        return Err(loaded.error_at("phase.t_max", message));
    }
    Ok(())
}

/// The arm's executed trajectories: a rollout at `T = phase.t_max` lasts
/// `(t_max - 1) dt` plus `extra` (a key and its time, s: the putt's
/// rolling time), recorded at the model's `sensor_rate` Hz, every rollout
/// in flight at once within `output.memory_limit` and each within the
/// core's limit.
pub fn check_arm(
    loaded: &LoadedConfig,
    demo: Recorded,
    sensor_rate: f64,
    extra: Option<(&str, f64)>,
) -> Result<(), ConfigError> {
    let t_max = rollout_steps(loaded);
    let movement = (t_max.saturating_sub(1)) as f64 * demo.dt;
    let (extra_key, extra_time) = extra.unwrap_or(("phase.t_max", 0.0));
    // The longer of the two is what makes the rollout long: name it.
    let key = if extra_time > movement { extra_key } else { "phase.t_max" };
    let seconds = movement + extra_time;
    // `as` saturates: an infinite or huge count becomes usize::MAX, refused below.
    let samples = ((seconds * sensor_rate).floor() as usize).saturating_add(1);
    let sizes = [("sensor samples", samples), ("values per sample", ARM_VALUES_PER_SAMPLE)];
    let described = format!(
        "a rollout at T = phase.t_max = {t_max} lasts {} s on the arm ({} s of movement, {} s after it)",
        shown(seconds),
        shown(movement),
        shown(extra_time)
    );
    if let Err(e) = limits::check("the executed trajectory", &sizes) {
        let value = if key == "phase.t_max" { t_max.to_string() } else { shown(extra_time) };
        return Err(loaded.error_at(key, format!("is {value}: {described}: {e}")));
    }
    let in_flight = in_flight(loaded);
    let total = bytes(samples as f64 * ARM_VALUES_PER_SAMPLE as f64) * in_flight as f64;
    let limit = loaded.config.output.memory_limit as f64;
    if total > limit {
        let value = if key == "phase.t_max" { t_max.to_string() } else { shown(extra_time) };
        let message = format!(
            "is {value}: {described}, {samples} sensor samples at {sensor_rate} Hz, optimizer.samples = {in_flight} rollouts at once hold {}, more than output.memory_limit = {}",
            size(total),
            size(limit)
        );
        return Err(loaded.error_at(key, message));
    }
    Ok(())
}

/// The fit's SVD of `[Psi; sqrt(ridge) I]` (`(T0 + N) x N`, with its `U`
/// and `Psi` itself): within the core's limit, `output.memory_limit` and
/// [`MAX_FIT_WORK`].
fn check_fit(loaded: &LoadedConfig) -> Result<(), ConfigError> {
    let c = &loaded.config;
    let (t0, n) = (c.demonstration.resample, c.primitive.n);
    let rows = t0.saturating_add(n);
    let sizes = [("demonstration.resample + primitive.n", rows), ("primitive.n", n)];
    core_limit(loaded, ("primitive.n", n), "the fit's matrix", &sizes)?;
    let memory = bytes((t0 as f64 + 2.0 * rows as f64) * n as f64);
    let limit = c.output.memory_limit as f64;
    if memory > limit {
        let message = format!(
            "is {n}: fitting {n} basis functions to demonstration.resample = {t0} samples holds {}, more than output.memory_limit = {}",
            size(memory),
            size(limit)
        );
        return Err(loaded.error_at("primitive.n", message));
    }
    let work = rows as f64 * (n as f64) * (n as f64);
    if work > MAX_FIT_WORK {
        let message = format!(
            "is {n}: fitting {n} basis functions to demonstration.resample = {t0} samples takes (T0 + N) N^2 = {work:e} operations, more than the limit of {MAX_FIT_WORK:e} (just above a fit of 1000 functions to 1000 samples); use fewer functions or samples"
        );
        return Err(loaded.error_at("primitive.n", message));
    }
    Ok(())
}

/// The plan's grid points times its solves, within [`MAX_PLAN_WORK`].
fn check_plan(loaded: &LoadedConfig) -> Result<(), ConfigError> {
    let p = &loaded.config.plan;
    let solves = p.refine_iterations as f64 + 1.0;
    let work = p.grid as f64 * solves;
    if work > MAX_PLAN_WORK {
        let message = format!(
            "is {}: {solves} solves (plan.refine_iterations + 1) of a program over {} grid points are {work:e} point solves, more than the limit of {MAX_PLAN_WORK:e}; use at most {} points",
            p.grid,
            p.grid,
            (MAX_PLAN_WORK / solves).floor()
        );
        return Err(loaded.error_at("plan.grid", message));
    }
    Ok(())
}

/// The optimizer starts at the demonstration's reproduction (every `alpha`
/// 1, `lambda` 1): a feasible set that excludes it would move every sample
/// onto its bound and the mean with them.
fn check_start(loaded: &LoadedConfig) -> Result<(), ConfigError> {
    let c = &loaded.config;
    if !c.optimizer.mode.has_phase_parameters() {
        return Ok(());
    }
    let ph = &c.phase;
    if ph.m > 1 && ph.alpha_min > 1.0 {
        let message = format!(
            "is {}, expected at most 1: the optimizer starts at alpha = 1 (the demonstration's timing)",
            shown(ph.alpha_min)
        );
        return Err(loaded.error_at("phase.alpha_min", message));
    }
    if ph.lambda_min > 1.0 {
        let message = format!(
            "is {}, expected at most 1: the optimizer starts at lambda = 1 (the demonstration's amplitude)",
            shown(ph.lambda_min)
        );
        return Err(loaded.error_at("phase.lambda_min", message));
    }
    if ph.lambda_max < 1.0 {
        let message = format!(
            "is {}, expected at least 1: the optimizer starts at lambda = 1 (the demonstration's amplitude)",
            shown(ph.lambda_max)
        );
        return Err(loaded.error_at("phase.lambda_max", message));
    }
    Ok(())
}

/// The most time steps a rollout has: `phase.t_max` (resolved), or `T0`
/// when the phase is the demonstration's (shape only).
fn rollout_steps(loaded: &LoadedConfig) -> usize {
    match loaded.config.optimizer.mode {
        Mode::ShapeOnly => loaded.config.demonstration.resample,
        _ => loaded.step_range().1,
    }
}

/// Rollouts evaluated at once, at most: one iteration's samples. Not the
/// pool's threads, which `optimize --threads` sets after `check` has run:
/// what `check` passes must start with any thread count.
fn in_flight(loaded: &LoadedConfig) -> usize {
    loaded.config.optimizer.samples.max(1)
}

/// Samples of a trajectory of `t_max` steps at the demonstration's step,
/// decompressed to the recording's rate (`phasemp_core::spline::decompress`).
fn decompressed_samples(demo: Recorded, t_max: usize) -> usize {
    let duration = t_max.saturating_sub(1) as f64 * demo.dt;
    ((duration * demo.rate * (1.0 + 1e-12)).floor() + 1.0) as usize
}

/// `sizes` within the core's per-array limit; the error names the key and its value.
fn core_limit(
    loaded: &LoadedConfig,
    (key, value): (&str, usize),
    what: &str,
    sizes: &[(&str, usize)],
) -> Result<(), ConfigError> {
    limits::check(what, sizes).map(|_| ()).map_err(|e| loaded.error_at(key, format!("is {value}: {e}")))
}

/// `x` as a message shows it: in full up to 1e15, else in exponent form.
fn shown(x: f64) -> String {
    if x.abs() < 1e15 { x.to_string() } else { format!("{x:e}") }
}

/// Bytes of `values` f64 values.
fn bytes(values: f64) -> f64 {
    values * 8.0
}

/// `bytes` in words: GiB, MiB or bytes.
fn size(bytes: f64) -> String {
    const GIB: f64 = (1u64 << 30) as f64;
    const MIB: f64 = (1u64 << 20) as f64;
    if bytes >= GIB {
        format!("{:.1} GiB", bytes / GIB)
    } else if bytes >= MIB {
        format!("{:.1} MiB", bytes / MIB)
    } else {
        format!("{bytes} bytes")
    }
}
