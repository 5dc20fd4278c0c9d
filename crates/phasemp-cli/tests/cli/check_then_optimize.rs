//! What `check` passes, `optimize` can run: configs drawn around the
//! shipped Sec. V-A experiment (sizes, times, variances, ridge, alpha_min,
//! the memory limit, with extreme values) are checked as `phasemp check`
//! checks them (the config read, the run's setup built), and every one that
//! passes runs a short optimization in this process, through the library.
//! None may fail after its check passed, and none may panic (an abort would
//! end this test binary).

use crate::helpers::*;
use phasemp_experiment::config::LoadedConfig;
use phasemp_experiment::experiment::Setup;
use phasemp_experiment::run::{self, Finished, RunOptions, Silent};
use proptest::prelude::*;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The shipped experiment the configs are drawn around.
fn shipped() -> String {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/v_a_multi_phase.toml");
    std::fs::read_to_string(path).unwrap()
}

/// One drawn config's changes to the shipped one.
#[derive(Debug, Clone)]
struct Drawn {
    mode: &'static str,
    resample: u64,
    n: u64,
    m: u64,
    variance: f64,
    ridge: f64,
    alpha_min: f64,
    t_max: Option<u64>,
    variance_t: f64,
    variance_alpha: f64,
    variance_lambda: f64,
    memory_limit: u64,
    iterations: u64,
    samples: u64,
}

impl Drawn {
    /// The shipped config with these values, on `demo`, without figures.
    fn toml(&self, demo: &std::path::Path) -> String {
        let mut doc: toml::Table = toml::from_str(&shipped()).unwrap();
        let mut set = |table: &str, key: &str, value: toml::Value| {
            let mut at = &mut doc;
            for part in table.split('.') {
                at = at.entry(part).or_insert(toml::Value::Table(Default::default())).as_table_mut().unwrap();
            }
            at.insert(key.into(), value);
        };
        let int = |x: u64| toml::Value::Integer(x.min(i64::MAX as u64) as i64);
        set("demonstration", "path", s(demo).into());
        set("demonstration", "resample", int(self.resample));
        set("primitive", "n", int(self.n));
        set("primitive", "variance", self.variance.into());
        set("primitive", "ridge", self.ridge.into());
        set("phase", "m", int(self.m));
        set("phase", "alpha_min", self.alpha_min.into());
        if let Some(t_max) = self.t_max {
            set("phase", "t_max", int(t_max));
        }
        set("optimizer", "mode", self.mode.into());
        set("optimizer", "iterations", int(self.iterations));
        set("optimizer", "samples", int(self.samples));
        set("optimizer.variance", "t", self.variance_t.into());
        set("optimizer.variance", "alpha", self.variance_alpha.into());
        set("optimizer.variance", "lambda", self.variance_lambda.into());
        set("output", "figures", false.into());
        set("output", "memory_limit", int(self.memory_limit));
        toml::to_string(&doc).unwrap()
    }
}

/// The shipped value three times in four, else one of `extremes`.
fn around<T: Clone + std::fmt::Debug + 'static>(shipped: T, extremes: Vec<T>) -> BoxedStrategy<T> {
    prop_oneof![3 => Just(shipped), 1 => prop::sample::select(extremes)].boxed()
}

/// The shipped value or one of `extremes`, as often: for the settings
/// whose extremes only fail together (a long `T` range and a wide
/// exploration of it).
fn often<T: Clone + std::fmt::Debug + 'static>(shipped: T, extremes: Vec<T>) -> BoxedStrategy<T> {
    prop_oneof![1 => Just(shipped), 1 => prop::sample::select(extremes)].boxed()
}

fn drawn() -> impl Strategy<Value = Drawn> {
    let sizes = (
        around("multi_phase", vec!["uniform_phase", "shape_only"]),
        around(200u64, vec![2, 3, 10, 1000, 5000, 100_000]),
        around(20u64, vec![2, 5, 200, 5000, 100_000]),
        around(9u64, vec![1, 2, 40]),
        around(
            None,
            vec![Some(2u64), Some(100), Some(10_000), Some(1_000_000), Some(10_000_000), Some(1_000_000_000)],
        ),
        // Small limits keep the runs that pass short (a run at T = 1e6
        // takes a minute in a debug build); the bounds are the same code.
        around(32u64 << 20, vec![1 << 20]),
        1u64..=2,
        2u64..=4,
    );
    let values = (
        around(100.0, vec![1e-300, 1e-3, 1.0, 1e6, 1e300]),
        around(0.0, vec![1e-9, 1.0, 3e9, 1e300]),
        often(1e-3, vec![1e-300, 1.0, 2.0, 1e300]),
        often(1e3, vec![0.0, 1e14, 1e18, 1e300]),
        around(10.0, vec![0.0, 1e300]),
        around(0.1, vec![0.0, 1e300]),
    );
    (sizes, values).prop_map(
        |(
            (mode, resample, n, m, t_max, memory_limit, iterations, samples),
            (variance, ridge, alpha_min, variance_t, variance_alpha, variance_lambda),
        )| Drawn {
            mode,
            resample,
            n,
            m,
            variance,
            ridge,
            alpha_min,
            t_max,
            variance_t,
            variance_alpha,
            variance_lambda,
            memory_limit,
            iterations,
            samples,
        },
    )
}

/// What became of one drawn config.
#[derive(Debug, PartialEq)]
enum Ended {
    /// `check` refused it.
    Refused,
    /// It passed `check` and ran to its end.
    Ran,
}

/// `check`, then (if it passed) a short run on one thread into `out`; an
/// error after the check passed is returned as such.
fn check_then_optimize(
    config: &std::path::Path,
    text: String,
    out: &std::path::Path,
) -> Result<Ended, String> {
    let Ok(loaded) = LoadedConfig::parse(config, text) else { return Ok(Ended::Refused) };
    if Setup::new(loaded.clone()).is_err() {
        return Ok(Ended::Refused);
    }
    let options = RunOptions { out: out.to_path_buf(), threads: Some(1), ..Default::default() };
    match run::start(loaded, &options, &mut Silent) {
        Ok(Finished::Complete { .. }) => Ok(Ended::Ran),
        Ok(Finished::Stopped { done, .. }) => Err(format!("stopped after {done} iterations")),
        Err(e) => Err(format!("optimize failed after check passed: {e}")),
    }
}

/// Drawn configs, from a fixed seed: many pass `check`, many do not (the
/// test asserts both, so that it tests something either way).
const CASES: u32 = 48;

#[test]
fn what_check_passes_optimize_runs() {
    let config = ProptestConfig {
        cases: CASES,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_221),
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    let mut runner = proptest::test_runner::TestRunner::new(config);
    let counts = std::cell::RefCell::new((0usize, 0usize));
    let result = runner.run(&drawn(), |drawn| {
        let t = Tmp::new();
        let demo = t.csv_demo();
        let config = t.path("c.toml");
        let text = drawn.toml(&demo);
        std::fs::write(&config, &text).unwrap();
        let out = t.path("run");
        let ended = catch_unwind(AssertUnwindSafe(|| check_then_optimize(&config, text, &out)));
        prop_assert!(ended.is_ok(), "{drawn:?}: panicked");
        let ended = ended.unwrap();
        prop_assert!(ended.is_ok(), "{drawn:?}: {}", ended.unwrap_err());
        let mut counts = counts.borrow_mut();
        if ended.unwrap() == Ended::Ran {
            prop_assert!(out.join("summary.json").is_file(), "{drawn:?}: no summary");
            counts.0 += 1;
        } else {
            let left = out.exists() || t.path("run.partial").exists();
            prop_assert!(!left, "{drawn:?}: a refused config left a directory");
            counts.1 += 1;
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let (ran, refused) = counts.into_inner();
    assert!(ran >= 8 && refused >= 8, "{ran} configs ran, {refused} were refused");
}
