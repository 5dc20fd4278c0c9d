//! End-to-end tests: the `phasemp` binary on demonstrations the tests
//! generate (the docs/arm.md §3 putt under ideal tracking).

mod helpers;

use helpers::*;
use std::fs;

#[test]
fn v_a_multi_phase_reaches_the_joint_1_target_within_2_percent() {
    let t = Tmp::new();
    let demo = t.mcap_demo();
    // On the reproduction the optimizer can meet every joint's target; on
    // the recording (the default, see the test below) joints 2-4 ask for
    // velocities the smoothed primitive does not reach, and the reward
    // trades some of joint 1's accuracy for theirs.
    let extra = "[optimizer]\nmode = \"multi_phase\"\n[target]\nreference = \"reproduction\"\n";
    let config = t.config("va.toml", &demo, extra);
    let out = t.path("runs/va");
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]);
    run.success();
    assert!(run.stderr.is_empty(), "--quiet printed: {}", run.stderr);
    let summary = json(&out.join("summary.json"));
    let target = f64s(&summary["target"]["velocity"]);
    let original = f64s(&summary["original"]["crossing_velocity"]);
    let optimized = f64s(&summary["optimized"]["crossing_velocity"]);
    // The target doubles joint 1 and keeps the others.
    assert_eq!(target[0], 2.0 * original[0]);
    assert_eq!(&target[1..], &original[1..]);
    // The original crossing is the demonstration's downswing through 0.1 rad
    // (the fit smooths the speed, not the timing, of the 1.2 s downswing).
    let analytic = putt_crossing_time(0.1);
    let time = summary["original"]["crossing_time"].as_f64().unwrap();
    assert!(
        (time - analytic).abs() < 0.05,
        "original crosses at {time} s, the demonstration at {analytic} s"
    );
    let error = (optimized[0] - target[0]).abs() / target[0];
    assert!(error < 0.02, "joint 1 crosses at {} rad/s, target {}", optimized[0], target[0]);
    for file in
        ["config.toml", "history.csv", "original.csv", "original.mcap", "optimized.csv", "optimized.mcap"]
    {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    for fig in ["trajectories.svg", "velocities.svg", "phase.svg", "reward.svg"] {
        assert!(fs::read_to_string(out.join(fig)).unwrap().contains("<svg"), "{fig} is not an SVG");
    }
    // The figures show what the run measured: the original crossing (found
    // here by the rule of docs/method.md §2.5 on the demonstration), every
    // joint's target velocity, and one iteration per reward point.
    let q = putt();
    let i = (0..SAMPLES - 1).find(|&i| (q[(i, 0)] - 0.1) * (q[(i + 1, 0)] - 0.1) <= 0.0).unwrap();
    let figure = |name: &str| fs::read_to_string(out.join(name)).unwrap();
    let crossed = format!("original crossing at {:.3} s", i as f64 / RATE);
    assert!(figure("trajectories.svg").contains(&crossed), "trajectories.svg lacks {crossed:?}");
    let velocities = figure("velocities.svg");
    for v in &target {
        assert!(velocities.contains(&format!("target {v:.3}")), "velocities.svg lacks the target {v:.3}");
    }
    for panel in ["joint 1 (j1) velocity", "joint 4 (j4) velocity"] {
        assert!(velocities.contains(panel), "velocities.svg lacks the panel {panel:?}");
    }
    assert!(figure("phase.svg").contains("phase before and after (multi_phase)"));
    assert_eq!(fs::read_to_string(out.join("history.csv")).unwrap().lines().count(), 101);
    assert!(!out.with_extension("partial").exists());
}

/// The target's original velocity is measured on the recording at its own
/// rate by default, on the reproduction on request, and the summary reports
/// both.
#[test]
fn the_target_is_twice_the_recorded_velocity_unless_the_reproduction_is_asked_for() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    // The recording's crossing by the rule of docs/method.md §2.5, by hand.
    let q = putt();
    let i = (0..SAMPLES - 1).find(|&i| (q[(i, 0)] - 0.1) * (q[(i + 1, 0)] - 0.1) <= 0.0).unwrap();
    let recorded: Vec<f64> = (0..4).map(|d| (q[(i + 1, d)] - q[(i, d)]) * RATE).collect();
    let mut targets = Vec::new();
    for reference in ["", "[target]\nreference = \"reproduction\"\n"] {
        let config = t.config("e.toml", &demo, &format!("{}{reference}", few_iterations("multi_phase")));
        let out = t.path(&format!("run{}", targets.len()));
        phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
        let summary = json(&out.join("summary.json"));
        let original = &summary["target"]["original_velocity"];
        assert_eq!(f64s(&original["recording"]), recorded);
        let reproduction = f64s(&original["reproduction"]);
        // The paper's basis smooths the 1.2 s downswing: a warning says so
        // and names a finer basis.
        assert!(reproduction[0] < 0.95 * recorded[0], "{reproduction:?} against {recorded:?}");
        let warning = summary["warnings"][0].as_str().unwrap();
        assert!(warning.contains("primitive.n = "), "{warning}");
        targets.push(f64s(&summary["target"]["velocity"]));
        let basis = if reference.is_empty() { &recorded } else { &reproduction };
        assert_eq!(targets.last().unwrap()[0], 2.0 * basis[0]);
        assert_eq!(&targets.last().unwrap()[1..], &basis[1..]);
        assert_eq!(
            summary["target"]["reference"],
            if reference.is_empty() { "recording" } else { "reproduction" }
        );
    }
    assert_ne!(targets[0], targets[1]);
    // The basis the warning names does reproduce the recorded velocity.
    let summary = json(&t.path("run0/summary.json"));
    let warning = summary["warnings"][0].as_str().unwrap();
    let advice = warning.split("; ").last().unwrap();
    let words: Vec<&str> = advice.split_whitespace().collect();
    let (n, variance) = (words[2], words[6]);
    let extra = format!("{}[primitive]\nn = {n}\nvariance = {variance}\n", few_iterations("multi_phase"));
    let config = t.config("finer.toml", &demo, &extra);
    phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("finer")), "--quiet"]).success();
    let summary = json(&t.path("finer/summary.json"));
    assert!(summary.get("warnings").is_none(), "{advice}: {}", summary["warnings"]);
}

#[test]
fn optimized_trajectory_files_are_at_the_robot_rate_and_agree() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("va.toml", &demo, &few_iterations("multi_phase"));
    let out = t.path("run");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    let csv = phasemp_experiment::formats::read(&out.join("optimized.csv"), "/joint_states").unwrap();
    let mcap = phasemp_experiment::formats::read(&out.join("optimized.mcap"), "/joint_states").unwrap();
    assert_eq!(csv.names, ["j1", "j2", "j3", "j4"]);
    assert_eq!(csv.positions, mcap.positions);
    assert!((csv.rate(&out).unwrap() - RATE).abs() < 1e-6);
    let summary = json(&out.join("summary.json"));
    let duration = summary["optimized"]["duration"].as_f64().unwrap();
    assert!((csv.times.last().unwrap() - duration).abs() <= 1.0 / RATE);
    let original = phasemp_experiment::formats::read(&out.join("original.mcap"), "/joint_states").unwrap();
    assert_eq!(original.len(), SAMPLES);
}

#[test]
fn resumed_run_equals_an_uninterrupted_one_whatever_the_threads() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("e.toml", &demo, &few_iterations("multi_phase"));
    let (whole, parts) = (t.path("whole"), t.path("parts"));
    phasemp(&["optimize", "--config", s(&config), "--out", s(&whole), "--quiet", "--threads", "2"]).success();
    let stopped = phasemp(&[
        "optimize",
        "--config",
        s(&config),
        "--out",
        s(&parts),
        "--threads",
        "1",
        "--stop-after",
        "4",
    ]);
    stopped.success();
    assert!(stopped.stderr.contains("stopped after 4 iterations"), "{}", stopped.stderr);
    assert!(!parts.exists(), "an unfinished run must not have its final directory");
    let partial = t.path("parts.partial");
    let records = fs::read_to_string(partial.join("records.jsonl")).unwrap();
    assert_eq!(records.lines().count(), 4);
    assert_eq!(json(&partial.join("checkpoint.json"))["rwr"]["iteration"], 4);
    let resolved = partial.join("config.toml");
    let text = fs::read_to_string(&resolved).unwrap();
    // Any edit of the resolved config is refused, naming the first changed
    // key, not only the ones the optimizer's state would notice.
    for (from, to, says) in [
        ("samples = 12", "samples = 13", "optimizer.samples was 12, is 13"),
        ("ratio = 2.0", "ratio = 2.5", "target.ratio was 2.0, is 2.5"),
        ("beta = 10.0", "beta = 12.0", "task.beta was 10.0, is 12.0"),
        ("n = 20", "n = 21", "primitive.n was 20, is 21"),
    ] {
        assert!(text.contains(from), "{from} not in the resolved config");
        fs::write(&resolved, text.replace(from, to)).unwrap();
        let run = phasemp(&["optimize", "--resume", s(&parts)]);
        run.fails(1, &format!("the config changed since the run started ({says}); start a new run"));
    }
    // Formatting alone is no change.
    fs::write(&resolved, format!("# reformatted\n{}", text.replace(" = ", "   =   "))).unwrap();
    phasemp(&["optimize", "--resume", s(&parts), "--quiet", "--stop-after", "4"]).success();
    fs::write(&resolved, text).unwrap();
    // A kill during an atomic write leaves its temporary file; the resumed,
    // finished directory holds none.
    fs::write(partial.join(".tmp-killed"), vec![0u8; 1000]).unwrap();
    phasemp(&["optimize", "--resume", s(&parts), "--quiet", "--threads", "1"]).success();
    assert!(!parts.join(".tmp-killed").exists());
    for file in
        ["summary.json", "history.csv", "optimized.csv", "optimized.mcap", "phase.csv", "checkpoint.json"]
    {
        assert!(fs::read(whole.join(file)).unwrap() == fs::read(parts.join(file)).unwrap(), "{file} differs");
    }
    assert!(!partial.exists());
    let again = phasemp(&["optimize", "--resume", s(&parts)]);
    again.fails(2, "already complete");
}

#[test]
fn a_run_killed_at_any_moment_resumes_to_the_same_result() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let extra =
        "[optimizer]\nmode = \"multi_phase\"\niterations = 300\nsamples = 30\n[output]\nfigures = false\n";
    let config = t.config("e.toml", &demo, extra);
    let (whole, killed) = (t.path("whole"), t.path("killed"));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_phasemp"))
        .args(["optimize", "--config", s(&config), "--out", s(&killed), "--quiet"])
        .spawn()
        .unwrap();
    let checkpoint = t.path("killed.partial/checkpoint.json");
    // Whole lines of the run's records (the one being appended may be cut).
    let records = |path: &std::path::Path| {
        fs::read_to_string(path.with_file_name("records.jsonl")).map_or(0, |t| t.matches('\n').count())
    };
    let started = std::time::Instant::now();
    while !checkpoint.exists() || records(&checkpoint) == 0 {
        assert!(started.elapsed().as_secs() < 60, "no checkpoint appeared");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!killed.exists(), "the run finished before it could be killed");
    let done = records(&checkpoint);
    assert!(done > 0 && done < 300, "{done} iterations at the kill");
    let mut leftovers: Vec<_> = fs::read_dir(t.path("killed.partial"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    leftovers.sort();
    // The config, the checkpoint, and the lock of the killed process, which
    // the resume takes over; the recording's copies are written during the
    // optimization, so they may be there too, and the temporary file of one
    // being written (the resume removes it).
    let written_early = |f: &String| f.starts_with("original.") || f.starts_with(".tmp-");
    let (early, state): (Vec<_>, Vec<_>) = leftovers.iter().partition(|f| written_early(f));
    assert_eq!(
        state,
        ["checkpoint.json", "config.toml", "phasemp.json", "records.jsonl", "run.lock"],
        "{leftovers:?}"
    );
    assert!(early.len() <= 3, "{leftovers:?}");
    phasemp(&["optimize", "--resume", s(&killed), "--quiet"]).success();
    assert!(!killed.join("run.lock").exists());
    phasemp(&["optimize", "--config", s(&config), "--out", s(&whole), "--quiet"]).success();
    for file in ["summary.json", "history.csv", "optimized.csv", "original.csv", "original.mcap"] {
        assert!(
            fs::read(whole.join(file)).unwrap() == fs::read(killed.join(file)).unwrap(),
            "{file} differs"
        );
    }
    assert!(
        fs::read_dir(&killed).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with(".tmp-"))
    );
}

#[test]
fn the_three_shipped_v_a_modes_show_the_papers_claim_as_the_readme_states_it() {
    // The shipped experiments, as the golden test runs them (100 x 50 each).
    let runs = crate::golden::shipped_runs();
    let names = ["v_a_multi_phase", "v_a_uniform_phase", "v_a_shape_only"];
    let [multi, uniform, shape] = names.map(|n| json(&runs[n].join("summary.json")));
    // Every mode meets joint 1's target within 2% ...
    for s in [&multi, &uniform, &shape] {
        let error = s["optimized"]["target_error"].as_f64().unwrap();
        assert!(error < 0.02, "{} misses the target by {error}", s["mode"]);
    }
    // ... the multi-phase primitive keeps the speed far from the crossing
    // closest to the original, and changing only the shape deforms the path most.
    let far = |s: &serde_json::Value| s["peak_speed_far_ratio"][0].as_f64().unwrap();
    assert!(
        far(&multi) < far(&uniform) && far(&uniform) < far(&shape),
        "{} {} {}",
        far(&multi),
        far(&uniform),
        far(&shape)
    );
    let dev = |s: &serde_json::Value| s["optimized"]["path_deviation"].as_f64().unwrap();
    assert!(dev(&shape) > dev(&multi) && dev(&shape) > dev(&uniform));
    // The uniform phase speeds the whole movement up: it is much shorter.
    let duration = |s: &serde_json::Value| s["optimized"]["duration"].as_f64().unwrap();
    assert!(duration(&uniform) < 0.5 * duration(&multi));
    let t = Tmp::new();
    let figure = t.path("compare.svg");
    let [a, b, c] = names.map(|n| runs[n].clone());
    let cmp = phasemp(&["compare", s(&a), s(&b), s(&c), "--out", s(&figure)]);
    cmp.success();
    for mode in ["multi_phase", "uniform_phase", "shape_only"] {
        assert!(cmp.stdout.contains(mode), "{}", cmp.stdout);
    }
    let svg = fs::read_to_string(&figure).unwrap();
    for mode in ["multi_phase", "uniform_phase", "shape_only"] {
        assert!(
            svg.contains(&format!(">\n{mode}\n</text>")),
            "the comparison figure has no curve labelled {mode}"
        );
    }
}

/// The first data row of a trajectory CSV, without its time.
fn first_positions(csv: &std::path::Path) -> Vec<f64> {
    let text = fs::read_to_string(csv).unwrap();
    text.lines().nth(1).unwrap().split(',').skip(1).map(|v| v.parse().unwrap()).collect()
}

#[test]
fn the_amplitude_about_the_start_keeps_the_pose_and_the_path_and_meets_the_target() {
    let runs = crate::golden::shipped_runs();
    let [paper, start] =
        ["v_a_multi_phase", "v_a_multi_phase_start"].map(|n| json(&runs[n].join("summary.json")));
    let error = start["optimized"]["target_error"].as_f64().unwrap();
    assert!(error < 0.02, "the start form misses the target by {error}");
    // The paper's form starts at lambda q_0; the start form at q_0 itself.
    let lambda = paper["optimized"]["theta"]["lambda"].as_f64().unwrap();
    let paper_start = first_positions(&runs["v_a_multi_phase"].join("optimized.csv"));
    let kept = first_positions(&runs["v_a_multi_phase_start"].join("optimized.csv"));
    for (k, p) in kept.iter().zip(&paper_start) {
        assert!((k - p / lambda).abs() < 1e-12, "start pose {k}, the paper's run's {p} / {lambda}");
    }
    let dev = |s: &serde_json::Value| s["optimized"]["path_deviation"].as_f64().unwrap();
    assert!(
        dev(&start) < 0.1 && dev(&paper) > 0.3,
        "path deviation {} (paper's form {})",
        dev(&start),
        dev(&paper)
    );
    assert!(start["optimized"]["theta"]["lambda"].as_f64().unwrap() <= 1.1);
}

/// The velocity of `joint` (0-based) at its first crossing of `position`
/// in a trajectory CSV, by the rule of docs/method.md §2.5, written here
/// from the file alone.
fn crossing_velocity_in_csv(csv: &std::path::Path, joint: usize, position: f64) -> Option<f64> {
    crossings_in_csv(csv, joint, position).first().map(|c| c.1)
}

/// Every interval of a trajectory CSV where `joint` (0-based) crosses
/// `position`, as (time, velocity of the joint); on a trajectory with no
/// sample exactly at `position` these are its crossings, in order.
fn crossings_in_csv(csv: &std::path::Path, joint: usize, position: f64) -> Vec<(f64, f64)> {
    let text = fs::read_to_string(csv).unwrap();
    let rows: Vec<Vec<f64>> =
        text.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert!(rows.iter().all(|r| r[joint + 1] != position), "a sample exactly at {position}");
    rows.windows(2)
        .filter_map(|w| {
            let (a, b) = (w[0][joint + 1] - position, w[1][joint + 1] - position);
            let crosses =
                w[0][joint + 1] != w[1][joint + 1] && ((a <= 0.0 && b >= 0.0) || (a >= 0.0 && b <= 0.0));
            crosses.then(|| (w[0][0], (w[1][joint + 1] - w[0][joint + 1]) / (w[1][0] - w[0][0])))
        })
        .collect()
}

/// Joint 1 passes -0.2 rad twice, back on the backswing and forwards on
/// the downswing: `crossing = 2` makes the downswing's the target.
#[test]
fn a_target_at_its_second_crossing_is_met_there() {
    let t = Tmp::new();
    let demo = crate::golden::repo().join("data/original_trajectory.mcap");
    let extra = "[target]\njoint = 1\nposition = -0.2\ncrossing = 2\nratio = 2.0\n[optimizer]\niterations = 60\nsamples = 50\n";
    let config = t.config("second.toml", &demo, extra);
    let out = t.path("run");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["target"]["crossing"], 2);
    let wanted = f64s(&summary["target"]["velocity"])[0];
    let original = crossings_in_csv(&out.join("original.csv"), 0, -0.2);
    assert_eq!(original.len(), 2, "{original:?}");
    assert!(original[0].1 < 0.0 && original[1].1 > 0.0, "back, then forwards: {original:?}");
    assert!(
        (wanted / (2.0 * original[1].1) - 1.0).abs() < 1e-6,
        "twice the downswing (CSV times have 9 decimals)'s {}",
        original[1].1
    );
    assert!((summary["original"]["crossing_time"].as_f64().unwrap() - original[1].0).abs() < 1e-9);
    let optimized = crossings_in_csv(&out.join("optimized.csv"), 0, -0.2);
    let error = (optimized[1].1 / wanted - 1.0).abs();
    assert!(error < 0.03, "the optimized downswing passes at {} rad/s, target {wanted}", optimized[1].1);
    assert!(optimized[0].1 < 0.0, "the backswing still passes first");
    let config_out = fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(config_out.contains("crossing = 2"), "{config_out}");
}

#[test]
fn two_targets_in_one_movement_are_both_met_within_3_percent() {
    let dir = &crate::golden::shipped_runs()["v_a_two_targets"];
    let summary = json(&dir.join("summary.json"));
    let targets = summary["targets"].as_array().unwrap();
    assert_eq!(targets.len(), 2);
    // The first target is the summary's `target` too.
    assert_eq!(summary["target"]["position"], targets[0]["position"]);
    for t in targets {
        let (position, ratio) = (t["position"].as_f64().unwrap(), t["ratio"].as_f64().unwrap());
        let original = t["original_velocity"]["reproduction"][0].as_f64().unwrap();
        let wanted = f64s(&t["velocity"])[0];
        assert_eq!(wanted, ratio * original);
        // On the trajectory as optimized (the primitive's step) and as
        // exported at the recording's rate, whose finer steps measure a
        // slightly different forward difference.
        assert!(t["target_error"].as_f64().unwrap() < 0.03, "through {position} rad: {t}");
        let exported = crossing_velocity_in_csv(&dir.join("optimized.csv"), 0, position).unwrap();
        let error = (exported / wanted - 1.0).abs();
        assert!(error < 0.03, "optimized.csv passes {position} rad at {exported} rad/s, target {wanted}");
    }
    // One is slower and the other faster than the original: no uniform
    // retiming does both.
    assert!(targets[0]["ratio"].as_f64().unwrap() < 1.0 && targets[1]["ratio"].as_f64().unwrap() > 1.0);
}

/// The convex warm start of two targets: `u = (lambda, rho_1, rho_2)`
/// corrected on both crossings' velocities stacked, from which RWR starts
/// far above the paper's initialization and meets both within 3%.
#[test]
fn two_targets_start_from_the_warm_start_of_both() {
    let t = Tmp::new();
    std::os::unix::fs::symlink(crate::golden::repo().join("data"), t.path("data")).unwrap();
    fs::create_dir(t.path("experiments")).unwrap();
    let text = fs::read_to_string(crate::golden::repo().join("experiments/v_a_two_targets.toml")).unwrap();
    let run = |init: &str| {
        let edited = text
            .replace("iterations = 200", "iterations = 10")
            .replace("init = \"convex\"", &format!("init = \"{init}\""));
        let config = t.file(&format!("experiments/{init}.toml"), edited);
        phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path(init)), "--quiet"]).success();
        t.path(init)
    };
    let (convex, paper) = (run("convex"), run("paper"));
    let summary = json(&convex.join("summary.json"));
    let warm = &summary["initialization"]["warm_start"];
    let targets = summary["targets"].as_array().unwrap();
    let stacked: Vec<f64> = targets.iter().flat_map(|t| f64s(&t["velocity"])).collect();
    let velocity = f64s(&warm["velocity"]);
    assert_eq!(velocity.len(), 8, "both targets' crossing velocities: {warm}");
    let error = velocity.iter().zip(&stacked).map(|(v, w)| (v - w).powi(2)).sum::<f64>().sqrt();
    assert!((error - warm["error"].as_f64().unwrap()).abs() < 1e-12, "{error} vs {warm}");
    assert_eq!(warm["later_ratios"].as_array().unwrap().len(), 1, "{warm}");
    let rounds = warm["rounds"].as_array().unwrap();
    assert_eq!((rounds[0]["ratio"].as_f64(), rounds[0]["later_ratios"][0].as_f64()), (Some(1.0), Some(1.0)));
    assert!(rounds.iter().all(|r| [0, 4].contains(&r["rollouts"].as_u64().unwrap())), "{warm}");
    assert!(error < rounds[0]["error"].as_f64().unwrap(), "the correction improved on the plan");
    // Measured: 0.31 against 0.0006 in the first iteration.
    let (r_convex, r_paper) = (mean_reward(&convex, 1), mean_reward(&paper, 1));
    assert!(r_convex > 0.2 && r_convex > 100.0 * r_paper, "convex {r_convex}, paper {r_paper}");
    for t in targets {
        assert!(t["target_error"].as_f64().unwrap() < 0.03, "{t}");
    }
    history_starts_at_the_reproductions_crossings(&paper);
}

/// history.csv follows every target at the policy mean: in the first
/// iteration the paper's initial mean, which reproduces the demonstration,
/// so its crossings are the reproduction's and each error is
/// |1 - ratio| / ratio.
fn history_starts_at_the_reproductions_crossings(dir: &std::path::Path) {
    let summary = json(&dir.join("summary.json"));
    let targets = summary["targets"].as_array().unwrap();
    let history = fs::read_to_string(dir.join("history.csv")).unwrap();
    let header: Vec<&str> = history.lines().next().unwrap().split(',').collect();
    let first: Vec<&str> = history.lines().nth(1).unwrap().split(',').collect();
    let cell = |name: &str| -> f64 {
        let i = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no {name} in {header:?}"));
        first[i].parse().unwrap()
    };
    for (k, t) in targets.iter().enumerate() {
        let ratio = t["ratio"].as_f64().unwrap();
        let original = t["original_velocity"]["reproduction"][0].as_f64().unwrap();
        let (velocity, error) =
            (cell(&format!("target{}_velocity", k + 1)), cell(&format!("target{}_error", k + 1)));
        assert!((velocity - original).abs() < 1e-9 * original.abs(), "{velocity} vs {original}");
        assert!(
            (error - (1.0 - ratio).abs() / ratio).abs() < 1e-9,
            "target {}: {error}, ratio {ratio}",
            k + 1
        );
    }
}

#[test]
fn shape_with_phase_turns_the_crossing_velocity_that_multi_phase_cannot() {
    // The target asks for a crossing velocity whose direction the
    // demonstration's path does not have there: no timing reaches it within
    // 3.1% (the lowest error over every amplitude, measured on the path in
    // numpy by tests/python/test_shape_with_phase.py).
    let shipped = &crate::golden::shipped_runs()["v_a_multi_phase_shape"];
    let summary = json(&shipped.join("summary.json"));
    let error = summary["optimized"]["velocity_error"].as_f64().unwrap();
    assert!(error < 0.02, "multi_phase_shape misses the target by {error}");
    let v = f64s(&summary["optimized"]["crossing_velocity"]);
    let wanted = f64s(&summary["target"]["velocity"]);
    assert_eq!(wanted, [2.37, 0.0, 0.0, 0.08]);
    let gap = v.iter().zip(&wanted).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    assert!((gap / 2.37f64.hypot(0.08) - error).abs() < 1e-12);
    // The same run with the phase alone: the same optimizer and budget.
    let t = Tmp::new();
    std::os::unix::fs::symlink(crate::golden::repo().join("data"), t.path("data")).unwrap();
    fs::create_dir(t.path("experiments")).unwrap();
    let text =
        fs::read_to_string(crate::golden::repo().join("experiments/v_a_multi_phase_shape.toml")).unwrap();
    let start = text.find("[shape]").unwrap();
    let end = text.find("[target]").unwrap();
    let text =
        format!("{}{}", &text[..start], &text[end..]).replace("\"multi_phase_shape\"", "\"multi_phase\"");
    let config = t.file("experiments/phase_only.toml", text);
    phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("run")), "--quiet"]).success();
    let phase_only = json(&t.path("run/summary.json"));
    let error = phase_only["optimized"]["velocity_error"].as_f64().unwrap();
    assert!(error > 0.03, "multi_phase reaches the target within {error}");
    // The offset alone moves each of joints 2-4 by at most 2 * bound = 0.2 rad.
    let deviation = summary["optimized"]["path_deviation"].as_f64().unwrap();
    assert!(deviation < 0.2 * 3f64.sqrt(), "path deviation {deviation} rad");
}

#[test]
fn the_convex_warm_start_of_shape_with_phase_is_the_multi_phases_with_zero_offsets() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let run = |mode: &str, name: &str| {
        let extra = format!(
            "[optimizer]\nmode = \"{mode}\"\ninit = \"convex\"\niterations = 1\nsamples = 4\n[optimizer.variance]\noffset = 0.003\n"
        );
        let config = t.config(&format!("{name}.toml"), &demo, &extra);
        phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path(name)), "--quiet"]).success();
        json(&t.path(name).join("summary.json"))["initialization"].clone()
    };
    let multi = run("multi_phase", "multi");
    let shape = run("multi_phase_shape", "shape");
    let values = |v: &serde_json::Value| {
        v.as_object().unwrap().values().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>()
    };
    let (m_mean, s_mean) = (values(&multi["mean"]), values(&shape["mean"]));
    let (m_var, s_var) = (f64s(&multi["variance"]), f64s(&shape["variance"]));
    // Every joint offset by the default 5 functions.
    assert_eq!((m_mean.len(), s_mean.len(), s_var.len()), (10, 30, 30));
    assert_eq!(s_mean[..10], m_mean[..]);
    assert_eq!(s_var[..10], m_var[..]);
    assert!(s_mean[10..].iter().all(|x| *x == 0.0) && s_var[10..].iter().all(|x| *x == 0.003));
    assert!(multi["warm_start"]["rollouts"].as_u64().unwrap() > 0);
    assert_eq!(shape["warm_start"], multi["warm_start"]);
}

#[test]
fn progress_is_one_line_per_iteration_off_a_terminal() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("e.toml", &demo, &few_iterations("uniform_phase"));
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("r"))]);
    run.success();
    let lines: Vec<&str> = run.stderr.lines().filter(|l| l.starts_with("iteration ")).collect();
    assert_eq!(lines.len(), 6, "{}", run.stderr);
    assert!(lines[5].starts_with("iteration 6/6: mean reward"), "{}", lines[5]);
}

#[test]
fn report_redraws_the_figures_the_run_drew() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("e.toml", &demo, &few_iterations("multi_phase"));
    let out = t.path("r");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    let figures = ["trajectories.svg", "velocities.svg", "phase.svg", "reward.svg"];
    // Drawn from the run directory's files alone: the same figures, byte for byte.
    let drawn = figures.map(|fig| fs::read(out.join(fig)).unwrap());
    for fig in figures {
        fs::remove_file(out.join(fig)).unwrap();
    }
    phasemp(&["report", s(&out)]).success();
    for (fig, drawn) in figures.iter().zip(&drawn) {
        assert!(String::from_utf8_lossy(drawn).contains("<svg"), "{fig}");
        assert!(fs::read(out.join(fig)).unwrap() == *drawn, "{fig} is not the figure the run drew");
    }
    phasemp(&["report", s(&t.path("nothing"))]).fails(2, "not a finished run directory");
}

#[test]
fn fit_writes_the_primitive_and_its_reproduction() {
    let t = Tmp::new();
    let demo = t.mcap_demo();
    let out = t.path("fit");
    phasemp(&["fit", "--demo", s(&demo), "--out", s(&out)]).success();
    let primitive = json(&out.join("primitive.json"));
    assert_eq!(primitive["weights"].as_array().unwrap().len(), 4);
    assert_eq!(primitive["weights"][0].as_array().unwrap().len(), 20);
    let reproduction =
        phasemp_experiment::formats::read(&out.join("reproduction.csv"), "/joint_states").unwrap();
    let original = phasemp_experiment::formats::read(&demo, "/joint_states").unwrap();
    assert_eq!(reproduction.len(), original.len());
    let worst = (&reproduction.positions - &original.positions).abs().max();
    assert!(worst < 0.05, "the reproduction is {worst} rad off the demonstration");
    assert!(fs::read_to_string(out.join("fit.svg")).unwrap().contains("<svg"));
    phasemp(&["fit", "--demo", s(&demo), "--out", s(&out)]).fails(2, "already exists");
}

#[test]
fn an_existing_run_directory_is_replaced_only_with_force() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("e.toml", &demo, &few_iterations("uniform_phase"));
    let out = t.path("r");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    fs::write(out.join("note.txt"), "the user's").unwrap();
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).fails(2, "already exists");
    assert!(out.join("note.txt").exists());
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet", "--force"]).success();
    assert!(!out.join("note.txt").exists() && out.join("summary.json").exists());
}

/// `--force` never deletes what phasemp did not write: not a directory of
/// the user's files, not the directory holding the run's own config and
/// demonstration, not a regular file; each is a usage error (exit 2) that
/// names what is there, and everything stays.
#[test]
fn force_replaces_only_directories_phasemp_wrote() {
    let t = Tmp::new();
    let w = t.path("W");
    fs::create_dir(&w).unwrap();
    let demo = w.join("putt.csv");
    fs::copy(t.csv_demo(), &demo).unwrap();
    let config = w.join("exp.toml");
    fs::write(&config, format!("[demonstration]\npath = \"putt.csv\"\n{}", few_iterations("uniform_phase")))
        .unwrap();
    let holds_inputs = phasemp(&["optimize", "--config", s(&config), "--out", s(&w), "--force", "--quiet"]);
    holds_inputs.fails(2, "an input of this run; choose another output directory");
    let user = t.path("mine");
    fs::create_dir(&user).unwrap();
    fs::write(user.join("thesis.tex"), "years of work").unwrap();
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&user), "--force", "--quiet"]);
    run.fails(2, "is not a phasemp output directory (it has no phasemp.json; it holds thesis.tex)");
    let file = t.file("results.txt", "keep me");
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&file), "--force", "--quiet"]);
    run.fails(2, "is a file, not a phasemp output directory");
    for args in [["fit", "--config"], ["plan", "--config"]] {
        let run = phasemp(&[args[0], args[1], s(&config), "--out", s(&user), "--force"]);
        run.fails(2, "is not a phasemp output directory");
        phasemp(&[args[0], args[1], s(&config), "--out", s(&w), "--force"]).fails(2, "an input of this run");
    }
    assert!(demo.is_file() && config.is_file() && user.join("thesis.tex").is_file());
    assert_eq!(fs::read_to_string(&file).unwrap(), "keep me");
    for leftover in ["W.partial", "mine.partial", "results.txt.partial", "results.txt.old", "mine.old"] {
        assert!(!t.path(leftover).exists(), "{leftover} was left behind");
    }
    // A user directory that happens to be named like a working directory
    // is not removed either.
    let named = t.path("r.partial");
    fs::create_dir(&named).unwrap();
    fs::write(named.join("data.csv"), "1,2").unwrap();
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("r")), "--quiet"]);
    run.fails(2, "is not a directory phasemp made (it has no phasemp.json; it holds data.csv)");
    assert!(named.join("data.csv").is_file());
}

#[test]
fn convert_round_trips_csv_through_mcap() {
    let t = Tmp::new();
    let csv = t.csv_demo();
    let (mcap, back) = (t.path("x.mcap"), t.path("back.csv"));
    phasemp(&["convert", s(&csv), s(&mcap), "--joints", "j3,j1"]).success();
    phasemp(&["convert", s(&mcap), s(&back)]).success();
    let original = phasemp_experiment::formats::read(&csv, "/joint_states").unwrap();
    let round = phasemp_experiment::formats::read(&back, "/joint_states").unwrap();
    assert_eq!(round.names, ["j3", "j1"]);
    assert_eq!(round.positions.column(1), original.positions.column(0));
    assert_eq!(round.positions.column(0), original.positions.column(2));
    for (a, b) in round.times.iter().zip(&original.times) {
        assert!((a - b).abs() < 1e-9);
    }
}

/// Joint names are checked wherever a trajectory is read or written: a
/// repeated or empty name is an error naming it (exit 1), and nothing is
/// written that phasemp itself would then reject.
#[test]
fn repeated_or_empty_joint_names_are_rejected_on_read_and_write() {
    let t = Tmp::new();
    let csv = t.csv_demo();
    let out = t.path("twice.mcap");
    let run = phasemp(&["convert", s(&csv), s(&out), "--joints", "j1,j1"]);
    run.fails(1, "joint 2 repeats the name \"j1\" (names: j1, j1)");
    assert!(!out.exists());
    let text = fs::read_to_string(&csv).unwrap();
    let repeated = t.file("repeated.csv", text.replacen("j2", "j1", 1));
    let run = phasemp(&["convert", s(&repeated), s(&t.path("r.mcap"))]);
    run.fails(1, "repeated.csv:1:3: joint \"j1\" appears twice in the header");
    let empty = t.file("empty.csv", text.replacen(",j2,", ",,", 1));
    phasemp(&["convert", s(&empty), s(&t.path("e.mcap"))]).fails(1, "empty.csv:1:3: empty joint name");
    let config = t.config("e.toml", &repeated, &few_iterations("multi_phase"));
    let fit_out = t.path("fit");
    phasemp(&["fit", "--config", s(&config), "--out", s(&fit_out)]).fails(1, "appears twice");
    assert!(!fit_out.exists() && !t.path("r.mcap").exists() && !t.path("e.mcap").exists());
}

/// Sizes beyond their bounds are config errors before anything is
/// allocated, and more threads than cores are capped with a note (the
/// result does not depend on the count).
#[test]
fn sizes_are_bounded_and_threads_capped() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("big.toml", &demo, "[optimizer]\nsamples = 1000000000\n");
    let out = t.path("big");
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]);
    run.fails(2, "big.toml:5:11: optimizer.samples: is 1000000000, expected an integer from 1 to 100000");
    assert!(!out.exists() && !t.path("big.partial").exists());
    phasemp(&["check", "--config", s(&config)]).fails(2, "optimizer.samples");
    let config = t.config("e.toml", &demo, "[optimizer]\niterations = 2\nsamples = 4\n");
    let cores = std::thread::available_parallelism().unwrap().get();
    let many = (cores + 61).to_string();
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("many")), "--threads", &many]);
    run.success();
    let note = format!("warning: {many} threads asked for, {cores} cores here: using {cores}");
    assert!(run.stderr.contains(&note), "{}", run.stderr);
    phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("one")), "--quiet", "--threads", "1"])
        .success();
    assert_eq!(
        fs::read(t.path("many/checkpoint.json")).unwrap(),
        fs::read(t.path("one/checkpoint.json")).unwrap()
    );
}

#[test]
fn check_prints_the_config_with_every_default() {
    let t = Tmp::new();
    let config = t.config("e.toml", &t.csv_demo(), "[optimizer]\nsamples = 7\n");
    let run = phasemp(&["check", "--config", s(&config)]);
    run.success();
    let resolved: toml::Value = toml::from_str(&run.stdout).unwrap();
    assert_eq!(resolved["optimizer"]["samples"].as_integer(), Some(7));
    assert_eq!(resolved["optimizer"]["iterations"].as_integer(), Some(100));
    assert_eq!(resolved["phase"]["t_max"].as_integer(), Some(10000));
}

/// `check` rejects what `optimize` would reject before its first rollout,
/// with the same message and exit code: the checks are the run's own.
#[test]
fn check_rejects_what_optimize_rejects() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let cases = [
        ("kind.toml", "[rollout]\nkind = \"robot\"\n", 2, "rollout.kind: is \"robot\", expected one of"),
        (
            "far.toml",
            "[target]\nposition = 3.0\n",
            2,
            "target.position: the demonstration's joint 1 (j1) never passes 3",
        ),
        ("joint.toml", "[target]\njoint = 7\n", 2, "target.joint: is 7, but the demonstration has 4 joints"),
        ("missing.toml", "", 1, "missing.csv"),
    ];
    for (name, extra, code, says) in cases {
        let demo = if name == "missing.toml" { t.path("missing.csv") } else { demo.clone() };
        let config = t.config(name, &demo, &format!("{}{extra}", few_iterations("multi_phase")));
        phasemp(&["check", "--config", s(&config)]).fails(code, says);
        let out = t.path(&format!("run-{name}"));
        phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).fails(code, says);
    }
}

mod arm;
mod bad_input;
mod bounds;
mod check_then_optimize;
mod cmaes;
mod config_space;
mod degenerate;
mod golden;
mod interactive;
mod putt;
mod recordings;
mod rundirs;
mod stop;
mod sweep;
mod throw;

/// `mean_reward` of iteration `i` (1-based) in a run's `history.csv`.
fn mean_reward(out: &std::path::Path, i: usize) -> f64 {
    let history = fs::read_to_string(out.join("history.csv")).unwrap();
    let row = history.lines().nth(i).unwrap();
    row.split(',').nth(1).unwrap().parse().unwrap()
}

#[test]
fn convex_init_starts_rwr_from_the_plan() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let run = |name: &str, init: &str| {
        let extra =
            format!("[optimizer]\nmode = \"multi_phase\"\ninit = \"{init}\"\niterations = 2\nsamples = 12\n");
        let config = t.config(&format!("{name}.toml"), &demo, &extra);
        let out = t.path(name);
        phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
        out
    };
    let (paper, convex) = (run("paper", "paper"), run("convex", "convex"));
    let (r_paper, r_convex) = (mean_reward(&paper, 1), mean_reward(&convex, 1));
    assert!(
        r_convex > 0.5 && r_convex > 3.0 * r_paper,
        "first-iteration mean reward: convex {r_convex}, paper {r_paper}"
    );
    let summary = json(&convex.join("summary.json"));
    let init = &summary["initialization"];
    assert_eq!(init["init"], "convex");
    let plan = &init["plan"];
    assert_eq!(plan["joint"], 1);
    assert!(plan["velocity_error"].as_f64().unwrap() < 5e-3, "{plan}");
    assert!(init["reward"].as_f64().unwrap() > 0.9, "{init}");
    // mu_0 and Sigma_0 are the warm start's, which the run records.
    let warm = &init["warm_start"];
    let names = (2..=9).map(|m| format!("alpha_{m}")).chain(["T".into(), "lambda".into()]);
    for (i, name) in names.enumerate() {
        assert_eq!(warm["theta"][i], init["mean"][&name], "{name}");
    }
    assert_eq!(warm["variance"], init["variance"]);
    let rounds = warm["rounds"].as_array().unwrap();
    let executed: u64 = rounds.iter().map(|r| r["rollouts"].as_u64().unwrap()).sum();
    assert_eq!(warm["rollouts"].as_u64().unwrap(), executed + 10);
    assert_eq!(json(&paper.join("summary.json"))["initialization"]["init"], "paper");
    assert!(json(&paper.join("summary.json"))["initialization"].get("warm_start").is_none());
    // A resumed convex run keeps its warm start: the same run, byte for byte.
    let (config, parts) = (t.path("convex.toml"), t.path("parts"));
    phasemp(&["optimize", "--config", s(&config), "--out", s(&parts), "--quiet", "--stop-after", "1"])
        .success();
    phasemp(&["optimize", "--resume", s(&parts), "--quiet", "--threads", "1"]).success();
    for file in ["summary.json", "history.csv", "checkpoint.json"] {
        assert_eq!(fs::read(convex.join(file)).unwrap(), fs::read(parts.join(file)).unwrap(), "{file}");
    }
    assert!(json(&paper.join("summary.json"))["initialization"].get("plan").is_none());
}

#[test]
fn plan_writes_the_planned_trajectory_and_figures() {
    let t = Tmp::new();
    let demo = t.mcap_demo();
    let config = t.config("p.toml", &demo, "[plan]\ngrid = 801\n");
    let out = t.path("plan");
    phasemp(&["plan", "--config", s(&config), "--out", s(&out)]).success();
    let plan = json(&out.join("plan.json"));
    assert!(plan["velocity_error"].as_f64().unwrap() < 5e-3, "{}", plan["velocity_error"]);
    assert_eq!(plan["z_grid"].as_array().unwrap().len(), 801);
    assert_eq!(plan["theta"].as_array().unwrap().len(), 10);
    let original = phasemp_experiment::formats::read(&demo, "/joint_states").unwrap();
    for stem in ["planned", "fitted"] {
        let csv =
            phasemp_experiment::formats::read(&out.join(format!("{stem}.csv")), "/joint_states").unwrap();
        let mcap =
            phasemp_experiment::formats::read(&out.join(format!("{stem}.mcap")), "/joint_states").unwrap();
        assert_eq!(csv.names, original.names);
        assert_eq!(csv.len(), mcap.len());
        let rate = csv.rate(&out).unwrap();
        assert!((rate - RATE).abs() < 1e-6, "{stem} at {rate} Hz");
        // Twice as fast at the crossing: shorter than the original.
        assert!(csv.len() < original.len(), "{stem}: {} samples", csv.len());
    }
    for fig in ["rate.svg", "phase.svg", "velocity.svg"] {
        assert!(fs::read_to_string(out.join(fig)).unwrap().contains("<svg"), "{fig}");
    }
    assert!(!t.path("plan.partial").exists());
    phasemp(&["plan", "--config", s(&config), "--out", s(&out)]).fails(2, "already exists");
    let bad = t.config("bad.toml", &demo, "[plan]\nhold_steps = -1.0\n");
    phasemp(&["plan", "--config", s(&bad), "--out", s(&t.path("bad"))])
        .fails(2, "bad.toml:5:14: plan.hold_steps");
}

/// The checkpoint keeps its size whatever the iterations: the history is
/// appended to `records.jsonl`, which the checkpoint covers by a running
/// digest. A record appended just before a kill, and not yet covered, is
/// dropped on resume; a covered record that was changed stops the resume.
#[test]
fn the_checkpoint_stays_small_and_covers_exactly_its_records() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("e.toml", &demo, &few_iterations("multi_phase"));
    let (whole, parts) = (t.path("whole"), t.path("parts"));
    phasemp(&["optimize", "--config", s(&config), "--out", s(&whole), "--quiet"]).success();
    let partial = t.path("parts.partial");
    let size_at = |n: &str| {
        phasemp(&["optimize", "--resume", s(&parts), "--quiet", "--stop-after", n]).success();
        fs::metadata(partial.join("checkpoint.json")).unwrap().len()
    };
    phasemp(&["optimize", "--config", s(&config), "--out", s(&parts), "--quiet", "--stop-after", "1"])
        .success();
    let (one, five) = (fs::metadata(partial.join("checkpoint.json")).unwrap().len(), size_at("5"));
    assert!(five < one + 300, "checkpoint.json grew from {one} to {five} bytes over 4 iterations");
    let checkpoint = json(&partial.join("checkpoint.json"));
    assert_eq!(checkpoint["rwr"]["history"].as_array().unwrap().len(), 0);
    // Lines appended after the checkpoint of iteration 5 was written (fast
    // iterations share a checkpoint, so several may be uncovered).
    let records = partial.join("records.jsonl");
    let text = fs::read_to_string(&records).unwrap();
    let last = text.lines().last().unwrap().to_string();
    fs::write(&records, format!("{text}{last}\n{last}\n{last}\n")).unwrap();
    phasemp(&["optimize", "--resume", s(&parts), "--quiet"]).success();
    for file in ["summary.json", "history.csv", "checkpoint.json", "records.jsonl"] {
        assert!(fs::read(whole.join(file)).unwrap() == fs::read(parts.join(file)).unwrap(), "{file} differs");
    }
    // A covered record edited: the resume refuses, naming the file.
    let other = t.path("other");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&other), "--quiet", "--stop-after", "3"])
        .success();
    let records = t.path("other.partial/records.jsonl");
    let text = fs::read_to_string(&records).unwrap();
    fs::write(&records, text.replacen("\"no_crossing\":0", "\"no_crossing\":1", 1)).unwrap();
    phasemp(&["optimize", "--resume", s(&other), "--quiet"])
        .fails(1, "records.jsonl: holds 3 whole records that do not match");
}
