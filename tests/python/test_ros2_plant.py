"""`rollout.kind = "ros2"` over the wire: `phasemp optimize` drives a fake
robot (tests/python/fake_robot.py, Eclipse Cyclone DDS through the
`cyclonedds` package: an independent DDS implementation) through its
FollowJointTrajectory action and records its joint states.

Every test runs the fake robot and phasemp inside a network namespace of
their own with only the loopback interface (`unshare -n`, then `lo` up with
a multicast route), so no DDS traffic leaves the machine; where `unshare -n`
is not allowed the tests are skipped, never run on the host network.

- A short Sec. V-B-style run (joint 1 through 0.1 rad at half its original
  velocity): the optimized movement the run reports is what the fake robot
  published, resampled here with scipy's spline, and its crossing and
  reward, measured here by docs/method.md §2.5, are the summary's.
- A trajectory over a speed limit is not sent (the robot counts no goal of
  it), scores 0 and is counted under `velocity_limit`.
- A rejected and an aborted goal are failed rollouts counted with the
  controller's error code; joint states that stop stop the run with exit 1
  and keep its checkpoint.

Needs: cyclonedds, numpy, scipy, pytest, `ip` and the `phasemp` binary built
with `--features ros2`
($PHASEMP_BIN, or target/{release,debug}/phasemp under $CARGO_TARGET_DIR or
the workspace root).
"""

import json
import math
import os
import pathlib
import shlex
import shutil
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "python"))
from test_rosbag_demonstration import phasemp_binary  # noqa: E402
FAKE_ROBOT = ROOT / "tests" / "python" / "fake_robot.py"
JOINTS = ["shoulder_yaw", "shoulder", "elbow", "wrist"]
RATE = 480.0


def netns_allowed():
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return False
    return subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode == 0


pytestmark = [
    pytest.mark.skipif(
        not netns_allowed(),
        reason="`unshare -n` is not allowed here (it needs root or user namespaces): "
        "the fake robot runs only inside a network namespace of its own, never on the host network",
    ),
]


def write_demo(path, duration=0.6):
    """Four joints for `duration` s at 480 Hz; joint 1 rises from -0.2 rad
    to 0.3 rad (through 0.1 rad once), the others move a little."""
    n = int(round(duration * RATE)) + 1
    t = np.arange(n) / RATE
    s = 0.5 * (1 - np.cos(np.pi * t / duration))
    q = np.column_stack([-0.2 + 0.5 * s, 0.5 + 0.1 * s, 0.6 - 0.1 * s, 0.3 + 0.05 * s])
    lines = ["time,joint1,joint2,joint3,joint4"] + [",".join(repr(float(v)) for v in [ti, *row]) for ti, row in zip(t, q)]
    path.write_text("\n".join(lines) + "\n")


def write_config(dir, iterations=2, samples=4, options="", extra=""):
    demo = dir / "demo.csv"
    write_demo(demo)
    config = dir / "robot.toml"
    limits = "position_limits = [[-2.0, 2.0], [-2.0, 2.0], [-2.0, 2.0], [-2.0, 2.0]]\n"
    speeds = "velocity_limits = [5.0, 5.0, 5.0, 5.0]\n"
    if "velocity_limits" in options:
        speeds = ""
    config.write_text(
        f'[demonstration]\npath = "{demo}"\nresample = 60\n'
        "[primitive]\nn = 8\n[phase]\nm = 3\n"
        "[target]\njoint = 1\nposition = 0.1\nratio = 0.5\n"
        f"[optimizer]\niterations = {iterations}\nsamples = {samples}\nseed = 1\n"
        '[rollout]\nkind = "ros2"\n[rollout.options]\n'
        f"joints = {json.dumps(JOINTS)}\nmove_time = 0.3\nsettle_time = 0.1\npoint_rate = 100.0\n"
        f"{limits}{speeds}joint_state_timeout = 1.0\nserver_timeout = 10.0\n{options}"
        "[output]\nfigures = false\n"
        f"{extra}"
    )
    return config


class Ran:
    """What a run in the namespace left: phasemp's exit code and output,
    the fake robot's goals and the joint states it published."""

    def __init__(self, dir, code):
        self.code = code
        self.stderr = (dir / "phasemp.err").read_text()
        self.robot = (dir / "robot.err").read_text()
        log = dir / "goals.jsonl"
        lines = [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []
        self.goals = [line for line in lines if "goal" in line]
        self.measurements = [line for line in lines if "measurement" in line]
        states = dir / "states.csv"
        self.states = np.loadtxt(states, delimiter=",", ndmin=2) if states.stat().st_size else np.zeros((0, 5))


# Kills `phasemp` (its pid in argv[2], SIGKILL) once the checkpoint
# argv[1] saves argv[3] rollouts of an iteration in progress.
KILLER = """
import json, os, signal, sys, time
path, pid, wanted = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
while True:
    try:
        saved = len(json.load(open(path)).get("rollouts", []))
    except (OSError, ValueError):
        saved = 0
    if saved >= wanted:
        os.kill(pid, signal.SIGKILL)
        break
    time.sleep(0.005)
"""


def run_in_netns(dir, phasemp_args, robot_args=(), timeout=600, kill_at=None):
    """The fake robot and `phasemp <phasemp_args>` in a network namespace
    of their own with only loopback (multicast routed to it); with
    `kill_at = (checkpoint, k)`, phasemp is killed (SIGKILL) once
    `checkpoint` saves `k` rollouts of an iteration in progress."""
    q = shlex.quote
    ready = dir / "robot.ready"
    robot = " ".join(
        q(str(a))
        for a in [sys.executable, FAKE_ROBOT, "--joints", *JOINTS, "--start", "-0.1", "0.5", "0.6", "0.3",
                  "--ready", ready, "--log", dir / "goals.jsonl", "--states-log", dir / "states.csv", *robot_args]
    )
    phasemp = " ".join(q(str(a)) for a in [phasemp_binary(), *phasemp_args])
    killer = ""
    if kill_at is not None:
        checkpoint, k = kill_at
        killer = " ".join(q(str(a)) for a in [sys.executable, "-c", KILLER, checkpoint, "$phasemp", k])
        killer = killer.replace("'$phasemp'", '"$phasemp"')
    script = f"""
set -e
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
{robot} > {q(str(dir / "robot.err"))} 2>&1 &
robot=$!
for i in $(seq 1200); do [ -e {q(str(ready))} ] && break; sleep 0.05; done
set +e
{phasemp} > {q(str(dir / "phasemp.out"))} 2> {q(str(dir / "phasemp.err"))} &
phasemp=$!
{killer}
wait $phasemp
code=$?
kill $robot
wait $robot
exit $code
"""
    env = dict(os.environ, CYCLONEDDS_URI="<General><Interfaces><NetworkInterface name=\"lo\" multicast=\"true\"/></Interfaces><AllowMulticast>true</AllowMulticast></General>")
    done = subprocess.run(["unshare", "-n", "bash", "-c", script], env=env, timeout=timeout)
    return Ran(dir, done.returncode)


def crossing_report(q, dt, target, beta=10.0):
    """docs/method.md §2.5 on `q` at step `dt`: the first sample t where the
    target joint's two sides' signs are not opposite (and differ), the
    forward-difference velocity of every joint there, and eq. (7)."""
    j, p = target["joint"] - 1, target["position"]
    a, b = np.sign(q[:-1, j] - p), np.sign(q[1:, j] - p)
    t = np.flatnonzero((a * b <= 0) & (q[:-1, j] != q[1:, j]))[0]
    velocity = (q[t + 1] - q[t]) / dt
    return velocity, math.exp(-beta * np.linalg.norm(velocity - np.array(target["velocity"])))


def read_csv(path):
    lines = path.read_text().splitlines()
    return np.array([[float(v) for v in line.split(",")] for line in lines[1:]])


def test_a_short_sec_v_b_run_measures_what_the_robot_executed(tmp_path):
    from scipy.interpolate import CubicSpline

    config = write_config(tmp_path)
    out = tmp_path / "run"
    ran = run_in_netns(tmp_path, ["optimize", "--config", config, "--out", out, "--quiet"])
    assert ran.code == 0, ran.stderr + ran.robot
    summary = json.loads((out / "summary.json").read_text())
    robot = summary["robot"]
    # 2 iterations of 4 samples and the mean, each two goals (to the start
    # pose, then the trajectory); then mu_0 and the optimum executed for the
    # outputs and mu_0 once more for the summary's initialization.
    assert robot["rollouts"] == {"executed": 10, "position_limit": 0, "velocity_limit": 0, "rejected": 0,
                                 "aborted": 0, "failed": 0}, robot
    assert len(ran.goals) == 2 * (10 + 3) and all(g["accepted"] and g["status"] == 4 for g in ran.goals)
    # The gripper's own messages (2 % of the robot's) are skipped.
    assert robot["skipped_joint_states"] > 0
    # The optimized movement as the run recorded it, and the robot's own
    # record of the states it published while executing it: the run's
    # recording runs from a state the robot published to another.
    executed = read_csv(out / "executed_optimized.csv")
    n, dt = len(executed), executed[1, 0] - executed[0, 0]
    duration = (n - 1) * dt
    stamps, arm = ran.states[:, 0], ran.states[:, 1:]
    matches = []
    for goal in ran.goals[1::2]:
        near = (stamps >= goal["samples"][0][0] - 0.05) & (stamps <= goal["samples"][-1][0] + 0.05)
        for first in np.flatnonzero(near):
            ends = np.flatnonzero(np.abs(stamps - (stamps[first] + duration)) < 1e-7)
            if len(ends):
                spline = CubicSpline(stamps[first : ends[0] + 1], arm[first : ends[0] + 1], bc_type="natural")
                grid = stamps[first] + np.arange(n) * dt
                grid[-1] = stamps[ends[0]]
                resampled = spline(grid)
                error = np.abs(executed[:, 1:] - resampled).max()
                matches.append((error, goal["goal"], resampled))
    error, goal, resampled = min(matches, key=lambda m: m[0])
    # The same states resampled the same way: equal to rounding, unless a
    # state was lost on the way (best effort), which moves the spline a little.
    assert error < 1e-4, (error, goal)
    assert goal == 24, "the optimum is executed after mu_0"
    target = summary["target"]
    velocity, reward = crossing_report(resampled, dt, target)
    reported = summary["optimized"]
    np.testing.assert_allclose(reported["crossing_velocity"], velocity, rtol=1e-3, atol=1e-3)
    assert abs(reported["reward"] - reward) <= 1e-2 * reward + 1e-6
    # The goal file for the robot is the optimum's goal as it was sent: the
    # robot's joint names, a point every 1/point_rate s, the same floats.
    import yaml

    sent = yaml.safe_load((out / "goal.yaml").read_text())["trajectory"]
    assert sent["joint_names"] == JOINTS
    times = [p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in sent["points"]]
    np.testing.assert_allclose(times[:-1], np.arange(len(times) - 1) / 100.0, atol=1e-9)
    optimum = next(g for g in ran.goals if g["goal"] == goal)
    assert [p["positions"] for p in sent["points"]] == [s[1:] for s in optimum["points"]], "not the goal sent"


def test_a_short_sec_v_b_run_over_the_robot_meets_its_target(tmp_path):
    # Half the original velocity at joint 1's crossing (Sec. V-B's 0.5x),
    # from the convex warm start, stopped once the policy mean's crossing
    # is within 5 % of the target: every rollout executed by the robot.
    config = write_config(tmp_path, iterations=10, samples=4)
    text = config.read_text()
    config.write_text(
        text.replace("seed = 1\n", 'seed = 1\ninit = "convex"\n[optimizer.stop]\nconsecutive = 1\ntarget_error = 0.05\n')
    )
    out = tmp_path / "run"
    ran = run_in_netns(tmp_path, ["optimize", "--config", config, "--out", out, "--quiet"])
    assert ran.code == 0, ran.stderr + ran.robot
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop"]["stopped_early"], summary["stop"]
    wanted = summary["target"]["velocity"][0]
    assert wanted == pytest.approx(0.5 * summary["target"]["original_velocity"]["recording"][0], rel=1e-12)
    # The policy mean of the iteration the rule stopped at, as the robot
    # executed it then: within 5 % of the target. (Its execution once more
    # for the outputs repeats it only as well as the fake robot does, §5.)
    records = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines()]
    assert len(records) == summary["stop"]["iteration"] < 10
    reached = records[-1]["report"]["mean_crossings"][0]["velocity"][0][0]
    assert abs(reached - wanted) < 0.05 * abs(wanted), (reached, wanted)


def history_of(out):
    work = out.parent / (out.name + ".partial")
    records = work / "records.jsonl"
    return [json.loads(line) for line in records.read_text().splitlines()]


def test_a_trajectory_over_a_speed_limit_is_not_sent_and_is_counted(tmp_path):
    # The demonstration's peak speed of joint 1 is 0.5 * pi / (2 * 0.6) = 1.31 rad/s:
    # a limit of 1.0 rad/s refuses every sample and the mean.
    config = write_config(tmp_path, options="velocity_limits = [1.0, 5.0, 5.0, 5.0]\n")
    out = tmp_path / "run"
    ran = run_in_netns(tmp_path, ["optimize", "--config", config, "--out", out, "--quiet", "--stop-after", "1"])
    assert ran.code == 0, ran.stderr + ran.robot
    assert ran.goals == [], "no goal of a trajectory over its limits reaches the robot"
    (record,) = history_of(out)
    assert record["flags"]["velocity_limit"] == 5, record
    assert record["flags"]["executed"] == 0
    assert record["report"]["failed"] == 4, record


def test_a_rejected_goal_is_a_failed_rollout_counted_as_rejected(tmp_path):
    config = write_config(tmp_path, iterations=2, samples=2)
    out = tmp_path / "run"
    ran = run_in_netns(
        tmp_path, ["optimize", "--config", config, "--out", out, "--quiet", "--stop-after", "1"], ["--mode", "reject"]
    )
    assert ran.code == 0, ran.stderr + ran.robot
    (record,) = history_of(out)
    assert record["flags"]["rejected"] == 3, record
    assert [g["accepted"] for g in ran.goals] == [False] * 3, "each rollout stops at its first rejected goal"


def test_an_aborted_goal_is_a_failed_rollout_with_the_controllers_error_code(tmp_path):
    config = write_config(tmp_path, iterations=2, samples=2)
    out = tmp_path / "run"
    ran = run_in_netns(
        tmp_path, ["optimize", "--config", config, "--out", out, "--quiet", "--stop-after", "1"], ["--mode", "abort"]
    )
    assert ran.code == 0, ran.stderr + ran.robot
    (record,) = history_of(out)
    assert record["flags"]["aborted"] == 3, record
    assert record["flags"]["error_code -4 PATH_TOLERANCE_VIOLATED"] == 3, record
    assert all(g["status"] == 6 and g["error_code"] == -4 for g in ran.goals)


def test_joint_states_that_stop_stop_the_run_with_exit_1_and_keep_its_checkpoint(tmp_path):
    # Silent from the 7th goal on: the first goal of the second iteration
    # (each of the first iteration's 3 rollouts is 2 goals).
    config = write_config(tmp_path, iterations=3, samples=2)
    out = tmp_path / "run"
    ran = run_in_netns(
        tmp_path,
        ["optimize", "--config", config, "--out", out, "--quiet"],
        ["--mode", "silent", "--silent-after", "7"],
    )
    assert ran.code == 1, ran.stderr
    assert not out.exists()
    assert len(history_of(out)) == 1, "the first iteration's record is kept"
    # The second iteration's first rollout (goals 7 and 8) found the robot
    # silent during its trajectory: the run stops there, that rollout not
    # saved (a resume runs it again), nothing more sent.
    assert "iteration 2, rollout 1: " in ran.stderr, ran.stderr
    said = "0 joint states with every joint were recorded during the execution; at least 2 are needed on /joint_states"
    assert said in ran.stderr, ran.stderr
    state = json.loads((out.parent / "run.partial" / "checkpoint.json").read_text())
    assert state["rwr"]["iteration"] == 1 and "rollouts" not in state, state
    assert len(ran.goals) == 8, ran.goals


def trajectory_goals(goals):
    """The digests of the trajectories the robot received (goals of more
    than one point; each rollout's move to its start pose is one point)."""
    return [g["digest"] for g in goals if len(g.get("points", [])) > 2]


def test_a_run_killed_mid_iteration_resumes_without_sending_a_finished_rollouts_goal_again(tmp_path):
    # Uninterrupted: 2 iterations of 4 samples and the mean.
    config = write_config(tmp_path, iterations=2, samples=4)
    whole_dir = tmp_path / "whole"
    whole_dir.mkdir()
    whole = run_in_netns(whole_dir, ["optimize", "--config", config, "--out", whole_dir / "run", "--quiet"])
    assert whole.code == 0, whole.stderr + whole.robot
    # The same run killed (SIGKILL) once its checkpoint holds 2 finished
    # rollouts of the first iteration, then resumed (a fresh fake robot).
    dir = tmp_path / "killed"
    dir.mkdir()
    out = dir / "run"
    checkpoint = dir / "run.partial" / "checkpoint.json"
    killed = run_in_netns(dir, ["optimize", "--config", config, "--out", out, "--quiet"], kill_at=(checkpoint, 2))
    assert killed.code == -9 or killed.code == 137, killed.stderr
    state = json.loads(checkpoint.read_text())
    saved = state["rollouts"]
    assert state["rwr"]["iteration"] == 0 and [r["index"] for r in saved] == [0, 1], saved
    before = trajectory_goals(killed.goals)
    # The two saved rollouts' goals, and perhaps the third's, under way at the kill.
    assert 2 <= len(before) <= 3, killed.goals
    (dir / "goals.jsonl").rename(dir / "goals_killed.jsonl")
    resumed = run_in_netns(dir, ["optimize", "--resume", out, "--quiet"])
    assert resumed.code == 0, resumed.stderr + resumed.robot
    after = trajectory_goals(resumed.goals)
    assert not set(before[:2]) & set(after), "a finished rollout's goal was sent again"
    # The resumed run sends the rest of the first iteration exactly as the
    # uninterrupted one did: its ask is the checkpointed optimizer's, to the bit.
    uninterrupted = trajectory_goals(whole.goals)
    assert before[:2] == uninterrupted[:2]
    assert after[:3] == uninterrupted[2:5]
    assert len(before[:2]) + len(after) == len(uninterrupted), "every other rollout once, then the outputs"
    # The fake robot is deterministic in what it is sent, not in what it
    # executes: a goal starts on its next 1 ms step, the 480 Hz states fall
    # where the wall clock puts them, and the resumed robot starts from its
    # initial pose, not where the killed run left it. So the comparison is
    # of what phasemp decides: the sent trajectories above, bit for bit,
    # and the rollouts counted (the saved ones' flags are read back).
    a = json.loads((whole_dir / "run" / "summary.json").read_text())
    b = json.loads((out / "summary.json").read_text())
    assert b["robot"]["rollouts"]["executed"] == a["robot"]["rollouts"]["executed"] == 10


MEASURED = '[task]\nkind = "measured"\n[task.options]\nwhat = "distance"\nbeta_distance = 2.0\n'
CAMERA = ["--measure", "/ball_distance", "--measure-pose", "0.3", "0.6", "0.5", "0.35"]


def test_a_distance_measured_on_a_topic_after_each_rollout_is_its_reward(tmp_path):
    config = write_config(
        tmp_path, options='measure_topic = "/ball_distance"\nmeasure_timeout = 2.0\n', extra=MEASURED
    )
    out = tmp_path / "run"
    ran = run_in_netns(tmp_path, ["optimize", "--config", config, "--out", out, "--quiet", "--stop-after", "1"], CAMERA)
    assert ran.code == 0, ran.stderr + ran.robot
    # The camera's distances after the iteration's 5 trajectories (4
    # samples, then the policy mean), each exp(-2 d) as the reward.
    distances = [m["measurement"] for m in ran.measurements]
    assert len(distances) == 5, ran.measurements
    rewards = [math.exp(-2.0 * d) for d in distances]
    (record,) = history_of(out)
    stats = record["report"]["stats"]
    assert abs(stats["policy_mean_reward"] - rewards[4]) < 1e-12, (stats, rewards)
    assert abs(stats["mean_reward"] - sum(rewards[:4]) / 4) < 1e-12, (stats, rewards)
    assert abs(stats["max_reward"] - max(rewards[:4])) < 1e-12, (stats, rewards)


def test_no_measurement_in_time_stops_the_run_naming_the_topic_and_the_setting(tmp_path):
    config = write_config(
        tmp_path, options='measure_topic = "/ball_distance"\nmeasure_timeout = 1.0\n', extra=MEASURED
    )
    out = tmp_path / "run"
    ran = run_in_netns(
        tmp_path, ["optimize", "--config", config, "--out", out, "--quiet"], [*CAMERA, "--measure-skip", "1"]
    )
    assert ran.code == 1, ran.stderr
    said = (
        "iteration 1, rollout 1: no measurement (std_msgs/msg/Float64) on /ball_distance within 1 s of the "
        "trajectory's end (rollout.options.measure_timeout): stopping the run"
    )
    assert said in ran.stderr, ran.stderr
    assert len(ran.goals) == 2, "nothing is sent after the missing measurement"
    state = json.loads((out.parent / "run.partial" / "checkpoint.json").read_text())
    assert state["rwr"]["iteration"] == 0 and "rollouts" not in state, state
