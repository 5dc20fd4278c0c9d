//! `phasemp sweep`: a grid of overrides over a base experiment, each case
//! an ordinary run directory, the table gathered from them; re-running
//! skips what is complete, a failing case does not stop the others, bad
//! overrides are refused before anything runs.

use crate::helpers::*;
use std::fs;
use std::path::{Path, PathBuf};

/// A base config on the test putt (ideal tracking, a short run) and a
/// sweep file over it with `body`.
fn sweep_file(t: &Tmp, body: &str) -> PathBuf {
    let demo = t.csv_demo();
    let base =
        t.config("base.toml", &demo, "[optimizer]\nmode = \"multi_phase\"\niterations = 4\nsamples = 10\n");
    t.file("sweep.toml", format!("base = {:?}\n{body}", s(&base)))
}

fn rows(out: &Path) -> Vec<Vec<String>> {
    let text = fs::read_to_string(out.join("sweep.csv")).unwrap();
    text.lines().map(|l| l.split(',').map(String::from).collect()).collect()
}

const GRID: &str = "[grid]\n\"target.ratio\" = [1.5, 2.0]\n\"optimizer.seed\" = [1, 2]\n";

#[test]
fn a_grid_sweep_runs_every_case_as_its_own_run_and_tabulates_them() {
    let t = Tmp::new();
    let sweep = sweep_file(&t, GRID);
    let out = t.path("sw");
    phasemp(&["sweep", "--config", s(&sweep), "--out", s(&out), "--jobs", "2", "--quiet"]).success();
    let table = rows(&out);
    let header = &table[0];
    assert_eq!(&header[..4], ["case", "optimizer.seed", "target.ratio", "status"]);
    assert_eq!(table.len(), 5, "a header and 4 cases");
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for row in &table[1..] {
        assert_eq!(row[col("status")], "complete", "{row:?}");
        // Each case is an ordinary run: the same as `phasemp optimize` on
        // its config, byte for byte.
        let name = &row[0];
        let single = t.path(&format!("single-{name}"));
        let config = out.join("cases").join(format!("{name}.toml"));
        phasemp(&["optimize", "--config", s(&config), "--out", s(&single), "--quiet"]).success();
        for file in ["summary.json", "history.csv", "optimized.csv"] {
            assert!(
                fs::read(single.join(file)).unwrap() == fs::read(out.join(name).join(file)).unwrap(),
                "{name}/{file}"
            );
        }
        // The table's figures are the summary's.
        let summary = json(&out.join(name).join("summary.json"));
        let reward: f64 = row[col("reward")].parse().unwrap();
        assert_eq!(reward, summary["optimized"]["reward"].as_f64().unwrap());
        let asked: f64 = row[col("target.ratio")].parse().unwrap();
        assert_eq!(summary["target"]["ratio"].as_f64().unwrap(), asked);
        let achieved: f64 = row[col("achieved_ratio")].parse().unwrap();
        let v = summary["optimized"]["crossing_velocity"][0].as_f64().unwrap();
        let original = summary["target"]["original_velocity"]["recording"][0].as_f64().unwrap();
        assert!((achieved - v / original).abs() < 1e-12, "{achieved} vs {}", v / original);
    }
    assert!(fs::read_to_string(out.join("sweep.svg")).unwrap().contains("achieved against asked"));
    // Again: nothing runs, nothing changes.
    let before = fs::read(out.join(&table[1][0]).join("summary.json")).unwrap();
    let again = phasemp(&["sweep", "--config", s(&sweep), "--out", s(&out)]);
    again.success();
    assert_eq!(again.stderr.matches("complete already").count(), 4, "{}", again.stderr);
    assert_eq!(fs::read(out.join(&table[1][0]).join("summary.json")).unwrap(), before);
}

#[test]
fn an_interrupted_sweep_completes_without_redoing_finished_cases() {
    let t = Tmp::new();
    // Cases of about a second each, so that the kill comes mid-sweep.
    let sweep = sweep_file(&t, &format!("{GRID}\"optimizer.iterations\" = [80]\n"));
    let out = t.path("sw");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_phasemp"))
        .args(["sweep", "--config", s(&sweep), "--out", s(&out), "--quiet"])
        .spawn()
        .unwrap();
    let first = out.join("iterations-80_seed-1_ratio-1.5/summary.json");
    let started = std::time::Instant::now();
    while !first.exists() {
        assert!(started.elapsed().as_secs() < 120, "the first case never finished");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done_before: Vec<_> = fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("summary.json").is_file())
        .map(|e| (e.file_name(), fs::metadata(e.path().join("summary.json")).unwrap().modified().unwrap()))
        .collect();
    assert!(!done_before.is_empty() && done_before.len() < 4, "{} cases done at the kill", done_before.len());
    let rerun = phasemp(&["sweep", "--config", s(&sweep), "--out", s(&out)]);
    rerun.success();
    assert_eq!(rerun.stderr.matches("complete already").count(), done_before.len(), "{}", rerun.stderr);
    for (name, modified) in done_before {
        let now = fs::metadata(out.join(&name).join("summary.json")).unwrap().modified().unwrap();
        assert_eq!(now, modified, "{name:?} was run again");
    }
    let table = rows(&out);
    let status = table[0].iter().position(|h| h == "status").unwrap();
    assert!(table[1..].iter().all(|r| r[status] == "complete"), "{table:?}");
}

#[test]
fn a_failing_case_is_reported_and_the_others_go_on() {
    let t = Tmp::new();
    let body = "[[case]]\n\"target.ratio\" = 1.5\n[[case]]\n\"target.position\" = 3.0\n[[case]]\n\"target.ratio\" = 2.0\n";
    let sweep = sweep_file(&t, body);
    let out = t.path("sw");
    let run = phasemp(&["sweep", "--config", s(&sweep), "--out", s(&out), "--quiet"]);
    run.fails(1, "1 of 3 cases failed");
    let table = rows(&out);
    let status: Vec<&str> = table[1..].iter().map(|r| r[3].as_str()).collect();
    assert_eq!(status, ["complete", "failed", "complete"]);
    let text = fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert!(text.contains("never passes 3"), "{text}");
}

#[test]
fn bad_sweeps_are_refused_before_anything_runs() {
    let t = Tmp::new();
    let cases = [
        ("[grid]\n\"target.ratoi\" = [1.0]\n", "case ratoi-1.0: ", "unknown field `ratoi`"),
        ("[grid]\n\"target.ratio\" = [\"fast\"]\n", "case ratio-fast: ", "target.ratio"),
        ("[grid]\n\"target.ratio\" = [-1.0]\n", "case ratio--1.0: ", "target.ratio: is -1"),
        ("[grid]\n\"target.ratio\" = []\n", "", "grid.\"target.ratio\": expected a non-empty list of values"),
        ("[grid]\n", "", "the sweep has no cases"),
        ("[grid]\n\"target..ratio\" = [1.0]\n", "", "is not a dotted config key"),
        ("[grid]\n\"target.ratio.x\" = [1.0]\n", "case x-1.0: ", "target.ratio: invalid type: map"),
        ("[grid]\n\"optimizer.mode.x\" = [1.0]\n", "", "optimizer.mode is not a table"),
        ("[sweep]\n", "", "unknown field `sweep`"),
    ];
    for (i, (body, case, says)) in cases.into_iter().enumerate() {
        let sweep = sweep_file(&t, body);
        let out = t.path(&format!("bad{i}"));
        let run = phasemp(&["sweep", "--config", s(&sweep), "--out", s(&out)]);
        run.fails(2, says);
        assert!(run.stderr.contains(&format!("sweep.toml: {case}")), "{}", run.stderr);
        assert!(!out.exists(), "{body}: {} was created", out.display());
    }
    let missing = t.file("missing.toml", "base = \"nowhere.toml\"\n[grid]\n\"target.ratio\" = [1.0]\n");
    phasemp(&["sweep", "--config", s(&missing), "--out", s(&t.path("m"))]).fails(1, "nowhere.toml");
    let user = t.path("mine");
    fs::create_dir(&user).unwrap();
    fs::write(user.join("notes.txt"), "mine").unwrap();
    let sweep = sweep_file(&t, GRID);
    phasemp(&["sweep", "--config", s(&sweep), "--out", s(&user)])
        .fails(2, "is not a directory phasemp sweep made");
}
