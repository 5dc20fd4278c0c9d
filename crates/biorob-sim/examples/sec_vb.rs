//! The paper's Sec. V-B on the simulated arm (SPEC 2.8): the multi-phase
//! primitive of the executed original putt is optimized with RWR, every
//! rollout executed by the arm, so that joint 1 passes 0.1 rad at `ratio`
//! times its original velocity. 20 iterations x 30 samples,
//! `Sigma_0 = diag(alpha: 10, T: 50000, lambda: 0.25)`, `beta = 10`.
//!
//! ```text
//! cargo run --release -p biorob-sim --example sec_vb -- --ratio 0.5
//! cargo run --release -p biorob-sim --example sec_vb -- --ratio 2 [--iterations 20] [--samples 30] [--seed 1] [--threads N]
//! cargo run --release -p biorob-sim --example sec_vb -- --ratio 2 --warm --iterations 5
//! ```
//!
//! `--warm` starts RWR from the convex plan of the target corrected on the
//! arm (`phasemp_core::warm`, issue 6) instead of the paper's `mu_0`, with
//! the covariance measured there (capped by the paper's `Sigma_0`).
//!
//! Per iteration: mean, standard deviation and largest sample reward, the
//! reward of the policy mean that drew the samples, the samples without a
//! valid crossing, the flagged rollouts (samples and mean), and the updated
//! mean and standard deviation of `T` and `lambda`.

use biorob_sim::{
    ArmModel, ArmRollout, ArmRolloutSettings, DemoConfig, SecVbSettings, original_trajectory, sec_vb_setup,
};
use phasemp_core::prelude::*;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::Instant;

struct Args {
    ratio: f64,
    iterations: usize,
    samples: usize,
    seed: u64,
    threads: Option<usize>,
    warm: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args { ratio: 2.0, iterations: 20, samples: 30, seed: 1, threads: None, warm: false };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        let bad = |e: &dyn std::fmt::Display| format!("{flag}: {e}");
        match flag.as_str() {
            "--ratio" => a.ratio = value()?.parse().map_err(|e| bad(&e))?,
            "--iterations" => a.iterations = value()?.parse().map_err(|e| bad(&e))?,
            "--samples" => a.samples = value()?.parse().map_err(|e| bad(&e))?,
            "--seed" => a.seed = value()?.parse().map_err(|e| bad(&e))?,
            "--threads" => a.threads = Some(value()?.parse().map_err(|e| bad(&e))?),
            "--warm" => a.warm = true,
            _ => return Err(format!("unknown argument {flag}")),
        }
    }
    Ok(a)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args().inspect_err(|_| {
        eprintln!(
            "usage: sec_vb [--ratio 0.5|2] [--iterations 20] [--samples 30] [--seed 1] [--threads N] [--warm]"
        );
    })?;
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global()?;
    }
    let start = Instant::now();
    let model = Arc::new(ArmModel::load_default()?);
    let original = original_trajectory(&model, &DemoConfig::default())?;
    let setup = sec_vb_setup(&original, &SecVbSettings { ratio: args.ratio, ..Default::default() })?;
    let rollout: ArmRollout<MultiPhase> = setup.rollout(model, ArmRolloutSettings::default())?;
    let v_orig = &setup.original_crossing.velocity;
    println!(
        "Sec. V-B on the simulated arm: {} iterations x {} samples, seed {}, {} threads",
        args.iterations,
        args.samples,
        args.seed,
        rayon::current_num_threads()
    );
    println!(
        "original: {} samples at {} Hz, joint 1 crosses 0.1 rad at {:.4} s with v = {:.4} rad/s",
        setup.original.nrows(),
        setup.rate_hz,
        setup.original_crossing.time,
        v_orig[0]
    );
    println!(
        "fit: T0 = {}, dt = {:.6} s, rms residual {:.2e} rad; target v1 = {:.4} rad/s ({}x)",
        setup.param.initial_mean()[setup.param.m() - 1],
        setup.compressed.dt,
        setup.fit.rms_residual,
        setup.target.velocity[0],
        args.ratio
    );
    let setup_time = start.elapsed();

    let mu0 = setup.param.initial_mean();
    let at_mu0 = rollout.evaluate(&mu0);
    let v0 = at_mu0.crossing.as_ref().map_or(f64::NAN, |c| c.velocity[0]);
    println!("at mu_0: v1 = {v0:.4} rad/s, reward {:.3e}\n", at_mu0.reward);
    rollout.take_flag_counts();

    let (mean, variance) = if args.warm {
        let settings =
            WarmStartSettings { max_variance: Some(setup.initial_variance()), ..Default::default() };
        let t0 = setup.compressed.positions.nrows();
        let primitive = setup.fit.primitive.clone();
        let start = WarmStart::new(
            primitive,
            setup.compressed.dt,
            t0,
            setup.target.clone(),
            PlanSettings::default(),
            settings,
        )?;
        let warm = warm_start(start, &rollout)?;
        println!(
            "warm start: {} rollouts, lambda {:.4}, joint 1 asked x{:.4}, ||v - v*|| = {:.4} rad/s, reward {:.3}\n",
            warm.rollouts,
            warm.lambda,
            warm.ratio,
            warm.error,
            warm.reward(10.0)
        );
        rollout.take_flag_counts();
        (warm.theta, warm.variance)
    } else {
        (mu0, setup.initial_variance())
    };
    let settings =
        RwrSettings::new(mean, variance, args.samples, args.seed).with_bounds(setup.param.bounds());
    let mut rwr = settings.check()?;
    println!(
        "{:>4} {:>9} {:>9} {:>9} {:>9} {:>6} {:>7} {:>7} {:>6} {:>7} {:>7} {:>6}",
        "iter",
        "mean R",
        "std R",
        "max R",
        "R(mu)",
        "no-x",
        "flagged",
        "T",
        "sd T",
        "lambda",
        "sd lam",
        "time s"
    );
    let opt_start = Instant::now();
    let mut last = Instant::now();
    let m = setup.param.m();
    optimize(&mut rwr, &rollout, args.iterations, |rwr, report| {
        let s = &report.stats;
        let flags = rollout.take_flag_counts();
        let mean = rwr.projected_mean();
        let sd = |i: usize| rwr.cov()[(i, i)].sqrt();
        println!(
            "{:>4} {:>9.3e} {:>9.3e} {:>9.3e} {:>9.3e} {:>6} {:>7} {:>7.1} {:>6.1} {:>7.4} {:>7.4} {:>6.2}",
            s.iteration + 1,
            s.mean_reward,
            s.std_reward,
            s.max_reward,
            s.policy_mean_reward.unwrap_or(f64::NAN),
            report.no_crossing + report.non_finite + report.failed,
            flags.flagged,
            mean[m - 1],
            sd(m - 1),
            mean[m],
            sd(m),
            last.elapsed().as_secs_f64()
        );
        last = Instant::now();
        ControlFlow::Continue(())
    })?;
    let opt_time = opt_start.elapsed();

    let theta = rwr.projected_mean();
    let run = rollout.run(&theta)?.ok_or("the final mean's trajectory is not finite")?;
    let target = &setup.target.velocity;
    println!("\nfinal mean theta: {:?}", theta.iter().map(|x| (x * 1e4).round() / 1e4).collect::<Vec<_>>());
    match &run.outcome.crossing {
        Some(c) => {
            let err = (&c.velocity - target).norm();
            println!(
                "final: joint 1 crosses at {:.4} s, v = [{}] rad/s",
                c.time,
                c.velocity.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(", ")
            );
            println!(
                "target:                       v* = [{}] rad/s",
                target.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(", ")
            );
            println!(
                "v1 {:.4} vs target {:.4} ({:+.1} %), ||v - v*|| = {err:.4} rad/s, reward {:.3}, flagged {}",
                c.velocity[0],
                target[0],
                100.0 * (c.velocity[0] / target[0] - 1.0),
                run.outcome.reward,
                run.flagged()
            );
        }
        None => println!("final mean: {:?}, no crossing", run.outcome.status),
    }
    if let Some(b) = rwr.best() {
        println!("best sample: reward {:.3} (iteration {})", b.reward, b.iteration + 1);
    }
    println!(
        "wall time: setup {:.2} s, optimization {:.2} s ({} rollouts), total {:.2} s",
        setup_time.as_secs_f64(),
        opt_time.as_secs_f64(),
        args.iterations * (args.samples + 1),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
