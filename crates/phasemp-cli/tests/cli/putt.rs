//! The putt plant end to end: a short run of the shipped 1.5 m putt writes
//! the ball's path (CSV and a `PointStamped` topic), reports the putt and
//! the motors' energy, and draws the green; bad green settings are errors
//! naming their key.

use crate::helpers::*;
use std::fs;
use std::path::{Path, PathBuf};

/// The shipped `putt_1_5m_multi_phase.toml` with `edit` applied, next to a
/// link to the repository's `data/`, as `name`.
fn shipped_putt(t: &Tmp, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let data = t.path("data");
    if !data.exists() {
        std::os::unix::fs::symlink(fs::canonicalize(repo.join("data")).unwrap(), &data).unwrap();
        fs::create_dir(t.path("experiments")).unwrap();
    }
    let text = fs::read_to_string(repo.join("experiments/putt_1_5m_multi_phase.toml")).unwrap();
    let path = t.path(&format!("experiments/{name}"));
    fs::write(&path, edit(text)).unwrap();
    path
}

fn short(text: String) -> String {
    text.replace("iterations = 12", "iterations = 2").replace("samples = 10", "samples = 4")
}

/// The warm start (docs/arm.md §5) from the shipped config at two hole
/// distances: the launch speed it asks for is the closed form's for where
/// it aims, the strike and the joint velocity follow from the original
/// putt's measured ratios, the secant steps end near the wanted launch
/// speed, the aim offset's steps end nearest the line, every rollout is
/// counted, and the first putt of the warm policy ends within 15 % of the
/// hole's distance from the hole.
#[test]
fn the_warm_start_s_first_putt_lands_within_15_percent_of_the_hole() {
    let t = Tmp::new();
    for distance in [1.0, 3.0] {
        let name = format!("warm_{distance}.toml");
        let config = shipped_putt(&t, &name, |text| {
            short(text).replace("hole_distance = 1.5", &format!("hole_distance = {distance}"))
        });
        let out = t.path(&format!("warm_{distance}"));
        phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
        let summary = json(&out.join("summary.json"));
        let warm = &summary["initialization"]["warm_start"];
        let goal = &warm["goal"];
        let e = &goal["estimate"];
        let get = |k: &str| e[k].as_f64().unwrap();
        // Closed forms: the aim past the hole, the skid-then-roll distance
        // of the launch speed (green friction 0.3, Stimpmeter 3.05 m).
        assert!((get("aim_distance") - (distance * 1.05 + 0.054)).abs() < 1e-12);
        let (a, mu_g) = (1.83f64.powi(2) / (2.0 * 3.05), 0.3 * 9.81);
        let v0 = get("launch_speed");
        let t_star = v0 / (3.5 * mu_g);
        let v1 = v0 - (mu_g + a) * t_star;
        let rolled = v0 * t_star - 0.5 * (mu_g + a) * t_star * t_star + v1 * v1 / (2.0 * a);
        assert!((rolled / get("aim_distance") - 1.0).abs() < 1e-3, "{v0} m/s rolls {rolled} m");
        // The original putt's ratios carry the launch speed to the joint.
        let original = &summary["putt"]["original"];
        assert_eq!(get("original_launch_speed"), original["launch_speed"].as_f64().unwrap());
        let ratio = get("original_launch_speed") / get("original_head_speed");
        assert!((get("head_speed") - v0 / ratio).abs() < 1e-9 * v0);
        let joint = get("head_speed") / get("head_speed_per_joint_velocity");
        assert!((get("joint_velocity") - joint).abs() < 1e-9 * joint);
        // The plan is of that velocity.
        let plan = &summary["initialization"]["plan"];
        assert!((plan["velocity"].as_f64().unwrap() - joint).abs() < 1e-9 * joint, "{plan}");
        // The chosen step's launch speed is the nearest to the wanted one.
        let wanted = goal["wanted"].as_f64().unwrap();
        let steps = goal["steps"].as_array().unwrap();
        let measured: Vec<f64> = steps.iter().map(|s| s["measured"].as_f64().unwrap()).collect();
        let chosen = goal["chosen"].as_u64().unwrap() as usize;
        let miss = |m: f64| (m / wanted - 1.0).abs();
        assert!(measured.iter().all(|m| miss(*m) >= miss(measured[chosen])), "{goal}");
        assert!(miss(measured[chosen]) < 0.03, "{goal}");
        // The aim (docs/arm.md §5): the offset's steps start at 0 from the
        // chosen step's putt, stay within shape.bound, and the optimizer
        // starts from the one nearest the line; each step after the first
        // is one more putt.
        let steer = &goal["steer"];
        let aims = steer["steps"].as_array().unwrap();
        let offset = |s: &serde_json::Value| s["offset"].as_f64().unwrap();
        let aim = |s: &serde_json::Value| s["measured"].as_f64().unwrap().abs();
        assert_eq!(offset(&aims[0]), 0.0);
        assert!(aims.iter().all(|s| offset(s).abs() <= 0.15), "{steer}");
        let steered = &aims[steer["chosen"].as_u64().unwrap() as usize];
        assert!(aims.iter().all(|s| aim(s) >= aim(steered)), "{steer}");
        let theta = warm["theta"].as_array().unwrap();
        assert_eq!(theta.len(), 11);
        assert_eq!(theta[10].as_f64().unwrap(), offset(steered));
        // Within what the hole allows, R / D.
        assert!(aim(steered) < 0.054 / distance, "{distance} m: {steer}");
        let rounds: u64 =
            warm["rounds"].as_array().unwrap().iter().map(|r| r["rollouts"].as_u64().unwrap()).sum();
        let putts = steps.len() + aims.len() - 1;
        assert_eq!(warm["rollouts"].as_u64().unwrap(), rounds + 10 + putts as u64);
        // The warm policy's first putt is iteration 1's policy mean: its
        // reward exp(-8 d) (1 when holed) gives its distance to the hole.
        let reward = summary["initialization"]["reward"].as_f64().unwrap();
        let d = -reward.ln() / 8.0;
        assert!(d <= 0.15 * distance, "{distance} m: the warm putt ends {d} m from the hole");
    }
}

/// The `PointStamped` messages on `/ball`: time and point, decoded by hand
/// from CDR (header stamp, frame id, then three float64 at 8-byte alignment).
fn ball_messages(path: &Path) -> Vec<[f64; 4]> {
    let bytes = fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("the MCAP has a summary section");
    let channel = summary.channels.values().find(|c| c.topic == "/ball").expect("a /ball channel");
    assert_eq!(channel.schema.as_ref().unwrap().name, "geometry_msgs/msg/PointStamped");
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/ball" {
            continue;
        }
        let d = &m.data;
        let u32_at = |i: usize| u32::from_le_bytes(d[i..i + 4].try_into().unwrap());
        let f64_at = |i: usize| f64::from_le_bytes(d[i..i + 8].try_into().unwrap());
        let t = u32_at(4) as f64 + u32_at(8) as f64 * 1e-9;
        let len = u32_at(12) as usize;
        let end = 16 + len - 4; // relative to the end of the 4-byte encapsulation
        let x = 4 + end.div_ceil(8) * 8;
        out.push([t, f64_at(x), f64_at(x + 8), f64_at(x + 16)]);
    }
    out
}

#[test]
fn a_putt_run_reports_the_ball_the_energy_and_draws_the_green() {
    let t = Tmp::new();
    let config = shipped_putt(&t, "putt.toml", short);
    let out = t.path("run");
    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
    let summary = json(&out.join("summary.json"));
    let putt = &summary["putt"];
    let hole = f64s(&putt["layout"]["hole"]);
    let ball = f64s(&putt["layout"]["ball"]);
    // The hole lies 1.5 m from the ball along the putt's line.
    let spacing = ((hole[0] - ball[0]).powi(2) + (hole[1] - ball[1]).powi(2)).sqrt();
    assert!((spacing - 1.5).abs() < 1e-12, "{spacing}");
    for (stem, which) in [("executed_optimized", "optimized"), ("executed_initial", "original")] {
        let csv = phasemp_experiment::formats::read(&out.join(format!("ball_{stem}.csv")), "/ball").unwrap();
        let last = csv.positions.row(csv.len() - 1);
        let figures = &putt[which];
        let distance = ((last[0] - hole[0]).powi(2) + (last[1] - hole[1]).powi(2)).sqrt();
        if figures["holed"] == true {
            assert!(distance < 0.054, "{which}: holed {distance} m from the centre");
        } else {
            let reported = figures["final_distance"].as_f64().unwrap();
            assert!((distance - reported).abs() < 1e-9, "{which}: {distance} vs {reported}");
        }
        // The MCAP carries the same path beside the joint states.
        let messages = ball_messages(&out.join(format!("{stem}.mcap")));
        assert_eq!(messages.len(), csv.len());
        for (m, i) in messages.iter().zip(0..) {
            assert!((m[0] - csv.times[i]).abs() < 1e-9);
            assert_eq!(&m[1..], csv.positions.row(i).iter().copied().collect::<Vec<_>>().as_slice());
        }
        // The ball rests on the green before the strike.
        assert!((csv.positions[(0, 2)] - ball[2]).abs() < 1e-12);
    }
    // The original movement falls short: the ball stops before the hole.
    assert_eq!(putt["original"]["end"], "stopped");
    let energy = &summary["energy"];
    for which in ["original", "optimized"] {
        let per_joint = f64s(&energy[which]["positive_work_per_joint"]);
        let total = energy[which]["positive_work"].as_f64().unwrap();
        assert!(per_joint.iter().all(|w| *w > 0.0));
        assert!((per_joint.iter().sum::<f64>() - total).abs() < 1e-12);
    }
    // The motors' file ends at the reported work, joint by joint.
    for (stem, which) in [("executed_optimized", "optimized"), ("executed_initial", "original")] {
        let file = out.join(format!("motors_{stem}.csv"));
        let motors = phasemp_experiment::formats::read(&file, "/joint_states").unwrap();
        assert_eq!(motors.names[0], "tau_joint1");
        assert_eq!(motors.names[4], "work_joint1");
        let last = motors.positions.row(motors.len() - 1);
        let reported = f64s(&energy[which]["positive_work_per_joint"]);
        for j in 0..4 {
            assert!(
                (last[4 + j] - reported[j]).abs() < 1e-12,
                "{which} joint {j}: {} vs {}",
                last[4 + j],
                reported[j]
            );
        }
    }
    let svg = fs::read_to_string(out.join("energy.svg")).unwrap();
    assert!(svg.contains("positive work of all motors so far") && svg.contains("motor torque, joint 4"));
    let ratio = energy["positive_work_ratio"].as_f64().unwrap();
    let w = |x: &str| energy[x]["positive_work"].as_f64().unwrap();
    assert_eq!(ratio, w("optimized") / w("original"));
    // The ball's path for the policy mean after each of the 2 iterations
    // and for the best sample, each starting at rest at the ball's place.
    let learning = fs::read_to_string(out.join("ball_learning.csv")).unwrap();
    let mut putts: Vec<&str> = learning.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    putts.dedup();
    assert_eq!(putts, ["iteration_1", "iteration_2", "best"]);
    for name in putts {
        let first = learning.lines().find(|l| l.starts_with(&format!("{name},"))).unwrap();
        let xyz: Vec<f64> = first.split(',').skip(2).map(|v| v.parse().unwrap()).collect();
        assert_eq!(xyz, ball, "{name}");
    }
    let green = fs::read_to_string(out.join("green.svg")).unwrap();
    assert!(green.contains("hole, 1.50 m") && green.contains("the green from above"));
    assert!(green.contains("best sample") && green.contains("policy mean after each iteration"));
}

#[test]
fn bad_green_settings_and_rewards_are_errors_naming_their_key() {
    let t = Tmp::new();
    let cases: [(&str, &str, &str); 10] = [
        (
            "hole_distance = 1.5",
            "hole_distance = 0.0",
            "rollout.options.hole_distance: is 0, expected a distance > 0 m",
        ),
        ("hole_distance = 1.5", "hole_distance = 9.0", "lies beyond the green (8 m long, 4 m wide)"),
        ("stimpmeter = 3.05", "stimpmeter = -3.05", "rollout.options.stimpmeter: is -3.05"),
        ("stimpmeter = 3.05", "stimp = 3.05", "rollout.options.stimp: unknown field `stimp`"),
        (
            "kind = \"putt\"\nmodel = \"../data/biorob.xml\"\n\n[rollout.options]\nhole_distance = 1.5\nstimpmeter = 3.05",
            "kind = \"arm\"\nmodel = \"../data/biorob.xml\"",
            "task.kind: is \"putt\", which needs the ball's roll on a green (signal \"ball\"); rollout.kind = \"arm\" reports motor_energy",
        ),
        (
            "beta_distance = 8.0",
            "beta_distance = 0.0",
            "task.options.beta_distance: is 0, expected a finite number > 0",
        ),
        ("beta_distance = 8.0", "beta = 8.0", "task.options.beta: unknown field `beta`"),
        (
            "kind = \"putt\"\n\n[task.options]",
            "kind = \"golf\"\n\n[task.options]",
            "task.kind: is \"golf\", expected one of \"velocity\", \"putt\"",
        ),
        (
            "kind = \"putt\"\n\n[task.options]",
            "kind = \"velocity\"\n\n[task.options]",
            "task.options.beta_distance: unknown field `beta_distance`",
        ),
        (
            "kind = \"putt\"\n\n[task.options]\nbeta_distance = 8.0",
            "energy_weight = 1.0",
            "which needs the motors' torques and work (signal \"motor_energy\"); rollout.kind = \"ideal\" reports none",
        ),
    ];
    for (i, (from, to, says)) in cases.into_iter().enumerate() {
        let config = shipped_putt(&t, &format!("bad{i}.toml"), |text| {
            assert!(text.contains(from), "{from}");
            let text = text.replace(from, to);
            if says.contains("ideal") {
                let rollout = "kind = \"putt\"\nmodel = \"../data/biorob.xml\"\n\n[rollout.options]\nhole_distance = 1.5\nstimpmeter = 3.05";
                text.replace(rollout, "kind = \"ideal\"")
            } else {
                text
            }
        });
        phasemp(&["check", "--config", s(&config)]).fails(2, says);
    }
}

#[test]
fn a_plant_without_settings_refuses_every_rollout_option() {
    let t = Tmp::new();
    for (kind, model) in [("ideal", ""), ("arm", "\nmodel = \"../data/biorob.xml\"")] {
        let config = shipped_putt(&t, &format!("{kind}_options.toml"), |text| {
            let start = text.find("[rollout]").unwrap();
            let head = text[..start]
                .replace("kind = \"putt\"\n\n[task.options]\nbeta_distance = 8.0", "kind = \"velocity\"");
            format!("{head}[rollout]\nkind = \"{kind}\"{model}\n\n[rollout.options]\nhole_distance = 1.5\n")
        });
        phasemp(&["check", "--config", s(&config)])
            .fails(2, "rollout.options.hole_distance: unknown field `hole_distance`");
    }
}
