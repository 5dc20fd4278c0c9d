//! Every size a config implies is bounded before it is allocated, with the
//! key, its value and the implied size named, and `check` runs the same
//! bounds as `optimize`: what `check` refuses, `optimize` refuses before it
//! makes its working directory.

use crate::helpers::*;
use std::time::Duration;

/// The short run these cases start from (200 samples, 10 basis functions).
const BASE: &str = "[demonstration]\nresample = 200\n[primitive]\nn = 10\n[optimizer]\niterations = 2\nsamples = 4\n[output]\nfigures = false\n";

/// `extra` TOML merged into [`BASE`] (its keys win) for the putt demonstration.
fn config(t: &Tmp, name: &str, extra: &str) -> std::path::PathBuf {
    let mut doc: toml::Table = toml::from_str(BASE).unwrap();
    let extra: toml::Table = toml::from_str(extra).unwrap();
    merge(&mut doc, extra);
    let demo = t.csv_demo();
    doc["demonstration"].as_table_mut().unwrap().insert("path".into(), s(&demo).into());
    t.file(name, toml::to_string(&doc).unwrap())
}

fn merge(into: &mut toml::Table, from: toml::Table) {
    for (k, v) in from {
        match (into.get_mut(&k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge(a, b),
            (_, v) => {
                into.insert(k, v);
            }
        }
    }
}

/// `check` and `optimize` both refuse `config` with exit 2 and `says`,
/// within a minute, and `optimize` leaves no directory.
fn both_refuse(t: &Tmp, config: &std::path::Path, says: &[&str]) {
    let limit = Duration::from_secs(60);
    let check = phasemp_within(&["check", "--config", s(config)], limit);
    let out = t.path("run");
    let run = phasemp_within(&["optimize", "--config", s(config), "--out", s(&out), "--quiet"], limit);
    for (what, r) in [("check", &check), ("optimize", &run)] {
        assert_eq!(r.code, Some(2), "{what}: {}", r.stderr);
        for part in says {
            assert!(r.stderr.contains(part), "{what}: expected {part:?} in {}", r.stderr);
        }
    }
    assert_eq!(check.stderr, run.stderr, "check and optimize say different things");
    assert!(!out.exists() && !t.path("run.partial").exists(), "optimize left a directory");
}

#[test]
fn the_fit_is_bounded_in_memory_and_work() {
    let t = Tmp::new();
    // (2e5 rows) x 1e5 functions: 2e10 values, over the core's limit of 2^28.
    let huge = config(&t, "huge.toml", "[demonstration]\nresample = 100000\n[primitive]\nn = 100000\n");
    both_refuse(&t, &huge, &["primitive.n: is 100000: the fit's matrix", "20000000000 values"]);
    // 5000 functions on 5000 samples fit in memory, but the SVD's
    // (T0 + N) N^2 = 2.5e11 operations exceed the work bound.
    let slow = config(&t, "slow.toml", "[demonstration]\nresample = 5000\n[primitive]\nn = 5000\n");
    both_refuse(&t, &slow, &["primitive.n: is 5000", "(T0 + N) N^2 = 2.5e11 operations"]);
    // The fit's bytes, (T0 + 2 (T0 + N)) N 8 = (200 + 420) 10 8 = 49600, against the limit.
    let tight = config(&t, "tight.toml", "[output]\nmemory_limit = 49599\n");
    both_refuse(
        &t,
        &tight,
        &["primitive.n: is 10", "holds 49600 bytes, more than output.memory_limit = 49599 bytes"],
    );
    let enough = config(&t, "enough.toml", "[output]\nmemory_limit = 49600\n");
    let run = phasemp(&["check", "--config", s(&enough)]);
    run.fails(2, "phase.t_max");
    assert!(!run.stderr.contains("primitive.n"), "{}", run.stderr);
    let zero = config(&t, "zero.toml", "[output]\nmemory_limit = 0\n");
    both_refuse(&t, &zero, &["output.memory_limit: is 0, expected a number of bytes > 0"]);
}

#[test]
fn a_rollout_at_t_max_is_bounded() {
    let t = Tmp::new();
    // The phase-rate basis at T = 1e9 of 9 functions: 9e9 values.
    let basis = config(&t, "basis.toml", "[phase]\nt_max = 1000000000\n[optimizer.variance]\nt = 1e18\n");
    both_refuse(&t, &basis, &["phase.t_max: is 1000000000: the phase-rate basis", "9000000000 values"]);
    // At T = 1e7 the bases fit, but the optimized trajectory decompressed to
    // the recording's rate would not: (1e7 - 1) dt 480 Hz samples of 4 joints and the time.
    let long = config(&t, "long.toml", "[phase]\nt_max = 10000000\n[optimizer.variance]\nt = 1e14\n");
    let dt = (SAMPLES - 1) as f64 / RATE / 199.0;
    let samples = ((1e7 - 1.0) * dt * RATE * (1.0 + 1e-12)).floor() as usize + 1;
    let says = format!("samples = {samples} times joints + 1 = 5");
    both_refuse(&t, &long, &["phase.t_max: is 10000000: the decompressed optimized trajectory", &says]);
}

#[test]
fn the_start_lies_in_the_feasible_set() {
    let t = Tmp::new();
    for (extra, says) in [
        ("[phase]\nalpha_min = 1e300\n", "phase.alpha_min: is 1e300, expected at most 1"),
        ("[phase]\nlambda_min = 2.0\n", "phase.lambda_min: is 2, expected at most 1"),
        ("[phase]\nlambda_max = 0.5\nlambda_min = 0.1\n", "phase.lambda_max: is 0.5, expected at least 1"),
    ] {
        both_refuse(&t, &config(&t, "start.toml", extra), &[says]);
    }
    // At its bound the start is feasible.
    phasemp(&["check", "--config", s(&config(&t, "one.toml", "[phase]\nalpha_min = 1.0\n"))]).success();
}

#[test]
fn the_plan_is_bounded_in_work() {
    let t = Tmp::new();
    let grid = config(&t, "grid.toml", "[plan]\ngrid = 1000000\n");
    both_refuse(&t, &grid, &["plan.grid: is 1000000: 7 solves", "use at most 149796 points"]);
    // 7 solves of 149796 points are 2^20 - 4 point solves, of 149797 over 2^20.
    let most = config(&t, "most.toml", "[plan]\ngrid = 149796\n");
    phasemp(&["check", "--config", s(&most)]).success();
    let over = config(&t, "over.toml", "[plan]\ngrid = 149797\n");
    both_refuse(&t, &over, &["plan.grid: is 149797: 7 solves"]);
    let plan = t.path("plan");
    phasemp(&["plan", "--config", s(&grid), "--out", s(&plan)]).fails(2, "plan.grid");
    assert!(!plan.exists());
}

#[test]
fn the_arms_rollouts_are_bounded_by_the_rolling_time() {
    let t = Tmp::new();
    let putt = |roll: &str| {
        let extra = format!(
            "[task]\nkind = \"putt\"\n[rollout]\nkind = \"putt\"\nmodel = {:?}\n[rollout.options]\nhole_distance = 3.5\nlength = 1000.0\nwidth = 1000.0\nmax_roll_time = {roll}\n",
            s(&model_file())
        );
        config(&t, "putt.toml", &extra)
    };
    let key = "rollout.options.max_roll_time";
    // 1e5 s at 480 Hz: 4.8e7 samples of 18 values.
    both_refuse(
        &t,
        &putt("1e5"),
        &[&format!("{key}: is 100000: a rollout at T = phase.t_max = 4000"), "the executed trajectory"],
    );
    both_refuse(&t, &putt("1e300"), &[&format!("{key}: is 1e300"), "more values than a usize counts"]);
}

/// The memory a run's rollouts hold is bounded for one iteration's samples
/// at once, whatever `--threads` says: over memory limits that step across
/// the bound, `check` (which knows no thread count) and `optimize --threads
/// 32` (more threads than CI has cores, as many as the samples) give the
/// same verdict, and both verdicts occur.
#[test]
fn what_check_passes_optimize_starts_with_any_thread_count() {
    let t = Tmp::new();
    let mut verdicts = Vec::new();
    // 64 KiB to 256 MiB in steps of 2: the fit's own 49600 bytes fit in
    // all, 32 rollouts of up to 4000 steps only in the last ones.
    let limits = (0..13).map(|k| 65536u64 << k);
    for (k, limit) in limits.enumerate() {
        let extra = format!("[optimizer]\nsamples = 32\niterations = 1\n[output]\nmemory_limit = {limit}\n");
        let config = config(&t, &format!("c{k}.toml"), &extra);
        let check = phasemp(&["check", "--config", s(&config)]);
        let out = t.path(&format!("run{k}"));
        let run =
            phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--threads", "32", "--quiet"]);
        assert_eq!(
            check.code == Some(0),
            run.code == Some(0),
            "memory_limit = {limit}: check {} / optimize {}",
            check.stderr,
            run.stderr
        );
        if check.code != Some(0) {
            assert!(check.stderr.contains("optimizer.samples = 32 rollouts at once"), "{}", check.stderr);
        }
        verdicts.push(check.code == Some(0));
    }
    assert!(
        verdicts.contains(&true) && verdicts.contains(&false),
        "the limits do not cross the bound: {verdicts:?}"
    );
}
