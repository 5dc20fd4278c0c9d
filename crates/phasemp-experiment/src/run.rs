//! Running `phasemp optimize`: the run directory, checkpoints and resume,
//! and the files a finished run holds (docs/method.md §5).
//!
//! A run works in `<out>.partial` next to its final directory `<out>`; it
//! holds the resolved config and `checkpoint.json`, rewritten atomically
//! after every iteration. When the run finishes, every output is written
//! there (the recording's copies already while the optimizer runs, as they
//! depend on nothing it does), fsynced, and the directory is renamed to
//! `<out>`, so `<out>` only ever exists complete. A run that fails before
//! its first checkpoint removes its working directory; after that it is
//! kept for `--resume`.

use crate::atomic::{self, Durability, IoError, Syncer};
use crate::checkpoint::{Checkpoint, Record, Save, SavedRollout, WarmRecord, theta_digest};
use crate::config::{Init, LoadedConfig};
use crate::error::{Error, core};
use crate::experiment::Setup;
use crate::files::{self, CONFIG};
use crate::formats;
use crate::goal::{self, Points};
use crate::mcap_io::{self, Topic};
use crate::plant::extension::{Column, FinishedRun, Iteration};
use crate::plant::{Execution, Extension, Flags, SectionFigure};
use crate::registry::Registry;
use crate::rundir::{self, Found, Holder, Maker, Marker};
use crate::summary::{self, Summary};
use crate::trajectory::Trajectory;
use phasemp_core::driver::{Executor, ExecutorError};
use phasemp_core::prelude::*;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Options of one run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Final run directory.
    pub out: PathBuf,
    /// Rollout threads; `None` lets rayon choose (one per core).
    pub threads: Option<usize>,
    /// Replace an existing run directory (and discard an interrupted run there).
    pub force: bool,
    /// Stop (keeping the checkpoint) once this many iterations are done.
    pub stop_after: Option<usize>,
    /// Draws the figures of a finished run directory (`output.figures`);
    /// `None` writes none.
    pub figures: Option<DrawFigures>,
    /// The plant kinds `rollout.kind` chooses from.
    pub registry: Registry,
}

/// Draws the figures of the run directory it is given from `results` and
/// its smaller files (phase, history, the plant's extra files), written
/// with the durability it is given.
pub type DrawFigures = fn(&Path, &RunResults, Durability) -> Result<(), Error>;

/// What a finished run's figures show: the values its summary and
/// trajectory files hold (in memory while the run is written, so the
/// figures need not wait for those files).
#[derive(Debug, Clone, Copy)]
pub struct RunResults<'a> {
    /// `summary.json`.
    pub summary: &'a Summary,
    /// `original.*`: the demonstration as recorded.
    pub original: &'a Trajectory,
    /// `optimized.*`: the optimized trajectory at the recording's rate.
    pub optimized: &'a Trajectory,
    /// Executing plants: `executed_optimized.*`, the optimized trajectory
    /// as the plant executed it.
    pub executed: Option<&'a Trajectory>,
    /// The figures of summary sections the registry's kinds bring; those
    /// of the sections `summary` has are drawn.
    pub figures: &'a [SectionFigure],
}

impl<'a> RunResults<'a> {
    /// The trajectory the run's result is measured on: the executed one
    /// for executing plants, else the optimized one.
    pub fn result(&self) -> &'a Trajectory {
        self.executed.unwrap_or(self.optimized)
    }
}

/// What a run watcher is told.
pub trait Observer: Send {
    /// Something the user should know about the setup (also in the summary).
    fn warning(&mut self, _message: &str) {}
    /// The warm start from the plan (`optimizer.init = "convex"`) begins.
    fn warm_starting(&mut self) {}
    /// The warm start ended with `record`.
    fn warm_started(&mut self, _record: &WarmRecord) {}
    /// The run starts with `done` of `total` iterations already done.
    fn start(&mut self, _done: usize, _total: usize) {}
    /// An iteration finished; `done` are done now.
    fn iteration(&mut self, _record: &Record, _done: usize, _total: usize) {}
    /// The optimization loop ended (the outputs are written next).
    fn finish(&mut self) {}
}

/// An observer that says nothing.
pub struct Silent;
impl Observer for Silent {}

/// How a run ended.
#[derive(Debug)]
pub enum Finished {
    /// Every iteration ran; the run directory is complete.
    Complete {
        /// The run directory.
        dir: PathBuf,
        /// Its summary.
        summary: Box<Summary>,
    },
    /// Stopped early by `stop_after`; resume from `work`.
    Stopped {
        /// The working directory holding the checkpoint.
        work: PathBuf,
        /// Iterations done.
        done: usize,
    },
}

/// The working directory of the run whose final directory is `out`.
pub fn work_dir(out: &Path) -> PathBuf {
    atomic::sibling(out, "partial")
}

/// Starts a run of `loaded` into `options.out`.
pub fn start(
    loaded: LoadedConfig,
    options: &RunOptions,
    observer: &mut dyn Observer,
) -> Result<Finished, Error> {
    let work = work_dir(&options.out);
    rundir::check_output(&options.out, options.force, Maker::Optimize, &loaded.inputs())?;
    rundir::check_old(&options.out, options.force)?;
    clear_work(&work, &loaded, options)?;
    let pool = thread_pool(options.threads, observer)?;
    let setup = pool.install(|| Setup::with_registry(loaded, &options.registry))?;
    setup.warnings.iter().for_each(|w| observer.warning(w));
    if setup.loaded.config.optimizer.init == Init::Convex {
        observer.warm_starting();
    }
    let warm_start = pool.install(|| setup.warm_start())?;
    if let Some(record) = &warm_start {
        observer.warm_started(record);
    }
    let optimizer = setup.optimizer(warm_start.as_ref().map(|w| &w.result))?;
    let demonstration = setup.demo.digest();
    let marker = Marker::new(Maker::Optimize, &[setup.loaded.source.as_bytes(), demonstration.as_bytes()]);
    let lock = rundir::create(&work, &marker, rundir::LOCK)?;
    let mut guard = WorkGuard { path: work.clone(), keep: false };
    // The first files reach the disk while the first iterations run: a
    // machine crash before then loses no work, and leaves a directory that
    // `--force` starts over.
    let syncer = Syncer::new();
    let model = setup.plant.model_file().map(|m| m.path.as_path());
    let resolved = setup.loaded.resolved_toml(&absolute(&setup.demo.path), model);
    atomic::write_bytes_with(&work.join(CONFIG), Durability::Background(&syncer), resolved.as_bytes())?;
    let checkpoint = Checkpoint {
        format: crate::checkpoint::FORMAT,
        config: resolved,
        demonstration,
        model: setup.plant.model_file().map(|m| m.digest.clone()),
        warm_start,
        optimizer,
        records_digest: Checkpoint::no_records(),
        rollouts: Vec::new(),
        records: Vec::new(),
    };
    checkpoint.write(&work, Durability::Background(&syncer))?;
    guard.keep = true;
    continue_run(&setup, checkpoint, &work, options, &pool, observer, (lock, syncer))
}

/// Clears the way for a new run in `work` (the working directory of
/// `options.out`): nothing there, or an empty directory, or, with
/// `--force`, a run of phasemp's that no process is running. A live run is
/// refused; so is an interrupted or dead one without `--force` (naming the
/// command that continues or clears it), and anything phasemp did not make.
fn clear_work(work: &Path, loaded: &LoadedConfig, options: &RunOptions) -> Result<(), Error> {
    if rundir::inspect(work)? != Found::Made(Maker::Optimize) {
        return rundir::remove_made(work, Some(Maker::Optimize), "the working directory of this run");
    }
    let holder = Holder::of(work, rundir::LOCK)?;
    if let Holder::Live(pid) = holder {
        return Err(in_progress(work, pid));
    }
    if !options.force {
        let lock = match holder {
            Holder::Gone(_) => format!(", with {}", holder.describe(work, rundir::LOCK)),
            _ => String::new(),
        };
        let out = options.out.display();
        return Err(Error::Usage(if work.join(crate::files::CHECKPOINT).is_file() {
            format!(
                "an interrupted run is in {}{lock}; continue it with --resume {out}, or pass --force to start over",
                work.display()
            )
        } else {
            format!(
                "{} holds a run that was stopped before its first checkpoint{lock}; clear it and start over with \
                 phasemp optimize --config {} --out {out} --force",
                work.display(),
                loaded.file.display()
            )
        }));
    }
    std::fs::remove_dir_all(work)
        .map_err(|e| IoError::new(work, "cannot remove the interrupted run", e).into())
}

/// The error for a run that a live process is running in `work`.
fn in_progress(work: &Path, pid: Option<u32>) -> Error {
    let pid = pid.map_or(String::new(), |p| format!(" (pid {p})"));
    Error::Usage(format!("a run is in progress in {}{pid}; wait for it, or stop it first", work.display()))
}

/// Resumes the interrupted run of `dir` (its final directory or its
/// `.partial` working directory), with the config it started with.
pub fn resume(dir: &Path, options: &RunOptions, observer: &mut dyn Observer) -> Result<Finished, Error> {
    let (out, work) = match dir.file_name().and_then(|n| n.to_str()).and_then(|n| n.strip_suffix(".partial"))
    {
        Some(stem) => (atomic::parent_dir(dir).join(stem), dir.to_path_buf()),
        None => (dir.to_path_buf(), work_dir(dir)),
    };
    let cannot = |why: String| Error::Usage(format!("cannot resume {}: {why}", dir.display()));
    match rundir::inspect(&work)? {
        Found::Made(Maker::Optimize) => {}
        Found::Absent if out.exists() => {
            return Err(cannot(format!("the run is already complete (no {})", work.display())));
        }
        Found::Absent => return Err(cannot(format!("no interrupted run there (no {})", work.display()))),
        Found::Empty => return Err(cannot(format!("{} is empty", work.display()))),
        Found::File => return Err(cannot(format!("{} is a file", work.display()))),
        Found::Made(m) => {
            return Err(cannot(format!("{} was made by {}, not by a run", work.display(), m.command())));
        }
        Found::Foreign(what) => {
            return Err(cannot(format!(
                "{} is not a run's working directory phasemp made ({what}), so nothing in it is trusted; if it is \
                 an interrupted run of a phasemp release that writes no marker, start it over: remove it \
                 (rm -r {}) and run again",
                work.display(),
                work.display()
            )));
        }
    }
    let lock = rundir::Lock::take(&work, rundir::LOCK)?.map_err(|holder| match holder {
        Holder::Live(pid) => in_progress(&work, pid),
        _ => in_progress(&work, None),
    })?;
    if !work.join(crate::files::CHECKPOINT).is_file() {
        return Err(cannot(format!(
            "{} holds no checkpoint (the run was stopped before its first one); start it over with \
             phasemp optimize --config <its config> --out {} --force",
            work.display(),
            out.display()
        )));
    }
    remove_temporaries(&work)?;
    let loaded = LoadedConfig::read(&work.join(CONFIG))?;
    let checkpoint = Checkpoint::recover(&work)?;
    if let Some(change) = config_change(&checkpoint.config, &loaded.source) {
        return Err(Error::run_file(
            &work.join(CONFIG),
            format!("the config changed since the run started ({change}); start a new run"),
        ));
    }
    let setup = Setup::with_registry(loaded, &options.registry)?;
    if checkpoint.demonstration != setup.demo.digest() {
        return Err(Error::run_file(
            &setup.demo.path,
            "the demonstration changed since the run started (its digest differs); start a new run",
        ));
    }
    if let Some(model) = setup.plant.model_file()
        && checkpoint.model.as_deref() != Some(model.digest.as_str())
    {
        return Err(Error::run_file(
            &model.path,
            "the model changed since the run started (its digest differs); start a new run",
        ));
    }
    let fresh = setup.optimizer(checkpoint.warm_start.as_ref().map(|w| &w.result))?;
    let saved = &checkpoint.optimizer;
    if saved.method() != fresh.method()
        || saved.mean().len() != fresh.mean().len()
        || saved.samples() != fresh.samples()
        || saved.seed() != fresh.seed()
        || saved.bounds() != fresh.bounds()
    {
        return Err(Error::run_file(
            &work.join(CONFIG),
            "the config no longer matches the checkpoint (method, mode, samples, seed or bounds changed); start a new run",
        ));
    }
    let options = RunOptions { out, ..options.clone() };
    let pool = thread_pool(options.threads, observer)?;
    continue_run(&setup, checkpoint, &work, &options, &pool, observer, (lock, Syncer::new()))
}

/// Removes the temporary files of atomic writes that a killed run left in
/// its working directory, so that the finished directory holds none.
fn remove_temporaries(work: &Path) -> Result<(), Error> {
    let entries =
        std::fs::read_dir(work).map_err(|e| IoError::new(work, "cannot list the working directory", e))?;
    for entry in entries.filter_map(|e| e.ok()) {
        let path = entry.path();
        let temporary = entry.file_name().to_string_lossy().starts_with(atomic::TEMPORARY_PREFIX);
        if temporary && path.is_file() {
            std::fs::remove_file(&path)
                .map_err(|e| IoError::new(&path, "cannot remove a stale temporary file", e))?;
        }
    }
    Ok(())
}

/// The first key whose value differs between the resolved config a run
/// started with and `now` (`None` when they are the same TOML), described
/// with both values.
pub(crate) fn config_change(started: &str, now: &str) -> Option<String> {
    let parse = |text: &str| text.parse::<toml::Table>().ok();
    let (Some(a), Some(b)) = (parse(started), parse(now)) else {
        return (started != now).then(|| "the file no longer parses as it did".into());
    };
    first_difference(&a, &b, "")
}

fn first_difference(a: &toml::Table, b: &toml::Table, prefix: &str) -> Option<String> {
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    keys.into_iter().find_map(|k| {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match (a.get(k), b.get(k)) {
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => first_difference(x, y, &key),
            (x, y) if x == y => None,
            (x, y) => {
                let show = |v: Option<&toml::Value>| v.map_or("absent".to_string(), |v| v.to_string());
                Some(format!("{key} was {}, is {}", show(x), show(y)))
            }
        }
    })
}

fn continue_run(
    setup: &Setup,
    checkpoint: Checkpoint,
    work: &Path,
    options: &RunOptions,
    pool: &rayon::ThreadPool,
    observer: &mut dyn Observer,
    (lock, syncer): (rundir::Lock, Syncer),
) -> Result<Finished, Error> {
    let total = setup.loaded.config.optimizer.iterations;
    let rule = &setup.loaded.config.optimizer.stop;
    // A run the rule has ended (killed before its outputs were written)
    // runs no further iteration.
    let solved = crate::stop::reached(rule, &checkpoint.records);
    let done = checkpoint.optimizer.iteration();
    let stop = if solved { done } else { options.stop_after.unwrap_or(total).min(total) };
    let one_thread = if setup.one_at_a_time() { Some(thread_pool(Some(1), observer)?) } else { None };
    let pool = one_thread.as_ref().unwrap_or(pool);
    observer.start(done, total);
    let mut optimizer = checkpoint.optimizer.clone();
    let mut saver = Saver {
        setup,
        work,
        stop,
        total,
        synced: std::time::Instant::now(),
        saved: std::time::Instant::now(),
        observer: &mut *observer,
        rule: rule.clone(),
        one_at_a_time: setup.one_at_a_time() || pool.current_num_threads() == 1,
        asked: checkpoint.optimizer.clone(),
        sequential: setup.one_at_a_time(),
        unsaved: Vec::new(),
        rollout_flags: None,
        header: checkpoint,
    };
    let outputs = Durability::Background(&syncer);
    let (optimized, recording) = std::thread::scope(|scope| {
        // The recording's copies depend on nothing the optimizer does: a
        // run that will finish writes them meanwhile, on a thread that
        // only takes the cores the rollouts leave idle.
        let recording =
            (stop == total || solved).then(|| scope.spawn(|| write_recording(setup, work, outputs)));
        let rule = crate::stop::Rule::new(&saver.rule, &saver.header.records);
        let optimized = pool
            .install(|| Executor::new(setup).checkpoint(&mut saver).observer(rule).run(&mut optimizer, stop))
            .map_err(|e| match e {
                ExecutorError::Optimizer(e) => core("running the optimizer")(e),
                ExecutorError::Checkpoint(e) => e,
            });
        (optimized, recording.map(|r| r.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))))
    });
    optimized?;
    let checkpoint = Checkpoint { optimizer, ..saver.header };
    observer.finish();
    let done = checkpoint.optimizer.iteration();
    let solved = crate::stop::reached(rule, &checkpoint.records);
    if done < total && !solved {
        // Stopped between two checkpoints: save where it stopped.
        checkpoint.write(work, Durability::Synced)?;
        syncer.finish()?;
        return Ok(Finished::Stopped { work: work.to_path_buf(), done });
    }
    match recording {
        Some(written) => written?,
        // The rule ended a run that `stop_after` would have paused.
        None => write_recording(setup, work, outputs)?,
    }
    let summary = pool.install(|| write_outputs(setup, &checkpoint, work, options, outputs))?;
    // Published only once every output is on disk: until then, a crash
    // leaves the working directory, and resuming it writes them again.
    syncer.finish()?;
    drop(lock); // the finished directory holds no lock
    rundir::publish(work, &options.out, options.force)?;
    rundir::seal(&options.out)?;
    Ok(Finished::Complete { dir: options.out.clone(), summary: Box::new(summary) })
}

/// The run's checkpoint hook: records each iteration with the plant's
/// flags, writes `checkpoint.json` and tells the observer.
struct Saver<'a> {
    setup: &'a Setup,
    work: &'a Path,
    stop: usize,
    total: usize,
    synced: std::time::Instant,
    saved: std::time::Instant,
    observer: &'a mut dyn Observer,
    /// `optimizer.stop`: the iteration that ends the run is saved durably.
    rule: crate::config::StopConfig,
    /// Rollouts run one at a time (a plant that is not parallel, or one
    /// thread): each is saved in the checkpoint once it is finished.
    one_at_a_time: bool,
    /// The optimizer before the ask of the iteration in progress, which
    /// the checkpoint of a rollout holds (a resume asks it again).
    asked: Optimizer,
    /// The plant or the task runs rollouts one at a time (a real arm, a
    /// person): each rollout is saved, fsynced, and each iteration.
    sequential: bool,
    /// This iteration's rollouts finished since the last write (index,
    /// theta, outcome, flags).
    unsaved: Vec<(usize, Vec<f64>, Outcome, Option<Flags>)>,
    /// What the plant flagged in this iteration's rollouts one at a time.
    rollout_flags: Option<Flags>,
    /// The checkpoint; its optimizer is the one the run started (or
    /// resumed) with: each save writes the executor's. Its `rollouts` are
    /// the finished rollouts of the iteration in progress.
    header: Checkpoint,
}

/// `a` and `b` added cause by cause; `None` when neither flags anything.
fn plus_flags(a: Option<Flags>, b: Option<Flags>) -> Option<Flags> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.plus(&b)),
        (a, b) => a.or(b),
    }
}

impl Saver<'_> {
    /// The error that stops the run once the plant cannot go on.
    fn fault(&self, when: impl FnOnce() -> String) -> Result<(), Error> {
        match self.setup.fault() {
            Some(message) => Err(Error::Plant { what: when(), message }),
            None => Ok(()),
        }
    }
}

impl phasemp_core::driver::Checkpoint<Optimizer> for &mut Saver<'_> {
    type Error = Error;

    fn one_at_a_time(&self) -> bool {
        self.one_at_a_time
    }

    /// The outcome the checkpoint holds for rollout `index` of this
    /// iteration, its flags counted as if it had run now; a saved rollout
    /// whose `theta` the ask no longer gives is refused.
    fn saved(
        &mut self,
        optimizer: &Optimizer,
        index: usize,
        theta: &[f64],
    ) -> Result<Option<Outcome>, Error> {
        let Some(saved) = self.header.rollouts.iter().find(|r| r.index == index) else {
            return Ok(None);
        };
        if saved.theta != theta_digest(theta) {
            let message = format!(
                "rollout {} of iteration {} was saved for a theta (digest {}) that the optimizer no longer asks \
                 for (digest {}); the run cannot be resumed; start a new run (--force)",
                index + 1,
                optimizer.iteration() + 1,
                saved.theta,
                theta_digest(theta)
            );
            return Err(Error::run_file(&self.work.join(crate::files::CHECKPOINT), message));
        }
        let (outcome, flags) = (saved.outcome.clone(), saved.flags.clone());
        self.rollout_flags = plus_flags(self.rollout_flags.take(), flags);
        Ok(Some(outcome))
    }

    /// Saves the rollout just finished into the checkpoint (at once and
    /// fsynced when the plant or the task runs rollouts one at a time, a
    /// robot's or a person's; else with the rollouts after it, as often as
    /// the iterations' checkpoints), unless the run cannot go on.
    fn rollout(
        &mut self,
        optimizer: &Optimizer,
        index: usize,
        theta: &[f64],
        outcome: &Outcome,
    ) -> Result<(), Error> {
        self.fault(|| format!("iteration {}, rollout {}", optimizer.iteration() + 1, index + 1))?;
        let flags = self.setup.plant.take_flags();
        self.rollout_flags = plus_flags(self.rollout_flags.take(), flags.clone());
        // Kept as they are until written: fast rollouts share a write.
        self.unsaved.push((index, theta.to_vec(), outcome.clone(), flags));
        let synced = self.sequential || self.synced.elapsed() >= DURABLE_INTERVAL;
        if !synced && self.saved.elapsed() < SAVE_INTERVAL {
            return Ok(());
        }
        let unsaved = self.unsaved.drain(..).map(|(index, theta, outcome, flags)| SavedRollout {
            index,
            theta: theta_digest(&theta),
            outcome,
            flags,
        });
        self.header.rollouts.extend(unsaved);
        let durability = if synced { Durability::Synced } else { Durability::Unsynced };
        self.header.write_with(&self.asked, self.work, durability)?;
        let now = std::time::Instant::now();
        self.saved = now;
        if synced {
            self.synced = now;
        }
        Ok(())
    }

    fn save(&mut self, optimizer: &Optimizer, report: &IterationReport) -> Result<(), Error> {
        self.fault(|| format!("iteration {}", optimizer.iteration()))?;
        let mean = optimizer.mean().iter().copied().collect();
        let flags = plus_flags(self.rollout_flags.take(), self.setup.plant.take_flags());
        self.header.rollouts.clear();
        self.unsaved.clear();
        if self.one_at_a_time {
            self.asked = optimizer.clone();
        }
        // Slow iterations (real or simulated rollouts) get a durable checkpoint
        // each (a sequential plant's always); fast ones (ideal rollouts, a fraction of a millisecond) a
        // checkpoint every SAVE_INTERVAL, a durable one a second, and the last.
        let streak = if report.mean_succeeded { crate::stop::streak(&self.header.records) + 1 } else { 0 };
        let ends = self.rule.enabled() && streak >= self.rule.consecutive;
        let last = optimizer.iteration() == self.stop || ends;
        // A sequential plant's iteration (rollouts of seconds) is always saved in full.
        let save = if last || self.sequential || self.synced.elapsed() >= DURABLE_INTERVAL {
            Save::Durable
        } else if self.saved.elapsed() >= SAVE_INTERVAL {
            Save::Checkpoint
        } else {
            Save::RecordOnly
        };
        self.header.append(self.work, Record { report: report.clone(), mean, flags }, optimizer, save)?;
        let now = std::time::Instant::now();
        if save != Save::RecordOnly {
            self.saved = now;
        }
        if save == Save::Durable {
            self.synced = now;
        }
        let record = self.header.records.last().expect("just pushed");
        self.observer.iteration(record, optimizer.iteration(), self.total);
        Ok(())
    }
}

/// Longest time between two fsynced checkpoints.
const DURABLE_INTERVAL: std::time::Duration = std::time::Duration::from_secs(1);

/// Longest time between two checkpoints: the most work a killed run
/// repeats when resumed. Writing one costs about 0.2 ms, as much as 50
/// ideal rollouts, so fast iterations share one.
const SAVE_INTERVAL: std::time::Duration = std::time::Duration::from_millis(20);

/// The rollout threads: `threads`, capped at the machine's cores (more only
/// cost time; results do not depend on the count), with a note when capped.
fn thread_pool(threads: Option<usize>, observer: &mut dyn Observer) -> Result<rayon::ThreadPool, Error> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        if n > cores {
            observer.warning(&format!("{n} threads asked for, {cores} cores here: using {cores}"));
        }
        builder = builder.num_threads(n.min(cores));
    }
    builder.build().map_err(|e| Error::Usage(format!("cannot start {threads:?} threads: {e}")))
}

/// Removes a working directory unless told to keep it.
struct WorkGuard {
    path: PathBuf,
    keep: bool,
}

impl Drop for WorkGuard {
    fn drop(&mut self) {
        if !self.keep {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

fn absolute(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

/// The run's result: the final policy mean (projected onto the bounds),
/// or, when `optimizer.stop` ended the run, the mean its last iteration
/// evaluated and found successful (the update after it is untested).
fn result_mean(setup: &Setup, checkpoint: &Checkpoint) -> Vec<f64> {
    let records = &checkpoint.records;
    let total = setup.loaded.config.optimizer.iterations;
    if !(crate::stop::reached(&setup.loaded.config.optimizer.stop, records) && records.len() < total) {
        return checkpoint.optimizer.projected_mean();
    }
    // The mean an iteration evaluates is the one the previous left.
    let mut theta = match records.len().checked_sub(2) {
        Some(k) => records[k].mean.clone(),
        None => setup.initial_policy(checkpoint.warm_start.as_ref().map(|w| &w.result)).0,
    };
    setup.param().bounds().project(&mut theta);
    theta
}

/// Writes every output of a finished run into `work` and returns its summary.
fn write_outputs(
    setup: &Setup,
    checkpoint: &Checkpoint,
    work: &Path,
    options: &RunOptions,
    durability: Durability,
) -> Result<Summary, Error> {
    let theta = result_mean(setup, checkpoint);
    let param = setup.param();
    let dt = param.dt();
    let optimized = param.trajectory(&theta).map_err(core("the optimized trajectory"))?;
    let topic = &setup.loaded.config.output.topic;
    let demo = &setup.demo;
    let names = demo.names().to_vec();
    let mu0 = param.initial_mean();
    let (initial, executed) = if setup.one_at_a_time() {
        (setup.execute(&mu0, "mu_0"), setup.execute(&theta, "the optimized theta"))
    } else {
        rayon::join(|| setup.execute(&mu0, "mu_0"), || setup.execute(&theta, "the optimized theta"))
    };
    let executions = summary::Executions { initial: initial?, optimized: executed? };
    let (initial, executed) = (&executions.initial.execution, &executions.optimized.execution);
    let extensions = setup.extensions();
    if executed.executed {
        for (stem, ex) in [(files::EXECUTED_OPTIMIZED, executed), (files::EXECUTED_INITIAL, initial)] {
            for ext in ["csv", "mcap"] {
                write_execution(&work.join(format!("{stem}.{ext}")), topic, ex, &extensions, durability)?;
            }
        }
    }
    let iterations: Vec<Iteration> =
        checkpoint.records.iter().map(|r| Iteration { mean: &r.mean, flags: r.flags.as_ref() }).collect();
    let finished = FinishedRun {
        initial: (files::EXECUTED_INITIAL, initial),
        optimized: (files::EXECUTED_OPTIMIZED, executed),
        iterations: &iterations,
        best: checkpoint.optimizer.best().map(|b| b.theta.as_slice()),
        topic,
        durability,
    };
    let mut sections = serde_json::Map::new();
    let mut warnings = Vec::new();
    let mut columns = Vec::new();
    for extension in &extensions {
        sections.extend(extension.summary(&finished)?.into_iter().map(|(k, v)| (k.to_string(), v)));
        warnings.extend(extension.write(&finished, work)?);
        columns.extend(extension.history(&iterations));
    }
    write_goal(setup, &optimized, dt, &names, work, durability)?;
    let robot = decompress(&Sampled { dt, positions: optimized }, demo.rate)
        .map_err(core("decompressing the optimized trajectory"))?;
    let optimized = Trajectory::at_rate(names, robot, demo.rate);
    // The optimized trajectory's two files, the run's largest (the
    // recording's were written during the optimization), beside the
    // summary, its small files and the figures.
    let writes = ["mcap", "csv"].map(|ext| work.join(format!("{}.{ext}", files::OPTIMIZED)));
    let (written, summary) = rayon::join(
        || writes.par_iter().try_for_each(|path| formats::write_with(path, topic, &optimized, durability)),
        || -> Result<Summary, Error> {
            let mut summary = summary::build(setup, checkpoint, &theta, &executions, sections)?;
            summary.warnings.extend(warnings);
            write_phase(setup, &theta, &work.join(files::PHASE), durability)?;
            let history = History {
                records: &checkpoint.records,
                names: &param.names(),
                targets: &setup.targets,
                columns: &columns,
            };
            history.write(&work.join(files::HISTORY), durability)?;
            let json = serde_json::to_string_pretty(&summary).expect("summaries serialize");
            atomic::write_bytes_with(&work.join(files::SUMMARY), durability, json.as_bytes())?;
            let results = RunResults {
                summary: &summary,
                original: &demo.recording,
                optimized: &optimized,
                executed: executed.executed.then_some(&executed.trajectory),
                figures: options.registry.figures(),
            };
            if let Some(draw) = options.figures.filter(|_| setup.loaded.config.output.figures) {
                draw(work, &results, durability)?;
            }
            Ok(summary)
        },
    );
    written?;
    summary
}

/// Writes `goal.{mcap,yaml}` into `work`: the optimized trajectory
/// `desired` (at step `dt`, of the recording's joints `names`) in the form
/// the plant sends movements to its robot.
fn write_goal(
    setup: &Setup,
    desired: &nalgebra::DMatrix<f64>,
    dt: f64,
    names: &[String],
    work: &Path,
    durability: Durability,
) -> Result<(), Error> {
    let form = setup.plant.goal_form();
    let points = match form.rate {
        Some(rate) => Points::sampled(desired, dt, rate),
        None => Points::at_samples(desired, dt),
    };
    let points = points.map_err(core("the goal's points"))?;
    let names = form.joint_names.as_deref().unwrap_or(names);
    Ok(goal::write(work, files::GOAL, names, &points, durability)?)
}

/// Writes the recording's copies `original.{csv,mcap}` into `work` at a
/// low scheduling priority.
fn write_recording(setup: &Setup, work: &Path, durability: Durability) -> Result<(), Error> {
    lower_this_threads_priority();
    let topic = &setup.loaded.config.output.topic;
    for ext in ["csv", "mcap"] {
        let path = work.join(format!("{}.{ext}", files::ORIGINAL));
        formats::write_with(&path, topic, &setup.demo.recording, durability)?;
    }
    Ok(())
}

/// Makes the calling thread the last to get a core (Linux: nice 19 for
/// this thread only); elsewhere a no-op.
fn lower_this_threads_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: `setpriority` on the calling thread's own id changes nothing else.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t, 19);
    }
}

/// Writes an execution to `path` atomically: MCAP with the joint positions
/// on `topic`, the plant's channels and the extensions' point topics on
/// theirs, or CSV with the positions.
fn write_execution(
    path: &Path,
    topic: &str,
    execution: &Execution,
    extensions: &[&dyn Extension],
    durability: Durability,
) -> Result<(), Error> {
    match formats::Format::of(path)? {
        formats::Format::Csv => formats::write_with(path, topic, &execution.trajectory, durability)?,
        formats::Format::Mcap => {
            let main = Topic { name: topic, trajectory: &execution.trajectory, effort: None };
            let channels = execution.channels.iter().map(|c| Topic {
                name: c.topic,
                trajectory: &c.trajectory,
                effort: c.effort.as_ref(),
            });
            let topics: Vec<_> = std::iter::once(main).chain(channels).collect();
            let points: Vec<_> = extensions.iter().flat_map(|e| e.points(execution)).collect();
            mcap_io::write_topics_and_points(path, &topics, &points, durability)?
        }
    }
    Ok(())
}

fn write_phase(setup: &Setup, theta: &[f64], path: &Path, durability: Durability) -> Result<(), Error> {
    let param = setup.param();
    let dt = param.dt();
    let before =
        uniform_phase(setup.loaded.config.demonstration.resample).map_err(core("the original phase"))?;
    let after = param.phase(theta).map_err(core("the optimized phase"))?;
    let mut csv = String::from("curve,time,z\n");
    for (curve, z) in [("original", &before), ("optimized", &after)] {
        for (i, v) in z.iter().enumerate() {
            csv.push_str(curve);
            csv.push(',');
            crate::csv_io::push_number(&mut csv, i as f64 * dt);
            csv.push(',');
            crate::csv_io::push_number(&mut csv, *v);
            csv.push('\n');
        }
    }
    atomic::write_bytes_with(path, durability, csv.as_bytes())?;
    Ok(())
}

/// Most parameters whose policy mean `history.csv` lists per iteration.
const HISTORY_THETA_LIMIT: usize = 32;

/// What `history.csv` lists: one row a record; with several targets, each
/// one's velocity and relative error at the policy mean's crossing
/// (`target<k>_velocity`, `target<k>_error`, empty when the mean does not
/// cross it); the extensions' columns after the optimizer's.
struct History<'a> {
    records: &'a [Record],
    names: &'a [String],
    targets: &'a [Target],
    columns: &'a [Column],
}

impl History<'_> {
    fn write(&self, path: &Path, durability: Durability) -> Result<(), Error> {
        let (records, names, targets, columns) = (self.records, self.names, self.targets, self.columns);
        let names = if names.len() <= HISTORY_THETA_LIMIT { names } else { &[] };
        // One target's error is the reward's: history.csv stays as it was.
        let targets = if targets.len() > 1 { targets } else { &[] };
        // CMA-ES's step size after each update; RWR has none.
        let cmaes = records.iter().any(|r| r.report.stats.step_size.is_some());
        atomic::write_file_with(path, durability, |w| {
            use std::io::Write;
            write!(
                w,
                "iteration,mean_reward,std_reward,max_reward,policy_mean_reward,best_reward,zero_rewards,no_crossing,non_finite,failed,updated,jitter"
            )?;
            if cmaes {
                write!(w, ",step_size")?;
            }
            columns.iter().try_for_each(|c| write!(w, ",{}", c.header))?;
            (1..=targets.len()).try_for_each(|k| write!(w, ",target{k}_velocity,target{k}_error"))?;
            names.iter().try_for_each(|n| write!(w, ",mean_{n}"))?;
            writeln!(w)?;
            for (row, r) in records.iter().enumerate() {
                let (s, rep) = (&r.report.stats, &r.report);
                let mean_reward = s.policy_mean_reward.map(|v| v.to_string()).unwrap_or_default();
                write!(
                    w,
                    "{},{},{},{},{mean_reward},{},{},{},{},{},{},{}",
                    s.iteration + 1,
                    s.mean_reward,
                    s.std_reward,
                    s.max_reward,
                    s.best_reward,
                    s.zero_rewards,
                    rep.no_crossing,
                    rep.non_finite,
                    rep.failed,
                    s.updated,
                    s.jitter
                )?;
                if cmaes {
                    write!(w, ",{}", s.step_size.map(|v| v.to_string()).unwrap_or_default())?;
                }
                columns
                    .iter()
                    .try_for_each(|c| write!(w, ",{}", c.values.get(row).map_or("", String::as_str)))?;
                for (k, t) in targets.iter().enumerate() {
                    match r.report.mean_crossings.get(k).and_then(Option::as_ref) {
                        Some(c) => {
                            write!(w, ",{},{}", c.velocity[t.joint], t.joint_error(c.velocity.as_slice()))?
                        }
                        None => write!(w, ",,")?,
                    }
                }
                r.mean.iter().take(names.len()).try_for_each(|v| write!(w, ",{v}"))?;
                writeln!(w)?;
            }
            Ok(())
        })?;
        Ok(())
    }
}
