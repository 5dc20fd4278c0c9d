"""Later crossings from Python: nth_crossing against the documented rule
written here in numpy, and a target at the second crossing through
target_velocity, plan and the warm start."""

import numpy as np
import pytest

import phasemp_rs as pm
from conftest import RATE


def np_nth_crossing(q, dt, joint, p, n):
    """docs/method.md §2.5: crossing intervals (q_t - p)(q_t+1 - p) <= 0 with
    q_t != q_t+1; after one at t the count resumes at the first later sample
    not exactly at p."""
    x = q[:, joint]
    start = 0
    for k in range(1, n + 1):
        a, b = x[start:-1] - p, x[start + 1:] - p
        hits = np.nonzero(((a <= 0) & (b >= 0) | (a >= 0) & (b <= 0)) & (x[start:-1] != x[start + 1:]))[0]
        if len(hits) == 0:
            return None
        t = start + hits[0]
        if k == n:
            return t, t * dt, (q[t + 1] - q[t]) / dt
        rest = np.nonzero(x[t + 1:] != p)[0]
        if len(rest) == 0:
            return None
        start = t + 1 + rest[0]
    return None


def test_nth_crossing_matches_the_numpy_rule():
    rng = np.random.default_rng(7)
    for _ in range(200):
        # Random walks on a grid that rests on and touches the position.
        x = np.cumsum(rng.integers(-2, 3, size=rng.integers(2, 40))) * 0.25
        q = np.column_stack([x, -x])
        p = 0.25 * rng.integers(-2, 3)
        for n in range(1, 6):
            got, expected = pm.nth_crossing(q, 0.1, 0, p, n), np_nth_crossing(q, 0.1, 0, p, n)
            if expected is None:
                assert got is None, (x, p, n)
                continue
            assert got[0] == expected[0] and got[1] == pytest.approx(expected[1], abs=1e-12)
            np.testing.assert_allclose(got[2], expected[2], rtol=1e-12)
    x = np.array([0.0, 1.0, 0.0, 1.0])
    q = np.column_stack([x, x])
    nth, first = pm.nth_crossing(q, 0.1, 0, 0.5, 1), pm.first_crossing(q, 0.1, 0, 0.5)
    assert nth[0] == first[0] == 0 and np.array_equal(nth[2], first[2])
    with pytest.raises(pm.PhasempError, match="counted from 1"):
        pm.nth_crossing(q, 0.1, 0, p, 0)


@pytest.fixture(scope="module")
def backswing_and_downswing(putt):
    """The synthetic putt's joint 1 passes -0.2 rad back, then forwards."""
    dt, tau = pm.compress(putt, RATE, 500)
    prim = pm.fit(tau)
    mode = pm.MultiPhase(prim, dt=dt)
    q = mode.trajectory(mode.initial_mean())
    back, down = np_nth_crossing(q, dt, 0, -0.2, 1), np_nth_crossing(q, dt, 0, -0.2, 2)
    assert back[2][0] < 0 < down[2][0]
    return dt, prim, mode, q, down


def test_a_target_at_the_second_crossing_is_planned_and_measured_there(backswing_and_downswing):
    dt, prim, mode, q, down = backswing_and_downswing
    target = pm.target_velocity(q, dt, 0, -0.2, 1.5, crossing=2)
    np.testing.assert_allclose(target, np.r_[1.5 * down[2][0], down[2][1:]], rtol=1e-12)
    p = pm.plan(prim, dt, [(0, -0.2, target, 2)])
    c = mode.nth_crossing(p["theta"], 0, -0.2, 2)
    assert c[2][0] == pytest.approx(target[0], rel=5e-3)
    assert mode.nth_crossing(p["theta"], 0, -0.2, 1)[2][0] < 0, "the backswing still passes first"
    with pytest.raises(pm.PhasempError, match="crossing 3"):
        pm.plan(prim, dt, [(0, -0.2, target, 3)])
    with pytest.raises(pm.PhasempError, match="fewer than 3 times"):
        pm.target_velocity(q, dt, 0, -0.2, 1.5, crossing=3)


def test_the_warm_start_corrects_a_target_at_its_second_crossing(backswing_and_downswing):
    dt, prim, mode, q, down = backswing_and_downswing
    target = pm.target_velocity(q, dt, 0, -0.2, 1.5, crossing=2)
    ws = pm.WarmStart(prim, dt, (0, -0.2, target, 2))
    first = ws.ask()
    np.testing.assert_allclose(first[0], pm.plan(prim, dt, [(0, -0.2, target, 2)])["theta"], rtol=1e-12)

    def told(theta):
        c = np_nth_crossing(mode.trajectory(theta), dt, 0, -0.2, 2)
        return np.full(4, np.nan) if c is None else c[2]

    thetas = first
    while len(thetas):
        ws.tell(np.array([told(th) for th in thetas]))
        thetas = ws.ask()
    r = ws.result
    np.testing.assert_array_equal(r["velocity"], told(r["theta"]))
    assert r["error"] == pytest.approx(np.linalg.norm(r["velocity"] - target), rel=1e-12)


def test_ideal_rewards_of_several_targets_and_later_crossings_match_numpy(backswing_and_downswing):
    """docs/method.md §2.5: R = exp(-beta sqrt(sum_k ||v_k - v*_k||^2)) over
    every target's crossing, 0 when one is missed."""
    dt, prim, mode, q, down = backswing_and_downswing
    back_target = pm.target_velocity(q, dt, 0, -0.2, 0.8, crossing=1)
    down_target = pm.target_velocity(q, dt, 0, -0.2, 1.5, crossing=2)
    targets = [(0, -0.2, back_target), (0, -0.2, down_target, 2)]
    rng = np.random.default_rng(3)
    mean = mode.initial_mean()
    thetas = mean + 0.02 * rng.standard_normal((12, len(mean))) * np.abs(mean)
    beta = 10.0

    def np_reward(theta, wanted):
        traj = mode.trajectory(theta)
        crossings = [np_nth_crossing(traj, dt, j, p, n) for j, p, _, n in wanted]
        if any(c is None for c in crossings):
            return 0.0
        gap = sum(np.sum((c[2] - w[2]) ** 2) for c, w in zip(crossings, wanted))
        return np.exp(-beta * np.sqrt(gap))

    both = [(0, -0.2, back_target, 1), (0, -0.2, down_target, 2)]
    expected = np.array([np_reward(th, both) for th in thetas])
    got = pm.ideal_rewards(mode, thetas, targets=targets, beta=beta)
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-300)
    assert expected.min() > 0, "every sample crosses both times"
    second = np.array([np_reward(th, both[1:]) for th in thetas])
    np.testing.assert_allclose(pm.ideal_rewards(mode, thetas, down_target, 0, -0.2, beta, crossing=2), second, rtol=1e-10)
    assert pm.ideal_reward(mode, thetas[0], down_target, 0, -0.2, beta, crossing=2) == pytest.approx(second[0], rel=1e-10)
    # A third crossing of -0.2 rad is never made: no reward.
    assert pm.ideal_reward(mode, mean, down_target, 0, -0.2, beta, crossing=3) == 0.0
    with pytest.raises(pm.PhasempError, match="either target"):
        pm.ideal_rewards(mode, thetas, down_target, targets=targets)
    with pytest.raises(pm.PhasempError, match="counted from 1"):
        pm.ideal_rewards(mode, thetas, down_target, crossing=0)
