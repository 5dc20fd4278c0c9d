"""A real robot's recording as the demonstration: rosbag2 directories
written by `rosbags` (tests/python/make_bag.py), as `ros2 bag record -s
mcap /joint_states` writes them, read by `phasemp`, and checked against
what was written and against scipy's natural cubic spline.

Needs `pip install rosbags numpy scipy pytest` and the `phasemp` binary:
$PHASEMP_BIN, or target/{release,debug}/phasemp under $CARGO_TARGET_DIR or
the workspace root.
"""

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from make_bag import GRIPPER, make_bag  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "crates" / "phasemp-cli" / "tests" / "python"))
from cli_binary import phasemp_binary  # noqa: E402,F401

ROOT = pathlib.Path(__file__).resolve().parents[2]
JOINTS = ["joint1", "joint2", "joint3", "joint4"]


def phasemp(*args, ok=True):
    done = subprocess.run([phasemp_binary(), *map(str, args)], capture_output=True, text=True)
    if ok:
        assert done.returncode == 0, done.stderr
    return done


def read_csv(path):
    with open(path) as f:
        names = f.readline().strip().split(",")[1:]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return names, data[:, 0], data[:, 1:]


def config(tmp_path, demonstration, extra="", iterations=0):
    """An ideal-plant Sec. V-A config on `demonstration` (lines of the
    [demonstration] table), its run directory under tmp_path."""
    path = tmp_path / f"config_{len(list(tmp_path.glob('config_*')))}.toml"
    path.write_text(
        f"""[demonstration]
{demonstration}
resample = 500

[target]
joint = 1
position = 0.1
ratio = 2.0

[optimizer]
mode = "multi_phase"
iterations = {iterations}
samples = 20
seed = 1

[output]
dir = "{tmp_path / ('run_' + path.stem)}"
figures = false
{extra}"""
    )
    return path, tmp_path / ("run_" + path.stem)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("bags") / "putt"
    return out, make_bag(out, seed=3, gap=(2000, 6))


def test_convert_reads_the_chosen_joints_at_their_header_stamps(bag, tmp_path):
    path, found = bag
    out = tmp_path / "read.csv"
    phasemp("convert", path, out, "--joints", ",".join(JOINTS))
    names, times, q = read_csv(out)
    assert names == JOINTS
    stamps = found["stamps"]
    assert times.size == stamps.size, "one sample an arm message, the gripper's skipped"
    np.testing.assert_allclose(times, (stamps - stamps[0]) / 1e9, rtol=0, atol=1e-12)
    # The positions as written, reordered from the broadcaster's order.
    np.testing.assert_array_equal(q, found["positions"][:, [found["names"].index(j) for j in JOINTS]])


def test_a_run_on_the_bag_resamples_the_spline_through_the_stamps(bag, tmp_path):
    path, found = bag
    cfg, run = config(tmp_path, f'path = "{path}"\njoints = {json.dumps(JOINTS)}')
    done = phasemp("optimize", "--config", cfg)
    summary = json.loads((run / "summary.json").read_text())
    read = summary["demonstration"]["read"]
    assert read["time"] == "header"
    assert read["files"] == 1
    assert read["messages"] == found["messages"]
    assert read["skipped"] == found["gripper"]
    assert summary["demonstration"]["samples"] != found["stamps"].size or not read["equally_spaced"]
    assert read["equally_spaced"] is False
    # The recording at its own rate: the natural spline through every
    # sample at its stamp, evaluated where phasemp evaluated it.
    stamps = (found["stamps"] - found["stamps"][0]) / 1e9
    q = found["positions"][:, [found["names"].index(j) for j in JOINTS]]
    names, times, resampled = read_csv(run / "original.csv")
    assert names == JOINTS
    assert times[0] == 0.0 and abs(times[-1] - stamps[-1]) < 1e-12
    expected = CubicSpline(stamps, q, bc_type="natural")(times)
    np.testing.assert_allclose(resampled, expected, rtol=0, atol=1e-9)
    # Its rate: the whole number of median intervals nearest the duration.
    median = np.median(np.diff(stamps))
    assert read["median_interval"] == pytest.approx(median, rel=1e-12)
    count = round(stamps[-1] / median) + 1
    assert times.size == count
    assert summary["demonstration"]["rate"] == pytest.approx((count - 1) / stamps[-1], rel=1e-12)
    # The one run of six lost messages is the one gap (single drops are
    # not), named by the sample before it and its time.
    intervals = np.diff(stamps)
    expected_gaps = [i for i in range(intervals.size) if intervals[i] > 2.5 * median]
    assert expected_gaps == [found["gap"]]
    gaps = read["gaps"]
    assert read["gap_count"] == 1 and len(gaps) == 1
    assert gaps[0]["sample"] == found["gap"] + 1
    assert gaps[0]["time"] == pytest.approx(stamps[found["gap"]], abs=1e-12)
    assert gaps[0]["length"] == pytest.approx(intervals[found["gap"]], abs=1e-12)
    warning = f"after sample {found['gap'] + 1} at {stamps[found['gap']]:.6f} s"
    assert any(warning in w for w in summary["warnings"]), summary["warnings"]
    assert warning in done.stderr


def test_log_times_are_taken_when_asked(bag, tmp_path):
    path, found = bag
    cfg, run = config(tmp_path, f'path = "{path}"\njoints = {json.dumps(JOINTS)}\ntime = "log"')
    phasemp("optimize", "--config", cfg)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["demonstration"]["read"]["time"] == "log"
    logs = (found["log_times"] - found["log_times"][0]) / 1e9
    q = found["positions"][:, [found["names"].index(j) for j in JOINTS]]
    _, times, resampled = read_csv(run / "original.csv")
    np.testing.assert_allclose(resampled, CubicSpline(logs, q, bc_type="natural")(times), rtol=0, atol=1e-9)


def test_unset_stamps_fall_back_to_the_log_time(tmp_path):
    path = tmp_path / "unstamped"
    found = make_bag(path, seed=4, stamps=False, gripper_every=0)
    out = tmp_path / "read.csv"
    phasemp("convert", path, out, "--joints", ",".join(JOINTS))
    _, times, _ = read_csv(out)
    np.testing.assert_allclose(times, (found["log_times"] - found["log_times"][0]) / 1e9, rtol=0, atol=1e-12)
    cfg, _ = config(tmp_path, f'path = "{path}"\njoints = {json.dumps(JOINTS)}\ntime = "header"')
    e = phasemp("optimize", "--config", cfg, ok=False)
    assert e.returncode == 1
    assert "every header.stamp is zero" in e.stderr and 'demonstration.time = "log"' in e.stderr


def test_a_stamp_that_goes_back_names_both_messages(tmp_path):
    path = tmp_path / "backwards"
    found = make_bag(path, seed=5, backwards_at=300, gripper_every=0)
    cfg, run = config(tmp_path, f'path = "{path}"\njoints = {json.dumps(JOINTS)}')
    e = phasemp("optimize", "--config", cfg, ok=False)
    assert e.returncode == 1 and not run.exists()
    s = found["stamps"]
    back, before = ("%d.%09d" % divmod(int(ns), 10**9) for ns in (s[300], s[299]))
    assert str(path) in e.stderr
    assert f"message 301 (in log-time order; sample 301 of the chosen joints) has header.stamp {back} s" in e.stderr
    assert f"message 300 before it {before} s" in e.stderr


def test_a_chosen_joint_on_no_message_is_named(bag, tmp_path):
    path, _ = bag
    cfg, _ = config(tmp_path, f'path = "{path}"\njoints = ["joint1", "wrist"]')
    e = phasemp("optimize", "--config", cfg, ok=False)
    assert e.returncode == 1
    assert f'no joint named "wrist" (joints in the file: joint3, {GRIPPER}, joint1, joint4, joint2)' in e.stderr


def test_a_bag_with_another_topic_or_a_cut_file_fails_clearly(bag, tmp_path):
    path, _ = bag
    cfg, _ = config(tmp_path, f'path = "{path}"\ntopic = "/arm/joint_states"\njoints = {json.dumps(JOINTS)}')
    e = phasemp("optimize", "--config", cfg, ok=False)
    assert "no messages on topic /arm/joint_states (topics in the file: /joint_states (" in e.stderr
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "metadata.yaml").write_text((path / "metadata.yaml").read_text())
    data = (path / f"{path.name}.mcap").read_bytes()
    (cut / f"{path.name}.mcap").write_bytes(data[: len(data) // 2])
    cfg, _ = config(tmp_path, f'path = "{cut}"\njoints = {json.dumps(JOINTS)}')
    e = phasemp("optimize", "--config", cfg, ok=False)
    assert e.returncode == 1 and "truncated MCAP file" in e.stderr and f"{path.name}.mcap" in e.stderr
    (cut / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n")
    e = phasemp("optimize", "--config", cfg, ok=False)
    assert 'storage_identifier is "sqlite3"' in e.stderr


def test_times_in_nanoseconds_are_refused_naming_the_unit(tmp_path):
    names, t, q = read_csv(ROOT / "data" / "original_trajectory.csv")
    csv = tmp_path / "ns.csv"
    rows = "".join(f"{round(ti * 1e9)}," + ",".join(repr(float(v)) for v in qi) + "\n" for ti, qi in zip(t, q))
    csv.write_text("time," + ",".join(names) + "\n" + rows)
    cfg, run = config(tmp_path, f'path = "{csv}"')
    e = phasemp("optimize", "--config", cfg, ok=False)
    assert e.returncode == 1 and not run.exists()
    assert "the times look like nanoseconds (480" in e.stderr and "demonstration.time_unit" in e.stderr
    e = phasemp("simulate", "--input", csv, "--out", tmp_path / "x.csv", "--model", ROOT / "data" / "biorob.xml", ok=False)
    assert e.returncode == 1 and "look like nanoseconds" in e.stderr
    cfg, run = config(tmp_path, f'path = "{csv}"\ntime_unit = "ns"')
    phasemp("optimize", "--config", cfg)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["demonstration"]["rate"] == pytest.approx(480.0, rel=1e-6)


def test_the_shipped_recording_as_a_bag_gives_the_same_run(tmp_path):
    """data/original_trajectory as a robot records it (jitter, drops, a
    gripper): the run's result within the resampling's error."""
    path = tmp_path / "shipped"
    make_bag(path, seed=7)
    cfg_bag, run_bag = config(tmp_path, f'path = "{path}"\njoints = {json.dumps(JOINTS)}', iterations=5)
    cfg_file, run_file = config(tmp_path, f'path = "{ROOT / "data" / "original_trajectory.mcap"}"', iterations=5)
    phasemp("optimize", "--config", cfg_bag)
    phasemp("optimize", "--config", cfg_file)
    a = json.loads((run_bag / "summary.json").read_text())
    b = json.loads((run_file / "summary.json").read_text())
    # The recording's crossing velocity: the jitter moves the samples by a
    # few percent of an interval, the spline through them by much less.
    va, vb = a["target"]["original_velocity"], b["target"]["original_velocity"]
    assert va["recording"][0] == pytest.approx(vb["recording"][0], rel=1e-3)
    np.testing.assert_allclose(va["recording"], vb["recording"], rtol=0, atol=2e-3)
    # The fitted primitive (T0 samples from the same movement) is the same
    # to the resampling's error.
    np.testing.assert_allclose(va["reproduction"], vb["reproduction"], rtol=0, atol=1e-6)
    da, db = a["demonstration"], b["demonstration"]
    assert da["fit_rms_residual"] == pytest.approx(db["fit_rms_residual"], rel=1e-3)
    assert da["rate"] == pytest.approx(db["rate"], rel=1e-3)
    assert a["original"]["reward"] == pytest.approx(b["original"]["reward"], abs=1e-3)
    assert a["initialization"]["reward"] == pytest.approx(b["initialization"]["reward"], abs=1e-3)
    # Five iterations of RWR from the same seed on (nearly) the same target.
    assert a["optimized"]["reward"] == pytest.approx(b["optimized"]["reward"], abs=0.05)
    assert a["optimized"]["target_error"] < 0.01 and b["optimized"]["target_error"] < 0.01


def test_the_example_config_runs_on_a_bag(tmp_path):
    """docs/examples/bag.toml on the bag make_bag.py writes, as its comment says."""
    make_bag(tmp_path / "putt_bag", seed=11)
    cfg = tmp_path / "bag.toml"
    cfg.write_text((ROOT / "docs" / "examples" / "bag.toml").read_text())
    out = tmp_path / "run"
    phasemp("optimize", "--config", cfg, "--out", out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["demonstration"]["joints"] == JOINTS
    assert summary["demonstration"]["read"]["skipped"] > 0
    assert summary["optimized"]["target_error"] < 0.01


def test_a_bag_with_an_empty_topic_names_what_it_holds(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_HUMBLE)
    path = tmp_path / "empty"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=typestore)
    cfg, run = config(tmp_path, f'path = "{path}"')
    e = phasemp("optimize", "--config", cfg, ok=False)
    assert e.returncode == 1 and not run.exists()
    assert f"{path}: no messages on topic /joint_states (topics in the file: none)" in e.stderr
