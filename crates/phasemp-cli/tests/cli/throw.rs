//! The throw plant and task end to end: a short run of the shipped 0.3 m
//! throw reports the release and the landing, writes the flights (CSV and
//! a `/flight` topic), rewards the landing's distance to the target and
//! draws the flights; bad throw settings are errors naming their key.

use crate::helpers::*;
use std::fs;
use std::path::{Path, PathBuf};

/// The shipped `throw_0_3m_multi_phase.toml` with `edit` applied, next to
/// a link to the repository's `data/`, as `name`.
fn shipped_throw(t: &Tmp, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let data = t.path("data");
    if !data.exists() {
        std::os::unix::fs::symlink(fs::canonicalize(repo.join("data")).unwrap(), &data).unwrap();
        fs::create_dir(t.path("experiments")).unwrap();
    }
    let text = fs::read_to_string(repo.join("experiments/throw_0_3m_multi_phase.toml")).unwrap();
    let path = t.path(&format!("experiments/{name}"));
    fs::write(&path, edit(text)).unwrap();
    path
}

fn short(text: String) -> String {
    text.replace("iterations = 15", "iterations = 2").replace("samples = 12", "samples = 4")
}

#[test]
fn a_throw_run_reports_the_flight_rewards_the_landing_and_draws_the_flights() {
    let t = Tmp::new();
    let config = shipped_throw(&t, "throw.toml", short);
    let out = t.path("run");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    let summary = json(&out.join("summary.json"));
    let throw = &summary["throw"];
    let layout = &throw["layout"];
    let (origin, direction, target) =
        (f64s(&layout["origin"]), f64s(&layout["direction"]), f64s(&layout["target"]));
    // The target lies 0.3 m from the original release along the
    // horizontal direction the ball left in.
    let release = &throw["original"]["release"];
    assert_eq!(f64s(&release["position"]), origin);
    let v = f64s(&release["velocity"]);
    let speed = v[0].hypot(v[1]);
    assert!((direction[0] - v[0] / speed).abs() < 1e-12 && (direction[1] - v[1] / speed).abs() < 1e-12);
    assert!(((target[0] - origin[0]).hypot(target[1] - origin[1]) - 0.3).abs() < 1e-12);
    let g = 9.81;
    // The floor 1 m down; the ball's radius is data/biorob.xml's ball_radius.
    let landing_height = -1.0 + 0.02134;
    for (stem, which) in [("executed_optimized", "optimized"), ("executed_initial", "original")] {
        let figures = &throw[which];
        assert_eq!(figures["end"], "landed", "{which}");
        let flight =
            phasemp_experiment::formats::read(&out.join(format!("flight_{stem}.csv")), "/flight").unwrap();
        let (first, last) = (flight.positions.row(0), flight.positions.row(flight.len() - 1));
        let p = f64s(&figures["release"]["position"]);
        let v = f64s(&figures["release"]["velocity"]);
        assert_eq!(first.iter().copied().collect::<Vec<_>>(), p);
        let landing = f64s(&figures["landing"]);
        assert_eq!(last.iter().copied().collect::<Vec<_>>(), landing);
        // The landing is the projectile's from the release.
        let time = (v[2] + (v[2] * v[2] + 2.0 * g * (p[2] - landing_height)).sqrt()) / g;
        let (x, y) = (p[0] + v[0] * time, p[1] + v[1] * time);
        let range = (x - p[0]).hypot(y - p[1]);
        assert!((landing[0] - x).hypot(landing[1] - y) < 1e-3 * range, "{which}: {landing:?} vs {x}, {y}");
        assert!((landing[2] - landing_height).abs() < 1e-9);
        let distance = (landing[0] - target[0]).hypot(landing[1] - target[1]);
        assert!((figures["distance"].as_f64().unwrap() - distance).abs() < 1e-12);
        let mcap = fs::read(out.join(format!("{stem}.mcap"))).unwrap();
        let messages = mcap::MessageStream::new(&mcap)
            .unwrap()
            .filter(|m| m.as_ref().unwrap().channel.topic == "/flight");
        assert_eq!(messages.count(), flight.len());
    }
    // history.csv: the landing distance of the policy mean after each
    // iteration; the reward of the mean an iteration starts from (mu_0,
    // then the previous iteration's) is exp(-beta_distance d),
    // beta_distance = 10.
    let history = fs::read_to_string(out.join("history.csv")).unwrap();
    let mut lines = history.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    let mut start = throw["original"]["distance"].as_f64().unwrap();
    for row in &rows {
        let reward: f64 = row[column("policy_mean_reward")].parse().unwrap();
        assert!((reward - (-10.0 * start).exp()).abs() < 1e-12, "{reward} vs d = {start}");
        start = row[column("throw_distance")].parse().unwrap();
    }
    let last: f64 = rows[1][column("throw_distance")].parse().unwrap();
    assert_eq!(last, throw["optimized"]["distance"].as_f64().unwrap());
    let svg = fs::read_to_string(out.join("flight.svg")).unwrap();
    assert!(svg.contains("the flights from above") && svg.contains("the flights from the side"));
    assert!(svg.contains("target, 0.30 m"));
}

#[test]
fn bad_throw_settings_are_errors_naming_their_key() {
    let t = Tmp::new();
    let cases = [
        (
            "target_distance = 0.3",
            "target_distance = -0.3",
            "rollout.options.target_distance: is -0.3, expected a distance > 0 m",
        ),
        ("target_distance = 0.3", "distance = 0.3", "rollout.options.distance: unknown field `distance`"),
        ("floor_height = -1.0", "floor_height = nan", "rollout.options.floor_height: is NaN"),
        (
            "floor_height = -1.0",
            "max_flight_time = 0.0",
            "rollout.options.max_flight_time: is 0, expected a time > 0 s",
        ),
        (
            "floor_height = -1.0",
            "max_flight_time = 1000.0",
            "rollout.options.max_flight_time: is 1000 s, expected at most 60 s",
        ),
        (
            "beta_distance = 10.0",
            "beta_distance = 0.0",
            "task.options.beta_distance: is 0, expected a finite number > 0",
        ),
        (
            "kind = \"throw\"\nmodel = \"../data/biorob.xml\"",
            "kind = \"arm\"\nmodel = \"../data/biorob.xml\"\n[none]",
            "task.kind: is \"throw\", which needs the ball's flight from the club to the floor (signal \"flight\"); rollout.kind = \"arm\" reports motor_energy",
        ),
    ];
    for (i, (from, to, says)) in cases.into_iter().enumerate() {
        let config = shipped_throw(&t, &format!("bad{i}.toml"), |text| {
            assert!(text.contains(from), "{from}");
            let text = text.replace(from, to);
            // The arm plant has no options of its own.
            match text.find("[none]") {
                Some(at) => text[..at].to_string(),
                None => text,
            }
        });
        phasemp(&["check", "--config", s(&config)]).fails(2, says);
    }
}
