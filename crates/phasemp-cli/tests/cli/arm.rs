//! The simulated arm end to end: `demo`, `simulate`, and `optimize` with
//! `rollout.kind = "arm"` on a short putt.

use crate::helpers::*;
use phasemp_experiment::formats;
use phasemp_experiment::trajectory::Trajectory;
use std::fs;
use std::path::{Path, PathBuf};

/// A 2.5 s putt (1201 samples at 480 Hz): hold, backswing to -0.35 rad,
/// downswing through 0.1 rad to 0.4 rad, return. Arm rollouts of it stop
/// after about 1.5 s of simulated time.
const SHORT_PUTT: &str = "samples = 1201
joint1_keyframes = [[0.0, 0.0], [0.3, 0.0], [1.0, -0.35], [1.1, -0.35], [1.7, 0.4], [2.0, 0.4], [2.5, 0.0]]
";

const DEMO_FILES: [&str; 4] =
    ["demonstration.mcap", "demonstration.csv", "original_trajectory.mcap", "original_trajectory.csv"];

/// `phasemp demo` of the short putt into `dir`.
fn short_demo(t: &Tmp, dir: &str) -> PathBuf {
    let settings = t.file("short_putt.toml", SHORT_PUTT);
    let out = t.path(dir);
    phasemp(&["demo", "--out", s(&out), "--model", s(&model_file()), "--config", s(&settings)]).success();
    out
}

fn read(path: &Path, topic: &str) -> Trajectory {
    formats::read(path, topic).unwrap()
}

#[test]
fn demo_regenerates_byte_identical_files() {
    let t = Tmp::new();
    let (a, b) = (t.path("a"), t.path("b"));
    for out in [&a, &b] {
        phasemp(&["demo", "--out", s(out), "--model", s(&model_file())]).success();
    }
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
    for f in DEMO_FILES {
        let bytes = fs::read(a.join(f)).unwrap();
        assert!(bytes == fs::read(b.join(f)).unwrap(), "{f} differs between two runs");
        assert!(bytes == fs::read(shipped.join(f)).unwrap(), "data/{f} is not `phasemp demo --out data/`");
    }
    // docs/arm.md §3: 5959 samples at 480 Hz; joint 1 of the executed original
    // passes 0.1 rad on the downswing, after the demonstration does.
    let demo = read(&a.join("demonstration.mcap"), "/joint_states");
    let original = read(&a.join("original_trajectory.mcap"), "/joint_states");
    let motor = read(&a.join("original_trajectory.mcap"), "/motor_states");
    assert_eq!(demo.names, ["joint1", "joint2", "joint3", "joint4"]);
    for tr in [&demo, &original, &motor] {
        assert_eq!(tr.len(), 5959);
        assert!((tr.rate(&a).unwrap() - 480.0).abs() < 1e-6);
    }
    assert_eq!(read(&a.join("original_trajectory.csv"), "").positions, original.positions);
    assert_eq!(read(&a.join("demonstration.csv"), "").positions, demo.positions);
    let cross = |tr: &Trajectory| {
        phasemp_core::crossing::first_crossing(&tr.positions, 1.0 / 480.0, 0, 0.1).unwrap().unwrap()
    };
    let (cd, co) = (cross(&demo), cross(&original));
    assert!(co.time > cd.time && co.time < cd.time + 0.1, "{} vs {}", co.time, cd.time);
    assert!(co.time > 6.4 && co.time < 7.6);
    // The motors lead the links by the spring deflection holding the arm up.
    let deflection = (&motor.positions - &original.positions).abs().max();
    assert!(deflection > 1e-3 && deflection < 0.6, "spring deflection {deflection}");
    // Another seed gives another tremor.
    let c = t.path("c");
    phasemp(&["demo", "--out", s(&c), "--model", s(&model_file()), "--seed", "7"]).success();
    assert!(fs::read(c.join("demonstration.csv")).unwrap() != fs::read(a.join("demonstration.csv")).unwrap());
}

#[test]
fn demo_and_simulate_bad_input() {
    let t = Tmp::new();
    let out = t.path("out");
    let missing = t.path("none.xml");
    phasemp(&["demo", "--out", s(&out), "--model", s(&missing)]).fails(1, s(&missing));
    assert!(!out.exists(), "a failed demo left its output directory");
    let settings = t.file("d.toml", "samples = 100\nsampels = 3\n");
    phasemp(&["demo", "--out", s(&out), "--model", s(&model_file()), "--config", s(&settings)])
        .fails(2, "d.toml:2:1: unknown field `sampels`");
    let settings = t.file("d.toml", "tremor_cutoff_hz = 1000.0\n");
    phasemp(&["demo", "--out", s(&out), "--model", s(&model_file()), "--config", s(&settings)])
        .fails(2, "tremor_cutoff_hz");
    assert!(!out.exists());
    // A size beyond its bound is refused before anything is allocated.
    let settings = t.file("d.toml", "samples = 1000000000\n");
    phasemp(&["demo", "--out", s(&out), "--model", s(&model_file()), "--config", s(&settings)])
        .fails(2, "samples from 2 to 1000000, got 1000000000");
    assert!(!out.exists());
    // So is a rate whose tremor burn-in (2 s at that rate) would be huge.
    let settings = t.file("d.toml", "rate_hz = 1e12\n");
    phasemp(&["demo", "--out", s(&out), "--model", s(&model_file()), "--config", s(&settings)])
        .fails(2, "rate_hz is 1000000000000, expected at most 500000 Hz");
    assert!(!out.exists());
    let putt = t.csv_demo();
    let target = t.path("x.mcap");
    let run = phasemp(&[
        "simulate",
        "--model",
        s(&model_file()),
        "--input",
        s(&putt),
        "--out",
        s(&target),
        "--joints",
        "j1,j2,j3",
    ]);
    run.fails(2, "3 joints (j1, j2, j3), but the arm has 4");
    let corrupt = t.file("arm.xml", "<mujoco");
    let run = phasemp(&["simulate", "--model", s(&corrupt), "--input", s(&putt), "--out", s(&target)]);
    run.fails(1, s(&corrupt));
    assert!(!target.exists());
}

#[test]
fn simulate_tracks_a_file_like_the_demo_does() {
    let t = Tmp::new();
    let data = short_demo(&t, "data");
    let out = t.path("executed.mcap");
    let input = data.join("demonstration.csv");
    let run = phasemp(&["simulate", "--model", s(&model_file()), "--input", s(&input), "--out", s(&out)]);
    run.success();
    let link = read(&out, "/joint_states");
    let motor = read(&out, "/motor_states");
    let original = read(&data.join("original_trajectory.csv"), "");
    assert_eq!(link.len(), 1201);
    assert_eq!(motor.len(), 1201);
    let worst = (&link.positions - &original.positions).abs().max();
    assert!(worst < 1e-6, "simulate and demo tracked the same putt {worst} rad apart");
    assert!((&motor.positions - &link.positions).abs().max() > 1e-4);
}

fn arm_config(t: &Tmp, name: &str, demo: &Path, model: &Path, extra: &str) -> PathBuf {
    let text = format!(
        "[demonstration]\npath = {:?}\n[optimizer]\niterations = 2\nsamples = 4\n[optimizer.variance]\nt = 2000.0\nlambda = 0.01\n[target]\nratio = 1.5\n[rollout]\nkind = \"arm\"\nmodel = {:?}\n{extra}",
        s(demo),
        s(model)
    );
    t.file(name, text)
}

#[test]
fn arm_optimize_writes_executed_trajectories_and_resumes_bit_identically() {
    let t = Tmp::new();
    let data = short_demo(&t, "data");
    let recording = data.join("original_trajectory.mcap");
    let model = t.path("arm.xml");
    fs::copy(model_file(), &model).unwrap();
    let config = arm_config(&t, "e.toml", &recording, &model, "");
    let whole = t.path("whole");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&whole), "--quiet", "--threads", "2"]).success();

    for f in [
        "config.toml",
        "summary.json",
        "history.csv",
        "checkpoint.json",
        "original.csv",
        "original.mcap",
        "optimized.csv",
        "optimized.mcap",
        "phase.csv",
        "executed_optimized.csv",
        "executed_optimized.mcap",
        "executed_initial.csv",
        "executed_initial.mcap",
        "trajectories.svg",
        "velocities.svg",
        "phase.svg",
        "reward.svg",
    ] {
        assert!(whole.join(f).is_file(), "{f} missing");
    }
    let summary = json(&whole.join("summary.json"));
    assert_eq!(summary["rollout"], "arm");
    assert!(summary["measured_on"]["optimized"].as_str().unwrap().contains("executed by the arm"));
    assert!(summary["measured_on"]["original"].as_str().unwrap().contains("recording"));
    // The target is measured on the recording at 480 Hz (docs/method.md §2.5).
    let original = read(&recording, "/joint_states");
    let dt = 1.0 / 480.0;
    let cross = |tr: &Trajectory| phasemp_core::crossing::first_crossing(&tr.positions, dt, 0, 0.1).unwrap();
    let v_orig = cross(&original).unwrap().velocity;
    let target = f64s(&summary["target"]["velocity"]);
    assert_eq!(target[0], 1.5 * v_orig[0]);
    assert_eq!(target[1..], v_orig.as_slice()[1..]);
    // The optimized metrics are those of the executed trajectory at 480 Hz.
    let executed = read(&whole.join("executed_optimized.mcap"), "/joint_states");
    assert_eq!(read(&whole.join("executed_optimized.csv"), "").positions, executed.positions);
    assert!((executed.rate(&whole).unwrap() - 480.0).abs() < 1e-6);
    let motor = read(&whole.join("executed_optimized.mcap"), "/motor_states");
    assert_eq!(motor.len(), executed.len());
    let c = cross(&executed).expect("the executed optimum crosses");
    assert_eq!(f64s(&summary["optimized"]["crossing_velocity"]), c.velocity.as_slice());
    let duration = summary["optimized"]["duration"].as_f64().unwrap();
    assert!((duration - (executed.len() - 1) as f64 * dt).abs() < 1e-9);
    let initial = read(&whole.join("executed_initial.csv"), "");
    let c0 = cross(&initial).expect("mu_0 executed crosses");
    assert_eq!(f64s(&summary["executed_initial"]["crossing_velocity"]), c0.velocity.as_slice());
    assert!(summary["arm_flags"]["tracked"].as_u64().unwrap() >= 10);
    let figure = fs::read_to_string(whole.join("trajectories.svg")).unwrap();
    assert!(figure.contains("optimized, as executed"), "the figure lacks the executed optimum");
    let history = fs::read_to_string(whole.join("history.csv")).unwrap();
    assert!(history.lines().next().unwrap().contains(",arm_flagged,"), "{history}");
    assert_eq!(history.lines().count(), 3);
    // The early-stopped rollout of mu_0 (iteration 1's policy mean) and its
    // full execution cross alike: the same reward, bit for bit.
    let header: Vec<&str> = history.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "policy_mean_reward").unwrap();
    let first: Vec<&str> = history.lines().nth(1).unwrap().split(',').collect();
    let stopped_reward: f64 = first[column].parse().unwrap();
    assert_eq!(summary["executed_initial"]["reward"].as_f64().unwrap(), stopped_reward);

    // Stopped after one iteration on one thread, resumed on one: the same run.
    let parts = t.path("parts");
    let stopped = phasemp(&[
        "optimize",
        "--config",
        s(&config),
        "--out",
        s(&parts),
        "--threads",
        "1",
        "--stop-after",
        "1",
    ]);
    stopped.success();
    assert!(stopped.stderr.contains("stopped after 1 iterations"), "{}", stopped.stderr);
    // A changed model is refused.
    let xml = fs::read_to_string(&model).unwrap();
    fs::write(&model, format!("{xml}\n<!-- edited -->\n")).unwrap();
    phasemp(&["optimize", "--resume", s(&parts), "--quiet"]).fails(1, "the model changed");
    fs::write(&model, xml).unwrap();
    phasemp(&["optimize", "--resume", s(&parts), "--quiet", "--threads", "1"]).success();
    for f in [
        "summary.json",
        "history.csv",
        "checkpoint.json",
        "optimized.mcap",
        "executed_optimized.csv",
        "executed_optimized.mcap",
        "executed_initial.mcap",
    ] {
        assert!(fs::read(whole.join(f)).unwrap() == fs::read(parts.join(f)).unwrap(), "{f} differs");
    }
}

/// The convex warm start's claim on the shipped Sec. V-B double-velocity
/// target: RWR started from the plan corrected on the arm reaches, after
/// k iterations, a mean reward at least as high as RWR from the paper's
/// initialization after 4k, with the same 30 samples per iteration, and the
/// warm start spends fewer rollouts than one iteration. Checked at k = 2
/// on the shipped experiments' runs (the shipped configs run k = 5 against
/// 20: 0.775 against 0.714).
#[test]
fn warm_start_on_the_arm_matches_paper_init_in_a_quarter_of_the_iterations() {
    let runs = crate::golden::shipped_runs();
    let (paper, warm) = (&runs["v_b_double"], &runs["v_b_double_convex"]);
    let (sp, sw) = (json(&paper.join("summary.json")), json(&warm.join("summary.json")));
    assert_eq!((sp["iterations"].as_u64(), sp["samples"].as_u64()), (Some(8), Some(30)));
    assert_eq!((sw["iterations"].as_u64(), sw["samples"].as_u64()), (Some(2), Some(30)));
    let (r_paper, r_warm) = (crate::mean_reward(paper, 8), crate::mean_reward(warm, 2));
    assert!(
        r_warm >= r_paper,
        "mean reward: warm start after 2 iterations {r_warm}, paper after 8 {r_paper}"
    );
    // ... at less than half the rollouts, the warm start's included (each
    // iteration runs its 30 samples and the policy mean). How many rounds
    // the correction takes moves with the 480 Hz sample the crossing
    // velocity is measured at: 25 to 37 rollouts on arms within 7 µrad.
    let rollouts = sw["initialization"]["warm_start"]["rollouts"].as_u64().unwrap();
    let (warm_total, paper_total) = (rollouts + 2 * 31, 8 * 31);
    assert!(2 * warm_total < paper_total, "the warm start took {rollouts} rollouts, {warm_total} in all");
    assert_eq!(sw["target"], sp["target"]);
}

#[test]
fn arm_runs_keep_the_motor_topic_for_the_motors() {
    let t = Tmp::new();
    let data = short_demo(&t, "data");
    let recording = data.join("original_trajectory.mcap");
    let config = arm_config(&t, "e.toml", &recording, &model_file(), "[output]\ntopic = \"/motor_states\"\n");
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("run")), "--quiet"]);
    run.fails(2, "e.toml:15:9: output.topic: /motor_states carries the motor angles of arm runs");
    assert!(!t.path("run").exists() && !t.path("run.partial").exists());
}

/// Every file of the run directory `dir`, by name.
fn files_of(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| (e.file_name().into_string().unwrap(), fs::read(e.path()).unwrap()))
        .collect();
    files.sort();
    files
}

/// A column of `history.csv` in `dir`, one value per iteration.
fn history_column(dir: &Path, name: &str) -> Vec<f64> {
    let history = fs::read_to_string(dir.join("history.csv")).unwrap();
    let mut lines = history.lines();
    let column = lines.next().unwrap().split(',').position(|h| h == name).unwrap();
    lines.map(|l| l.split(',').nth(column).unwrap().parse().unwrap()).collect()
}

/// An arm run on one thread saves every rollout it finishes in its
/// checkpoint: killed (SIGKILL) mid-iteration, it resumes at the next
/// rollout and is, file for file, the uninterrupted run (on two threads,
/// which saves none). The finished rollouts are read back, not executed
/// again: a resume from the same checkpoint with one saved reward changed
/// (its digest recorded as the run's) learns from the changed reward.
#[test]
fn an_arm_run_killed_mid_iteration_resumes_at_the_next_rollout_bit_for_bit() {
    let t = Tmp::new();
    let data = short_demo(&t, "data");
    let recording = data.join("original_trajectory.mcap");
    let config = arm_config(&t, "e.toml", &recording, &model_file(), "[output]\nfigures = false\n");
    let (whole, killed, forged) = (t.path("whole"), t.path("killed"), t.path("forged"));
    phasemp(&["optimize", "--config", s(&config), "--out", s(&whole), "--quiet", "--threads", "2"]).success();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_phasemp"))
        .args(["optimize", "--config", s(&config), "--out", s(&killed), "--quiet", "--threads", "1"])
        .spawn()
        .unwrap();
    let work = t.path("killed.partial");
    let saved = |dir: &Path| {
        let text = fs::read_to_string(dir.join("checkpoint.json")).unwrap_or_default();
        let checkpoint: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        checkpoint["rollouts"].as_array().map_or(0, Vec::len)
    };
    let started = std::time::Instant::now();
    while saved(&work) < 2 {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before two rollouts were saved");
        assert!(started.elapsed().as_secs() < 120, "no rollout was saved");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!killed.exists(), "the run finished before it could be killed");
    let checkpoint = json(&work.join("checkpoint.json"));
    let (iteration, rollouts) = (checkpoint["rwr"]["iteration"].as_u64().unwrap() as usize, saved(&work));
    assert!((2..5).contains(&rollouts), "{rollouts} of the iteration's 5 rollouts saved at the kill");
    // The same checkpoint, its first saved reward changed.
    let forged_work = t.path("forged.partial");
    fs::create_dir(&forged_work).unwrap();
    for (name, bytes) in files_of(&work) {
        fs::write(forged_work.join(name), bytes).unwrap();
    }
    use phasemp_experiment::{atomic::Durability, rundir};
    let forge = |edit: &dyn Fn(&mut serde_json::Value), record: bool| {
        let mut edited = checkpoint.clone();
        edit(&mut edited);
        let bytes = serde_json::to_vec(&edited).unwrap();
        if record {
            rundir::record_checkpoint(&forged_work, &bytes, Durability::Unsynced).unwrap();
        }
        fs::write(forged_work.join("checkpoint.json"), &bytes).unwrap();
    };
    // A saved rollout edited is refused by the digests, like any checkpoint.
    let other_theta = |c: &mut serde_json::Value| c["rollouts"][1]["theta"] = "0123456789abcdef".into();
    forge(&other_theta, false);
    let resume = ["optimize", "--resume", s(&forged), "--quiet", "--threads", "1"];
    phasemp(&resume).fails(1, "is not the checkpoint this run wrote");
    // One whose theta the optimizer does not ask for is refused, naming it.
    forge(&other_theta, true);
    let says =
        format!("rollout 2 of iteration {} was saved for a theta (digest 0123456789abcdef)", iteration + 1);
    phasemp(&resume).fails(1, &says);
    let reward = checkpoint["rollouts"][0]["outcome"]["reward"].as_f64().unwrap();
    forge(&|c| c["rollouts"][0]["outcome"]["reward"] = serde_json::json!(reward + 0.25), true);

    phasemp(&["optimize", "--resume", s(&killed), "--quiet", "--threads", "1"]).success();
    let (a, b) = (files_of(&whole), files_of(&killed));
    assert_eq!(a.iter().map(|f| &f.0).collect::<Vec<_>>(), b.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs from the uninterrupted run's");
    }
    phasemp(&["optimize", "--resume", s(&forged), "--quiet", "--threads", "1"]).success();
    let (before, after) = (history_column(&whole, "mean_reward"), history_column(&forged, "mean_reward"));
    assert_eq!(before[..iteration], after[..iteration], "the iterations before the kill are the records'");
    // The mean reward of the 4 samples moves by a quarter of the change.
    let moved = after[iteration] - before[iteration];
    assert!((moved - 0.25 / 4.0).abs() < 1e-12, "the saved reward was not read back: moved by {moved}");
}
