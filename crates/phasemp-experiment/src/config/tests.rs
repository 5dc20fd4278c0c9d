//! The config module's unit tests.

use super::task::MOVED_REWARD_KEYS;
use super::*;

fn parse(text: &str) -> Result<LoadedConfig, ConfigError> {
    LoadedConfig::parse(Path::new("e.toml"), text.to_string())
}

#[test]
fn empty_config_is_the_paper_default() {
    let c = parse("").unwrap();
    assert_eq!(c.config, Config::default());
    assert_eq!(c.config.optimizer.variance.t, 1000.0);
    assert_eq!(c.step_range(), (10, 10000));
}

#[test]
fn unknown_key_wrong_type_and_range_are_located() {
    let e = parse("[phase]\nm = 9\nbogus = 1\n").unwrap_err();
    assert_eq!(e.place, Some((3, 1)));
    assert!(e.message.contains("unknown field `bogus`"), "{e}");
    let e = parse("[optimizer]\nsamples = \"many\"\n").unwrap_err();
    assert_eq!(e.place, Some((2, 11)));
    assert_eq!(
        e.message,
        "optimizer.samples: invalid type: string \"many\", expected an integer from 1 to 100000"
    );
    let e = parse("[optimizer]\nsamples = 2.5\n").unwrap_err();
    assert_eq!(
        e.message,
        "optimizer.samples: invalid type: floating point `2.5`, expected an integer from 1 to 100000"
    );
    let e = parse("[optimizer]\nseed = -1\n").unwrap_err();
    assert!(e.message.ends_with("expected an integer >= 0"), "{}", e.message);
    let e = parse("[optimizer.variance]\nt = true\n").unwrap_err();
    assert_eq!(
        e.to_string(),
        "e.toml:2:5: optimizer.variance.t: invalid type: boolean `true`, expected a number"
    );
    let e = parse("[task]\n  beta = -1.0\n").unwrap_err();
    assert_eq!(e.to_string(), "e.toml:2:10: task.beta: is -1, expected a finite number > 0");
    let e = parse("[optimizer.variance]\nt = -5.0\n").unwrap_err();
    assert_eq!(e.place, Some((2, 5)));
}

#[test]
fn messages_name_the_key_the_user_wrote_and_its_bounds() {
    // A key set twice is named, at its second place.
    let e = parse("[primitive]\nn = 20\nn = 30\n").unwrap_err();
    assert_eq!(e.place, Some((3, 1)), "{e}");
    assert!(e.message.starts_with("primitive.n: duplicate key"), "{e}");
    // Keys whose minimum is 1 say so for a wrong type too, in a list of targets as well.
    for (text, key, says) in [
        ("[target]\njoint = -1\n", "target.joint", "expected a 1-based joint number"),
        ("[[target]]\njoint = 1\n[[target]]\ncrossing = -2\n", "target[2].crossing", "from 1 (the first)"),
        ("[shape]\nfunctions = 1.5\n", "shape.functions", "expected an integer from 2 to 100"),
    ] {
        let e = parse(text).unwrap_err();
        assert!(e.message.starts_with(&format!("{key}: ")), "{e}");
        assert!(e.message.contains(says) && !e.message.contains(">= 0"), "{e}");
    }
    // A default t_min of M + 1 beyond T0 is phase.m's doing.
    let e = parse("[demonstration]\nresample = 100\n[phase]\nm = 150\n").unwrap_err();
    assert_eq!(e.place, Some((4, 5)), "{e}");
    assert!(e.message.starts_with("phase.m: is 150, so the default phase.t_min = phase.m + 1 = 151"), "{e}");
    let e = parse("[demonstration]\nresample = 100\n[phase]\nm = 150\nt_min = 120\n").unwrap_err();
    assert!(e.message.starts_with("phase.t_min: "), "{e}");
}

#[test]
fn resolved_config_reads_back_the_same() {
    let c = parse("[optimizer]\nmode = \"uniform_phase\"\n").unwrap();
    let text = c.resolved_toml(Path::new("/d/x.csv"), None);
    let back = parse(&text).unwrap();
    assert_eq!(back.config.optimizer.mode, Mode::UniformPhase);
    assert_eq!(back.config.phase.t_min, Some(10));
    assert_eq!(back.config.demonstration.path, PathBuf::from("/d/x.csv"));
}

#[test]
fn model_defaults_next_to_the_config_and_resolves_absolute() {
    let c = LoadedConfig::parse(Path::new("/x/exp/e.toml"), "[rollout]\nkind = \"arm\"\n".into()).unwrap();
    assert_eq!(c.model_path(), PathBuf::from("/x/exp/../data/biorob.xml"));
    let resolved = c.resolved_toml(Path::new("/d.csv"), Some(&c.model_path()));
    let resolved: Config = toml::from_str(&resolved).unwrap();
    assert_eq!(resolved.rollout.model, Some(PathBuf::from("/x/exp/../data/biorob.xml")));
    let ideal = parse("").unwrap();
    let resolved: Config = toml::from_str(&ideal.resolved_toml(Path::new("/d.csv"), None)).unwrap();
    assert_eq!(resolved.rollout.model, None);
    let given = LoadedConfig::parse(Path::new("/x/e.toml"), "[rollout]\nmodel = \"m.xml\"\n".into()).unwrap();
    let resolved: Config = toml::from_str(&given.resolved_toml(Path::new("/d.csv"), None)).unwrap();
    assert_eq!(resolved.rollout.model, Some(PathBuf::from("/x/m.xml")));
}

/// The config's budget and exploration are the preset's.
fn assert_preset(c: &Config, p: phasemp_core::presets::Preset) {
    assert_eq!((c.optimizer.iterations, c.optimizer.samples), (p.iterations, p.samples));
    let v = &c.optimizer.variance;
    assert_eq!((v.alpha, v.t, v.lambda), (p.alpha_variance, p.t_variance, p.lambda_variance));
}

fn shipped(name: &str) -> Config {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments").join(name);
    LoadedConfig::read(&path).unwrap().config
}

#[test]
fn every_shipped_experiment_is_a_valid_config() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 20, "{names:?}");
    for name in names {
        LoadedConfig::read(&dir.join(&name)).unwrap_or_else(|e| panic!("{e}"));
    }
    let putt = shipped("putt_3_5m_multi_phase_shape.toml");
    assert_eq!((putt.optimizer.mode, putt.shape.joints.as_slice()), (Mode::MultiPhaseShape, &[2, 3, 4][..]));
}

#[test]
fn reference_config_is_the_defaults() {
    assert_eq!(shipped("reference.toml"), Config::default());
}

#[test]
fn shipped_experiments_are_spec_2_8() {
    for (name, mode) in [
        ("v_a_multi_phase.toml", Mode::MultiPhase),
        ("v_a_uniform_phase.toml", Mode::UniformPhase),
        ("v_a_shape_only.toml", Mode::ShapeOnly),
    ] {
        let c = shipped(name);
        assert_eq!(c.optimizer.mode, mode, "{name}");
        assert_eq!((c.optimizer.iterations, c.optimizer.samples), (100, 50), "{name}");
        assert_preset(&c, phasemp_core::presets::SEC_V_A);
        assert_eq!(
            (c.target.first().joint, c.target.first().position, c.target.first().ratio),
            (1, 0.1, Some(2.0))
        );
        assert_eq!(c.rollout.kind, "ideal");
    }
    for (name, ratio) in [("v_b_half.toml", 0.5), ("v_b_double.toml", 2.0)] {
        let c = shipped(name);
        assert_eq!(c.optimizer.mode, Mode::MultiPhase);
        assert_eq!((c.optimizer.iterations, c.optimizer.samples), (20, 30), "{name}");
        assert_preset(&c, phasemp_core::presets::SEC_V_B);
        assert_eq!(
            (c.target.first().joint, c.target.first().position, c.target.first().ratio),
            (1, 0.1, Some(ratio))
        );
        assert_eq!(c.rollout.kind, "arm");
        assert_eq!(c.rollout.model, Some(PathBuf::from(DEFAULT_MODEL)));
    }
    for c in ["v_a_multi_phase.toml", "v_a_uniform_phase.toml", "v_a_shape_only.toml", "v_b_half.toml"]
        .map(shipped)
    {
        assert_eq!(c.demonstration.path, PathBuf::from("../data/original_trajectory.mcap"));
        assert_eq!(
            (c.demonstration.resample, c.primitive.n, c.primitive.variance, c.phase.m, c.task.beta),
            (500, 20, 100.0, 9, 10.0)
        );
    }
}

#[test]
fn shipped_convex_experiment_is_v_b_double_warm_started() {
    let c = shipped("v_b_double_convex.toml");
    let paper = shipped("v_b_double.toml");
    assert_eq!(c.optimizer.init, Init::Convex);
    assert_eq!((c.optimizer.iterations, c.optimizer.samples), (5, 30));
    assert_eq!(c.warm_start, phasemp_core::warm::WarmStartSettings::default());
    assert_eq!((c.target, c.rollout, c.phase), (paper.target, paper.rollout, paper.phase));
}

#[test]
fn sections_are_the_core_settings() {
    let c = parse("[primitive]\nn = 30\n[plan]\ngrid = 501\nspeed_limits = [1.0, 2.0]\n").unwrap();
    let fit = phasemp_core::primitive::FitSettings { n: 30, ..Default::default() };
    assert_eq!(c.config.primitive, fit);
    let plan = phasemp_core::plan::PlanSettings {
        grid: 501,
        speed_limits: Some(vec![1.0, 2.0]),
        ..Default::default()
    };
    assert_eq!(c.config.plan, plan);
    let e = parse("[plan]\nlambda = 1.0\n").unwrap_err();
    assert!(e.message.contains("unknown field `lambda`"), "{e}");
    let e = parse("[plan]\nhold_steps = -1.0\n").unwrap_err();
    assert_eq!(e.to_string(), "e.toml:2:14: plan.hold_steps: is -1, expected finite, from 0 to 1000");
}

/// Optional fields that serialize to nothing, which reference.toml
/// lists commented out (`# key = value`, `# [table]`).
const OPTIONAL: [&str; 24] = [
    "demonstration.time",
    "demonstration.time_unit",
    "shape.joints",
    "target.crossing",
    "shape.functions",
    "shape.bound",
    "optimizer.variance.offset",
    "target.velocity",
    "phase.amplitude",
    "phase.amplitude_joints",
    "optimizer.method",
    "optimizer.cmaes.sigma",
    "task.kind",
    "task.energy_weight",
    "task.options",
    "phase.t_min",
    "phase.t_max",
    "rollout.model",
    "rollout.options",
    "output.dir",
    "output.memory_limit",
    "plan.speed_limits",
    "plan.accel_limits",
    "warm_start.max_variance",
];

/// The dotted keys of `table`, an empty table counting as a key.
fn dotted_keys(table: &toml::Table, prefix: &str, keys: &mut std::collections::BTreeSet<String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v.as_table() {
            Some(t) if !t.is_empty() => dotted_keys(t, &key, keys),
            _ => {
                keys.insert(key);
            }
        }
    }
}

/// `text` with commented-out assignments (`# key = value`) and table
/// headers (`# [table]`) uncommented.
fn uncommented(text: &str) -> String {
    text.lines().map(uncommented_line).collect::<Vec<_>>().join("\n")
}

/// A comment that is TOML by itself (`# key = value`, `# [table]`),
/// uncommented; any other line as it is.
fn uncommented_line(line: &str) -> &str {
    let is_key = |k: &str| !k.is_empty() && k.chars().all(|c| c.is_ascii_lowercase() || c == '_');
    let rest = line.strip_prefix("# ").unwrap_or_default();
    let header = rest.starts_with('[') && rest.trim_end().ends_with(']');
    let assignment = rest.split_once(" = ").is_some_and(|(k, _)| is_key(k));
    let toml = (header || assignment) && rest.parse::<toml::Table>().is_ok();
    if toml { rest } else { line }
}

#[test]
fn reference_config_lists_every_field() {
    let mut defaults = std::collections::BTreeSet::new();
    let text = toml::to_string(&Config::default()).unwrap();
    dotted_keys(&toml::from_str(&text).unwrap(), "", &mut defaults);
    for key in OPTIONAL {
        assert!(!defaults.contains(key), "{key} serializes by default: not optional");
        defaults.insert(key.to_string());
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/reference.toml");
    let reference = uncommented(&std::fs::read_to_string(path).unwrap());
    let mut listed = std::collections::BTreeSet::new();
    dotted_keys(&toml::from_str(&reference).unwrap(), "", &mut listed);
    assert_eq!(listed, defaults, "reference.toml (left) against Config's fields (right)");
}

/// Every key the config validates, with a value just outside what it
/// accepts: (table, key, bad value, what the message must say).
const BAD_VALUES: &[(&str, &str, &str, &str)] = &[
    ("demonstration", "path", "\"\"", "expected a file name"),
    ("demonstration", "topic", "\"\"", "expected a topic name"),
    (
        "demonstration",
        "time",
        "\"stamp\"",
        "unknown variant `stamp`, expected one of `auto`, `header`, `log`",
    ),
    ("demonstration", "time_unit", "\"sec\"", "unknown variant `sec`, expected one of `s`, `ms`, `us`, `ns`"),
    ("demonstration", "joints", "[\"a\", \"a\"]", "listed twice"),
    ("demonstration", "joints", "[\"\"]", "must not be empty"),
    ("demonstration", "resample", "1", "is 1, expected an integer from 2 to 1000000"),
    ("demonstration", "resample", "1000001", "expected an integer from 2 to 1000000"),
    ("primitive", "n", "1", "is 1, expected an integer >= 2"),
    ("primitive", "n", "501", "expected at most demonstration.resample = 500"),
    ("primitive", "variance", "0.0", "is 0, expected a finite number > 0"),
    ("primitive", "ridge", "-1e-9", "expected a finite number >= 0"),
    ("phase", "m", "0", "is 0, expected an integer >= 1"),
    ("phase", "k_phi", "-1.0", "expected a finite number > 0"),
    ("phase", "alpha_min", "0.0", "expected a finite number > 0"),
    ("phase", "lambda_min", "0.0", "expected a finite number > 0"),
    ("phase", "lambda_max", "1e-4", "expected a finite number >= lambda_min (phase.lambda_min = 0.001)"),
    ("phase", "t_min", "1", "is 1, expected an integer >= 2"),
    ("phase", "t_max", "499", "must hold demonstration.resample = 500"),
    ("phase", "t_max", "5", "is 5, expected an integer >= t_min (phase.t_min = 10)"),
    ("phase", "t_min", "501", "must hold demonstration.resample = 500"),
    ("phase", "amplitude", "\"pose\"", "unknown variant `pose`, expected `zero` or `start`"),
    ("phase", "amplitude_joints", "[0]", "joint numbers count from 1"),
    ("phase", "amplitude_joints", "[2, 2]", "joint 2 is listed twice"),
    ("target", "joint", "0", "expected a 1-based joint number"),
    ("target", "position", "nan", "expected a finite number"),
    ("target", "ratio", "0.0", "expected a finite number > 0"),
    ("target", "velocity", "nan", "expected finite velocities (rad/s)"),
    ("target", "velocity", "[1.0, inf]", "expected finite velocities (rad/s)"),
    ("target", "velocity", "\"fast\"", "expected a velocity in rad/s or a list of one per joint"),
    ("shape", "joints", "[0]", "joint numbers count from 1"),
    ("shape", "joints", "[3, 3]", "joint 3 is listed twice"),
    ("shape", "functions", "1", "is 1, expected an integer from 2 to 100"),
    ("shape", "bound", "0.0", "is 0, expected a finite number > 0"),
    ("target", "half_window", "-0.5", "expected a finite number > 0"),
    ("target", "crossing", "0", "is 0, expected which crossing of the position is meant, from 1"),
    ("target", "reference", "\"recorded\"", "unknown variant `recorded`"),
    ("task", "beta", "inf", "expected a finite number > 0"),
    ("optimizer", "samples", "0", "is 0, expected an integer from 1 to 100000"),
    ("optimizer", "samples", "100001", "is 100001, expected an integer from 1 to 100000"),
    ("optimizer", "iterations", "1000001", "expected at most 1000000"),
    ("optimizer", "min_variance", "-1.0", "expected a finite number >= 0"),
    ("optimizer.variance", "alpha", "-1.0", "expected a finite number >= 0"),
    ("optimizer.variance", "t", "nan", "expected a finite number >= 0"),
    ("optimizer.variance", "lambda", "-0.1", "expected a finite number >= 0"),
    ("optimizer.variance", "w", "inf", "expected a finite number >= 0"),
    ("optimizer.variance", "offset", "-1.0", "expected a finite number >= 0"),
    ("optimizer", "mode", "\"multi\"", "unknown variant `multi`"),
    ("optimizer", "method", "\"cma\"", "unknown variant `cma`"),
    ("optimizer.cmaes", "sigma", "0.0", "is 0, expected a finite number > 0"),
    ("plan", "grid", "2", "is 2, expected from 3 to 1e6 points"),
    ("plan", "min_rate_ratio", "1e-4", "expected finite and >= 1e-3"),
    ("plan", "accel_weight", "-1.0", "expected finite and >= 0"),
    ("plan", "rate_weight", "-1.0", "expected finite and >= 0"),
    ("plan", "smooth_weight", "nan", "expected finite and >= 0"),
    ("plan", "duration_weight", "-1.0", "expected finite and >= 0"),
    ("plan", "hold_steps", "1001.0", "expected finite, from 0 to 1000"),
    ("plan", "fit_steps_range", "0.95", "expected from 0 to 0.9"),
    ("plan", "refine_tolerance", "0.0", "expected finite and > 0"),
    ("plan", "refine_iterations", "1001", "expected at most 1000"),
    ("plan", "speed_limits", "[1.0, 0.0]", "expected > 0"),
    ("plan", "accel_limits", "[-1.0]", "expected > 0"),
    ("warm_start", "tolerance", "0.0", "expected finite and > 0"),
    ("warm_start", "lambda_step", "-1.0", "expected finite and > 0"),
    ("warm_start", "ratio_step", "nan", "expected finite and > 0"),
    ("warm_start", "max_lambda_change", "0.0", "expected finite and > 0"),
    ("warm_start", "max_ratio_change", "0.0", "expected finite and > 0"),
    ("warm_start", "velocity_spread", "-0.01", "expected finite and > 0"),
    ("warm_start", "sensitivity_step", "0.0", "expected finite and > 0"),
    ("warm_start", "max_rounds", "1001", "expected at most 1000"),
    ("warm_start", "max_variance", "[1.0]", "has 1 entries, expected one entry per parameter: 10"),
    (
        "warm_start",
        "max_variance",
        "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0]",
        "expected finite and > 0",
    ),
    ("task", "kind", "\"\"", "expected a task kind"),
    ("task", "energy_weight", "-0.5", "expected a finite number >= 0"),
    ("rollout", "kind", "\"\"", "expected a plant kind"),
    ("output", "topic", "\"\"", "expected a topic name"),
    ("output", "memory_limit", "0", "is 0, expected a number of bytes > 0"),
];

#[test]
fn every_validated_key_rejects_a_bad_value_where_it_stands() {
    for &(table, key, value, says) in BAD_VALUES {
        // A comment line first, so the value's place is not trivially 1:1.
        let text = format!("# bad {key}\n[{table}]\n{key} = {value}\n");
        let e = parse(&text).expect_err(&format!("{table}.{key} = {value} was accepted"));
        let dotted = format!("{table}.{key}");
        assert!(e.message.starts_with(&format!("{dotted}: ")), "{dotted} = {value}: {e}");
        assert!(e.message.contains(says), "{dotted} = {value}: {e}");
        assert_eq!(e.place, Some((3, key.chars().count() + 4)), "{dotted} = {value}: {e}");
    }
    // Every key the checks above this module name is in the table (the
    // variance keys are named through a loop, the plan and warm-start
    // keys by the core: the table lists those by hand).
    let source = [
        include_str!("mod.rs"),
        include_str!("demonstration.rs"),
        include_str!("locate.rs"),
        include_str!("optimizer.rs"),
        include_str!("output.rs"),
        include_str!("phase.rs"),
        include_str!("rollout.rs"),
        include_str!("target.rs"),
        include_str!("task.rs"),
    ]
    .map(|text| text.split("#[cfg(test)]").next().unwrap())
    .concat();
    let table_keys: std::collections::BTreeSet<String> =
        BAD_VALUES.iter().map(|(t, k, _, _)| format!("{t}.{k}")).collect();
    let named = source.split('"').filter(|k| {
        let section = k.split('.').next().unwrap_or_default();
        k.contains('.') && !k.contains([' ', '{']) && !k.ends_with('.') && SECTIONS.contains(&section)
    });
    for key in named {
        // Not single-key values: the model and directory are paths checked when
        // used, the options by their plant, `init` against `mode`.
        // The moved `[reward]` keys are named in the error for that table.
        let unchecked = [
            "rollout.model",
            "output.dir",
            "rollout.options",
            "optimizer.init",
            "task.options",
            "task.options.beta_distance",
        ];
        if !unchecked.contains(&key) {
            assert!(table_keys.contains(key), "{key} is validated but has no bad-value case");
        }
    }
}

/// The config's sections.
const SECTIONS: [&str; 11] = [
    "demonstration",
    "primitive",
    "phase",
    "shape",
    "target",
    "task",
    "optimizer",
    "plan",
    "warm_start",
    "rollout",
    "output",
];

#[test]
fn the_reward_table_of_earlier_configs_says_where_its_keys_went() {
    for (key, new) in MOVED_REWARD_KEYS {
        let e = parse(&format!("# earlier\n[reward]\n{key} = 1.0\n")).unwrap_err();
        assert_eq!(e.place, Some((3, key.len() + 4)), "{e}");
        assert!(e.message.starts_with(&format!("reward.{key}: the [reward] table is now [task] (")), "{e}");
        assert!(e.message.contains(&format!("reward.{key} is {new}")), "{e}");
    }
    let e = parse("[reward]\n").unwrap_err();
    assert!(e.message.starts_with("reward: the [reward] table is now [task]"), "{e}");
    // Where each key went is where the config reads it.
    let moved =
        "[task]\nkind = \"putt\"\nbeta = 3.0\nenergy_weight = 0.5\n[task.options]\nbeta_distance = 4.0\n";
    let task = parse(moved).unwrap().config.task;
    assert_eq!((task.kind.as_str(), task.beta, task.energy_weight), ("putt", 3.0, 0.5));
    assert_eq!(task.options.get("beta_distance").and_then(toml::Value::as_float), Some(4.0));
}

#[test]
fn the_shape_offset_is_for_its_mode_and_a_velocity_replaces_the_ratio() {
    let e = parse("[shape]\nbound = 0.1\n").unwrap_err();
    assert!(
        e.to_string().starts_with("e.toml:1:1: shape: applies to optimizer.mode = \"multi_phase_shape\""),
        "{e}"
    );
    let ok =
        parse("[optimizer]\nmode = \"multi_phase_shape\"\n[shape]\njoints = [2]\nbound = 0.1\n").unwrap();
    assert_eq!((ok.config.shape.joints.clone(), ok.config.shape.functions), (vec![2], 5));
    let e = parse("[target]\nratio = 2.0\nvelocity = 1.5\n").unwrap_err();
    assert!(e.to_string().starts_with("e.toml:2:9: target.ratio: is given with velocity"), "{e}");
    let one = parse("[target]\nvelocity = 1.5\n").unwrap();
    assert_eq!(
        (one.config.target.first().ratio, one.config.target.first().velocity.clone()),
        (None, Some(TargetVelocity::Joint(1.5)))
    );
    // Written back as given: no ratio appears beside the velocity.
    let back = toml::to_string(&one.config).unwrap();
    let again = parse(&back).unwrap().config.target.first().clone();
    assert_eq!((again.ratio, again.velocity), (None, Some(TargetVelocity::Joint(1.5))), "{back}");
    let every = parse("[[target]]\nvelocity = [1, 0, 0, 0.5]\n[[target]]\nposition = -0.2\n").unwrap();
    let targets = every.config.target.all();
    assert_eq!(targets[0].velocity, Some(TargetVelocity::Every(vec![1.0, 0.0, 0.0, 0.5])));
    assert_eq!((targets[1].ratio, targets[1].velocity.clone()), (Some(DEFAULT_RATIO), None));
}

#[test]
fn the_amplitude_is_for_the_multi_phase_mode() {
    let e = parse("[optimizer]\nmode = \"uniform_phase\"\n[phase]\namplitude = \"start\"\n").unwrap_err();
    assert!(e.to_string().starts_with("e.toml:4:13: phase.amplitude: applies to optimizer.mode"), "{e}");
    let e = parse("[optimizer]\nmode = \"shape_only\"\n[phase]\namplitude_joints = [1]\n").unwrap_err();
    assert!(e.to_string().contains("phase.amplitude_joints: applies to"), "{e}");
    let c = parse("[phase]\namplitude = \"start\"\namplitude_joints = [2, 1]\n").unwrap();
    assert_eq!(c.config.phase.amplitude_joints, vec![2, 1]);
}

#[test]
fn targets_are_one_table_or_a_list_of_tables() {
    let one = parse("[target]\nratio = 0.5\n").unwrap();
    assert_eq!(one.config.target.all().len(), 1);
    // One target is written back as one table: a run's config.toml is unchanged.
    let text = toml::to_string(&one.config).unwrap();
    assert!(text.contains("[target]\n") && !text.contains("[[target]]"), "{text}");
    let two = parse("[[target]]\nratio = 2.0\n[[target]]\nposition = -0.2\nratio = 0.5\n").unwrap();
    let targets = two.config.target.all();
    assert_eq!(
        (targets.len(), targets[1].position, targets[1].ratio, targets[1].joint),
        (2, -0.2, Some(0.5), 1)
    );
    let again: Config = toml::from_str(&toml::to_string(&two.config).unwrap()).unwrap();
    assert_eq!(again, two.config);
    // Errors name the entry, from 1, and where it is.
    let e = parse("[[target]]\nratio = 2.0\n[[target]]\nratio = -1.0\n").unwrap_err();
    assert_eq!(e.to_string(), "e.toml:4:9: target[2].ratio: is -1, expected a finite number > 0");
    let e = parse("[[target]]\nratio = 2.0\n[[target]]\nratoi = 1.0\n").unwrap_err();
    assert!(e.to_string().starts_with("e.toml:4:1: target[2]: unknown field `ratoi`"), "{e}");
    let e = parse("[[target]]\n[[target]]\nratio = 0.5\n").unwrap_err();
    assert!(e.to_string().contains("target[2].position: the same joint and position as target[1]"), "{e}");
    assert!(parse("target = []\n").unwrap_err().to_string().contains("at least one target"));
}

#[test]
fn cmaes_needs_two_samples_positive_variances_and_no_rwr_setting() {
    let cmaes = "[optimizer]\nmethod = \"cmaes\"\n";
    let c = parse(cmaes).unwrap();
    assert_eq!((c.config.optimizer.method, c.config.optimizer.cmaes.sigma), (Method::Cmaes, 1.0));
    for (extra, place, says) in [
        (
            "samples = 1\n",
            (3, 11),
            "optimizer.samples: is 1, expected at least 2 with optimizer.method = \"cmaes\"",
        ),
        ("min_variance = 0.5\n", (3, 16), "optimizer.min_variance: is 0.5, expected 0 with"),
        (
            "[optimizer.variance]\nt = 0.0\n",
            (4, 5),
            "optimizer.variance.t: is 0, expected a finite number > 0 with",
        ),
    ] {
        let e = parse(&format!("{cmaes}{extra}")).unwrap_err();
        assert_eq!(e.place, Some(place), "{e}");
        assert!(e.message.starts_with(says), "{e}");
    }
    // A variance the mode does not use may be 0; with RWR every variance may.
    parse(&format!("{cmaes}[optimizer.variance]\nw = 0.0\n")).unwrap();
    parse("[optimizer]\nsamples = 1\n[optimizer.variance]\nt = 0.0\n").unwrap();
    // RWR's resolved config does not mention CMA-ES; CMA-ES's names its method.
    let rwr = parse("").unwrap().resolved_toml(Path::new("/d.csv"), None);
    assert!(!rwr.contains("method") && !rwr.contains("cmaes"), "{rwr}");
    let sigma = parse(&format!("{cmaes}[optimizer.cmaes]\nsigma = 0.5\n")).unwrap();
    let text = sigma.resolved_toml(Path::new("/d.csv"), None);
    assert!(text.contains("method = \"cmaes\"") && text.contains("sigma = 0.5"), "{text}");
    assert_eq!(parse(&text).unwrap().config.optimizer, sigma.config.optimizer);
}

#[test]
fn line_column_counts_characters() {
    assert_eq!(line_column("ab\ncé d", 7), (2, 4));
}

/// The options of a plant or task in these tests.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct SomeOptions {
    speed: f64,
    #[serde(default)]
    inner: Option<InnerOptions>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct InnerOptions {
    depth: usize,
}

fn options_error(text: &str, key: &str) -> ConfigError {
    let loaded = parse(text).unwrap();
    let table = match key {
        "rollout.options" => &loaded.config.rollout.options,
        _ => &loaded.config.task.options,
    };
    loaded.options_at::<SomeOptions>(key, table).unwrap_err()
}

#[test]
fn an_options_error_names_the_key_it_is_on_from_the_text() {
    // An unknown key, in a table or inline, is named at its own place.
    let e = options_error("[rollout.options]\nspeed = 1.0\nsped = 2.0\n", "rollout.options");
    assert_eq!(
        e.to_string(),
        "e.toml:3:1: rollout.options.sped: unknown field `sped`, expected `speed` or `inner`"
    );
    let e = options_error("[task]\noptions = { speed = 1.0, spede = 2 }\n", "task.options");
    assert_eq!((e.place, e.message.split(':').next()), (Some((2, 26)), Some("task.options.spede")), "{e}");
    // A value of the wrong type, nested too, is named at the value.
    let e = options_error("# options\n[task.options]\nspeed = \"fast\"\n", "task.options");
    assert_eq!((e.place, e.message.split(':').next()), (Some((3, 9)), Some("task.options.speed")), "{e}");
    let e = options_error(
        "[rollout.options]\nspeed = 1.0\n[rollout.options.inner]\ndepth = -3\n",
        "rollout.options",
    );
    assert_eq!(
        (e.place, e.message.split(':').next()),
        (Some((4, 9)), Some("rollout.options.inner.depth")),
        "{e}"
    );
    let e = options_error("[rollout.options]\nspeed = 1.0\ninner = { deep = 3 }\n", "rollout.options");
    assert_eq!(e.message.split(':').next(), Some("rollout.options.inner.deep"), "{e}");
    // A missing key is the table's: at the table, or at no place without one.
    let e = options_error("[rollout.options]\ninner = { depth = 3 }\n", "rollout.options");
    assert_eq!(
        (e.place, e.message.as_str()),
        (Some((1, 1)), "rollout.options: missing field `speed`"),
        "{e}"
    );
    let e = options_error("", "task.options");
    assert_eq!((e.place, e.message.as_str()), (None, "task.options: missing field `speed`"), "{e}");
}

#[test]
fn a_key_set_twice_is_named_from_the_line_it_is_on() {
    for (text, key, place) in [
        ("[phase]\nm = 9\n\"m\" = 10\n", "phase.m", (3, 1)),
        ("[[target]]\njoint = 1\n[[target]]\njoint = 2\n  joint = 3\n", "target.joint", (5, 3)),
        ("seed = 1\n[optimizer]\nseed = 2\nseed = 3\n", "optimizer.seed", (4, 1)),
        ("m = 1\nm = 2\n", "m", (2, 1)),
    ] {
        let e = parse(text).unwrap_err();
        assert_eq!(e.place, Some(place), "{e}");
        assert!(e.message.starts_with(&format!("{key}: duplicate key")), "{e}");
    }
    // Another error in a text that does not parse, not on a key, names none.
    let e = parse("[phase]\nm = 9 9\n").unwrap_err();
    assert!(!e.message.starts_with("phase"), "{e}");
}

#[test]
fn options_changed_after_reading_are_named_by_their_table() {
    let mut loaded = parse("[rollout.options]\nspeed = 1.0\n").unwrap();
    loaded.config.rollout.options.insert("sped".into(), toml::Value::Float(2.0));
    let e = loaded.options_at::<SomeOptions>("rollout.options", &loaded.config.rollout.options).unwrap_err();
    assert_eq!((e.place, e.message.split(':').next()), (Some((1, 1)), Some("rollout.options")), "{e}");
    assert!(e.message.contains("unknown field `sped`"), "{e}");
}
