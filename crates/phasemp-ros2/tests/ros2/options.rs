//! `[rollout.options]`: defaults, and a clear error naming the key for each
//! bad value, also through a config file (with its line and column).

use crate::helpers::names;
use phasemp_experiment::config::LoadedConfig;
use phasemp_experiment::registry::Registry;
use phasemp_ros2::options::Ros2Options;

fn valid() -> Ros2Options {
    Ros2Options {
        position_limits: vec![[-1.0, 1.0], [-2.0, 2.0]],
        velocity_limits: vec![3.0, 4.0],
        ..Default::default()
    }
}

#[test]
fn the_defaults_name_the_usual_controller_and_topic_and_the_demonstrations_joints() {
    let checked = valid().check(&names(&["a", "b"])).unwrap();
    assert_eq!(checked.action, "/arm_controller/follow_joint_trajectory");
    assert_eq!(checked.joint_states, "/joint_states");
    assert_eq!(checked.joints, names(&["a", "b"]));
    assert_eq!(checked.domain_id, 0);
    assert_eq!(checked.limits.velocity, vec![3.0, 4.0]);
}

/// A change of the valid options.
type Change = fn(&mut Ros2Options);

#[test]
fn each_bad_value_is_an_error_naming_its_key() {
    let demo = names(&["a", "b"]);
    let cases: Vec<(Change, &str, &str)> = vec![
        (|o| o.joints = names(&["x"]), "joints", "names 1 joints, but the demonstration has 2"),
        (|o| o.joints = names(&["x", "x"]), "joints[2]", "\"x\" is named twice"),
        (|o| o.joints = names(&["x", ""]), "joints[2]", "is empty"),
        (|o| o.action = "arm/follow".into(), "action", "expected an absolute ROS name"),
        (|o| o.joint_states = "/joint states".into(), "joint_states", "expected an absolute ROS name"),
        (|o| o.domain_id = 233, "domain_id", "is 233, expected 0 to 232"),
        (|o| o.move_time = 0.0, "move_time", "is 0, expected > 0"),
        (|o| o.settle_time = -1.0, "settle_time", "is -1, expected >= 0"),
        (|o| o.point_rate = f64::NAN, "point_rate", "expected > 0"),
        (|o| o.point_rate = 1e12, "point_rate", "expected at most 10000"),
        (|o| o.joint_state_timeout = 0.0, "joint_state_timeout", "expected > 0"),
        (|o| o.server_timeout = -2.0, "server_timeout", "expected > 0"),
        (|o| o.measure_topic = "ball distance".into(), "measure_topic", "expected an absolute ROS name"),
        (|o| o.measure_timeout = 0.0, "measure_timeout", "is 0, expected > 0"),
        (|o| o.position_limits.pop().map(drop).unwrap(), "position_limits", "has 1 [lower, upper] pairs"),
        (|o| o.position_limits[1] = [2.0, 2.0], "position_limits[2]", "is [2, 2], expected finite"),
        (|o| o.velocity_limits = vec![1.0], "velocity_limits", "has 1 values, expected one per joint (2)"),
        (|o| o.velocity_limits[0] = 0.0, "velocity_limits[1]", "is 0, expected > 0"),
    ];
    for (change, key, message) in cases {
        let mut options = valid();
        change(&mut options);
        let e = options.check(&demo).unwrap_err();
        assert_eq!(e.key, key, "{e}");
        assert!(e.message.contains(message), "{key}: {e}");
        assert!(e.to_string().starts_with(&format!("rollout.options.{key}: ")), "{e}");
    }
}

/// A config of a two-joint demonstration with `options` as its
/// `[rollout.options]`.
fn config(dir: &std::path::Path, options: &str) -> LoadedConfig {
    let demo = dir.join("demo.csv");
    let rows: String =
        (0..200).map(|i| format!("{},{},{}\n", i as f64 / 100.0, 0.002 * i as f64, 0.1)).collect();
    std::fs::write(&demo, format!("time,a,b\n{rows}")).unwrap();
    let text = format!(
        "[demonstration]\npath = {:?}\n[primitive]\nn = 10\n[target]\nposition = 0.1\nratio = 1.5\n\
         [rollout]\nkind = \"ros2\"\n[rollout.options]\n{options}",
        demo.to_str().unwrap()
    );
    LoadedConfig::parse(&dir.join("robot.toml"), text).unwrap()
}

#[test]
fn a_bad_option_in_a_config_is_a_config_error_located_at_its_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let registry = phasemp_ros2::register(Registry::builtin());
    let cases = [
        (
            "position_limits = [[-1, 1], [1, -1]]\nvelocity_limits = [1, 1]\n",
            "robot.toml:11:29: rollout.options.position_limits[2]: is [1, -1]",
        ),
        (
            "position_limits = [[-1, 1], [-1, 1]]\nvelocity_limits = [1, -1]\n",
            "robot.toml:12:23: rollout.options.velocity_limits[2]: is -1, expected > 0",
        ),
        (
            "position_limits = [[-1, 1]]\nvelocity_limits = [1, 1]\n",
            "robot.toml:11:19: rollout.options.position_limits: has 1",
        ),
        (
            "velocity_limit = [1, 1]\n",
            "robot.toml:11:1: rollout.options.velocity_limit: unknown field `velocity_limit`, expected one of `action`",
        ),
        ("domain_id = -1\n", "robot.toml:11:13: rollout.options.domain_id: invalid value: integer `-1`"),
    ];
    for (options, expected) in cases {
        let e = phasemp_experiment::experiment::Setup::with_registry(config(dir.path(), options), &registry)
            .err()
            .expect("a bad option is an error");
        assert!(e.to_string().contains(expected), "{options}: {e}");
        // A config error: the command exits with 2.
        assert!(matches!(e, phasemp_experiment::error::Error::Config(_)), "{e:?}");
    }
}

#[test]
fn the_shipped_robot_config_sets_up_without_connecting_to_anything() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/robot_v_b_half.toml");
    let loaded = LoadedConfig::read(&path).unwrap();
    let setup = phasemp_experiment::experiment::Setup::with_registry(
        loaded,
        &phasemp_ros2::register(Registry::builtin()),
    )
    .unwrap();
    assert_eq!(setup.loaded.config.rollout.kind, "ros2");
    assert!(!setup.plant.parallel(), "a robot's rollouts run one at a time");
    assert_eq!(setup.plant.fault(), None);
}
