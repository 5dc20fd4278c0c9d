"""Convex phase planning from Python: targets met, checked independently."""

import numpy as np
import pytest

import phasemp_rs as pm
from conftest import RATE, np_first_crossing


@pytest.fixture(scope="module")
def setup(putt):
    dt, tau = pm.compress(putt, RATE, 500)
    prim = pm.fit(tau)
    original = prim.trajectory(pm.uniform_phase(500))
    return dt, prim, pm.target_velocity(original, dt, 0, 0.1, 2.0)


def test_plan_meets_the_target_on_its_own_samples(setup):
    dt, prim, target = setup
    p = pm.plan(prim, dt, [(0, 0.1, target[0])])
    q = p["trajectory"]
    assert q.shape == (p["steps"], 4) and p["phase"][0] == 0.0 and p["phase"][-1] == 100.0
    _, _, v = np_first_crossing(q, dt, 0, 0.1)
    assert abs(v[0] / target[0] - 1) < 0.005
    # The fitted paper parameters reproduce it under ideal tracking too.
    mode = pm.MultiPhase(prim, dt=dt)
    c = mode.first_crossing(p["theta"], 0, 0.1)
    assert abs(c[2][0] / target[0] - 1) < 0.005
    assert len(p["theta"]) == 10 and p["theta"][8] == p["fit"]["phase"].shape[0]


def test_a_target_is_a_scalar_or_every_joint_s_velocity(setup):
    dt, prim, target = setup
    scalar = pm.plan(prim, dt, [(0, 0.1, target[0])])
    # The plan reads only the joint's own entry: the others change nothing.
    for velocity in (target, np.concatenate([[target[0]], [0.3, -2.0, 5.0]])):
        vector = pm.plan(prim, dt, [(0, 0.1, velocity)])
        np.testing.assert_array_equal(vector["theta"], scalar["theta"])
        np.testing.assert_array_equal(vector["b"], scalar["b"])
    with pytest.raises(pm.PhasempError, match="velocity has 3 entries, expected one per joint"):
        pm.plan(prim, dt, [(0, 0.1, target[:3])])
    with pytest.raises(pm.PhasempError, match="velocity of joint 3 is not finite"):
        pm.plan(prim, dt, [(0, 0.1, [target[0], 0.0, np.nan, 0.0])])
    with pytest.raises(pm.PhasempError, match="target velocity: expected a number"):
        pm.plan(prim, dt, [(0, 0.1, "fast")])


def test_settings_as_a_dict_or_keywords_and_the_problem_apart(setup):
    dt, prim, target = setup
    targets = [(0, 0.1, target[0])]
    as_dict = pm.plan(prim, dt, targets, {"grid": 601, "hold_steps": 2.0})
    as_keywords = pm.plan(prim, dt, targets, {"grid": 601}, hold_steps=2.0)
    np.testing.assert_array_equal(as_dict["theta"], as_keywords["theta"])
    assert len(as_dict["z_grid"]) == 601
    with pytest.raises(pm.PhasempError, match="plan settings: grid is given both"):
        pm.plan(prim, dt, targets, {"grid": 601}, grid=801)
    # The amplitude and the mode of the fit are the problem's.
    p = pm.plan(prim, dt, targets, lam=1.2, mode={"m": 5})
    assert len(p["theta"]) == 6 and p["theta"][-1] == 1.2
    with pytest.raises(pm.PhasempError, match="plan settings: unknown field `lambda`"):
        pm.plan(prim, dt, targets, {"lambda": 1.2})
    with pytest.raises(pm.PhasempError, match="plan problem: lambda is 0"):
        pm.plan(prim, dt, targets, lam=0.0)
    with pytest.raises(pm.PhasempError, match="mode settings: unknown field `fit`"):
        pm.plan(prim, dt, targets, mode={"fit": 1})


def test_plan_errors_name_the_target(setup):
    dt, prim, target = setup
    with pytest.raises(pm.PhasempError, match=r"velocity target 1 \(joint 1 through 0.1 rad at -"):
        pm.plan(prim, dt, [(0, 0.1, -target[0])])  # wrong direction
    with pytest.raises(pm.PhasempError, match=r"velocity target 1 \(joint 8 through 0.1 rad\): joint index 7 out of range"):
        pm.plan(prim, dt, [(7, 0.1, target[0])])
    with pytest.raises(pm.PhasempError, match="plan settings: unknown field `surprise`"):
        pm.plan(prim, dt, [(0, 0.1, target[0])], {"surprise": 1})
    with pytest.raises(pm.PhasempError, match="plan settings: unknown field `surprise`"):
        pm.plan(prim, dt, [(0, 0.1, target[0])], surprise=1)
    with pytest.raises(pm.PhasempError, match="time step dt must be finite and > 0"):
        pm.plan(prim, 0.0, [(0, 0.1, target[0])])
