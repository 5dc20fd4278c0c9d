//! Recordings as a robot makes them: rosbag2 directories of several MCAP
//! files, joints in another order among others, a second publisher on the
//! topic, irregular times, times in other units. (The Python tests read
//! bags that the independent `rosbags` library wrote: tests/python.)

use crate::helpers::*;
use nalgebra::DMatrix;
use phasemp_experiment::formats;
use phasemp_experiment::trajectory::Trajectory;
use std::path::{Path, PathBuf};

const JOINTS: [&str; 4] = ["j1", "j2", "j3", "j4"];

/// The putt's samples `range`, under `names` (a permutation of the
/// joints, `grip` a joint of its own, at 0.02 rad).
fn part(range: std::ops::Range<usize>, names: &[&str]) -> Trajectory {
    let q = putt();
    let positions =
        DMatrix::from_fn(range.len(), names.len(), |i, j| match JOINTS.iter().position(|n| *n == names[j]) {
            Some(c) => q[(range.start + i, c)],
            None => 0.02,
        });
    let times = range.clone().map(|i| i as f64 / RATE).collect();
    Trajectory { names: names.iter().map(|n| n.to_string()).collect(), times, positions }
}

/// A rosbag2 directory of three MCAP files, listed in `metadata.yaml` as
/// rosbag2 writes it: the first half of the putt, the second half with the
/// joints in another order beside a gripper joint, and `grip` messages of
/// the gripper alone between the samples. Returns the directory.
fn bag(t: &Tmp) -> PathBuf {
    let dir = t.path("bag");
    std::fs::create_dir(&dir).unwrap();
    formats::write(&dir.join("bag_0.mcap"), "/joint_states", &part(0..3000, &JOINTS)).unwrap();
    let reordered = ["j3", "grip", "j1", "j4", "j2"];
    formats::write(&dir.join("bag_1.mcap"), "/joint_states", &part(3000..SAMPLES, &reordered)).unwrap();
    let mut gripper = part(0..100, &["grip"]);
    gripper.times.iter_mut().for_each(|x| *x = *x * 50.0 + 0.5 / RATE);
    formats::write(&dir.join("bag_2.mcap"), "/joint_states", &gripper).unwrap();
    let metadata = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
                    relative_file_paths:\n  - bag_0.mcap\n  - bag_1.mcap\n  - 'bag_2.mcap'\n  \
                    duration:\n    nanoseconds: 12412500000\n";
    std::fs::write(dir.join("metadata.yaml"), metadata).unwrap();
    dir
}

fn run(t: &Tmp, name: &str, demo: &Path, demonstration: &str) -> serde_json::Value {
    let extra = format!("{demonstration}\n{}", few_iterations("multi_phase"));
    let text = format!("[demonstration]\npath = {:?}\n{extra}", s(demo));
    let config = t.file(&format!("{name}.toml"), text);
    let out = t.path(name);
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out)]).success();
    json(&out.join("summary.json"))
}

#[test]
fn a_bag_of_several_files_gives_the_run_of_its_recording() {
    let t = Tmp::new();
    let dir = bag(&t);
    let from_bag = run(&t, "run_bag", &dir, "joints = [\"j1\", \"j2\", \"j3\", \"j4\"]");
    let from_file = run(&t, "run_file", &t.mcap_demo(), "");
    let read = &from_bag["demonstration"]["read"];
    assert_eq!(read["files"], 3);
    assert_eq!(read["messages"], SAMPLES + 100);
    assert_eq!(read["skipped"], 100, "the gripper's own messages");
    assert_eq!(read["time"], "header");
    assert_eq!(read["equally_spaced"], true);
    // An equally spaced recording is resampled as it is from one file: the
    // same run, bit for bit.
    for key in ["target", "original", "optimized", "initialization", "history"] {
        assert_eq!(from_bag[key], from_file[key], "{key}");
    }
    let (a, b) = (&from_bag["demonstration"], &from_file["demonstration"]);
    for key in ["samples", "rate", "joints", "dt", "fit_rms_residual"] {
        assert_eq!(a[key], b[key], "demonstration.{key}");
    }
    // Without a choice of joints the messages disagree, which says how to choose.
    let config = t.file("all.toml", format!("[demonstration]\npath = {:?}\n", s(&dir)));
    let e = phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("all"))]);
    e.fails(1, "bag: topic /joint_states: message 2 names joints [grip], message 1 [j1, j2, j3, j4] (choose joints with demonstration.joints");
}

#[test]
fn a_bag_whose_metadata_is_wrong_is_named() {
    let t = Tmp::new();
    let dir = bag(&t);
    let config = t.file("e.toml", format!("[demonstration]\npath = {:?}\njoints = [\"j1\"]\n", s(&dir)));
    let optimize = || phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("run"))]);
    let metadata = dir.join("metadata.yaml");
    std::fs::write(
        &metadata,
        "rosbag2_bagfile_information:\n  relative_file_paths:\n  - ../elsewhere.mcap\n",
    )
    .unwrap();
    optimize().fails(
        1,
        "metadata.yaml: relative_file_paths names \"../elsewhere.mcap\"; expected .mcap files inside",
    );
    std::fs::write(&metadata, "rosbag2_bagfile_information:\n  relative_file_paths:\n  - absent.mcap\n")
        .unwrap();
    optimize().fails(1, "absent.mcap: cannot read the trajectory file");
    std::fs::write(&metadata, [0xff, 0xfe]).unwrap();
    optimize().fails(1, "metadata.yaml: cannot read the rosbag2 metadata");
    std::fs::remove_file(&metadata).unwrap();
    optimize().fails(1, "bag: a directory without metadata.yaml, so no rosbag2 bag");
    assert!(!t.path("run").exists());
}

/// The putt at irregular times: interval `i` stretched by a deterministic
/// few percent, with samples 2000-2003 lost (a gap of 5 intervals) and
/// every 97th lost alone (2 intervals: no gap).
fn irregular_csv(t: &Tmp, scale: f64) -> (PathBuf, Vec<f64>) {
    let q = putt();
    let kept: Vec<usize> = (0..SAMPLES).filter(|i| !(2000..2004).contains(i) && i % 97 != 50).collect();
    let time = |i: usize| (i as f64 + 0.04 * ((i * 7919) % 13) as f64 / 13.0 - 0.02) / RATE;
    let mut text = String::from("time,j1,j2,j3,j4\n");
    let mut times = Vec::new();
    for &i in &kept {
        let at = if i == 0 { 0.0 } else { time(i) };
        times.push(at);
        text.push_str(&format!("{}", at * scale));
        (0..4).for_each(|j| text.push_str(&format!(",{}", q[(i, j)])));
        text.push('\n');
    }
    (t.file("irregular.csv", text), times)
}

#[test]
fn an_irregular_csv_is_resampled_with_its_gap_named() {
    let t = Tmp::new();
    let (csv, times) = irregular_csv(&t, 1.0);
    let summary = run(&t, "run", &csv, "");
    let read = &summary["demonstration"]["read"];
    assert_eq!((read["time"].as_str(), read["equally_spaced"].as_bool()), (Some("csv"), Some(false)));
    // The gap: after the last kept sample before the lost 2000-2003.
    let before = times.iter().position(|&x| x > 1999.5 / RATE).unwrap() - 1;
    let gaps = read["gaps"].as_array().unwrap();
    assert_eq!(gaps.len(), 1, "{gaps:?}: single losses are no gap");
    assert_eq!(gaps[0]["sample"], before + 1);
    assert_eq!(gaps[0]["time"].as_f64().unwrap(), times[before]);
    assert_eq!(gaps[0]["length"].as_f64().unwrap(), times[before + 1] - times[before]);
    let warning = format!("after sample {} at {:.6} s", before + 1, times[before]);
    let warnings = summary["warnings"].as_array().unwrap();
    assert!(warnings.iter().any(|w| w.as_str().unwrap().contains(&warning)), "{warnings:?}");
    // The recording at its own rate: the putt's nominal 480 Hz, to the
    // nearest whole number of median intervals over its duration.
    let rate = summary["demonstration"]["rate"].as_f64().unwrap();
    assert!((rate - RATE).abs() < 0.01 * RATE, "{rate}");
    // The same times in milliseconds: refused, naming the unit; read with
    // demonstration.time_unit, the same run.
    let t2 = Tmp::new();
    let (moved, _) = irregular_csv(&t2, 1e3);
    let config = t2.file("e.toml", format!("[demonstration]\npath = {:?}\n", s(&moved)));
    let refused = phasemp(&["optimize", "--config", s(&config), "--out", s(&t2.path("r"))]);
    refused.fails(1, "the times look like milliseconds (");
    refused.fails(1, "say so with demonstration.time_unit (\"ms\", \"us\" or \"ns\")");
    assert!(!t2.path("r").exists());
    let in_ms = run(&t2, "ms", &moved, "time_unit = \"ms\"");
    let rate_ms = in_ms["demonstration"]["rate"].as_f64().unwrap();
    assert!((rate_ms - rate).abs() < 1e-9 * rate, "{rate_ms} against {rate}");
}

#[test]
fn a_recording_too_long_for_its_interval_is_refused_before_it_is_allocated() {
    let t = Tmp::new();
    // A median interval of 1 ns over 0.25 s: 2.5e8 samples of 2 joints.
    let csv = t.file("long.csv", "time,j1,j2\n0,0,0\n0.000000001,0,0\n0.000000002,0.1,0\n0.25,0.2,0\n");
    let config = t.file("e.toml", format!("[demonstration]\npath = {:?}\n", s(&csv)));
    let e = phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("r"))]);
    e.fails(1, "long.csv: 0.25 s at a median interval of 0.000000001 s: the demonstration at its own rate: samples = 250000001 times joints = 2");
}
