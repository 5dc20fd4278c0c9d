"""The simulated arm through Python: it tracks, lags, and reports errors."""

import pathlib

import numpy as np
import pytest

import phasemp_rs as pm

MODEL = pathlib.Path(__file__).resolve().parents[3] / "data" / "biorob.xml"
POSE = np.array([0.0, 0.6, -0.9, 0.3])


def test_holds_a_pose_and_lags_behind_a_ramp():
    rate = 480.0
    t = np.arange(int(1.5 * rate)) / rate
    q = np.tile(POSE, (len(t), 1))
    q[:, 0] = 0.2 * np.clip(t - 0.5, 0, None)  # joint 1 ramps at 0.2 rad/s from 0.5 s
    out = pm.Arm(str(MODEL)).track(q, rate)
    assert out["rate"] == 480.0 and out["link"].shape[1] == 4
    assert not out["flagged"]
    n = len(out["time"])
    # Before the ramp the arm holds the pose closely.
    np.testing.assert_allclose(out["link"][: int(0.4 * 480)], np.tile(POSE, (int(0.4 * 480), 1)), atol=0.01)
    # On the ramp an elastic arm lags: executed joint 1 is behind the desired one.
    late = slice(n - 50, n)
    assert np.all(out["link"][late, 0] < out["desired"][late, 0])
    assert np.all(np.abs(out["link"][late, 0] - out["desired"][late, 0]) < 0.05)


def test_bad_arm_input_raises():
    with pytest.raises(pm.PhasempError, match="nowhere.xml"):
        pm.Arm("/nowhere.xml")
    arm = pm.Arm(str(MODEL))
    with pytest.raises(pm.PhasempError):
        arm.track(np.zeros((100, 3)), 480.0)
    with pytest.raises(pm.PhasempError):
        arm.track(np.zeros((100, 4)), 0.0)
    with pytest.raises(pm.PhasempError):
        arm.track(np.full((100, 4), np.nan), 480.0)


DATA = MODEL.parent


def _csv(name):
    table = np.loadtxt(DATA / name, delimiter=",", skiprows=1)
    return table[:, 1:]


def test_a_putt_reports_where_the_ball_went_and_what_the_motors_spent():
    recording = _csv("original_trajectory.csv")
    demonstration = _csv("demonstration.csv")
    putt = pm.Putt(recording, 480.0, hole_distance=1.5)
    layout = putt.layout
    ball, hole, d = np.array(layout["ball"]), np.array(layout["hole"]), np.array(layout["direction"])
    # The hole is 1.5 m from the ball along a unit horizontal direction.
    assert abs(np.linalg.norm(d) - 1.0) < 1e-12
    np.testing.assert_allclose(hole, ball[:2] + 1.5 * d, atol=1e-12)
    out = putt.execute(demonstration, 480.0)
    assert out["end"] == "stopped" and not out["holed"]
    # The final distance and the reward follow from the ball's last position.
    last = out["ball"][-1]
    distance = np.hypot(last[1] - hole[0], last[2] - hole[1])
    assert abs(out["final_distance"] - distance) < 1e-12
    assert abs(out["reward"] - np.exp(-2.0 * distance)) < 1e-12
    # The ball rolled on a straight-ish line: its travel is the aim error off the putt's line.
    travel = last[1:3] - ball[:2]
    across = -travel[0] * d[1] + travel[1] * d[0]
    assert abs(np.arctan2(across, travel @ d) - out["aim_error"]) < 1e-12
    # The motors did positive work on every joint; a whole movement costs more than one stopped
    # once the ball has stopped.
    whole = putt.execute(demonstration, 480.0, whole_movement=True)
    assert all(w > 0 for w in out["positive_work"])
    assert sum(whole["positive_work"]) > sum(out["positive_work"])
    assert len(whole["time"]) == len(demonstration)
    # Aimed along its own putt, the ball travels along the new line.
    aimed = putt.aimed_along(demonstration, 480.0)
    again = aimed.execute(demonstration, 480.0)
    assert abs(again["aim_error"]) < 1e-9


def test_bad_putt_input_raises():
    recording = _csv("original_trajectory.csv")
    with pytest.raises(pm.PhasempError, match="hole_distance"):
        pm.Putt(recording, 480.0, hole_distance=0.0)
    with pytest.raises(pm.PhasempError, match="stimpmeter"):
        pm.Putt(recording, 480.0, stimpmeter=-3.05)
    with pytest.raises(pm.PhasempError, match="beyond the green"):
        pm.Putt(recording, 480.0, hole_distance=20.0)
    with pytest.raises(pm.PhasempError, match="never crosses"):
        pm.Putt(recording, 480.0, position=2.5)
    with pytest.raises(pm.PhasempError, match="columns"):
        pm.Putt(recording[:, :3], 480.0)
    # The options are the putt plant's [rollout.options], unknown keys refused by name.
    with pytest.raises(pm.PhasempError, match="unknown field `hole_distanse`"):
        pm.Putt(recording, 480.0, hole_distanse=1.5)
