//! Every numeric config key at, inside and just outside its bounds, on a
//! short run: the run either succeeds with finite results or fails with
//! exit 1 or 2 and a message naming the key; it never hangs (a per-case
//! timeout) and never aborts or panics.

use crate::helpers::*;
use proptest::prelude::*;
use std::time::{Duration, Instant};

/// `(section, key, integer)`: the numeric keys a run reads.
const KEYS: &[(&str, &str, bool)] = &[
    ("demonstration", "resample", true),
    ("primitive", "n", true),
    ("primitive", "variance", false),
    ("primitive", "ridge", false),
    ("phase", "m", true),
    ("phase", "k_phi", false),
    ("phase", "alpha_min", false),
    ("phase", "lambda_min", false),
    ("phase", "lambda_max", false),
    ("phase", "t_min", true),
    ("phase", "t_max", true),
    ("target", "joint", true),
    ("target", "position", false),
    ("target", "ratio", false),
    ("target", "half_window", false),
    ("task", "beta", false),
    ("optimizer", "iterations", true),
    ("optimizer", "samples", true),
    ("optimizer", "seed", true),
    ("optimizer", "min_variance", false),
    ("optimizer.variance", "alpha", false),
    ("optimizer.variance", "t", false),
    ("optimizer.variance", "lambda", false),
];

/// Values at and around the bounds every key has (0, 1, 2), far out, and
/// tiny and huge ones. (Found by this test: a ratio of 1e300 made the
/// far-target warning print an infinite distance.)
const VALUES: &[f64] =
    &[-1e300, -1.0, -1e-9, 0.0, 1e-300, 1e-9, 0.5, 1.0, 1.5, 2.0, 3.0, 7.0, 50.0, 1e3, 1e6, 1e9, 1e300];

/// Runs `phasemp optimize` on `config`, killing it after `limit`.
fn run_with_limit(config: &std::path::Path, out: &std::path::Path, limit: Duration) -> (Option<i32>, String) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_phasemp"))
        .args(["optimize", "--config", s(config), "--out", s(out), "--quiet"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut stderr = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
            return (status.code(), stderr);
        }
        if started.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            return (None, "timed out".into());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_216),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn every_numeric_key_gives_a_finite_run_or_an_error_naming_it(
        key in 0..KEYS.len(),
        value in prop::sample::select(VALUES),
    ) {
        let (section, name, integer) = KEYS[key];
        // Sizes inside their bounds but large (up to the largest bound, 1e6)
        // are long runs, not hangs; beyond the bounds (1e9) is tested.
        prop_assume!(!(integer && value > 1e3 && value <= 1e6));
        let t = Tmp::new();
        let demo = t.csv_demo();
        let text = if integer { format!("{}", value.round().clamp(-1e18, 1e18) as i64) } else { format!("{value:e}") };
        // A short run on few samples, the key under test set last.
        let base = "[demonstration]\nresample = 200\n[primitive]\nn = 10\n[optimizer]\niterations = 2\nsamples = 4\n[output]\nfigures = false\n";
        let mut doc: toml::Table = toml::from_str(&format!("[demonstration]\npath = {:?}\n", s(&demo))).unwrap();
        let base: toml::Table = toml::from_str(base).unwrap();
        for (k, v) in base { doc.entry(k).or_insert(toml::Value::Table(Default::default())).as_table_mut().unwrap().extend(v.as_table().unwrap().clone()); }
        let mut at = &mut doc;
        for part in section.split('.') {
            at = at.entry(part).or_insert(toml::Value::Table(Default::default())).as_table_mut().unwrap();
        }
        at.insert(name.into(), toml::from_str::<toml::Table>(&format!("v = {text}")).unwrap()["v"].clone());
        let config = t.file("c.toml", toml::to_string(&doc).unwrap());
        let out = t.path("run");
        let (code, stderr) = run_with_limit(&config, &out, Duration::from_secs(60));
        let dotted = format!("{section}.{name}");
        prop_assert!(code.is_some(), "{dotted} = {text}: the run hung");
        prop_assert!(!stderr.contains("panicked"), "{dotted} = {text}: {stderr}");
        match code.unwrap() {
            0 => {
                let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
                prop_assert!(!summary.contains("NaN") && !summary.contains("inf"), "{dotted} = {text}: {summary}");
            }
            1 | 2 => {
                prop_assert!(stderr.starts_with("error: "), "{dotted} = {text}: {stderr}");
                // A config error names the key (or the one it conflicts with).
                if code == Some(2) {
                    let names_a_key = stderr.contains(&dotted) || KEYS.iter().any(|(s, n, _)| stderr.contains(&format!("{s}.{n}")));
                    prop_assert!(names_a_key, "{dotted} = {text}: {stderr}");
                }
                prop_assert!(!out.exists(), "{dotted} = {text}: a failed run left its directory");
            }
            other => prop_assert!(false, "{dotted} = {text}: exit {other}: {stderr}"),
        }
    }
}
