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
