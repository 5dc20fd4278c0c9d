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


def test_plan_errors_name_the_constraint(setup):
    dt, prim, target = setup
    with pytest.raises(pm.PhasempError, match="joint 0"):
        pm.plan(prim, dt, [(0, 0.1, -target[0])])  # wrong direction
    with pytest.raises(pm.PhasempError, match="surprise"):
        pm.plan(prim, dt, [(0, 0.1, target[0])], {"surprise": 1})
