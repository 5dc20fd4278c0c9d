"""A trajectory file the CLI writes reads back with Python's `mcap` and
`mcap-ros2-support` (what Foxglove-style tooling uses).

Needs `pip install mcap mcap-ros2-support pytest` and the `phasemp`
binary: $PHASEMP_BIN, or target/{release,debug}/phasemp under
$CARGO_TARGET_DIR or the workspace root.
"""

import json
import math
import subprocess

import numpy as np

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from cli_binary import ROOT, phasemp_binary


def test_joint_states_decode_with_mcap_ros2(tmp_path):
    rate, n = 480.0, 200
    names = ["shoulder_yaw", "shoulder_pitch", "elbow"]
    rows = [[i / rate] + [math.sin(i / 50.0 + k) for k in range(3)] for i in range(n)]
    csv = tmp_path / "in.csv"
    csv.write_text("time," + ",".join(names) + "\n" + "".join(",".join(repr(v) for v in r) + "\n" for r in rows))
    out = tmp_path / "out.mcap"
    subprocess.run([phasemp_binary(), "convert", str(csv), str(out)], check=True)

    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        decoded = list(reader.iter_decoded_messages(topics=["/joint_states"]))
    assert len(decoded) == n
    for i, (schema, channel, message, msg) in enumerate(decoded):
        assert schema.name == "sensor_msgs/msg/JointState"
        assert schema.encoding == "ros2msg"
        assert channel.message_encoding == "cdr"
        assert list(msg.name) == names
        assert list(msg.position) == rows[i][1:]
        assert len(msg.velocity) == 3 and len(msg.effort) == 0
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert stamp == message.log_time == round(i / rate * 1e9)
    # Velocities are finite differences of the positions.
    v = decoded[10][3].velocity[0]
    expected = (rows[11][1] - rows[9][1]) / (rows[11][0] - rows[9][0])
    assert abs(v - expected) < 1e-9


def test_shipped_original_trajectory_has_link_and_motor_states():
    """`phasemp demo` output (data/): link angles on /joint_states, motor
    angles with torques as efforts on /motor_states, 5959 samples each."""
    path = ROOT / "data" / "original_trajectory.mcap"
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        by_topic = {"/joint_states": [], "/motor_states": []}
        for _, channel, message, msg in reader.iter_decoded_messages():
            by_topic[channel.topic].append((message.log_time, msg))
    names = ["joint1", "joint2", "joint3", "joint4"]
    for topic, messages in by_topic.items():
        assert len(messages) == 5959, topic
        assert all(list(m.name) == names for _, m in messages)
        assert [t for t, _ in messages] == [round(i / 480.0 * 1e9) for i in range(5959)]
    assert all(len(m.effort) == 0 for _, m in by_topic["/joint_states"])
    assert all(len(m.effort) == 4 for _, m in by_topic["/motor_states"])
    # The motors lead the links by the spring deflection; both stay close.
    gap = max(
        abs(a.position[j] - b.position[j])
        for (_, a), (_, b) in zip(by_topic["/joint_states"], by_topic["/motor_states"])
        for j in range(4)
    )
    assert 1e-3 < gap < 0.6


def decode(path):
    """Every decoded message of an MCAP file, by topic: (log time, message)."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        by_topic = {}
        for schema, channel, message, msg in reader.iter_decoded_messages():
            assert schema.name == "sensor_msgs/msg/JointState" and channel.message_encoding == "cdr"
            by_topic.setdefault(channel.topic, []).append((message.log_time, msg))
    return by_topic


def read_csv(path):
    lines = path.read_text().splitlines()
    return lines[0].split(",")[1:], [[float(v) for v in line.split(",")] for line in lines[1:]]


def report_of(q, rate, target, beta, half_window):
    """What docs/method.md §3 reports of a trajectory sampled at `rate`,
    measured here: the crossing of the target joint through its position by
    the rule of §2.5 (the first t with the two sides' signs not opposite and
    the samples different), its time, the forward-difference velocity of
    every joint there, the duration, the peak speeds within the window
    |t - t_c| <= half_window around the crossing and outside it (velocity
    sample t at the time of sample t; a sample exactly half_window away is
    near), the mean squared acceleration, the reward and the error."""
    dt = 1.0 / rate
    j, p = target["joint"] - 1, target["position"]
    a, b = np.sign(q[:-1, j] - p), np.sign(q[1:, j] - p)
    t = np.flatnonzero((a * b <= 0) & (q[:-1, j] != q[1:, j]))[0]
    velocity = (q[t + 1] - q[t]) / dt
    speeds = np.abs(np.diff(q, axis=0)) / dt
    # Whole samples apart, compared with the window in samples (no rounding at the edge).
    near = np.abs(np.arange(len(q) - 1) - t) <= half_window * rate + 1e-9
    accel = (q[2:] - 2 * q[1:-1] + q[:-2]) / dt**2
    v_star = np.array(target["velocity"])
    return {
        "crossing_time": t * dt,
        "crossing_velocity": velocity,
        "duration": (len(q) - 1) * dt,
        "peak_speed_near": speeds[near].max(axis=0),
        "peak_speed_far": speeds[~near].max(axis=0),
        "mean_sq_accel": (accel**2).sum(axis=1).mean(),
        "reward": math.exp(-beta * np.linalg.norm(velocity - v_star)),
        "target_error": abs(velocity[j] - v_star[j]) / abs(v_star[j]),
    }


def test_every_mcap_an_arm_run_writes_decodes_and_matches_its_csv(tmp_path):
    """A short arm run on the shipped data: original, optimized and both
    executed trajectories decode with mcap-ros2-support, hold what their CSVs
    hold, and the executed ones add the motor angles and torques. What
    summary.json reports of the original, of mu_0 as executed and of the
    optimum as executed is what the decoded files show (docs/method.md §3:
    an arm run's metrics are taken on the link angles it executed at 480 Hz):
    a summary measured on another trajectory (the planned one, mu_0's) or an
    export of another one fails this."""
    config = tmp_path / "arm.toml"
    config.write_text(
        f'[demonstration]\npath = "{ROOT / "data" / "original_trajectory.mcap"}"\n'
        "[optimizer]\niterations = 1\nsamples = 2\n"
        f'[rollout]\nkind = "arm"\nmodel = "{ROOT / "data" / "biorob.xml"}"\n'
        "[output]\nfigures = false\n"
    )
    out = tmp_path / "run"
    subprocess.run([phasemp_binary(), "optimize", "--config", str(config), "--out", str(out), "--quiet"], check=True)
    mcaps = sorted(p.name for p in out.glob("*.mcap"))
    # goal.mcap holds the optimum as a JointTrajectory (tests/python/test_goal_files.py).
    assert mcaps == ["executed_initial.mcap", "executed_optimized.mcap", "goal.mcap", "optimized.mcap", "original.mcap"]
    mcaps.remove("goal.mcap")
    for name in mcaps:
        by_topic = decode(out / name)
        names, rows = read_csv(out / name.replace(".mcap", ".csv"))
        links = by_topic["/joint_states"]
        assert len(links) == len(rows), name
        for (stamp, msg), row in zip(links, rows):
            assert list(msg.name) == names
            assert list(msg.position) == row[1:]
            assert stamp == round(row[0] * 1e9)
        executed = name.startswith("executed_")
        assert sorted(by_topic) == (["/joint_states", "/motor_states"] if executed else ["/joint_states"])
        if executed:
            motors = by_topic["/motor_states"]
            assert len(motors) == len(links) and all(len(m.effort) == 4 for _, m in motors)

    summary = json.loads((out / "summary.json").read_text())
    assert summary["measured_on"]["optimized_dt"] == 1 / 480.0
    target, beta = summary["target"], 10.0
    reports = {}
    for section, name in [("original", "original"), ("executed_initial", "executed_initial"),
                          ("optimized", "executed_optimized")]:
        links = decode(out / f"{name}.mcap")["/joint_states"]
        # The time stamps were checked above: sample k at k / 480 s.
        q = np.array([list(msg.position) for _, msg in links])
        measured = report_of(q, 480.0, target, beta, 0.5)
        reports[section] = measured
        reported = summary[section]
        for key, value in measured.items():
            if key in reported:
                # The same sums in another order: measured to 1e-15 relative.
                np.testing.assert_allclose(reported[key], value, rtol=1e-12, atol=1e-15, err_msg=f"{section}.{key}")
    near = np.array(reports["optimized"]["peak_speed_near"]) / reports["original"]["peak_speed_near"]
    np.testing.assert_allclose(summary["peak_speed_near_ratio"], near, rtol=1e-12)
    far = np.array(reports["optimized"]["peak_speed_far"]) / reports["original"]["peak_speed_far"]
    np.testing.assert_allclose(summary["peak_speed_far_ratio"], far, rtol=1e-12)


def assert_mcap_holds_its_csv(mcap, csv, motors):
    """`mcap` decodes with mcap-ros2-support to the positions and times of
    `csv`, on /joint_states, plus /motor_states (four torques a message)
    when `motors`."""
    by_topic = decode(mcap)
    names, rows = read_csv(csv)
    links = by_topic["/joint_states"]
    assert len(links) == len(rows) > 1, mcap
    for (stamp, msg), row in zip(links, rows):
        assert list(msg.name) == names, mcap
        assert list(msg.position) == row[1:], mcap
        assert stamp == round(row[0] * 1e9), mcap
    assert sorted(by_topic) == (["/joint_states", "/motor_states"] if motors else ["/joint_states"]), mcap
    if motors:
        assert len(by_topic["/motor_states"]) == len(links)
        assert all(len(m.effort) == 4 for _, m in by_topic["/motor_states"]), mcap


def test_every_mcap_the_other_commands_write_decodes_and_matches_its_csv(tmp_path):
    """Beside a run's: the shipped demonstration (`phasemp demo`), the
    reproduction of `phasemp fit`, the planned and fitted trajectories of
    `phasemp plan`, and what `phasemp simulate` executed (with the motors)."""
    data = ROOT / "data"
    assert_mcap_holds_its_csv(data / "demonstration.mcap", data / "demonstration.csv", motors=False)
    phasemp = phasemp_binary()
    subprocess.run([phasemp, "fit", "--demo", str(data / "demonstration.mcap"), "--out", str(tmp_path / "fit")],
                   check=True, capture_output=True)
    assert_mcap_holds_its_csv(tmp_path / "fit" / "reproduction.mcap", tmp_path / "fit" / "reproduction.csv", False)
    config = tmp_path / "plan.toml"
    config.write_text(f'[demonstration]\npath = "{data / "original_trajectory.mcap"}"\n[output]\nfigures = false\n')
    subprocess.run([phasemp, "plan", "--config", str(config), "--out", str(tmp_path / "plan")],
                   check=True, capture_output=True)
    for stem in ("planned", "fitted"):
        assert_mcap_holds_its_csv(tmp_path / "plan" / f"{stem}.mcap", tmp_path / "plan" / f"{stem}.csv", False)
    # A short stretch of the demonstration (0.4 s) on the arm, written both ways.
    lines = (data / "demonstration.csv").read_text().splitlines()[:193]
    short = tmp_path / "short.csv"
    short.write_text("\n".join(lines) + "\n")
    for ext in ("mcap", "csv"):
        subprocess.run([phasemp, "simulate", "--model", str(data / "biorob.xml"), "--input", str(short),
                        "--out", str(tmp_path / f"executed.{ext}")], check=True, capture_output=True)
    assert_mcap_holds_its_csv(tmp_path / "executed.mcap", tmp_path / "executed.csv", motors=True)
