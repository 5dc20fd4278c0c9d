"""phasemp_rs against independent numpy implementations of docs/method.md."""

import json

import numpy as np
import pytest

import phasemp_rs as pm
from conftest import (RATE, np_first_crossing, np_phase, np_phase_rate_basis, np_shape_basis)


def test_shape_basis_matches_numpy():
    z = np.linspace(-30, 130, 321)
    np.testing.assert_allclose(pm.shape_basis(z), np_shape_basis(z), rtol=0, atol=1e-12)
    np.testing.assert_allclose(pm.shape_basis(z, n=7, variance=12.5), np_shape_basis(z, 7, 12.5), atol=1e-12)


def test_shape_basis_stays_finite_far_away():
    psi = pm.shape_basis([-1e9, 1e9], n=20, variance=1.0)
    assert np.all(np.isfinite(psi))
    np.testing.assert_allclose(psi.sum(axis=1), 1.0, atol=1e-14)


def test_phase_rate_basis_matches_numpy():
    for T, m, k in [(500, 9, 1.0), (37, 3, 30.0), (10, 1, 1.0)]:
        phi = pm.phase_rate_basis(T, m=m, k_phi=k)
        assert phi.shape == (T - 1, m)
        np.testing.assert_allclose(phi, np_phase_rate_basis(T, m, k), atol=1e-12)


@pytest.mark.parametrize("alpha,T,k_phi", [
    ([1, 2, 0.3, 5, 1, 0.7, 3, 2.2, 0.9], 500, 1.0),
    ([1, 4], 400, 30.0),
    ([1, 0.25], 600, 30.0),
    ([1.0], 2, 1.0),
])
def test_phase_matches_an_euler_integration_in_numpy(alpha, T, k_phi):
    z = pm.phase(alpha, T, 1 / 480, k_phi=k_phi)
    assert z.shape == (T,) and z[0] == 0.0 and z[-1] == 100.0
    np.testing.assert_allclose(z, np_phase(alpha, T, 1 / 480, k_phi), rtol=0, atol=1e-9)


def test_phase_invariants():
    np.testing.assert_allclose(pm.phase([3.0] * 9, 300, 0.02), pm.uniform_phase(300), atol=1e-12)
    np.testing.assert_allclose(pm.phase([1, 2, 3], 300, 0.02), pm.phase([10, 20, 30], 300, 0.02), atol=1e-12)
    np.testing.assert_array_equal(pm.phase([1, 2, 3], 300, 0.02), pm.phase([1, 2, 3], 300, 7.0))
    np.testing.assert_array_equal(pm.uniform_phase(5), [0, 25, 50, 75, 100])


def test_fit_matches_numpy_least_squares(putt):
    dt, tau = pm.compress(putt, RATE, 500)
    prim = pm.fit(tau)
    psi = np_shape_basis(pm.uniform_phase(500))
    w_np = np.linalg.lstsq(psi, tau, rcond=None)[0]
    # The basis overlaps strongly, so compare what the weights produce.
    np.testing.assert_allclose(psi @ prim.weights, psi @ w_np, atol=1e-9)
    np.testing.assert_allclose(prim.trajectory(pm.uniform_phase(500)), psi @ w_np, atol=1e-9)
    ridge = pm.fit(tau, n=8, variance=60.0, ridge=0.1)
    psi8 = np_shape_basis(pm.uniform_phase(500), 8, 60.0)
    w_ridge = np.linalg.solve(psi8.T @ psi8 + 0.1 * np.eye(8), psi8.T @ tau)
    np.testing.assert_allclose(ridge.weights, w_ridge, atol=1e-9)


def test_first_crossing_matches_the_numpy_rule(putt):
    dt, tau = pm.compress(putt, RATE, 500)
    for joint, p in [(0, 0.1), (0, -0.2), (0, 0.0), (1, 0.61), (3, 5.0)]:
        got, expected = pm.first_crossing(tau, dt, joint=joint, position=p), np_first_crossing(tau, dt, joint, p)
        if expected is None:
            assert got is None
        else:
            assert got[0] == expected[0] and got[1] == pytest.approx(expected[1], abs=1e-12)
            np.testing.assert_allclose(got[2], expected[2], atol=1e-12)


def test_reward_and_target():
    assert pm.reward([2.0, 0.0], [1.7, 0.4]) == pytest.approx(np.exp(-10 * 0.5), abs=1e-15)
    q = np.column_stack([np.linspace(0, 1, 11), np.linspace(0, 0.5, 11)])
    np.testing.assert_allclose(pm.target_velocity(q, 0.1, 0, 0.45, 2.0), [2.0, 0.5], atol=1e-12)


def test_resample_is_a_natural_cubic_spline():
    x = np.array([0.0, 1.0, 2.5, 3.0, 4.0])
    line = 2 * x - 1
    np.testing.assert_allclose(pm.resample(x, line, [0.5, 2.0, 3.7]), 2 * np.array([0.5, 2.0, 3.7]) - 1, atol=1e-12)
    y = np.column_stack([np.sin(x), np.cos(x)])
    out = pm.resample(x, y, x)
    assert out.shape == (5, 2)
    np.testing.assert_allclose(out, y, atol=1e-12)


def test_multi_phase_mode(putt):
    dt, tau = pm.compress(putt, RATE, 500)
    prim = pm.fit(tau)
    mp = pm.MultiPhase(prim, dt=dt)
    assert isinstance(mp, pm.Mode)
    assert mp.names[-2:] == ["T", "lambda"] and len(mp.names) == 10
    theta = mp.initial_mean()
    np.testing.assert_allclose(mp.trajectory(theta), prim.trajectory(pm.uniform_phase(500)), atol=1e-9)
    theta2 = np.array([2, 1, 0.5, 1, 3, 1, 1, 0.2, 420, 1.2])
    alpha = np.concatenate([[1.0], theta2[:8]])
    np.testing.assert_allclose(mp.phase(theta2), np_phase(alpha, 420, dt), atol=1e-9)
    q = mp.trajectory(theta2)
    c, expected = mp.first_crossing(theta2), np_first_crossing(q, dt, 0, 0.1)
    assert c[0] == expected[0]
    np.testing.assert_allclose(c[2], expected[2], atol=1e-9)


def test_amplitude_about_the_start_pose(putt):
    """amplitude = "start" against its definition, in numpy from the paper's
    form at lambda = 1: q = q0 + lambda (q1 - q0), q(0) = q0; amplitude_joints
    scales only the joints it lists (1-based)."""
    dt, tau = pm.compress(putt, RATE, 500)
    prim = pm.fit(tau)
    theta = np.array([2, 1, 0.5, 1, 3, 1, 1, 0.2, 420, 1.6])
    q1 = pm.MultiPhase(prim, dt=dt).trajectory(np.concatenate([theta[:9], [1.0]]))
    q0 = q1[0]
    start = pm.MultiPhase(prim, dt=dt, amplitude="start").trajectory(theta)
    np.testing.assert_array_equal(start[0], q0)
    np.testing.assert_allclose(start, q0 + 1.6 * (q1 - q0), rtol=0, atol=1e-12)
    only_1 = pm.MultiPhase(prim, {"amplitude": "start", "amplitude_joints": [1]}, dt=dt).trajectory(theta)
    np.testing.assert_allclose(only_1[:, 0], start[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(only_1[:, 1:], q1[:, 1:])
    with pytest.raises(pm.PhasempError, match="amplitude_joints"):
        pm.MultiPhase(prim, dt=dt, amplitude_joints=[5])
    with pytest.raises(pm.PhasempError, match="unknown variant `pose`"):
        pm.MultiPhase(prim, dt=dt, amplitude="pose")


def run_sec_va(iterations=100, samples=50, seed=1):
    """Sec. V-A through ask/tell, with the reward computed here in numpy."""
    from conftest import synthetic_putt
    dt, tau = pm.compress(synthetic_putt(), RATE, 500)
    mp = pm.MultiPhase(pm.fit(tau), dt=dt)
    target = pm.target_velocity(mp.trajectory(mp.initial_mean()), dt, 0, 0.1, 2.0)
    lower, upper, integer = mp.bounds()
    rwr = pm.Rwr(mp.initial_mean(), [10.0] * 8 + [1000.0, 0.1], samples, seed, lower, upper, integer)

    def reward(theta):
        c = mp.first_crossing(theta, 0, 0.1)
        return 0.0 if c is None else float(np.exp(-10 * np.linalg.norm(c[2] - target)))

    for _ in range(iterations):
        thetas = rwr.ask()
        rwr.tell([reward(th) for th in thetas], mean_reward=reward(rwr.projected_mean()))
    return mp, rwr, target


def test_sec_va_through_ask_tell_reaches_the_target():
    mp, rwr, target = run_sec_va()
    c = mp.first_crossing(rwr.projected_mean(), 0, 0.1)
    assert c is not None
    assert abs(c[2][0] / target[0] - 1) < 0.02, (c[2][0], target[0])


def test_ideal_rewards_match_the_python_side_reward(putt):
    dt, tau = pm.compress(putt, RATE, 500)
    mp = pm.MultiPhase(pm.fit(tau), dt=dt)
    target = pm.target_velocity(mp.trajectory(mp.initial_mean()), dt)
    rwr = pm.Rwr(mp.initial_mean(), [10.0] * 8 + [1000.0, 0.1], 20, 3, *mp.bounds()[:2], integer=mp.bounds()[2])
    thetas = rwr.ask()
    batch = pm.ideal_rewards(mp, thetas, target)
    for th, r in zip(thetas, batch):
        c = mp.first_crossing(th)
        expected = 0.0 if c is None else np.exp(-10 * np.linalg.norm(c[2] - target))
        assert r == pytest.approx(expected, abs=1e-12)
        assert pm.ideal_reward(mp, th, target) == r


def test_from_state_resumes_bit_identically():
    def run(split):
        rwr = pm.Rwr([0.0, 0.0, 0.0], [2.0, 2.0, 2.0], 10, 42)
        peak = np.array([1.0, -1.0, 0.5])
        for i in range(12):
            if i == split:
                rwr.ask()  # save between ask and tell: pending samples survive
                rwr = pm.Rwr.from_state(rwr.state())
            s = rwr.ask()
            rwr.tell(np.exp(-10 * np.linalg.norm(s - peak, axis=1)))
        return rwr
    a, b = run(None), run(5)
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.cov, b.cov)
    assert a.state() == b.state()
    assert json.loads(a.state())["iteration"] == 12


def test_tell_statistics():
    rwr = pm.Rwr([0.0], [1.0], 4, 0)
    rwr.ask()
    stats = rwr.tell([0.0, 0.5, 1.0, 0.5], mean_reward=0.25)
    assert stats["iteration"] == 0 and rwr.iteration == 1
    assert stats["mean_reward"] == pytest.approx(0.5) and stats["std_reward"] == pytest.approx(np.std([0, 0.5, 1, 0.5]))
    assert stats["zero_rewards"] == 1 and stats["policy_mean_reward"] == 0.25 and stats["updated"]


@pytest.mark.parametrize("call", [
    lambda: pm.phase([1.0, 0.0], 10, 0.01),
    lambda: pm.phase([1.0, -2.0], 10, 0.01),
    lambda: pm.phase([1.0, np.nan], 10, 0.01),
    lambda: pm.phase([1.0], 1, 0.01),
    lambda: pm.uniform_phase(1),
    lambda: pm.phase([1.0], 10, 0.0),
    lambda: pm.fit(np.zeros((10, 2))),
    lambda: pm.fit(np.full((50, 2), np.nan)),
    lambda: pm.fit(np.zeros((4, 5, 6))),
    lambda: pm.fit("not an array"),
    lambda: pm.shape_basis([[1.0, 2.0]]),
    lambda: pm.first_crossing(np.zeros((10, 2)), 0.1, joint=5),
    lambda: pm.reward([1.0, 2.0], [1.0]),
    lambda: pm.resample([0.0, 1.0], [1.0, 2.0, 3.0], [0.5]),
    lambda: pm.Rwr([0.0], [1.0, 2.0], 5, 0),
    lambda: pm.Rwr([0.0], [-1.0], 5, 0),
    lambda: pm.Rwr.from_state("{}"),
])
def test_bad_input_raises_phasemp_error(call):
    with pytest.raises(pm.PhasempError):
        call()


def test_bad_rewards_raise_and_keep_the_samples():
    rwr = pm.Rwr([0.0], [1.0], 3, 0)
    s = rwr.ask()
    for bad in ([1.0, 2.0], [1.0, -1.0, 0.0], [np.nan, 1.0, 1.0]):
        with pytest.raises(pm.PhasempError):
            rwr.tell(bad)
    np.testing.assert_array_equal(rwr.ask(), s)
    assert issubclass(pm.PhasempError, ValueError)
