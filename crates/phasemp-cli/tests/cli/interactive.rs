//! `task.kind = "measured"` with `phasemp optimize --interactive`: each
//! rollout's reward typed in at the prompt, here through a pipe.

use crate::helpers::*;
use std::fs;
use std::io::Write;
use std::process::{Command, Stdio};

/// Two iterations of two samples and the policy mean, rewarded by what is typed.
const TYPED: &str = "[optimizer]\niterations = 2\nsamples = 2\n[task]\nkind = \"measured\"\n\
                     [task.options]\nwhat = \"reward\"\ntimeout = 30.0\n[output]\nfigures = false\n";

/// What the prompt prints each time it asks.
const ASKED: &str = "measured value of the movement just executed";

/// `phasemp args...` with `input` on its standard input, closed after it.
fn typed(args: &[&str], input: &str) -> Run {
    let mut child = Command::new(env!("CARGO_BIN_EXE_phasemp"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// The rows of `history.csv` in `dir`: iteration, mean reward, policy mean reward.
fn rewards(dir: &std::path::Path) -> Vec<(f64, f64)> {
    let history = fs::read_to_string(dir.join("history.csv")).unwrap();
    let mut lines = history.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |name| header.iter().position(|h| *h == name).unwrap();
    let (mean, policy) = (at("mean_reward"), at("policy_mean_reward"));
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .map(|v| (v[mean].parse().unwrap(), v[policy].parse().unwrap()))
        .collect()
}

/// Six rollouts (two iterations of 2 samples and the mean), then the
/// three executions of the outputs (mu_0 twice, the optimum).
const VALUES: [&str; 9] = ["0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7", "0.8", "0.9"];

#[test]
fn typed_rewards_are_the_rollouts_rewards_and_bad_input_is_asked_again() {
    let t = Tmp::new();
    let config = t.config("e.toml", &t.csv_demo(), TYPED);
    let out = t.path("run");
    let input = format!("abc\n1.5\n{}\n", VALUES.join("\n"));
    let run = typed(&["optimize", "--config", s(&config), "--out", s(&out), "--interactive"], &input);
    run.success();
    assert_eq!(run.stderr.matches(ASKED).count(), 9, "{}", run.stderr);
    assert!(run.stderr.contains("\"abc\" is not a number; type the reward, 0 to 1"), "{}", run.stderr);
    assert!(run.stderr.contains("1.5 is not a reward: expected a number from 0 to 1"), "{}", run.stderr);
    // The mean of each iteration's two samples, and its policy mean's.
    let expected = [((0.1 + 0.2) / 2.0, 0.3), ((0.4 + 0.5) / 2.0, 0.6)];
    for ((mean, policy), (want_mean, want_policy)) in rewards(&out).into_iter().zip(expected) {
        assert!((mean - want_mean).abs() < 1e-12 && policy == want_policy, "{mean} {policy}");
    }
    // Without the prompt, the ideal plant measures nothing outside.
    let without = phasemp(&["optimize", "--config", s(&config), "--out", s(&t.path("other")), "--quiet"]);
    without
        .fails(2, "task.kind: is \"measured\" without --interactive, which needs a value measured outside");
}

#[test]
fn the_input_ending_stops_the_run_with_its_checkpoint_and_a_resume_asks_only_the_rest() {
    let t = Tmp::new();
    let config = t.config("e.toml", &t.csv_demo(), TYPED);
    let (whole, parts) = (t.path("whole"), t.path("parts"));
    let all = format!("{}\n", VALUES.join("\n"));
    typed(&["optimize", "--config", s(&config), "--out", s(&whole), "--interactive", "--quiet"], &all)
        .success();
    // Four values: the first iteration and the first rollout of the second.
    let four = format!("{}\n", VALUES[..4].join("\n"));
    let stopped = typed(&["optimize", "--config", s(&config), "--out", s(&parts), "--interactive"], &four);
    stopped.fails(
        1,
        "iteration 2, rollout 2: the input ended before a value was typed at the prompt (--interactive)",
    );
    assert!(!parts.exists());
    let checkpoint = json(&t.path("parts.partial").join("checkpoint.json"));
    assert_eq!(checkpoint["rwr"]["iteration"], 1);
    assert_eq!(checkpoint["rollouts"].as_array().unwrap().len(), 1, "{checkpoint}");
    let rest = format!("{}\n", VALUES[4..].join("\n"));
    let resumed = typed(&["optimize", "--resume", s(&parts), "--interactive"], &rest);
    resumed.success();
    assert_eq!(resumed.stderr.matches(ASKED).count(), 5, "only the unanswered rollouts: {}", resumed.stderr);
    for file in ["summary.json", "history.csv", "checkpoint.json", "optimized.csv"] {
        assert!(fs::read(whole.join(file)).unwrap() == fs::read(parts.join(file)).unwrap(), "{file} differs");
    }
}

#[test]
fn no_value_within_the_timeout_stops_the_run_naming_the_setting() {
    let t = Tmp::new();
    let config = t.config("e.toml", &t.csv_demo(), &TYPED.replace("timeout = 30.0", "timeout = 0.5"));
    let out = t.path("run");
    let mut child = Command::new(env!("CARGO_BIN_EXE_phasemp"))
        .args(["optimize", "--config", s(&config), "--out", s(&out), "--interactive"])
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Standard input stays open and silent.
    let _input = child.stdin.take().unwrap();
    let started = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(started.elapsed().as_secs() < 60, "still waiting at the prompt");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(
            "iteration 1, rollout 1: no value was typed at the prompt within 0.5 s (task.options.timeout)"
        ),
        "{stderr}"
    );
    assert!(t.path("run.partial").join("checkpoint.json").is_file());
}
