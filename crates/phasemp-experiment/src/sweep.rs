//! Sweeps: one base experiment and a table of overrides, each case an
//! ordinary run directory, the key figures of all of them in `sweep.csv`.
//!
//! A sweep file names its base config and either a grid (every combination
//! of the listed values, keys in sorted order) or explicit cases, or both:
//!
//! ```toml
//! base = "../v_a_multi_phase.toml"   # relative to the sweep file
//! [grid]
//! "target.ratio" = [0.5, 1.0, 2.0]
//! "optimizer.seed" = [1, 2, 3]
//! [[case]]
//! "optimizer.mode" = "shape_only"
//! "target.ratio" = 2.0
//! ```
//!
//! [`Sweep::read`] checks every case's config before anything runs: an
//! unknown key or a bad value is an error naming the case and the key.
//! [`Sweep::prepare`] writes each case's config, self-contained, into
//! `cases/<case>.toml` under the sweep's directory; any runner then runs
//! each of them into `<case>/` ([`run_case`], or the Python package's Ray
//! tasks), skipping complete ones and resuming interrupted ones; and
//! [`collect`] gathers `sweep.csv` from the run directories.

use crate::atomic;
use crate::config::{ConfigError, LoadedConfig};
use crate::error::Error;
use crate::files;
use crate::plant::SweepColumn;
use crate::registry::Registry;
use crate::run::{self, Finished, RunOptions, Silent};
use crate::rundir::{self, Maker, Marker};
use crate::summary::{self, Summary};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Most cases a sweep may have.
pub const MAX_CASES: usize = 10_000;

/// The directory of the case configs inside a sweep's directory.
pub const CASES: &str = "cases";
/// The table of a sweep.
pub const SWEEP_CSV: &str = "sweep.csv";
/// Per case, how long its run took (written when it completes).
const TIMES: &str = "times";
/// The lock of the sweep running in a sweep's directory.
pub const LOCK: &str = "sweep.lock";

/// A sweep file, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepToml {
    base: PathBuf,
    #[serde(default)]
    grid: toml::Table,
    #[serde(default, rename = "case")]
    cases: Vec<toml::Table>,
}

/// One case: its name and its overrides, by dotted key.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Its directory name, made of its overrides.
    pub name: String,
    /// `(dotted key, value)`, in the sweep's key order.
    pub overrides: Vec<(String, toml::Value)>,
    /// Its config, checked, with every default written out.
    pub config: String,
}

/// A checked sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file.
    pub file: PathBuf,
    /// The base config.
    pub base: PathBuf,
    /// Every key any case overrides, in order (the table's columns).
    pub keys: Vec<String>,
    /// The cases, grid first.
    pub cases: Vec<Case>,
}

impl Sweep {
    /// Reads and checks the sweep file `file`.
    pub fn read(file: &Path) -> Result<Self, Error> {
        let fail = |message: String| Error::Sweep { file: file.to_path_buf(), message };
        let text = crate::input::read_text(file)
            .map_err(|e| atomic::IoError::new(file, "cannot read the sweep file", e))?;
        let raw: SweepToml = toml::from_str(&text).map_err(|e| fail(e.message().trim_end().to_string()))?;
        let base = atomic::parent_dir(file).join(&raw.base);
        let base_text = crate::input::read_text(&base)
            .map_err(|e| atomic::IoError::new(&base, "cannot read the sweep's base config", e))?;
        let base_table: toml::Table = toml::from_str(&base_text)
            .map_err(|e| fail(format!("base config {}: {}", base.display(), e.message().trim_end())))?;
        let overrides = expand(&raw).map_err(fail)?;
        let keys = column_keys(&overrides);
        let names = case_names(&overrides).map_err(fail)?;
        let mut cases = Vec::with_capacity(overrides.len());
        for (name, overrides) in names.into_iter().zip(overrides) {
            // The base config's line numbers would not locate an override:
            // the message names the case and the key instead.
            let config = case_config(&base, &base_table, &overrides).map_err(|e| match e {
                CaseError::Key(message) => fail(format!("case {name}: {message}")),
                CaseError::Config(e) => fail(format!("case {name}: {}", e.message)),
            })?;
            cases.push(Case { name, overrides, config });
        }
        Ok(Sweep { file: file.to_path_buf(), base, keys, cases })
    }

    /// Writes every case's config into `out/cases/` (atomically, each), so
    /// that a runner needs only the file and its run directory `out/<case>`;
    /// `out` must be new, empty, or a directory a sweep made. A case that
    /// has run (complete or interrupted) with another config than the one
    /// it has now is an error naming each such case; nothing is written.
    pub fn prepare(&self, out: &Path) -> Result<Vec<PathBuf>, Error> {
        rundir::open(out, &self.marker()?, None)?;
        self.write_cases(out)
    }

    /// The marker of this sweep's directory.
    fn marker(&self) -> Result<Marker, Error> {
        let text = crate::input::read_regular(&self.file, crate::input::TEXT_LIMIT)
            .map_err(|e| atomic::IoError::new(&self.file, "cannot read the sweep file", e))?;
        Ok(Marker::new(Maker::Sweep, &[&text]))
    }

    fn write_cases(&self, out: &Path) -> Result<Vec<PathBuf>, Error> {
        let dir = out.join(CASES);
        let changed = self.changed_cases(out);
        if !changed.is_empty() {
            let list = changed.iter().map(|(name, change)| format!("{name} ({change})")).collect::<Vec<_>>();
            let dirs =
                changed.iter().map(|(name, _)| out.join(name).display().to_string()).collect::<Vec<_>>();
            return Err(Error::Usage(format!(
                "{}: the config of {} case{} changed since {} ran in {}: {}; their results are of the old \
                 config: to run them again, remove {} (and any .partial beside them), or choose another --out",
                self.file.display(),
                changed.len(),
                if changed.len() == 1 { "" } else { "s" },
                if changed.len() == 1 { "it" } else { "they" },
                out.display(),
                list.join(", "),
                dirs.join(", ")
            )));
        }
        std::fs::create_dir_all(&dir).map_err(|e| atomic::IoError::new(&dir, "cannot create", e))?;
        let mut paths = Vec::with_capacity(self.cases.len());
        for case in &self.cases {
            let path = dir.join(format!("{}.toml", case.name));
            atomic::write_bytes(&path, case.config.as_bytes())?;
            paths.push(path);
        }
        Ok(paths)
    }

    /// The cases that have run in `out` (a run or working directory of
    /// theirs is there) under a config other than theirs now, as recorded
    /// in `out/cases/`, each with its first changed key.
    fn changed_cases(&self, out: &Path) -> Vec<(String, String)> {
        self.cases
            .iter()
            .filter(|case| {
                let dir = out.join(&case.name);
                dir.exists() || run::work_dir(&dir).exists()
            })
            .filter_map(|case| {
                let recorded = out.join(CASES).join(format!("{}.toml", case.name));
                let change = match crate::input::read_text(&recorded) {
                    Ok(text) => run::config_change(&text, &case.config)?,
                    Err(_) => format!("its recorded config {} is missing", recorded.display()),
                };
                Some((case.name.clone(), change))
            })
            .collect()
    }
}

/// Every case's overrides: the grid's combinations, then the explicit
/// cases.
fn expand(raw: &SweepToml) -> Result<Vec<Vec<(String, toml::Value)>>, String> {
    let mut cases: Vec<Vec<(String, toml::Value)>> = Vec::new();
    if !raw.grid.is_empty() {
        cases.push(Vec::new());
        for (key, values) in &raw.grid {
            let Some(values) = values.as_array().filter(|v| !v.is_empty()) else {
                return Err(format!("grid.\"{key}\": expected a non-empty list of values"));
            };
            cases = cases
                .into_iter()
                .flat_map(|case| {
                    values.iter().map(move |v| {
                        let mut c = case.clone();
                        c.push((key.clone(), v.clone()));
                        c
                    })
                })
                .collect();
            if cases.len() > MAX_CASES {
                return Err(format!("the grid has more than {MAX_CASES} cases"));
            }
        }
    }
    for (i, case) in raw.cases.iter().enumerate() {
        if case.is_empty() {
            return Err(format!("case {}: has no overrides", i + 1));
        }
        cases.push(case.iter().map(|(k, v)| (k.clone(), v.clone())).collect());
    }
    if cases.is_empty() {
        return Err("the sweep has no cases: give a [grid] of \"key\" = [values] or [[case]] entries".into());
    }
    if cases.len() > MAX_CASES {
        return Err(format!("the sweep has {} cases, at most {MAX_CASES}", cases.len()));
    }
    Ok(cases)
}

fn column_keys(cases: &[Vec<(String, toml::Value)>]) -> Vec<String> {
    let mut keys: Vec<String> = Vec::new();
    for (k, _) in cases.iter().flatten() {
        if !keys.contains(k) {
            keys.push(k.clone());
        }
    }
    keys
}

/// A case's name: `<last key part>-<value>` of each override, joined by
/// `_`; characters other than letters, digits, `.`, `-` become `-`.
fn case_names(cases: &[Vec<(String, toml::Value)>]) -> Result<Vec<String>, String> {
    let value = |v: &toml::Value| match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    let clean = |s: &str| {
        s.chars()
            .map(|c| if c.is_ascii_alphanumeric() || c == '.' || c == '-' { c } else { '-' })
            .collect::<String>()
    };
    let names: Vec<String> = cases
        .iter()
        .map(|case| {
            let parts = case.iter().map(|(k, v)| {
                let short = k.rsplit('.').next().unwrap_or(k);
                format!("{}-{}", clean(short), clean(&value(v)))
            });
            parts.collect::<Vec<_>>().join("_")
        })
        .collect();
    for (i, n) in names.iter().enumerate() {
        if let Some(j) = names[..i].iter().position(|m| m == n) {
            return Err(format!("cases {} and {} are the same run ({n})", j + 1, i + 1));
        }
    }
    Ok(names)
}

enum CaseError {
    Key(String),
    Config(Box<ConfigError>),
}

/// The base config with `overrides` set, checked and resolved: a config
/// whose paths are absolute, with every default written out.
fn case_config(
    base: &Path,
    table: &toml::Table,
    overrides: &[(String, toml::Value)],
) -> Result<String, CaseError> {
    let mut table = table.clone();
    for (key, value) in overrides {
        set_dotted(&mut table, key, value.clone()).map_err(CaseError::Key)?;
    }
    let text = toml::to_string(&table).expect("TOML tables serialize");
    let loaded = LoadedConfig::parse(base, text).map_err(|e| CaseError::Config(Box::new(e)))?;
    let demo = std::path::absolute(loaded.resolve(&loaded.config.demonstration.path))
        .unwrap_or_else(|_| loaded.resolve(&loaded.config.demonstration.path));
    let model = loaded.config.rollout.model.as_ref().map(|m| loaded.resolve(m));
    let model = model.map(|m| std::path::absolute(&m).unwrap_or(m));
    Ok(loaded.resolved_toml(&demo, model.as_deref()))
}

/// Sets `a.b.c = value` in `table`, creating the tables `a` and `a.b`.
fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("\"{key}\" is not a dotted config key such as \"target.ratio\""));
    }
    let (last, tables) = parts.split_last().expect("split gives one part at least");
    let mut at = table;
    for (i, part) in tables.iter().enumerate() {
        let entry = at.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        at = entry
            .as_table_mut()
            .ok_or_else(|| format!("{} is not a table, so \"{key}\" cannot be set", parts[..=i].join(".")))?;
    }
    at.insert(last.to_string(), value);
    Ok(())
}

/// How one case ended.
#[derive(Debug, Clone)]
pub enum CaseOutcome {
    /// It was complete already.
    Skipped,
    /// It ran (or resumed) to the end in this many seconds of wall time,
    /// and of process CPU time when it ran alone.
    Ran {
        /// Wall time, s.
        wall: f64,
        /// Process CPU time, s (`None` when cases ran side by side).
        cpu: Option<f64>,
    },
    /// It failed with this error.
    Failed(String),
}

/// Runs the case whose config is `config` into `out/<name>`: nothing if it is
/// complete, a resume if it was interrupted, else a new run; its timing goes
/// to `out/times/<name>.json`.
pub fn run_case(config: &Path, out: &Path, name: &str, options: &RunOptions, alone: bool) -> CaseOutcome {
    if let Err(e) = check_case_name(name) {
        return CaseOutcome::Failed(e.to_string());
    }
    let dir = out.join(name);
    if dir.join(files::SUMMARY).is_file() {
        return CaseOutcome::Skipped;
    }
    let (wall0, cpu0) = (std::time::Instant::now(), process_cpu());
    let options = RunOptions { out: dir.clone(), figures: None, ..options.clone() };
    let work = run::work_dir(&dir);
    let result = if work.join(crate::files::CHECKPOINT).is_file() {
        run::resume(&work, &options, &mut Silent)
    } else {
        LoadedConfig::read(config).map_err(Error::from).and_then(|l| run::start(l, &options, &mut Silent))
    };
    match result {
        Ok(Finished::Complete { .. }) => {
            let wall = wall0.elapsed().as_secs_f64();
            let cpu = alone.then(|| process_cpu() - cpu0);
            let times = serde_json::json!({ "wall_s": wall, "cpu_s": cpu });
            let path = out.join(TIMES).join(format!("{name}.json"));
            let written = std::fs::create_dir_all(out.join(TIMES))
                .map_err(|e| Error::from(atomic::IoError::new(&path, "cannot create", e)))
                .and_then(|_| Ok(atomic::write_bytes(&path, times.to_string().as_bytes())?));
            match written {
                Ok(()) => CaseOutcome::Ran { wall, cpu },
                Err(e) => CaseOutcome::Failed(crate::error::chain(&e)),
            }
        }
        Ok(Finished::Stopped { .. }) => {
            CaseOutcome::Failed("the run stopped before its last iteration".into())
        }
        Err(e) => CaseOutcome::Failed(crate::error::chain(&e)),
    }
}

/// Checks that `name` is one plain path component (no separator, not `.`
/// or `..`, not empty), so that a case's directory is inside the sweep's.
pub fn check_case_name(name: &str) -> Result<(), Error> {
    let mut parts = Path::new(name).components();
    match (parts.next(), parts.next()) {
        (Some(std::path::Component::Normal(part)), None) if part == name => Ok(()),
        _ => Err(Error::Usage(format!(
            "case name {name:?}: expected one plain path component (no '/', not '.' or '..')"
        ))),
    }
}

/// This process's CPU time so far (user + system), s.
fn process_cpu() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } != 0 {
        return f64::NAN;
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(usage.ru_utime) + secs(usage.ru_stime)
}

/// The columns of `sweep.csv` after the case's name and overrides, before
/// the plants' ([`Registry::sweep_columns`]) and [`TIMING`].
pub const FIGURES: [&str; 7] =
    ["status", "target_error", "reward", "achieved_ratio", "far_speed_ratio", "path_deviation", "duration"];

/// The last columns of `sweep.csv`.
pub const TIMING: [&str; 3] = ["wall_s", "cpu_s", "error"];

/// Every column of `sweep.csv` after the case's name and overrides, with
/// the registered kinds' `columns`.
pub fn figure_headers(columns: &[SweepColumn]) -> Vec<&'static str> {
    FIGURES.into_iter().chain(columns.iter().map(|c| c.header)).chain(TIMING).collect()
}

/// Gathers `out/sweep.csv` from the cases' run directories (atomically):
/// one row a case, its overrides, then [`figure_headers`] of the registry's columns;
/// `failures` holds the error of each case that failed in this sweep (by
/// name).
pub fn collect(
    sweep: &Sweep,
    out: &Path,
    failures: &[(String, String)],
    registry: &Registry,
) -> Result<PathBuf, Error> {
    let columns = registry.sweep_columns();
    let mut csv = String::from("case");
    for k in sweep.keys.iter().map(String::as_str).chain(figure_headers(columns)) {
        csv.push(',');
        csv.push_str(&csv_field(k));
    }
    csv.push('\n');
    for case in &sweep.cases {
        let mut row = vec![case.name.clone()];
        for key in &sweep.keys {
            let v = case.overrides.iter().find(|(k, _)| k == key).map(|(_, v)| v);
            row.push(v.map_or(String::new(), |v| match v {
                toml::Value::String(s) => s.clone(),
                other => other.to_string(),
            }));
        }
        let failed = failures.iter().find(|(n, _)| n == &case.name).map(|(_, e)| e.as_str());
        row.extend(figures_of(out, &case.name, failed, columns));
        csv.push_str(&row.iter().map(|f| csv_field(f)).collect::<Vec<_>>().join(","));
        csv.push('\n');
    }
    let path = out.join(SWEEP_CSV);
    atomic::write_bytes(&path, csv.as_bytes())?;
    Ok(path)
}

/// The [`figure_headers`] of one case.
fn figures_of(out: &Path, name: &str, failed: Option<&str>, columns: &[SweepColumn]) -> Vec<String> {
    let blank = |status: &str, error: &str| {
        let mut v = vec![status.to_string()];
        v.extend(std::iter::repeat_n(String::new(), figure_headers(columns).len() - 2));
        v.push(error.to_string());
        v
    };
    if let Some(error) = failed {
        return blank("failed", error);
    }
    let dir = out.join(name);
    let Ok(s) = summary::read(&dir) else { return blank("not run", "") };
    let times: serde_json::Value = crate::input::read_text(out.join(TIMES).join(format!("{name}.json")))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let num = |x: Option<f64>| x.map_or(String::new(), |x| x.to_string());
    let j = s.target.joint - 1;
    let mut row = vec![
        "complete".into(),
        num(s.optimized.target_error),
        num(Some(s.optimized.metrics.reward)),
        num(achieved_ratio(&s)),
        num(s.peak_speed_far_ratio.get(j).copied().flatten()),
        num(Some(s.optimized.metrics.trajectory.path_deviation)),
        num(Some(s.optimized.metrics.trajectory.duration)),
    ];
    row.extend(columns.iter().map(|c| section_value(&s, c)));
    row.extend([num(times["wall_s"].as_f64()), num(times["cpu_s"].as_f64()), String::new()]);
    row
}

/// The value of `column` in the summary `s`, as text: a number as the
/// other columns write theirs, a string as it is, a boolean or anything
/// else as JSON; empty where it is absent.
fn section_value(s: &Summary, column: &SweepColumn) -> String {
    use serde_json::Value;
    match s.sections.get(column.section).and_then(|v| v.pointer(column.pointer)) {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(text)) => text.clone(),
        Some(Value::Number(x)) => x.as_f64().map_or_else(|| x.to_string(), |x| x.to_string()),
        Some(value) => value.to_string(),
    }
}

/// The target joint's crossing velocity, optimized over original (what
/// `target.ratio` asks for).
pub fn achieved_ratio(s: &Summary) -> Option<f64> {
    let j = s.target.joint - 1;
    let v = s.optimized.metrics.trajectory.crossing_velocity.as_ref()?[j];
    let original = s.target.velocity[j] / s.target.ratio;
    (original != 0.0).then(|| v / original)
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// What a sweep did.
#[derive(Debug)]
pub struct SweepReport {
    /// Each case's outcome, in the sweep's order.
    pub outcomes: Vec<(String, CaseOutcome)>,
    /// The table.
    pub table: PathBuf,
}

/// Runs every case of `sweep` into `out` (`jobs` at a time, each with
/// `options.threads` rollout threads, or its share of the cores), skipping
/// complete cases and resuming interrupted ones; a failing case is reported
/// and the others go on. `progress` hears of each case as it ends. Writes
/// `sweep.csv`.
pub fn run(
    sweep: &Sweep,
    out: &Path,
    jobs: usize,
    options: &RunOptions,
    progress: &(dyn Fn(&Case, &CaseOutcome) + Sync),
) -> Result<SweepReport, Error> {
    // One sweep at a time in `out`: the lock is held until the table is written.
    let _lock = rundir::open(out, &sweep.marker()?, Some(LOCK))?;
    let configs = sweep.write_cases(out)?;
    let jobs = jobs.clamp(1, sweep.cases.len());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = options.threads.unwrap_or((cores / jobs).max(1));
    let options = RunOptions { threads: Some(threads), ..options.clone() };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Usage(format!("cannot start {jobs} sweep jobs: {e}")))?;
    let outcomes: Vec<(String, CaseOutcome)> = pool.install(|| {
        use rayon::prelude::*;
        sweep
            .cases
            .par_iter()
            .zip(&configs)
            .map(|(case, config)| {
                let outcome = run_case(config, out, &case.name, &options, jobs == 1);
                progress(case, &outcome);
                (case.name.clone(), outcome)
            })
            .collect()
    });
    let failures: Vec<(String, String)> = outcomes
        .iter()
        .filter_map(|(n, o)| match o {
            CaseOutcome::Failed(e) => Some((n.clone(), e.clone())),
            _ => None,
        })
        .collect();
    let table = collect(sweep, out, &failures, &options.registry)?;
    Ok(SweepReport { outcomes, table })
}
