//! A setting that leaves nothing to optimize is said, not hidden behind a
//! reward of 0: a run whose original movement has no crossing, or whose
//! every rollout fails, lists why under `degenerate` in its summary and
//! exits 1, its directory published so that the user can look.

use crate::helpers::*;

/// A short run of the putt on few samples with `extra` TOML.
fn short(t: &Tmp, name: &str, extra: &str) -> std::path::PathBuf {
    let base = "resample = 200\n[optimizer]\niterations = 2\nsamples = 4\n[output]\nfigures = false\n";
    t.config(name, &t.csv_demo(), &format!("{base}{extra}"))
}

#[test]
fn a_run_without_any_crossing_says_so_and_exits_1() {
    let t = Tmp::new();
    // A shape basis so wide that every function is flat, or a ridge so
    // strong that every weight is ~0: the movement stands still at one pose.
    for (name, extra) in
        [("wide", "[primitive]\nn = 10\nvariance = 1e300\n"), ("ridge", "[primitive]\nn = 10\nridge = 3e9\n")]
    {
        let config = short(&t, &format!("{name}.toml"), extra);
        let out = t.path(name);
        let run = phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]);
        run.fails(1, "the run optimized nothing: the original movement (mu_0) executed by the plant does not pass joint 1 through 0.1 rad");
        assert!(run.stderr.contains("every one of the 8 rollouts failed to pass joint 1 through 0.1 rad (8 without a crossing, 0 not finite, 0 failed)"), "{}", run.stderr);
        assert!(
            run.stderr.contains(&format!("its directory {} is published", out.display())),
            "{}",
            run.stderr
        );
        let summary = json(&out.join("summary.json"));
        let problems = summary["degenerate"].as_array().unwrap();
        assert_eq!(problems.len(), 2, "{name}: {problems:?}");
        assert!(problems[1].as_str().unwrap().starts_with("every one of the 8 rollouts"), "{problems:?}");
        assert!(!t.path(&format!("{name}.partial")).exists());
    }
    // A run that crosses lists nothing and exits 0.
    let config = short(&t, "fine.toml", "");
    let out = t.path("fine");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    assert!(json(&out.join("summary.json")).get("degenerate").is_none());
}

#[test]
fn an_arm_model_with_a_massless_link_is_refused_naming_file_and_body() {
    let t = Tmp::new();
    let xml = std::fs::read_to_string(model_file()).unwrap();
    let model = t.file("massless.xml", xml.replacen("mass=\"0.35\"", "mass=\"0\"", 1));
    let extra = format!("[rollout]\nkind = \"arm\"\nmodel = {:?}\n", s(&model));
    let config = short(&t, "arm.toml", &extra);
    let says = format!("{}: body link3: <inertial> mass is 0, expected > 0", model.display());
    phasemp(&["check", "--config", s(&config)]).fails(1, &says);
    let out = t.path("arm");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).fails(1, &says);
    assert!(!out.exists() && !t.path("arm.partial").exists());
}
