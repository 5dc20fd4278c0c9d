"""Trajectory files: round trips, and MCAP that standard ROS 2 tooling decodes."""

import numpy as np
import pytest

import phasemp_rs as pm

NAMES = ["joint1", "joint2", "joint3", "joint4"]


def sample(n=200, rate=480.0):
    t = np.arange(n) / rate
    q = np.column_stack([np.sin(t * (j + 1)) * 0.3 for j in range(4)])
    return t, q


@pytest.mark.parametrize("ext", ["mcap", "csv"])
def test_round_trip(tmp_path, ext):
    t, q = sample()
    path = tmp_path / f"traj.{ext}"
    pm.save_trajectory(str(path), t, q, NAMES)
    t2, q2, names = pm.load_trajectory(str(path))
    assert names == NAMES
    # MCAP stores nanosecond log times; CSV keeps full precision.
    np.testing.assert_allclose(t2, t, atol=1e-9)
    np.testing.assert_array_equal(q2, q)


def test_mcap_decodes_with_mcap_ros2_support(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    t, q = sample(50)
    path = tmp_path / "traj.mcap"
    pm.save_trajectory(str(path), t, q, NAMES)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages(topics=["/joint_states"]))
    assert len(decoded) == 50
    schema, channel, message, ros = decoded[7]
    assert schema.name == "sensor_msgs/msg/JointState" and schema.encoding == "ros2msg"
    assert channel.message_encoding == "cdr"
    assert message.log_time == round(t[7] * 1e9)
    assert list(ros.name) == NAMES
    np.testing.assert_array_equal(ros.position, q[7])
    assert ros.header.stamp.sec * 10**9 + ros.header.stamp.nanosec == message.log_time


@pytest.mark.parametrize("args", [
    (np.arange(3.0), np.zeros((4, 4)), NAMES),        # rows vs times
    (np.arange(4.0), np.zeros((4, 3)), NAMES),        # columns vs names
    (np.array([0.0, 1.0, 1.0, 2.0]), np.zeros((4, 4)), NAMES),  # not increasing
    (np.arange(4.0), np.full((4, 4), np.nan), NAMES),  # NaN
])
def test_bad_trajectories_are_refused_and_write_nothing(tmp_path, args):
    path = tmp_path / "bad.csv"
    with pytest.raises(pm.PhasempError):
        pm.save_trajectory(str(path), *args)
    assert not path.exists()


def test_unreadable_files_raise(tmp_path):
    with pytest.raises(pm.PhasempError, match="missing.csv"):
        pm.load_trajectory(str(tmp_path / "missing.csv"))
    bad = tmp_path / "bad.csv"
    bad.write_text("time,a\n0.0,1.0\n0.1,oops\n")
    with pytest.raises(pm.PhasempError, match="bad.csv:3"):
        pm.load_trajectory(str(bad))
    truncated = tmp_path / "t.mcap"
    t, q = sample(20)
    pm.save_trajectory(str(truncated), t, q, NAMES)
    truncated.write_bytes(truncated.read_bytes()[:100])
    with pytest.raises(pm.PhasempError):
        pm.load_trajectory(str(truncated))
    with pytest.raises(pm.PhasempError, match="topic"):
        pm.save_trajectory(str(tmp_path / "x.mcap"), t, q, NAMES)
        pm.load_trajectory(str(tmp_path / "x.mcap"), topic="/nothing")


@pytest.mark.parametrize("ext", ["mcap", "csv"])
def test_a_fifo_is_refused_at_once(tmp_path, ext):
    """A FIFO blocks its reader until a writer comes: load_trajectory refuses
    it, naming it. In a child process killed after a timeout, so that a
    regression fails instead of hanging the suite."""
    import os
    import subprocess
    import sys

    fifo = tmp_path / f"demo.{ext}"
    os.mkfifo(fifo)
    code = "import sys, phasemp_rs as pm; pm.load_trajectory(sys.argv[1])"
    child = subprocess.run(
        [sys.executable, "-c", code, str(fifo)], capture_output=True, text=True, timeout=60
    )
    assert child.returncode != 0
    assert "PhasempError" in child.stderr, child.stderr
    assert f"{fifo}: cannot read the trajectory file: a FIFO (named pipe), not a regular file" in child.stderr


def test_a_directory_is_refused(tmp_path):
    path = tmp_path / "demo.csv"
    path.mkdir()
    with pytest.raises(pm.PhasempError, match="a directory, not a regular file"):
        pm.load_trajectory(str(path))
