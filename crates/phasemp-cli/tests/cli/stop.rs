//! `optimizer.stop`: a run ends once its policy mean succeeded in enough
//! consecutive iterations, says so in its summary, and resumes to the same
//! end; a run that never gets there runs every iteration.

use crate::helpers::*;
use std::fs;
use std::path::Path;

/// A velocity run on ideal tracking with the stop rule `stop`.
fn velocity_run(iterations: usize, stop: &str) -> String {
    format!(
        "[optimizer]\nmode = \"multi_phase\"\niterations = {iterations}\nsamples = 12\n\
         [optimizer.stop]\n{stop}\n[target]\nreference = \"reproduction\"\n[output]\nfigures = false\n"
    )
}

/// Per record of `records.jsonl`, the policy mean's relative error at
/// joint 1 against `target` (from the crossing it recorded, not the flag;
/// nalgebra writes a vector as `[[entries], rows, null]`).
fn mean_errors(dir: &Path, target: f64) -> Vec<f64> {
    let text = fs::read_to_string(dir.join("records.jsonl")).unwrap();
    text.lines()
        .map(|line| {
            let record: serde_json::Value = serde_json::from_str(line).unwrap();
            let crossing = &record["report"]["mean_crossings"][0];
            (crossing["velocity"][0][0].as_f64().unwrap() - target).abs() / target.abs()
        })
        .collect()
}

#[test]
fn a_run_stops_after_its_mean_met_the_target_in_consecutive_iterations_and_resumes_there() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("stop.toml", &demo, &velocity_run(100, "consecutive = 2\ntarget_error = 0.05"));
    let out = t.path("whole");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    let summary = json(&out.join("summary.json"));
    let stop = &summary["stop"];
    let done = stop["iteration"].as_u64().unwrap() as usize;
    assert_eq!(stop["stopped_early"], true, "{stop}");
    assert_eq!(summary["iterations"].as_u64().unwrap() as usize, done);
    assert!(done < 100, "{stop}");
    // The rule by its definition, on the crossings the records hold: the
    // last two means within 5 % of the target, and no two in a row before.
    let target = f64s(&summary["target"]["velocity"])[0];
    let errors = mean_errors(&out, target);
    assert_eq!(errors.len(), done);
    let within: Vec<bool> = errors.iter().map(|e| *e < 0.05).collect();
    assert!(within[done - 2] && within[done - 1], "{errors:?}");
    assert!(
        !within[..done - 1].windows(2).any(|w| w[0] && w[1]),
        "it should have stopped sooner: {errors:?}"
    );
    let first = within.iter().position(|w| *w).unwrap() + 1;
    assert_eq!(stop["first_success"].as_u64().unwrap() as usize, first);
    assert_eq!(stop["rollouts_to_first_success"].as_u64().unwrap() as usize, first * 13);
    assert_eq!(stop["rollouts"].as_u64().unwrap() as usize, done * 13);
    assert!(stop["reason"].as_str().unwrap().contains("2 consecutive iterations"), "{stop}");
    assert_eq!(fs::read_to_string(out.join("history.csv")).unwrap().lines().count(), done + 1);
    // The result is the mean the last iteration found successful (the one
    // the iteration before left), not the untested update after it.
    let text = fs::read_to_string(out.join("records.jsonl")).unwrap();
    let records: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let tested = f64s(&records[done - 2]["mean"]);
    let theta = summary["optimized"]["theta"].as_object().unwrap();
    assert_eq!(theta.len(), tested.len());
    for ((name, value), mean) in theta.iter().zip(&tested) {
        // Projected onto the bounds: T to its nearest integer.
        let projected = if name == "T" { mean.round() } else { *mean };
        assert_eq!(value.as_f64().unwrap(), projected, "{name}");
    }
    let error = summary["optimized"]["target_error"].as_f64().unwrap();
    assert!(error < 0.05 && (error - errors[done - 1]).abs() < 1e-12, "{error} against {errors:?}");
    // Paused before the end and resumed: the same run, byte for byte.
    let parts = t.path("parts");
    let pause = (done - 1).to_string();
    phasemp(&["optimize", "--config", s(&config), "--out", s(&parts), "--quiet", "--stop-after", &pause])
        .success();
    assert!(!parts.exists());
    phasemp(&["optimize", "--resume", s(&parts), "--quiet", "--threads", "1"]).success();
    for file in ["summary.json", "history.csv", "checkpoint.json", "records.jsonl"] {
        assert!(fs::read(out.join(file)).unwrap() == fs::read(parts.join(file)).unwrap(), "{file} differs");
    }
}

#[test]
fn a_run_whose_mean_never_succeeds_runs_every_iteration() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    let config = t.config("never.toml", &demo, &velocity_run(5, "consecutive = 1\ntarget_error = 1e-9"));
    let out = t.path("run");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    let summary = json(&out.join("summary.json"));
    let stop = &summary["stop"];
    assert_eq!(stop["stopped_early"], false, "{stop}");
    assert_eq!((stop["iteration"].as_u64(), summary["iterations"].as_u64()), (Some(5), Some(5)));
    assert!(stop["first_success"].is_null() && stop["rollouts_to_first_success"].is_null(), "{stop}");
    let target = f64s(&summary["target"]["velocity"])[0];
    assert!(mean_errors(&out, target).iter().all(|e| *e >= 1e-9));
    assert!(stop["reason"].as_str().unwrap().starts_with("every iteration ran"), "{stop}");
    // Without the rule there is no stop section, and the run is the same.
    let plain = t.config("plain.toml", &demo, &velocity_run(5, "consecutive = 0"));
    let plain_out = t.path("plain");
    phasemp(&["optimize", "--config", s(&plain), "--out", s(&plain_out), "--quiet"]).success();
    assert!(json(&plain_out.join("summary.json")).get("stop").is_none());
    assert_eq!(
        fs::read(out.join("records.jsonl")).unwrap(),
        fs::read(plain_out.join("records.jsonl")).unwrap()
    );
}

#[test]
fn bad_stop_settings_are_errors_naming_the_key() {
    let t = Tmp::new();
    let demo = t.csv_demo();
    for (stop, says) in [
        ("consecutive = -1", "optimizer.stop.consecutive: invalid value: integer `-1`"),
        ("target_error = inf", "optimizer.stop.target_error: is inf, expected a finite number > 0"),
        ("target_error = 0.0", "optimizer.stop.target_error: is 0, expected a finite number > 0"),
        ("holed = 3", "unknown field `holed`"),
    ] {
        let config = t.config("bad.toml", &demo, &velocity_run(5, stop));
        let out = t.path("bad");
        phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).fails(2, says);
        assert!(!out.exists() && !t.path("bad.partial").exists());
    }
}
