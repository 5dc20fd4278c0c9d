//! The life of an output directory: phasemp removes or replaces only what
//! it made (its marker, `phasemp.json`), resumes only from a checkpoint it
//! wrote, and a lock whose process is gone is reported with the command
//! that clears it, never taken for a live run.

use crate::helpers::*;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};

/// Every file under `dir` with its content, to show that nothing changed.
fn contents(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut all = Vec::new();
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            all.extend(contents(&path));
        } else {
            all.push((path.clone(), fs::read(&path).unwrap()));
        }
    }
    all.sort();
    all
}

/// A user's directory `name` holding `files`.
fn user_dir(t: &Tmp, name: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = t.path(name);
    fs::create_dir_all(&dir).unwrap();
    for (file, text) in files {
        let path = dir.join(file);
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(path, text).unwrap();
    }
    dir
}

/// A short run's config.
fn short(t: &Tmp) -> PathBuf {
    let demo = t.csv_demo();
    t.config("e.toml", &demo, &few_iterations("multi_phase"))
}

/// A config whose run takes many seconds (it is killed, not awaited).
fn long(t: &Tmp) -> PathBuf {
    let demo = t.csv_demo();
    let extra =
        "[optimizer]\nmode = \"multi_phase\"\niterations = 100000\nsamples = 30\n[output]\nfigures = false\n";
    t.config("long.toml", &demo, extra)
}

/// A process of the binary, killed when dropped (a failing test leaves none behind).
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(args: &[&str]) -> Running {
    Running(Command::new(env!("CARGO_BIN_EXE_phasemp")).args(args).spawn().unwrap())
}

/// Waits until `path` exists.
fn wait_for(path: &Path) {
    let started = std::time::Instant::now();
    while !path.exists() {
        assert!(started.elapsed().as_secs() < 60, "{} never appeared", path.display());
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// The pid of a process that has ended.
fn dead_pid() -> u32 {
    let mut child = Command::new("true").spawn().unwrap();
    child.wait().unwrap();
    child.id()
}

#[test]
fn force_replaces_no_directory_phasemp_did_not_make() {
    let t = Tmp::new();
    let config = short(&t);
    for (command, lookalike) in
        [("optimize", "summary.json"), ("fit", "primitive.json"), ("plan", "plan.json")]
    {
        let u = user_dir(&t, &format!("u-{command}"), &[(lookalike, "{}"), ("notes.txt", "k")]);
        let before = contents(&u);
        let run = phasemp(&[command, "--config", s(&config), "--out", s(&u), "--force"]);
        run.fails(2, &format!("{} is not a phasemp output directory (it has no phasemp.json", s(&u)));
        assert!(run.stderr.contains(&format!("rm -r {}", s(&u))), "{}", run.stderr);
        assert_eq!(contents(&u), before, "{command} --force changed {}", u.display());
    }
    // What phasemp made is replaced, and only by the command that made it.
    let r = t.path("r");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet"]).success();
    let marker = json(&r.join("phasemp.json"));
    assert_eq!(marker["made_by"], "phasemp optimize");
    assert!(marker.get("checkpoints").is_none(), "a finished run's marker: {marker}");
    let run = phasemp(&["fit", "--config", s(&config), "--out", s(&r), "--force"]);
    run.fails(2, "was made by phasemp optimize, not by phasemp fit");
    assert!(r.join("summary.json").is_file());
    phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet", "--force"]).success();
    // A run directory without a marker (as a release without markers writes) is the user's to remove.
    fs::remove_file(r.join("phasemp.json")).unwrap();
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet", "--force"]);
    run.fails(2, "a phasemp release that writes no phasemp.json leaves its runs without one");
    assert!(r.join("summary.json").is_file());
}

#[test]
fn force_leaves_a_users_old_directory_alone() {
    let t = Tmp::new();
    let config = short(&t);
    let r = t.path("r");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet"]).success();
    let old = user_dir(&t, "r.old", &[("thesis.tex", "years of work")]);
    let (before, run_before) = (contents(&old), contents(&r));
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet", "--force"]);
    run.fails(2, &format!("{} is in the way (phasemp moves the directory it replaces there)", s(&old)));
    assert_eq!(contents(&old), before);
    assert_eq!(contents(&r), run_before);
    assert!(!t.path("r.partial").exists());
    // An `.old` phasemp left (a process killed while replacing) is its own.
    fs::remove_dir_all(&old).unwrap();
    fs::create_dir(&old).unwrap();
    fs::copy(r.join("phasemp.json"), old.join("phasemp.json")).unwrap();
    phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet", "--force"]).success();
    assert!(!old.exists() && r.join("summary.json").is_file());
}

#[test]
fn a_users_directory_named_like_a_working_directory_is_not_removed() {
    let t = Tmp::new();
    let config = short(&t);
    let x = t.path("x");
    let partial = user_dir(&t, "x.partial", &[("config.toml", "mine"), ("data.csv", "1,2")]);
    let before = contents(&partial);
    for force in [false, true] {
        let mut args = vec!["optimize", "--config", s(&config), "--out", s(&x), "--quiet"];
        args.extend(force.then_some("--force"));
        phasemp(&args).fails(2, &format!("{} is in the way", s(&partial)));
        assert_eq!(contents(&partial), before);
        for command in ["fit", "plan"] {
            let mut args = vec![command, "--config", s(&config), "--out", s(&x)];
            args.extend(force.then_some("--force"));
            phasemp(&args).fails(2, "is not a directory phasemp made (it has no phasemp.json");
            assert_eq!(contents(&partial), before, "{command} force={force}");
        }
    }
    let run = phasemp(&["optimize", "--resume", s(&x)]);
    run.fails(2, "is not a run's working directory phasemp made");
    assert_eq!(contents(&partial), before);
    assert!(!x.exists());
}

#[test]
fn a_sweep_writes_only_into_a_directory_a_sweep_made() {
    let t = Tmp::new();
    let config = short(&t);
    let sweep = t.file("sw.toml", format!("base = {:?}\n[grid]\n\"optimizer.seed\" = [1]\n", s(&config)));
    let d = user_dir(&t, "d", &[("cases/mine.toml", "x"), ("notes.txt", "k")]);
    let before = contents(&d);
    let run = phasemp(&["sweep", "--config", s(&sweep), "--out", s(&d), "--quiet"]);
    run.fails(2, &format!("{} is not a directory phasemp sweep made (it has no phasemp.json", s(&d)));
    assert_eq!(contents(&d), before);
    // A run directory is not a sweep's either.
    let r = t.path("r");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet"]).success();
    let run = phasemp(&["sweep", "--config", s(&sweep), "--out", s(&r), "--quiet"]);
    run.fails(2, "was made by phasemp optimize, not by phasemp sweep");
}

#[test]
fn compare_writes_only_an_svg_figure_outside_run_directories() {
    let t = Tmp::new();
    let config = short(&t);
    let r = t.path("r");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet"]).success();
    let summary = fs::read(r.join("summary.json")).unwrap();
    let run = phasemp(&["compare", s(&r), "--out", s(&r.join("summary.json"))]);
    run.fails(2, "give a name ending in .svg");
    let run = phasemp(&["compare", s(&r), "--out", s(&r.join("reward.svg")), "--force"]);
    run.fails(2, "is a directory phasemp optimize made, whose files are its own");
    assert_eq!(fs::read(r.join("summary.json")).unwrap(), summary);
    let figure = t.path("cmp.svg");
    phasemp(&["compare", s(&r), "--out", s(&figure)]).success();
    phasemp(&["compare", s(&r), "--out", s(&figure)]).fails(2, "already exists (pass --force to replace it)");
    phasemp(&["compare", s(&r), "--out", s(&figure), "--force"]).success();
    let text = t.file("notes.svg", "not a figure");
    let run = phasemp(&["compare", s(&r), "--out", s(&text), "--force"]);
    run.fails(2, "is not an SVG file; --force replaces only an SVG figure");
    assert_eq!(fs::read_to_string(&text).unwrap(), "not a figure");
}

/// A stopped run `r` of `config` (2 of its iterations), its working
/// directory returned.
fn stopped(config: &Path, r: &Path) -> PathBuf {
    phasemp(&["optimize", "--config", s(config), "--out", s(r), "--quiet", "--stop-after", "2"]).success();
    PathBuf::from(format!("{}.partial", s(r)))
}

#[test]
fn resume_refuses_an_edited_checkpoint() {
    let t = Tmp::new();
    let config = short(&t);
    let r = t.path("r");
    let partial = stopped(&config, &r);
    let path = partial.join("checkpoint.json");
    let original = fs::read_to_string(&path).unwrap();
    let refused = |why: &str| {
        let run = phasemp(&["optimize", "--resume", s(&r), "--quiet"]);
        run.fails(1, &format!("{}: is not the checkpoint this run wrote", s(&path)));
        assert!(!r.exists(), "{why}: a run was published");
    };
    // The first coordinate of the mean moved by 0.5, the rest of the file as it was.
    let at = original.find("\"mean\":").unwrap();
    let start = at + original[at..].find(|c: char| c == '-' || c.is_ascii_digit()).unwrap();
    let end = start + original[start..].find([',', ']']).unwrap();
    let mean: f64 = original[start..end].parse().unwrap();
    fs::write(&path, format!("{}{}{}", &original[..start], mean + 0.5, &original[end..])).unwrap();
    refused("the mean");
    // The config and the checkpoint's copy of it edited alike.
    let resolved = partial.join("config.toml");
    let config_text = fs::read_to_string(&resolved).unwrap();
    assert!(config_text.contains("samples = 12") && original.contains("samples = 12"));
    fs::write(&resolved, config_text.replace("samples = 12", "samples = 13")).unwrap();
    fs::write(&path, original.replace("samples = 12", "samples = 13")).unwrap();
    refused("the config");
    // Unedited, it resumes to the uninterrupted run.
    fs::write(&resolved, &config_text).unwrap();
    fs::write(&path, &original).unwrap();
    phasemp(&["optimize", "--resume", s(&r), "--quiet"]).success();
    let whole = t.path("whole");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&whole), "--quiet"]).success();
    for file in ["summary.json", "checkpoint.json", "phasemp.json"] {
        assert!(fs::read(whole.join(file)).unwrap() == fs::read(r.join(file)).unwrap(), "{file} differs");
    }
}

#[test]
fn a_sweep_whose_base_config_changed_does_not_reuse_old_results() {
    let t = Tmp::new();
    let config = short(&t);
    let sweep = t.file("sw.toml", format!("base = {:?}\n[grid]\n\"optimizer.seed\" = [1, 2]\n", s(&config)));
    let d = t.path("d");
    phasemp(&["sweep", "--config", s(&sweep), "--out", s(&d), "--quiet"]).success();
    // Case seed-2 interrupted: its run directory gone, a stopped run in its place.
    fs::remove_dir_all(d.join("seed-2")).unwrap();
    let case = d.join("cases/seed-2.toml");
    stopped(&case, &d.join("seed-2"));
    let before = contents(&d);
    let text = fs::read_to_string(&config).unwrap();
    fs::write(&config, text.replace("iterations = 6", "iterations = 7")).unwrap();
    let run = phasemp(&["sweep", "--config", s(&sweep), "--out", s(&d), "--quiet"]);
    run.fails(2, "the config of 2 cases changed since they ran in");
    for name in ["seed-1", "seed-2"] {
        assert!(run.stderr.contains(&format!("{name} (optimizer.iterations was 6, is 7)")), "{}", run.stderr);
    }
    assert_eq!(contents(&d), before, "nothing may change");
    // Back to the config they ran with: seed-1 is skipped, seed-2 resumed.
    fs::write(&config, text).unwrap();
    let run = phasemp(&["sweep", "--config", s(&sweep), "--out", s(&d)]);
    run.success();
    assert!(run.stderr.contains("seed-1: complete already"), "{}", run.stderr);
    assert!(d.join("seed-2/summary.json").is_file() && !d.join("seed-2.partial").exists());
}

#[test]
fn a_lock_whose_process_is_gone_is_reported_with_the_command_that_clears_it() {
    let t = Tmp::new();
    let config = short(&t);
    let r = t.path("r");
    // What a kill just after the lock is made leaves: the marker and the lock.
    let partial = stopped(&config, &r);
    for file in ["checkpoint.json", "records.jsonl", "config.toml"] {
        fs::remove_file(partial.join(file)).unwrap();
    }
    let pid = dead_pid();
    fs::write(partial.join("run.lock"), format!("{pid}\n")).unwrap();
    let stale = format!("names pid {pid}, which no longer holds it");
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet"]);
    run.fails(2, &stale);
    let clear = format!("phasemp optimize --config {} --out {} --force", s(&config), s(&r));
    assert!(run.stderr.contains(&clear), "{}", run.stderr);
    let run = phasemp(&["optimize", "--resume", s(&r), "--quiet"]);
    run.fails(2, "holds no checkpoint (the run was stopped before its first one)");
    assert!(run.stderr.contains("--force"), "{}", run.stderr);
    assert!(partial.join("phasemp.json").is_file(), "nothing is removed without --force");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet", "--force"]).success();
    assert!(r.join("summary.json").is_file() && !partial.exists());

    // A lock naming a live process that is not the run (pid 1) is stale too.
    let r2 = t.path("r2");
    let partial = stopped(&config, &r2);
    fs::write(partial.join("run.lock"), "1\n").unwrap();
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&r2), "--quiet"]);
    run.fails(2, "an interrupted run is in");
    assert!(run.stderr.contains("names pid 1, which no longer holds it"), "{}", run.stderr);
    assert!(!run.stderr.contains("in progress"), "{}", run.stderr);
    phasemp(&["optimize", "--resume", s(&r2), "--quiet"]).success();
    assert!(r2.join("summary.json").is_file() && !r2.join("run.lock").exists());
}

#[test]
fn a_live_run_is_refused_by_every_command_and_named() {
    let t = Tmp::new();
    let config = long(&t);
    let r = t.path("r");
    let mut running = spawn(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet"]);
    let child = &mut running.0;
    let partial = t.path("r.partial");
    wait_for(&partial.join("checkpoint.json"));
    let in_progress = format!("a run is in progress in {} (pid {})", s(&partial), child.id());
    for extra in [&[][..], &["--force"][..]] {
        let mut args = vec!["optimize", "--config", s(&config), "--out", s(&r), "--quiet"];
        args.extend(extra);
        phasemp(&args).fails(2, &in_progress);
    }
    phasemp(&["optimize", "--resume", s(&r), "--quiet"]).fails(2, &in_progress);
    assert!(child.try_wait().unwrap().is_none(), "the run was disturbed");
    child.kill().unwrap();
    child.wait().unwrap();
    // Killed: its lock is held by nobody, and --force clears the run.
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&r), "--quiet"]);
    run.fails(2, "an interrupted run is in");
    assert!(run.stderr.contains("which no longer holds it"), "{}", run.stderr);
}

#[test]
fn of_two_runs_started_at_once_one_runs_and_the_other_says_why_not() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let extra =
        "[optimizer]\nmode = \"multi_phase\"\niterations = 400\nsamples = 30\n[output]\nfigures = false\n";
    let config = t.config("e.toml", &demo, extra);
    let r = t.path("r");
    let args = ["optimize", "--config", s(&config), "--out", s(&r), "--quiet"];
    let spawn_quiet = || {
        Command::new(env!("CARGO_BIN_EXE_phasemp"))
            .args(args)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn_quiet(), spawn_quiet());
    let outputs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
    let codes: Vec<_> = outputs.iter().map(|o| o.status.code()).collect();
    assert!(codes.contains(&Some(0)) && codes.contains(&Some(2)), "{codes:?}");
    let loser = outputs.iter().find(|o| o.status.code() == Some(2)).unwrap();
    let stderr = String::from_utf8_lossy(&loser.stderr);
    let partial = t.path("r.partial");
    let said = [
        format!("another run is starting in {}", s(&partial)),
        format!("a run is in progress in {}", s(&partial)),
    ];
    assert!(said.iter().any(|m| stderr.contains(m.as_str())), "{stderr}");
    assert!(!stderr.contains("os error"), "{stderr}");
    assert!(r.join("summary.json").is_file() && !partial.exists());
}

#[test]
fn two_sweeps_into_one_directory_exclude_each_other() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let base =
        t.config("base.toml", &demo, "[optimizer]\nmode = \"multi_phase\"\niterations = 100\nsamples = 20\n");
    let sweep = t.file("sw.toml", format!("base = {:?}\n[grid]\n\"optimizer.seed\" = [1, 2]\n", s(&base)));
    let d = t.path("d");
    let args = ["sweep", "--config", s(&sweep), "--out", s(&d), "--quiet"];
    let spawn_quiet = || {
        Command::new(env!("CARGO_BIN_EXE_phasemp"))
            .args(args)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn_quiet(), spawn_quiet());
    let outputs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
    let codes: Vec<_> = outputs.iter().map(|o| o.status.code()).collect();
    assert!(codes.contains(&Some(0)) && codes.contains(&Some(2)), "{codes:?}");
    let loser = outputs.iter().find(|o| o.status.code() == Some(2)).unwrap();
    let stderr = String::from_utf8_lossy(&loser.stderr);
    let said =
        [format!("another sweep is running in {}", s(&d)), format!("another sweep is starting in {}", s(&d))];
    assert!(said.iter().any(|m| stderr.contains(m.as_str())), "{stderr}");
    assert!(!stderr.contains("os error"), "{stderr}");
    for case in ["seed-1", "seed-2"] {
        assert!(d.join(case).join("summary.json").is_file(), "{case}");
        assert!(!d.join(format!("{case}.partial")).exists(), "{case}.partial left behind");
    }
    assert!(!d.join("sweep.lock").exists());
}
