//! Bad input: each case exits with its code and one message naming the
//! file and the place, and leaves no run directory behind.

use crate::helpers::*;
use std::path::{Path, PathBuf};

/// Runs `optimize` on `config` and checks the failure and that no run
/// directory (final or partial) was left.
fn optimize_fails(t: &Tmp, config: &Path, code: i32, texts: &[&str]) {
    let out = t.path("run");
    let run = phasemp(&["optimize", "--config", s(config), "--out", s(&out)]);
    for text in texts {
        run.fails(code, text);
    }
    assert_eq!(run.stderr.lines().count(), 1, "one message: {}", run.stderr);
    assert!(!out.exists() && !t.path("run.partial").exists(), "a run directory was left");
}

fn with_config(extra: &str) -> (Tmp, PathBuf) {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("e.toml", &demo, extra);
    (t, config)
}

#[test]
fn unknown_key() {
    let (t, config) = with_config("[optimizer]\nsamplez = 3\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:1:", "unknown field `samplez`", "expected one of"]);
}

#[test]
fn unknown_section() {
    let (t, config) = with_config("[optimiser]\nsamples = 3\n");
    optimize_fails(&t, &config, 2, &["e.toml:4:", "unknown field `optimiser`"]);
}

#[test]
fn wrong_type() {
    let (t, config) = with_config("[optimizer]\nsamples = \"many\"\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:11:", "invalid type: string \"many\", expected"]);
}

#[test]
fn unknown_mode() {
    let (t, config) = with_config("[optimizer]\nmode = \"fast\"\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:8:", "multi_phase", "shape_only"]);
}

#[test]
fn out_of_range_value() {
    let (t, config) = with_config("[phase]\nm = 0\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:5: phase.m: is 0, expected an integer >= 1"]);
    let (t, config) = with_config("[optimizer.variance]\nalpha = -10.0\n");
    optimize_fails(
        &t,
        &config,
        2,
        &["e.toml:5:9: optimizer.variance.alpha: is -10, expected a finite number >= 0"],
    );
}

#[test]
fn target_joint_beyond_the_demonstration() {
    let (t, config) = with_config("[target]\njoint = 7\n");
    optimize_fails(
        &t,
        &config,
        2,
        &["e.toml:5:9: target.joint: is 7, but the demonstration has 4 joints (j1, j2, j3, j4)"],
    );
}

#[test]
fn target_position_never_crossed() {
    let (t, config) = with_config("[target]\nposition = 2.0\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:12: target.position:", "never passes 2 rad"]);
}

#[test]
fn target_crossing_beyond_the_demonstrations() {
    let (t, config) = with_config("[target]\ncrossing = 5\n");
    optimize_fails(
        &t,
        &config,
        2,
        &["e.toml:5:12: target.crossing: is 5,", "joint 1 (j1) passes 0.1 rad 2 times"],
    );
}

#[test]
fn arm_rollouts_with_a_missing_model_file() {
    // The default model, ../data/biorob.xml next to the config, is not there.
    let (t, config) = with_config("[rollout]\nkind = \"arm\"\n");
    let expected = t.path("../data/biorob.xml");
    optimize_fails(&t, &config, 1, &["cannot read model file", s(&expected)]);
    let (t, config) = with_config("[rollout]\nkind = \"arm\"\nmodel = \"arm.xml\"\n");
    optimize_fails(&t, &config, 1, &["cannot read model file", s(&t.path("arm.xml"))]);
}

#[test]
fn arm_rollouts_with_a_corrupt_model_file() {
    let (t, config) = with_config("[rollout]\nkind = \"arm\"\nmodel = \"arm.xml\"\n");
    t.file("arm.xml", "<mujoco model=\"biorob\"><worldbody><body name=\"rotor1\"");
    optimize_fails(&t, &config, 1, &["model file", s(&t.path("arm.xml"))]);
    // Well-formed XML that is not the arm.
    t.file("arm.xml", "<mujoco model=\"x\"><worldbody/></mujoco>");
    optimize_fails(&t, &config, 1, &["model file", s(&t.path("arm.xml"))]);
}

#[test]
fn arm_rollouts_need_four_joints() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let text = format!(
        "[demonstration]\npath = {:?}\njoints = [\"j1\", \"j2\", \"j3\"]\n[rollout]\nkind = \"arm\"\nmodel = {:?}\n",
        s(&demo),
        s(&model_file())
    );
    let config = t.file("e.toml", text);
    optimize_fails(
        &t,
        &config,
        2,
        &[
            "e.toml:3:10: demonstration.joints:",
            "need the arm's 4 joints",
            "demonstration.joints selects 3 of",
            "(j1, j2, j3)",
        ],
    );
}

#[test]
fn missing_config_file() {
    let t = Tmp::new();
    optimize_fails(&t, &t.path("nope.toml"), 2, &["nope.toml: cannot read the config file"]);
}

#[test]
fn missing_demonstration() {
    let t = Tmp::new();
    let config = t.config("e.toml", &t.path("absent.mcap"), "");
    optimize_fails(&t, &config, 1, &["absent.mcap: cannot read the trajectory file", "No such file"]);
}

#[test]
fn demonstration_of_unknown_format() {
    let t = Tmp::new();
    let demo = t.file("putt.txt", "time,j1\n0,0\n");
    let config = t.config("e.toml", &demo, "");
    optimize_fails(&t, &config, 1, &["putt.txt: unknown trajectory format"]);
}

#[test]
fn truncated_mcap() {
    let t = Tmp::new();
    let demo = t.mcap_demo();
    let bytes = std::fs::read(&demo).unwrap();
    std::fs::write(&demo, &bytes[..bytes.len() / 2]).unwrap();
    let config = t.config("e.toml", &demo, "");
    optimize_fails(&t, &config, 1, &["putt.mcap: truncated MCAP file"]);
}

#[test]
fn corrupt_mcap() {
    let t = Tmp::new();
    let demo = t.mcap_demo();
    let mut bytes = std::fs::read(&demo).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle..middle + 64].fill(0xa5);
    std::fs::write(&demo, &bytes).unwrap();
    let config = t.config("e.toml", &demo, "");
    optimize_fails(&t, &config, 1, &["putt.mcap: truncated or corrupt MCAP after "]);
    let demo = t.file("other.mcap", "time,j1\n0,1\n");
    let config = t.config("e.toml", &demo, "");
    optimize_fails(&t, &config, 1, &["other.mcap: not an MCAP file"]);
}

#[test]
fn missing_topic() {
    let t = Tmp::new();
    let demo = t.mcap_demo();
    let config = t.config("e.toml", &demo, "");
    std::fs::write(&config, std::fs::read_to_string(&config).unwrap() + "topic = \"/arm/joints\"\n").unwrap();
    optimize_fails(
        &t,
        &config,
        1,
        &["putt.mcap: no messages on topic /arm/joints", "/joint_states (5959 messages)"],
    );
}

#[test]
fn missing_joint() {
    let t = Tmp::new();
    let demo = t.mcap_demo();
    let config = t.config("e.toml", &demo, "");
    std::fs::write(&config, std::fs::read_to_string(&config).unwrap() + "joints = [\"j1\", \"elbow\"]\n")
        .unwrap();
    optimize_fails(
        &t,
        &config,
        1,
        &["putt.mcap: no joint named \"elbow\" (joints in the file: j1, j2, j3, j4)"],
    );
}

fn csv_case(content: &str, texts: &[&str]) {
    let t = Tmp::new();
    let demo = t.file("bad.csv", content);
    let config = t.config("e.toml", &demo, "");
    optimize_fails(&t, &config, 1, texts);
}

#[test]
fn bad_csv_header() {
    csv_case("t,j1,j2\n0,0,0\n", &["bad.csv:1:1: header starts with \"t\", expected `time,<joint names>`"]);
    csv_case("time,j1,j1\n0,0,0\n", &["bad.csv:1:3: joint \"j1\" appears twice"]);
}

#[test]
fn short_row() {
    csv_case("time,j1,j2\n0,0,0\n0.1,0\n", &["bad.csv:3: row has 2 fields, expected 3 (time,j1,j2)"]);
}

#[test]
fn non_number() {
    csv_case("time,j1,j2\n0,0,0\n0.1,0,abc\n", &["bad.csv:3:3: j2: expected a finite number, got \"abc\""]);
    csv_case("time,j1,j2\n0,0,0\n0.1,NaN,0\n", &["bad.csv:3:2: j1: expected a finite number"]);
}

#[test]
fn times_that_go_back_or_are_not_seconds() {
    csv_case("time,j1\n0,0\n0.1,0\n0.1,0\n", &["bad.csv:4:1: time 0.1 is not after"]);
    csv_case(
        "time,j1\n0,0\n2,0\n4,0\n",
        &[
            "bad.csv: the median interval between samples is 2 s (0.5 Hz)",
            "look like milliseconds (500 Hz if they are)",
        ],
    );
}

#[test]
fn usage_errors_exit_with_2() {
    phasemp(&["optimize"]).fails(2, "--config");
    phasemp(&["optimize", "--config", "a.toml", "--threads", "0"]).fails(2, "--threads");
    phasemp(&["frobnicate"]).fails(2, "unrecognized subcommand");
    phasemp(&["optimize", "--resume", "/nonexistent/run"]).fails(2, "no interrupted run there");
}

#[test]
fn convex_init_needs_multi_phase() {
    let (t, config) = with_config("[optimizer]\nmode = \"uniform_phase\"\ninit = \"convex\"\n");
    optimize_fails(&t, &config, 2, &["e.toml:6:8: optimizer.init: is \"convex\"", "multi_phase"]);
    let (t, config) = with_config("[optimizer]\ninit = \"warm\"\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:8:", "paper", "convex"]);
}

#[test]
fn bad_plan_section() {
    let (t, config) = with_config("[plan]\ngrid = 101\nweight = 1.0\n");
    optimize_fails(&t, &config, 2, &["e.toml:6:1:", "unknown field `weight`"]);
    let (t, config) = with_config("[plan]\ngrid = 2\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:8: plan.grid: is 2, expected"]);
    let (t, config) = with_config("[plan]\nspeed_limits = [1.0, 2.0]\n[optimizer]\ninit = \"convex\"\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:16: plan.speed_limits: has 2 entries", "4"]);
}

#[test]
fn bad_warm_start_section() {
    let (t, config) = with_config("[warm_start]\nspread = 0.01\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:1:", "unknown field `spread`", "velocity_spread"]);
    let (t, config) = with_config("[warm_start]\nvelocity_spread = 0.0\n");
    optimize_fails(
        &t,
        &config,
        2,
        &["e.toml:5:19: warm_start.velocity_spread: is 0, expected finite and > 0"],
    );
    let (t, config) = with_config("[warm_start]\nmax_variance = [1.0, 2.0]\n");
    optimize_fails(&t, &config, 2, &["e.toml:5:16: warm_start.max_variance: has 2 entries, expected", "10"]);
}

#[test]
fn an_infeasible_plan_is_a_run_error_naming_the_target() {
    let extra = "[plan]\nspeed_limits = [1.0, 5.0, 5.0, 5.0]\n[optimizer]\ninit = \"convex\"\n";
    let (t, config) = with_config(extra);
    optimize_fails(
        &t,
        &config,
        1,
        &["planning the timing for the target: joint 1 (j1) through 0.1 rad", "speed limit"],
    );
}

/// A target so far that every reward underflows to 0 runs (the user may
/// mean it) but says, on stderr and in the summary, why nothing is learnt.
#[test]
fn a_target_whose_rewards_all_underflow_is_warned_about() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config =
        t.config("far.toml", &demo, "[target]\nratio = 1e6\n[optimizer]\niterations = 2\nsamples = 4\n");
    let out = t.path("far");
    let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&out)]);
    run.success();
    let says = "so the optimizer cannot learn; lower task.beta below";
    assert!(run.stderr.contains(says), "{}", run.stderr);
    let summary = json(&out.join("summary.json"));
    assert!(summary["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains(says)));
    assert_eq!(summary["optimized"]["reward"].as_f64(), Some(0.0));
}

#[test]
fn a_velocity_list_or_shape_joint_that_does_not_fit_the_demonstration() {
    let (t, config) = with_config("[target]\nvelocity = [1.0, 0.0]\n");
    optimize_fails(
        &t,
        &config,
        2,
        &["e.toml:5:12: target.velocity: has 2 entries, expected a number or one per joint (4: "],
    );
    let (t, config) = with_config("[optimizer]\nmode = \"multi_phase_shape\"\n[shape]\njoints = [5]\n");
    optimize_fails(&t, &config, 2, &["e.toml:7:10: shape.joints: expected joint numbers from 1 to 4"]);
}

/// Long enough for any of these runs to fail on its own; a FIFO read that
/// blocks is killed after it.
const BLOCKED: std::time::Duration = std::time::Duration::from_secs(60);

/// Runs `optimize` on `config` within [`BLOCKED`], as [`optimize_fails`].
fn optimize_fails_within(t: &Tmp, config: &Path, code: i32, text: &str) {
    let out = t.path("run");
    let run = phasemp_within(&["optimize", "--config", s(config), "--out", s(&out)], BLOCKED);
    run.fails(code, text);
    assert_eq!(run.stderr.lines().count(), 1, "one message: {}", run.stderr);
    assert!(!out.exists() && !t.path("run.partial").exists(), "a run directory was left");
}

/// A FIFO as the demonstration or the config would block the read until a
/// writer comes: it is refused at once, named.
#[test]
fn a_fifo_as_demonstration_or_config_is_refused() {
    let t = Tmp::new();
    for name in ["demo.mcap", "demo.csv"] {
        let demo = fifo(&t, name);
        let config = t.config("e.toml", &demo, "");
        let says =
            format!("{}: cannot read the trajectory file: a FIFO (named pipe), not a regular file", s(&demo));
        optimize_fails_within(&t, &config, 1, &says);
    }
    let config = fifo(&t, "fifo.toml");
    let says =
        format!("{}: cannot read the config file: a FIFO (named pipe), not a regular file", s(&config));
    optimize_fails_within(&t, &config, 2, &says);
    let run = phasemp_within(&["check", "--config", s(&config)], BLOCKED);
    run.fails(2, &says);
    let demo_config = fifo(&t, "demo.toml");
    let out = t.path("demo");
    let run = phasemp_within(&["demo", "--config", s(&demo_config), "--out", s(&out)], BLOCKED);
    run.fails(2, "demo.toml: cannot read the demonstration config: a FIFO (named pipe), not a regular file");
    assert!(!out.exists());
}

/// `/dev/zero` never ends: as a config or a model file it is refused as the
/// device it is, not read until memory runs out.
#[test]
fn a_device_as_config_or_model_is_refused() {
    let t = Tmp::new();
    let zero = Path::new("/dev/zero");
    optimize_fails_within(
        &t,
        zero,
        2,
        "/dev/zero: cannot read the config file: a character device, not a regular file",
    );
    let (t, config) = with_config("[rollout]\nkind = \"arm\"\nmodel = \"/dev/zero\"\n");
    optimize_fails_within(
        &t,
        &config,
        1,
        "cannot read model file /dev/zero: a character device, not a regular file",
    );
    let out = t.path("demo");
    let run = phasemp_within(&["demo", "--model", "/dev/zero", "--out", s(&out)], BLOCKED);
    run.fails(1, "cannot read model file /dev/zero: a character device, not a regular file");
    assert!(!out.exists());
}

#[test]
fn a_directory_as_demonstration_is_refused() {
    let t = Tmp::new();
    let demo = t.path("putt.csv");
    std::fs::create_dir(&demo).unwrap();
    let config = t.config("e.toml", &demo, "");
    let says = format!("{}: cannot read the trajectory file: a directory, not a regular file", s(&demo));
    optimize_fails_within(&t, &config, 1, &says);
    let run = phasemp_within(&["convert", s(&demo), s(&t.path("out.mcap"))], BLOCKED);
    run.fails(1, &says);
}

/// `demo` writes the motor angles on /motor_states: the link angles' topic
/// must be another, or the file would not read back. Nothing is written.
#[test]
fn demo_refuses_the_motor_topic_for_the_link_angles() {
    let t = Tmp::new();
    let out = t.path("data");
    let run = phasemp_within(&["demo", "--out", s(&out), "--topic", "/motor_states"], BLOCKED);
    run.fails(2, "--topic /motor_states: that topic carries the executed motor angles; choose another");
    assert!(!out.exists());
}

/// MCAP log times are unsigned nanoseconds: a negative (or non-finite, or
/// too late) sample time is refused naming the sample, and no file is
/// written, where a CSV, which holds any finite time, reads it.
#[test]
fn times_an_mcap_cannot_hold_are_refused_on_write() {
    let t = Tmp::new();
    for (csv, says) in [
        (
            "time,j1\n-0.5,0\n0,1\n0.5,2\n",
            "topic /joint_states: sample 1 is at -0.5 s; an MCAP file holds times from 0 to below 2^31 s",
        ),
        ("time,j1\n0,0\n3e9,1\n", "topic /joint_states: sample 2 is at 3000000000 s"),
        ("time,j1\n0,0\n1e-10,1\n", "topic /joint_states: samples 1 and 2 are both at 0 ns"),
    ] {
        let input = t.file("in.csv", csv);
        let out = t.path("out.mcap");
        let run = phasemp_within(&["convert", s(&input), s(&out)], BLOCKED);
        run.fails(1, &format!("{}: {says}", s(&out)));
        assert!(!out.exists(), "{csv:?} was written");
    }
}

/// A joint name a CSV header cannot hold as it is (a comma, a double
/// quote, a line break, surrounding white space) is refused on writing a
/// CSV, and a run from such a demonstration (which writes CSV files) stops
/// before its first rollout; MCAP keeps any name.
#[test]
fn joint_names_a_csv_cannot_hold_are_refused() {
    use phasemp_experiment::formats::write;
    use phasemp_experiment::trajectory::Trajectory;
    let t = Tmp::new();
    for (name, holds) in
        [("a,b", "','"), ("say \"a\"", "'\"'"), ("a\nb", "'\\n'"), (" a", "surrounding white space")]
    {
        let names = vec!["j1".to_string(), name.to_string()];
        let q = putt().columns(0, 2).into_owned();
        let mcap = t.path("names.mcap");
        write(&mcap, "/joint_states", &Trajectory::at_rate(names, q, RATE)).unwrap();
        let back = phasemp_experiment::formats::read(&mcap, "/joint_states").unwrap();
        assert_eq!(back.names[1], name, "MCAP keeps the name");
        let csv = t.path("names.csv");
        let run = phasemp_within(&["convert", s(&mcap), s(&csv)], BLOCKED);
        let says = format!(
            "{}: joint 2 is named {name:?}, which holds {holds}: the header of a CSV trajectory",
            s(&csv)
        );
        run.fails(1, &says);
        assert!(!csv.exists());
        let config = t.config("e.toml", &mcap, "");
        let says = format!("{}: joint 2 is named {name:?}, which holds {holds}", s(&mcap));
        optimize_fails_within(&t, &config, 1, &says);
    }
}
