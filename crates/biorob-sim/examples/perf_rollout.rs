//! Runs the full default tracking rollout `N` times (default 5) for
//! profiling: `perf record target/release/examples/perf_rollout`.
use biorob_sim::{ArmModel, DemoConfig, TrackOptions, demonstration, track};

fn main() -> Result<(), biorob_sim::SimError> {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let model = ArmModel::load_default()?;
    let demo = demonstration(&DemoConfig::default())?;
    let t0 = std::time::Instant::now();
    for _ in 0..n {
        track(&model, &demo, &TrackOptions::default())?;
    }
    let per = t0.elapsed() / n as u32;
    let steps = (demo.duration() / model.timestep()).ceil();
    println!("{per:?} per rollout, {:.1} us per physics step", per.as_secs_f64() * 1e6 / steps);
    Ok(())
}
