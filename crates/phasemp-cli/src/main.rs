//! `phasemp`: the paper's experiments from TOML configs. See `phasemp --help`.

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use phasemp_experiment::checkpoint::{Record, WarmRecord};
use phasemp_experiment::config::{ConfigError, LoadedConfig};
use phasemp_experiment::error::Error;
use phasemp_experiment::formats;
use phasemp_experiment::plant::{Plant, PlantContext};
use phasemp_experiment::registry::Registry;
use phasemp_experiment::run::{self, Finished, Observer, RunOptions};
use phasemp_experiment::{arm, summary, trajectory};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod commands;
mod prompt;

use phasemp_cli::figures;

/// Movement primitives with multiple phase parameters: adapt a demonstrated
/// movement to a new velocity at a point of interest.
///
/// Exit codes: 0 success, 1 run failure (including unreadable or malformed
/// data files), 2 usage or config error.
#[derive(Parser)]
#[command(name = "phasemp", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run an experiment: fit, optimize with RWR, write the run directory.
    Optimize(OptimizeArgs),
    /// Fit a primitive to a demonstration and write it with its reproduction.
    Fit(FitArgs),
    /// Plan the timing that meets the config's target under ideal tracking
    /// (convex program) and write it: plan.json, planned.{csv,mcap} and
    /// fitted.{csv,mcap} at the recording's rate, rate.svg, phase.svg,
    /// velocity.svg.
    Plan(PlanArgs),
    /// Redraw the figures of a run directory.
    Report {
        /// The run directory.
        dir: PathBuf,
    },
    /// Compare runs (e.g. the three Sec. V-A modes): a table and a figure.
    Compare(CompareArgs),
    /// Run a sweep: a base experiment with a grid or list of overrides, each
    /// case a run directory, the key figures of all in sweep.csv and sweep.svg.
    /// Re-running it skips complete cases and resumes interrupted ones.
    Sweep(SweepArgs),
    /// Convert a trajectory file between MCAP and CSV (by extension).
    Convert {
        /// Input trajectory (.mcap, .csv, or a rosbag2 directory; MCAP
        /// samples at their header.stamp, or log time when no stamp is set).
        input: PathBuf,
        /// Output trajectory (.mcap or .csv), written atomically.
        output: PathBuf,
        /// MCAP topic to read and write.
        #[arg(long, default_value = "/joint_states")]
        topic: String,
        /// Joints to keep, in this order (comma-separated; default all).
        /// MCAP messages that lack one are skipped.
        #[arg(long, value_delimiter = ',')]
        joints: Vec<String>,
    },
    /// Write the synthetic demonstration and the original trajectory (docs/arm.md §3).
    ///
    /// The synthetic kinesthetic putt and the simulated arm tracking it (the
    /// "original trajectory") go to demonstration.{mcap,csv} and
    /// original_trajectory.{mcap,csv} in DIR, 480 Hz; the original's MCAP adds
    /// the motor angles and torques on /motor_states. The same options give
    /// byte-identical files.
    Demo(DemoArgs),
    /// Track a trajectory file on the simulated arm and write what it executed.
    ///
    /// The arm starts at rest at the first pose and tracks the file at its own
    /// rate; the executed trajectory is written at 480 Hz: MCAP with the link
    /// angles on the topic and the motor angles and torques on /motor_states,
    /// CSV with the link angles.
    Simulate(SimulateArgs),
    /// Check a config as a run would before its first rollout (the
    /// demonstration, the fit, the target, the plant) and print it with every
    /// default filled in.
    Check {
        /// The experiment config (TOML).
        #[arg(long)]
        config: PathBuf,
    },
}

#[derive(Args)]
struct OptimizeArgs {
    /// The experiment config (TOML).
    #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
    config: Option<PathBuf>,
    /// Run directory (default: output.dir of the config, else runs/NAME for config NAME.toml).
    #[arg(long, conflicts_with = "resume")]
    out: Option<PathBuf>,
    /// Rollout threads (default: one per core). Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
    /// Print nothing but errors.
    #[arg(long, short)]
    quiet: bool,
    /// Continue the interrupted run of this run directory (or its .partial
    /// working directory) with the config it started with.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// Replace an existing run directory (one phasemp wrote, holding none of
    /// the run's inputs), or an interrupted run there.
    #[arg(long)]
    force: bool,
    /// Stop after this many iterations, keeping the checkpoint for --resume.
    #[arg(long, value_name = "N")]
    stop_after: Option<usize>,
    /// task.kind = "measured": ask on the terminal for each rollout's value
    /// (the reward or the distance) after it is executed.
    #[arg(long)]
    interactive: bool,
}

#[derive(Args)]
struct FitArgs {
    /// Take the demonstration and primitive sections of this config.
    #[arg(long, required_unless_present = "demo", conflicts_with = "demo")]
    config: Option<PathBuf>,
    /// Or fit this demonstration file (MCAP or CSV) with the default settings.
    #[arg(long)]
    demo: Option<PathBuf>,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing output directory (one phasemp wrote, holding none
    /// of the inputs).
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct PlanArgs {
    /// The experiment config (TOML); its [plan] section sets the program.
    #[arg(long)]
    config: PathBuf,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing output directory (one phasemp wrote, holding none
    /// of the inputs).
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct DemoArgs {
    /// Output directory (created if missing; the four files in it are replaced).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Seed of the tremor (default: the demonstration config's, 2011).
    #[arg(long)]
    seed: Option<u64>,
    /// Arm model file (MJCF).
    #[arg(long, default_value = "data/biorob.xml", value_name = "FILE")]
    model: PathBuf,
    /// Demonstration settings (TOML: seed, rate_hz, samples, joint1_keyframes,
    /// address, coupling, tremor_rms, tremor_cutoff_hz; default the putt of docs/arm.md §3).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// MCAP topic of the joint angles.
    #[arg(long, default_value = "/joint_states")]
    topic: String,
}

#[derive(Args)]
struct SimulateArgs {
    /// Arm model file (MJCF).
    #[arg(long, default_value = "data/biorob.xml", value_name = "FILE")]
    model: PathBuf,
    /// The desired trajectory (.mcap or .csv; 4 joints, equally spaced samples).
    #[arg(long, value_name = "FILE")]
    input: PathBuf,
    /// The executed trajectory to write (.mcap or .csv), atomically.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// MCAP topic to read, and to write the link angles on.
    #[arg(long, default_value = "/joint_states")]
    topic: String,
    /// Joints of the input to track, in the arm's order (comma-separated; default all).
    #[arg(long, value_delimiter = ',')]
    joints: Vec<String>,
}

#[derive(Args)]
struct SweepArgs {
    /// The sweep file (TOML: base = "config.toml", [grid] and/or [[case]]).
    #[arg(long)]
    config: PathBuf,
    /// Sweep directory (default: runs/NAME for sweep file NAME.toml).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Cases run at once (default 1).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    jobs: u16,
    /// Rollout threads of each case (default: the cores shared among the jobs).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
    /// Print nothing but errors.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct CompareArgs {
    /// Run directories.
    #[arg(required = true, num_args = 1..)]
    runs: Vec<PathBuf>,
    /// The comparison figure (SVG) to write.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an existing figure (only an SVG file).
    #[arg(long)]
    force: bool,
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", chain(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

/// Exit code of usage and config errors.
const EXIT_USAGE: u8 = 2;
/// Exit code of run failures (unreadable or bad data files included).
const EXIT_FAILURE: u8 = 1;

/// The exit code of `e`: usage for what the user wrote (a command line, a
/// config or a sweep file), failure for what happened when it ran.
fn exit_code(e: &anyhow::Error) -> u8 {
    match (e.downcast_ref::<Error>(), e.downcast_ref::<ConfigError>()) {
        (Some(Error::Config(_) | Error::Usage(_) | Error::Sweep { .. }), _) | (None, Some(_)) => EXIT_USAGE,
        _ => EXIT_FAILURE,
    }
}

/// The error and its causes, skipping a cause its parent already quotes.
fn chain(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text = format!("{text}: {cause}");
        }
    }
    text
}

fn run() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Optimize(args) => optimize(args),
        Command::Fit(args) => fit(args),
        Command::Plan(args) => {
            let loaded = LoadedConfig::read(&args.config)?;
            let done = commands::plan(loaded, &args.out, args.force)?;
            let (t, p) = (done.planned.target(), &done.planned.plan);
            eprintln!(
                "planned joint {} ({}) through {} rad at {:.4} rad/s: achieved {} (error {:.3}%), T = {}; fitted theta: error {:.3}%, phase error {:.3}; written to {}",
                done.joint.0,
                done.joint.1,
                t.position,
                t.velocity[t.joint],
                p.achieved[0].map_or("no crossing".into(), |v| format!("{v:.4} rad/s")),
                100.0 * p.velocity_error,
                p.steps,
                100.0 * p.fit.velocity_error,
                p.fit.max_phase_error,
                args.out.display()
            );
            Ok(())
        }
        Command::Report { dir } => Ok(commands::report(&dir)?),
        Command::Compare(args) => compare(args),
        Command::Sweep(args) => sweep(args),
        Command::Convert { input, output, topic, joints } => {
            let options =
                trajectory::ReadOptions { topic: &topic, joints: &joints, time: Default::default() };
            let t = formats::read_with(&input, &options)?.trajectory;
            formats::write(&output, &topic, &t)?;
            eprintln!("{} samples of {} joints written to {}", t.len(), t.names.len(), output.display());
            Ok(())
        }
        Command::Demo(args) => demo(args),
        Command::Simulate(args) => {
            let ex = arm::simulate(&args.model, &args.input, &args.topic, &args.joints, &args.out)?;
            eprintln!(
                "the arm executed {} samples at {} Hz ({:.3} s){}; written to {}",
                ex.len(),
                ex.rate_hz,
                ex.time.last().copied().unwrap_or(0.0),
                flags_note(&ex.status),
                args.out.display()
            );
            Ok(())
        }
        Command::Check { config } => {
            // The setup of a run: every check `optimize` makes before its first
            // rollout (the demonstration, the fit, the target, the plant, the plan).
            let setup =
                phasemp_experiment::experiment::Setup::with_registry(LoadedConfig::read(&config)?, &kinds())?;
            setup.warnings.iter().for_each(|w| eprintln!("warning: {w}"));
            let demo = std::fs::canonicalize(&setup.demo.path).unwrap_or_else(|_| setup.demo.path.clone());
            let model = setup.plant.model_file().map(|m| m.path.as_path());
            print!("{}", setup.loaded.resolved_toml(&demo, model));
            Ok(())
        }
    }
}

/// The plant and task kinds the command runs: the library's and, built
/// with the `ros2` feature, the ROS 2 plant (`rollout.kind = "ros2"`);
/// without it, a config of that kind is an error that says how to build it.
fn kinds() -> Registry {
    #[cfg(feature = "ros2")]
    let kinds = phasemp_ros2::register(Registry::builtin());
    #[cfg(not(feature = "ros2"))]
    let kinds = Registry::builtin().with_plant(ROS2, without_ros2);
    kinds
}

/// `registry` with `task.kind = "measured"` asking on the terminal.
fn prompted(registry: Registry) -> Registry {
    use phasemp_experiment::task::measured;
    registry
        .with_task(measured::KIND, |context| measured::build_with_prompt(context, Box::new(prompt::Terminal)))
}

/// The ROS 2 plant's `rollout.kind`.
const ROS2: &str = "ros2";

/// The plant `ros2` in a command built without it.
#[cfg_attr(feature = "ros2", allow(dead_code))]
fn without_ros2(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    let message = format!(
        "is \"{ROS2}\", but this phasemp is built without the ROS 2 plant: build it with \
         `cargo build --release -p phasemp-cli --features ros2` (docs/robot.md)"
    );
    Err(context.loaded.error_at("rollout.kind", message).into())
}

fn optimize(args: OptimizeArgs) -> anyhow::Result<()> {
    let options = |out: PathBuf| RunOptions {
        out,
        threads: args.threads.map(usize::from),
        force: args.force,
        stop_after: args.stop_after,
        figures: Some(figures::draw_run),
        registry: if args.interactive { prompted(kinds()) } else { kinds() },
    };
    // The prompt's lines, not a bar drawn over them.
    let mut progress = match Progress::new(args.quiet) {
        Progress::Bar(_) if args.interactive => Progress::Lines,
        progress => progress,
    };
    let started = std::time::Instant::now();
    let finished = match (&args.resume, &args.config) {
        (Some(dir), _) => run::resume(dir, &options(dir.clone()), &mut progress)?,
        (None, Some(config)) => {
            let loaded = LoadedConfig::read(config)?;
            let out = args.out.clone().unwrap_or_else(|| default_out(&loaded, config));
            run::start(loaded, &options(out), &mut progress)?
        }
        (None, None) => unreachable!("clap requires --config or --resume"),
    };
    if !args.quiet {
        report_finish(&finished, started.elapsed());
    }
    match &finished {
        Finished::Complete { dir, summary } if !summary.degenerate.is_empty() => anyhow::bail!(
            "the run optimized nothing: {}; its directory {} is published so that you can look (summary.json lists this under \"degenerate\")",
            summary.degenerate.join("; "),
            dir.display()
        ),
        _ => Ok(()),
    }
}

fn sweep(args: SweepArgs) -> anyhow::Result<()> {
    use phasemp_experiment::sweep::{self, CaseOutcome};
    let plan = sweep::Sweep::read(&args.config)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(args.config.file_stem().unwrap_or_default()));
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(plan.cases.len() as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} cases, {elapsed} {msg}").expect("template"),
    );
    let options =
        RunOptions { threads: args.threads.map(usize::from), registry: kinds(), ..Default::default() };
    let started = std::time::Instant::now();
    let report = sweep::run(&plan, &out, usize::from(args.jobs), &options, &|case, outcome| {
        let what = match outcome {
            CaseOutcome::Skipped => "complete already".to_string(),
            CaseOutcome::Ran { wall, .. } => format!("done in {wall:.1} s"),
            CaseOutcome::Failed(e) => format!("FAILED: {e}"),
        };
        bar.inc(1);
        let failed = matches!(outcome, CaseOutcome::Failed(_));
        if !args.quiet && (!std::io::stderr().is_terminal() || failed) {
            bar.suspend(|| eprintln!("{}: {what}", case.name));
        }
    })?;
    bar.finish_and_clear();
    let svg = out.join("sweep.svg");
    figures::draw_sweep(&report.table, &svg)?;
    let failed = report.outcomes.iter().filter(|(_, o)| matches!(o, CaseOutcome::Failed(_))).count();
    if !args.quiet {
        eprintln!(
            "{} cases ({failed} failed) in {:.1} s: {} and {}",
            report.outcomes.len(),
            started.elapsed().as_secs_f64(),
            report.table.display(),
            svg.display()
        );
    }
    if failed > 0 {
        anyhow::bail!("{failed} of {} cases failed; see {}", report.outcomes.len(), report.table.display());
    }
    Ok(())
}

fn default_out(loaded: &LoadedConfig, config: &Path) -> PathBuf {
    match &loaded.config.output.dir {
        Some(dir) => loaded.resolve(dir),
        None => Path::new("runs").join(config.file_stem().unwrap_or_default()),
    }
}

fn report_finish(finished: &Finished, elapsed: std::time::Duration) {
    match finished {
        Finished::Complete { dir, summary } => {
            let o = &summary.optimized;
            let v = o.metrics.trajectory.crossing_velocity.as_ref().map(|v| v[summary.target.joint - 1]);
            let executed = if summary.executed_initial.is_some() { " (executed by the arm)" } else { "" };
            eprintln!(
                "done in {:.2} s: reward {:.4}, joint {} velocity at the crossing{executed} {} (target {:.4} rad/s, error {}); results in {}",
                elapsed.as_secs_f64(),
                o.metrics.reward,
                summary.target.joint,
                v.map_or("none (no crossing)".into(), |v| format!("{v:.4} rad/s")),
                summary.target.velocity[summary.target.joint - 1],
                o.target_error.map_or("-".into(), |e| format!("{:.2}%", 100.0 * e)),
                dir.display()
            );
            if let Some(error) = o.velocity_error {
                let error = error.map_or("-".into(), |e| format!("{:.2}%", 100.0 * e));
                eprintln!("  the whole crossing velocity (every joint) is {error} from its target");
            }
            for (i, t) in summary.targets.iter().enumerate() {
                let s = &t.target;
                eprintln!(
                    "  target {}: joint {} through {} rad at {} (target {:.4} rad/s, error {})",
                    i + 1,
                    s.joint,
                    s.position,
                    t.optimized_crossing_velocity
                        .as_ref()
                        .map_or("none (no crossing)".into(), |v| format!("{:.4} rad/s", v[s.joint - 1])),
                    s.velocity[s.joint - 1],
                    t.target_error.map_or("-".into(), |e| format!("{:.2}%", 100.0 * e)),
                );
            }
        }
        Finished::Stopped { work, done } => {
            eprintln!("stopped after {done} iterations; continue with --resume {}", work.display());
        }
    }
}

fn fit(args: FitArgs) -> anyhow::Result<()> {
    let loaded = match (&args.config, &args.demo) {
        (Some(config), _) => LoadedConfig::read(config)?,
        (None, Some(demo)) => {
            let text = format!("[demonstration]\npath = {}\n", toml_string(&std::path::absolute(demo)?));
            LoadedConfig::parse(Path::new("<--demo>"), text)?
        }
        (None, None) => unreachable!("clap requires --config or --demo"),
    };
    let fitted = commands::fit(&loaded, &args.out, args.force)?;
    eprintln!(
        "fitted {} basis functions to {} joints (rank {}, RMS residual {:.3e} rad); written to {}",
        loaded.config.primitive.n,
        fitted.joints,
        fitted.rank,
        fitted.rms_residual,
        args.out.display()
    );
    Ok(())
}

fn demo(args: DemoArgs) -> anyhow::Result<()> {
    let mut cfg = match &args.config {
        Some(path) => arm::read_demo_config(path)?,
        None => biorob_sim::DemoConfig::default(),
    };
    if let Some(seed) = args.seed {
        cfg.seed = seed;
    }
    let written = arm::demo(&args.out, &args.model, &cfg, args.config.as_deref(), &args.topic)?;
    eprintln!(
        "demonstration and original trajectory: {} samples at {} Hz, seed {}; tracking RMS error {} rad{}",
        written.samples,
        written.rate,
        cfg.seed,
        written.rms_error.map(|e| format!("{e:.4}")).join(" / "),
        if written.flagged { " (the tracker flagged saturation, a stop or a clamped angle)" } else { "" }
    );
    for f in &written.files {
        eprintln!("  {}", f.display());
    }
    Ok(())
}

fn flags_note(status: &biorob_sim::TrackStatus) -> &'static str {
    if status.non_finite {
        " (the state became non-finite: the output ends there)"
    } else if status.flagged() {
        " (flagged: torque saturation, a stop or range hit, or a clamped desired angle)"
    } else {
        ""
    }
}

fn toml_string(path: &Path) -> String {
    toml::Value::String(path.to_string_lossy().into_owned()).to_string()
}

fn compare(args: CompareArgs) -> anyhow::Result<()> {
    if let Some(out) = &args.out {
        commands::check_figure_out(out, args.force)?;
    }
    let summaries = args
        .runs
        .iter()
        .map(|d| summary::read(d).with_context(|| format!("reading run {}", d.display())))
        .collect::<anyhow::Result<Vec<_>>>()?;
    print!("{}", commands::comparison_table(&args.runs, &summaries));
    if let Some(out) = &args.out {
        commands::comparison_figure(&args.runs, out)?;
        eprintln!("figure written to {}", out.display());
    }
    Ok(())
}

/// Progress on stderr: a bar on a terminal, a line per iteration otherwise.
enum Progress {
    Bar(Option<ProgressBar>),
    Lines,
    Quiet,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        match (quiet, std::io::stderr().is_terminal()) {
            (true, _) => Progress::Quiet,
            (false, true) => Progress::Bar(None),
            (false, false) => Progress::Lines,
        }
    }
}

impl Observer for Progress {
    fn warning(&mut self, message: &str) {
        if !matches!(self, Progress::Quiet) {
            eprintln!("warning: {message}");
        }
    }

    fn warm_starting(&mut self) {
        if !matches!(self, Progress::Quiet) {
            eprintln!("warm start: correcting the convex plan on the rollouts...");
        }
    }

    fn warm_started(&mut self, record: &WarmRecord) {
        if !matches!(self, Progress::Quiet) {
            let w = &record.result;
            let asked: Vec<String> = std::iter::once(w.ratio)
                .chain(w.later_ratios.iter().copied())
                .map(|r| format!("x{r:.4}"))
                .collect();
            eprintln!(
                "warm start: {} rollouts, lambda {:.4}, joint velocity asked {}; crossing-velocity error {:.4} rad/s",
                w.rollouts,
                w.lambda,
                asked.join(", "),
                w.error
            );
        }
    }

    fn start(&mut self, done: usize, total: usize) {
        if let Progress::Bar(bar) = self {
            let b = ProgressBar::new(total as u64).with_position(done as u64);
            let style = ProgressStyle::with_template(
                "{bar:30} {pos}/{len} iterations  {msg}  [{elapsed_precise}, ETA {eta}]",
            )
            .expect("a valid template");
            b.set_style(style);
            *bar = Some(b);
        }
    }

    fn iteration(&mut self, record: &Record, done: usize, total: usize) {
        let s = &record.report.stats;
        let misses = record.report.no_crossing + record.report.non_finite + record.report.failed;
        let flagged = record.flags.as_ref().map_or(0, |f| f.get("flagged"));
        let text = format!(
            "mean reward {:.4} ± {:.4}, policy mean {:.4}, best {:.4}{}{}",
            s.mean_reward,
            s.std_reward,
            s.policy_mean_reward.unwrap_or(f64::NAN),
            s.best_reward,
            if misses > 0 { format!(", {misses} zero-reward rollouts") } else { String::new() },
            if flagged > 0 { format!(", {flagged} flagged by the arm") } else { String::new() }
        );
        match self {
            Progress::Bar(Some(bar)) => {
                bar.set_position(done as u64);
                bar.set_message(text);
            }
            Progress::Lines => eprintln!("iteration {done}/{total}: {text}"),
            _ => {}
        }
    }

    fn finish(&mut self) {
        if let Progress::Bar(Some(bar)) = self {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Built with or without the feature, the placeholder the command
    /// registers without it says how to build the plant in.
    #[test]
    fn a_ros2_config_without_the_ros2_plant_says_how_to_build_it() {
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/original_trajectory.mcap");
        let text =
            format!("[demonstration]\npath = {:?}\n[rollout]\nkind = \"ros2\"\n", data.display().to_string());
        let loaded = LoadedConfig::parse(Path::new("robot.toml"), text).unwrap();
        let registry = Registry::builtin().with_plant(ROS2, without_ros2);
        let e = phasemp_experiment::experiment::Setup::with_registry(loaded, &registry).err().unwrap();
        let message = e.to_string();
        assert!(message.contains("robot.toml:4:8: rollout.kind: is \"ros2\""), "{message}");
        assert!(message.contains("--features ros2"), "{message}");
    }
}
