"""Every run writes its optimized movement as a robot takes it: `goal.mcap`
(one `trajectory_msgs/msg/JointTrajectory`, read here by the independent
`mcap` + `mcap-ros2-support` packages) and `goal.yaml` (the goal of
`ros2 action send_goal`, read here by PyYAML's `safe_load`, which ros2cli
uses). Checked against the run's own `optimized.csv`: scipy's natural cubic
spline through the goal's points gives the optimized trajectory at the
recording's rate, and its derivative at the points is the goal's
velocities.

Needs: mcap, mcap-ros2-support, numpy, scipy, pyyaml, pytest and the
`phasemp` binary ($PHASEMP_BIN, or target/{release,debug}/phasemp under
$CARGO_TARGET_DIR or the workspace root).
"""

import pathlib
import sys

import numpy as np
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from scipy.interpolate import CubicSpline

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from test_rosbag_demonstration import ROOT, phasemp, read_csv  # noqa: E402


def seconds(duration):
    return duration["sec"] + duration["nanosec"] * 1e-9


def run(tmp_path, iterations=3):
    out = tmp_path / "run"
    config = tmp_path / "v_a.toml"
    text = (ROOT / "experiments" / "v_a_multi_phase.toml").read_text()
    demo = ROOT / "data" / "original_trajectory.mcap"
    text = text.replace('path = "../data/original_trajectory.mcap"', f'path = "{demo}"')
    text = text.replace("iterations = 100", f"iterations = {iterations}")
    assert str(demo) in text and f"iterations = {iterations}" in text
    config.write_text(text + "\n[output]\nfigures = false\n" if "[output]" not in text else text)
    phasemp("optimize", "--config", config, "--out", out, "--quiet")
    return out


def read_goal_mcap(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        messages = list(reader.iter_decoded_messages())
    assert len(messages) == 1, f"{path}: {len(messages)} messages, expected 1"
    schema, channel, _, msg = messages[0]
    assert schema.name == "trajectory_msgs/msg/JointTrajectory"
    assert channel.topic == "/goal"
    return msg


def test_the_goal_is_the_optimized_trajectory_in_mcap_and_in_yaml(tmp_path):
    out = run(tmp_path)
    names, t, q = read_csv(out / "optimized.csv")
    msg = read_goal_mcap(out / "goal.mcap")
    assert list(msg.joint_names) == names
    times = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points])
    positions = np.array([list(p.positions) for p in msg.points])
    velocities = np.array([list(p.velocities) for p in msg.points])
    assert positions.shape == velocities.shape == (len(times), len(names))
    # The goal's points span the optimized movement (which the recording's
    # rate samples up to its last whole interval).
    assert times[0] == 0.0 and 0.0 <= times[-1] - t[-1] < t[1] - t[0]
    assert np.all(np.diff(times) > 0)
    # The natural spline through the points is the optimized trajectory at
    # the recording's rate, and its derivative there is the velocities.
    spline = CubicSpline(times, positions, bc_type="natural")
    np.testing.assert_allclose(spline(t), q, atol=1e-9)
    np.testing.assert_allclose(spline(times, 1), velocities, atol=1e-6)

    goal = yaml.safe_load((out / "goal.yaml").read_text())
    trajectory = goal["trajectory"]
    assert trajectory["joint_names"] == names
    assert seconds(trajectory["header"]["stamp"]) == 0.0
    assert len(trajectory["points"]) == len(times)
    for k, point in enumerate(trajectory["points"]):
        # Every float exactly as in the MCAP message, and a float for YAML.
        assert point["positions"] == list(positions[k])
        assert point["velocities"] == list(velocities[k])
        assert all(isinstance(x, float) for x in point["positions"] + point["velocities"])
        assert abs(seconds(point["time_from_start"]) - times[k]) < 1e-9
