//! The paper's Sec. V-B on the simulated arm (docs/method.md §2.8,
//! docs/arm.md §4), assembled by the experiment pipeline from a shipped
//! config: the multi-phase primitive of the executed original putt is
//! optimized with RWR, every rollout executed by the arm, so that joint 1
//! passes 0.1 rad at the config's `target.ratio` times its original
//! velocity. `experiments/v_b_double.toml` (2x) by default; 20 iterations x
//! 30 samples, `Sigma_0 = diag(alpha: 10, T: 50000, lambda: 0.25)`,
//! `beta = 10`.
//!
//! ```text
//! cargo run --release -p phasemp-experiment --example sec_vb
//! cargo run --release -p phasemp-experiment --example sec_vb -- --config experiments/v_b_half.toml
//! cargo run --release -p phasemp-experiment --example sec_vb -- [--iterations N] [--seed S] [--threads N]
//! cargo run --release -p phasemp-experiment --example sec_vb -- --warm --iterations 5
//! ```
//!
//! The same setup as `phasemp optimize --config ...` (`Setup::new`), but
//! the example drives the optimizer itself, one `driver::step` per
//! iteration on the setup's plant, and writes nothing. `--config` is
//! relative to the repository root (or absolute); `--iterations` defaults
//! to the config's `optimizer.iterations`, `--seed` overrides
//! `optimizer.seed`. `--warm` sets `optimizer.init = "convex"`: RWR starts
//! from the convex plan of the target corrected on the arm
//! (`Setup::warm_start`, docs/method.md §4.2) instead of the paper's
//! `mu_0`, with the covariance measured there (capped by
//! `[optimizer.variance]`); a config with `init = "convex"` warm-starts
//! without it.
//!
//! Per iteration: mean, standard deviation and largest sample reward, the
//! reward of the policy mean that drew the samples, the samples without a
//! valid crossing, the rollouts the arm flagged (samples and mean; of them
//! saturated, hit a stop, desired clamped), and, for the multi-phase mode,
//! the updated mean and standard deviation of `T` and `lambda`.

use phasemp_core::driver::step;
use phasemp_core::prelude::*;
use phasemp_experiment::config::{Init, LoadedConfig};
use phasemp_experiment::experiment::Setup;
use std::path::{Path, PathBuf};
use std::time::Instant;

struct Args {
    config: PathBuf,
    iterations: Option<usize>,
    seed: Option<u64>,
    threads: Option<usize>,
    warm: bool,
}

const USAGE: &str =
    "usage: sec_vb [--config experiments/v_b_double.toml] [--iterations N] [--seed S] [--threads N] [--warm]";

fn parse_args() -> Result<Args, String> {
    let root =
        Path::new(env!("CARGO_MANIFEST_DIR")).ancestors().nth(2).expect("crates/<name> is two levels down");
    let mut a = Args {
        config: root.join("experiments/v_b_double.toml"),
        iterations: None,
        seed: None,
        threads: None,
        warm: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        let bad = |e: &dyn std::fmt::Display| format!("{flag}: {e}");
        match flag.as_str() {
            "--config" => a.config = root.join(value()?),
            "--iterations" => a.iterations = Some(value()?.parse().map_err(|e| bad(&e))?),
            "--seed" => a.seed = Some(value()?.parse().map_err(|e| bad(&e))?),
            "--threads" => a.threads = Some(value()?.parse().map_err(|e| bad(&e))?),
            "--warm" => a.warm = true,
            "--help" | "-h" => return Err(String::new()),
            _ => return Err(format!("unknown argument {flag}")),
        }
    }
    Ok(a)
}

fn main() -> std::process::ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("sec_vb: {e}");
            }
            eprintln!("{USAGE}");
            return std::process::ExitCode::from(2);
        }
    };
    match run(&args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sec_vb: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn velocities(v: &[f64]) -> String {
    v.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(", ")
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global()?;
    }
    let start = Instant::now();
    let mut loaded = LoadedConfig::read(&args.config)?;
    if args.warm {
        loaded.config.optimizer.init = Init::Convex;
    }
    if let Some(seed) = args.seed {
        loaded.config.optimizer.seed = seed;
    }
    let setup = Setup::new(loaded)?;
    let c = &setup.loaded.config;
    let iterations = args.iterations.unwrap_or(c.optimizer.iterations);
    let (joint, position) = (setup.joint, c.target.first().position);
    setup.warnings.iter().for_each(|w| eprintln!("warning: {w}"));
    println!(
        "{}: {} mode, {} plant; {iterations} iterations x {} samples, seed {}, {} threads",
        setup.loaded.file.display(),
        c.optimizer.mode.as_str(),
        c.rollout.kind,
        c.optimizer.samples,
        c.optimizer.seed,
        rayon::current_num_threads()
    );
    let demo = &setup.demo;
    let v_orig = setup.original_velocity.recording.as_ref().map_or(f64::NAN, |v| v[joint]);
    println!(
        "original: {} samples at {} Hz, joint {} crosses {position} rad with v = {v_orig:.4} rad/s",
        demo.recording.positions.nrows(),
        demo.rate,
        joint + 1,
    );
    println!(
        "fit: T0 = {}, dt = {:.6} s, rms residual {:.2e} rad; target v{} = {:.4} rad/s ({:.3}x)",
        c.demonstration.resample,
        demo.sampled.dt,
        demo.fit.rms_residual,
        joint + 1,
        setup.target.velocity[joint],
        setup.target.velocity[joint] / v_orig
    );
    let setup_time = start.elapsed();

    let plant = &*setup.plant;
    let mu0 = setup.param().initial_mean();
    let at_mu0 = setup.evaluate(&mu0);
    let v0 = at_mu0.crossing.as_ref().map_or(f64::NAN, |c| c.velocity[joint]);
    println!("at mu_0: v{} = {v0:.4} rad/s, reward {:.3e}", joint + 1, at_mu0.reward);
    plant.take_flags();

    let warm = setup.warm_start()?;
    if let Some(w) = &warm {
        let r = &w.result;
        println!(
            "warm start: {} rollouts, lambda {:.4}, joint {} asked x{:.4}, ||v - v*|| = {:.4} rad/s, reward {:.3}, flagged {}",
            r.rollouts,
            r.lambda,
            joint + 1,
            r.ratio,
            r.error,
            r.reward(c.task.beta),
            w.flags.as_ref().map_or(0, |f| f.get("flagged"))
        );
    }
    let mut rwr = setup.optimizer(warm.as_ref().map(|w| &w.result))?;
    let names = setup.param().names();
    let index = |name: &str| names.iter().position(|n| n == name);
    let (t, lambda) = (index("T"), index("lambda"));
    println!(
        "\n{:>4} {:>9} {:>9} {:>9} {:>9} {:>5} {:>7} {:>5} {:>5} {:>7} {:>7} {:>6} {:>7} {:>7} {:>6}",
        "iter",
        "mean R",
        "std R",
        "max R",
        "R(mu)",
        "no-x",
        "flagged",
        "sat",
        "stop",
        "clamped",
        "T",
        "sd T",
        "lambda",
        "sd lam",
        "time s"
    );
    let opt_start = Instant::now();
    let mut last = Instant::now();
    for _ in 0..iterations {
        let report = step(&mut rwr, &setup)?;
        let s = &report.stats;
        let flags = plant.take_flags().unwrap_or_default();
        let mean = rwr.projected_mean();
        let show = |i: Option<usize>, f: &dyn Fn(usize) -> String| i.map_or("-".into(), f);
        let cov = rwr.sample_cov();
        let sd = |i: usize| cov[(i, i)].sqrt();
        println!(
            "{:>4} {:>9.3e} {:>9.3e} {:>9.3e} {:>9.3e} {:>5} {:>7} {:>5} {:>5} {:>7} {:>7} {:>6} {:>7} {:>7} {:>6.2}",
            s.iteration + 1,
            s.mean_reward,
            s.std_reward,
            s.max_reward,
            s.policy_mean_reward.unwrap_or(f64::NAN),
            report.no_crossing + report.non_finite + report.failed,
            flags.get("flagged"),
            flags.get("saturated"),
            flags.get("hit_stop"),
            flags.get("desired_clamped"),
            show(t, &|i| format!("{:.1}", mean[i])),
            show(t, &|i| format!("{:.1}", sd(i))),
            show(lambda, &|i| format!("{:.4}", mean[i])),
            show(lambda, &|i| format!("{:.4}", sd(i))),
            last.elapsed().as_secs_f64()
        );
        last = Instant::now();
    }
    let opt_time = opt_start.elapsed();

    let theta = rwr.projected_mean();
    let outcome = setup.evaluate(&theta);
    let flagged = plant.take_flags().is_some_and(|f| f.get("flagged") > 0);
    let target = &setup.target.velocity;
    println!("\nfinal mean theta: {:?}", theta.iter().map(|x| (x * 1e4).round() / 1e4).collect::<Vec<_>>());
    match &outcome.crossing {
        Some(x) => {
            let err = (&x.velocity - target).norm();
            println!(
                "final: joint {} crosses at {:.4} s, v = [{}] rad/s",
                joint + 1,
                x.time,
                velocities(x.velocity.as_slice())
            );
            println!("target:                       v* = [{}] rad/s", velocities(target.as_slice()));
            println!(
                "v{} {:.4} vs target {:.4} ({:+.1} %), ||v - v*|| = {err:.4} rad/s, reward {:.3}, flagged {flagged}",
                joint + 1,
                x.velocity[joint],
                target[joint],
                100.0 * (x.velocity[joint] / target[joint] - 1.0),
                outcome.reward,
            );
        }
        None => println!("final mean: {:?}, no crossing", outcome.status),
    }
    if let Some(b) = rwr.best() {
        println!("best sample: reward {:.3} (iteration {})", b.reward, b.iteration + 1);
    }
    println!(
        "wall time: setup {:.2} s, optimization {:.2} s ({} rollouts), total {:.2} s",
        setup_time.as_secs_f64(),
        opt_time.as_secs_f64(),
        iterations * (c.optimizer.samples + 1),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
