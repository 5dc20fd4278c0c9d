//! Runs with `optimizer.method = "cmaes"` (docs/method.md §4.3): the same
//! files whatever the thread count, a resumed run equal to an uninterrupted
//! one, and a run directory that says which optimizer ran.

use crate::helpers::*;
use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

/// Every file of a run directory, by name.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let path = e.unwrap().path();
            (path.file_name().unwrap().to_string_lossy().into_owned(), fs::read(&path).unwrap())
        })
        .collect()
}

fn assert_same_files(a: &Path, b: &Path) {
    let (a, b) = (files(a), files(b));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (name, bytes) in &a {
        assert!(bytes == &b[name], "{name} differs");
    }
}

#[test]
fn a_cmaes_run_does_not_depend_on_the_threads_and_resumes_byte_for_byte() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let extra = format!("{}method = \"cmaes\"\n[output]\nfigures = false\n", few_iterations("multi_phase"));
    let config = t.config("e.toml", &demo, &extra);
    let run = |out: &Path, more: &[&str]| {
        let mut args = vec!["optimize", "--config", s(&config), "--out", s(out), "--quiet"];
        args.extend(more);
        phasemp(&args).success();
    };
    let (one, two, parts) = (t.path("one"), t.path("two"), t.path("parts"));
    run(&one, &["--threads", "1"]);
    run(&two, &["--threads", "2"]);
    // The paths of the working directory differ between runs; nothing else.
    assert_same_files(&one, &two);
    run(&parts, &["--threads", "2", "--stop-after", "3"]);
    let partial = t.path("parts.partial");
    let checkpoint = json(&partial.join("checkpoint.json"));
    assert_eq!(checkpoint["cmaes"]["iteration"], 3);
    assert!(checkpoint.get("rwr").is_none());
    assert!(checkpoint["cmaes"]["sigma"].as_f64().unwrap() > 0.0);
    // A record appended just before a kill, not yet covered by the
    // checkpoint, is dropped on resume.
    let records = partial.join("records.jsonl");
    let mut text = fs::read_to_string(&records).unwrap();
    text.push_str("{\"cut\": ");
    fs::write(&records, text).unwrap();
    phasemp(&["optimize", "--resume", s(&parts), "--quiet", "--threads", "1"]).success();
    assert_same_files(&one, &parts);
    // The run says which optimizer ran, and with which step sizes.
    let summary = json(&one.join("summary.json"));
    assert_eq!(summary["method"], "cmaes");
    assert_eq!(summary["initialization"]["step_size"], 1.0);
    let history = fs::read_to_string(one.join("history.csv")).unwrap();
    let header: Vec<&str> = history.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "step_size").expect("a step_size column");
    let sigmas: Vec<f64> =
        history.lines().skip(1).map(|l| l.split(',').nth(column).unwrap().parse().unwrap()).collect();
    assert_eq!(sigmas.len(), 6);
    assert!(sigmas.iter().all(|s| s.is_finite() && *s > 0.0), "{sigmas:?}");
    assert!(fs::read_to_string(one.join("config.toml")).unwrap().contains("method = \"cmaes\""));
}

#[test]
fn a_checkpoint_of_the_other_optimizer_is_refused() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("e.toml", &demo, &few_iterations("multi_phase"));
    let parts = t.path("parts");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&parts), "--quiet", "--stop-after", "2"])
        .success();
    // The resolved config now asks for CMA-ES while the checkpoint holds RWR.
    let resolved = t.path("parts.partial/config.toml");
    let text = fs::read_to_string(&resolved).unwrap();
    fs::write(&resolved, text.replace("[optimizer]\n", "[optimizer]\nmethod = \"cmaes\"\n")).unwrap();
    let run = phasemp(&["optimize", "--resume", s(&parts)]);
    run.fails(1, "optimizer.method was absent, is \"cmaes\"");
}

#[test]
fn cmaes_meets_the_v_a_target_within_2_percent() {
    let t = Tmp::new();
    let demo = t.mcap_demo();
    // As the RWR test in main.rs: on the reproduction every joint's target is reachable.
    let extra = "[optimizer]\nmethod = \"cmaes\"\n[target]\nreference = \"reproduction\"\n[output]\nfigures = false\n";
    let config = t.config("va.toml", &demo, extra);
    let out = t.path("va");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    let summary = json(&out.join("summary.json"));
    let error = summary["optimized"]["target_error"].as_f64().unwrap();
    assert!(error < 0.02, "joint 1 misses its target by {:.2} %", 100.0 * error);
}
