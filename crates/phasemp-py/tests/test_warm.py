"""The warm start from Python: ask/tell with rollouts computed here in numpy
(ideal tracking of the paper's Sec. V-A setup), checked against the math of
the correction and of the sensitivity-scaled covariance."""

import numpy as np
import pytest

import phasemp_rs as pm
from conftest import RATE, np_first_crossing

JOINT, POSITION = 0, 0.1
# The Sec. V-A cold-start variances of docs/method.md §2.8: the default cap per parameter.
COLD_VARIANCE = np.array([10.0] * 8 + [1000.0, 0.1])


@pytest.fixture(scope="module")
def setup(putt):
    dt, tau = pm.compress(putt, RATE, 500)
    prim = pm.fit(tau)
    mode = pm.MultiPhase(prim, dt=dt)
    target = pm.target_velocity(mode.trajectory(mode.initial_mean()), dt, JOINT, POSITION, 2.0)
    return dt, prim, mode, target


def crossing_velocity(mode, dt, theta):
    """The plant: ideal tracking, the first crossing by docs/method.md §2.5 in numpy; NaN if none."""
    c = np_first_crossing(mode.trajectory(theta), dt, JOINT, POSITION)
    return np.full(mode.trajectory(theta).shape[1], np.nan) if c is None else c[2]


def drive(ws, mode, dt, tamper=None):
    """Runs ws to the end; returns the batches as (thetas, told velocities).
    tamper(k, velocities) may change what batch k tells."""
    batches = []
    while True:
        thetas = ws.ask()
        if len(thetas) == 0:
            return batches
        np.testing.assert_array_equal(ws.ask(), thetas)  # the same batch until tell
        velocities = np.array([crossing_velocity(mode, dt, th) for th in thetas])
        if tamper is not None:
            tamper(len(batches), velocities)
        ws.tell(velocities)
        batches.append((thetas, velocities))


def plan_theta(prim, dt, velocity, settings=None, **problem):
    return pm.plan(prim, dt, [(JOINT, POSITION, velocity)], settings, **problem)["theta"]


@pytest.fixture(scope="module")
def finished(setup):
    dt, prim, mode, target = setup
    ws = pm.WarmStart(prim, dt, (JOINT, POSITION, target))
    assert not ws.done and ws.result is None and ws.rollouts == 0
    batches = drive(ws, mode, dt)
    return ws, batches


def test_first_round_is_the_plan_and_its_forward_difference_neighbours(setup, finished):
    dt, prim, mode, target = setup
    _, batches = finished
    thetas = batches[0][0]
    # u = (lambda, ratio) = (1, 1), then lambda + lambda_step and ratio + ratio_step (defaults 0.02, 0.01).
    assert thetas.shape == (3, 10)
    np.testing.assert_allclose(thetas[0], plan_theta(prim, dt, target[JOINT]), rtol=1e-12)
    np.testing.assert_allclose(thetas[1], plan_theta(prim, dt, target[JOINT], lam=1.02), rtol=1e-12)
    np.testing.assert_allclose(thetas[2], plan_theta(prim, dt, 1.01 * target[JOINT]), rtol=1e-12)


def test_correction_keeps_only_improvements_and_reports_the_plant_velocity(setup, finished):
    dt, prim, mode, target = setup
    ws, batches = finished
    r = ws.result
    assert ws.done and ws.ask().shape == (0, 10)
    with pytest.raises(pm.PhasempError, match="tell without a pending ask"):
        ws.tell(np.zeros((0, 4)))
    # Every round's error is ||v(trial) - v*||, kept only if it lowers the best so far.
    rounds = r["rounds"]
    assert 1 <= len(rounds) <= 1 + 8  # the plan itself, then at most max_rounds corrections
    corrections = [b for b in batches if len(b[0]) == 3]
    assert len(corrections) == len(rounds)  # every trial here had a plan, so a rollout
    best = None
    for round_, (thetas, velocities) in zip(rounds, corrections):
        assert thetas[0][-1] == pytest.approx(round_["lambda"], rel=1e-12)
        error = np.linalg.norm(velocities[0] - target)
        assert round_["error"] == pytest.approx(error, rel=1e-12)
        assert round_["accepted"] == (best is None or error < best)
        assert round_["rollouts"] == len(thetas)
        if round_["accepted"]:
            best, kept = error, (round_, thetas[0], velocities[0])
    assert rounds[0]["accepted"] and (rounds[0]["lambda"], rounds[0]["ratio"]) == (1.0, 1.0)
    assert r["error"] <= rounds[0]["error"]
    # The result is the last kept trial: its theta crosses with exactly the told velocity.
    round_, theta, velocity = kept
    np.testing.assert_array_equal(r["theta"], theta)
    np.testing.assert_array_equal(r["velocity"], velocity)
    np.testing.assert_array_equal(crossing_velocity(mode, dt, r["theta"]), r["velocity"])
    assert r["error"] == pytest.approx(np.linalg.norm(r["velocity"] - target), rel=1e-12)
    assert (r["lambda"], r["ratio"]) == (round_["lambda"], round_["ratio"])
    assert r["theta"][-1] == pytest.approx(r["lambda"], rel=1e-12)
    lower, upper, _ = mode.bounds()
    assert np.all(r["theta"] >= lower) and np.all(r["theta"] <= upper)
    assert r["rollouts"] == ws.rollouts == sum(len(b[0]) for b in batches)
    assert ws.reward() == pytest.approx(np.exp(-10 * r["error"]), rel=1e-12)
    assert ws.reward(beta=3.0) == pytest.approx(np.exp(-3 * r["error"]), rel=1e-12)


def test_second_trial_is_a_damped_gauss_newton_step(setup, finished):
    dt, prim, mode, target = setup
    ws, batches = finished
    rounds = ws.result["rounds"]
    if len(rounds) < 2:
        pytest.skip("the correction stopped after the plan itself")
    v = batches[0][1]
    jacobian = np.column_stack([(v[1] - v[0]) / 0.02, (v[2] - v[0]) / 0.01])
    residual = v[0] - target
    gauss_newton = -np.linalg.lstsq(jacobian, residual, rcond=None)[0]
    gauss_newton = np.clip(gauss_newton, [-0.3, -0.25], [0.3, 0.25])  # max_lambda/ratio_change
    step = np.array([rounds[1]["lambda"] - 1.0, rounds[1]["ratio"] - 1.0])
    # Damping shortens the step but keeps it close to Gauss-Newton's, and it
    # lowers the linearized residual.
    assert np.linalg.norm(step) <= np.linalg.norm(gauss_newton) * (1 + 1e-12)
    np.testing.assert_allclose(step, gauss_newton, rtol=0.05)
    assert np.linalg.norm(residual + jacobian @ step) < np.linalg.norm(residual)


def sensitivity_math(thetas, velocities, theta, v0, spread, cap):
    """s_i = ||v_i - v0|| / |step_i| (the whole ||v0|| where the step lost the
    crossing), variance_i = min((spread / s_i)^2, cap_i)."""
    steps = thetas - theta
    # Each row steps exactly one parameter, the i-th.
    np.testing.assert_array_equal(steps != 0, np.eye(len(theta), dtype=bool))
    h = np.abs(np.diag(steps))
    lost = ~np.all(np.isfinite(velocities), axis=1)
    s = np.linalg.norm(np.where(lost[:, None], v0, velocities - v0), axis=1) / h
    return h, s, np.minimum((spread / s) ** 2, cap)


def test_covariance_is_the_spread_over_the_sensitivities(finished):
    ws, batches = finished
    r = ws.result
    thetas, velocities = batches[-1]
    assert thetas.shape == (10, 10)
    h, s, variance = sensitivity_math(thetas, velocities, r["theta"], r["velocity"], 0.01, COLD_VARIANCE)
    # Steps: sensitivity_step * max(|theta_i|, 1), at least 1 (rounded) for the integer T.
    continuous = [i for i in range(10) if i != 8]
    np.testing.assert_allclose(h[continuous], 0.01 * np.maximum(np.abs(r["theta"][continuous]), 1), rtol=1e-9)
    assert h[8] == max(round(0.01 * r["theta"][8]), 1)
    np.testing.assert_allclose(r["sensitivity"], s, rtol=1e-12)
    np.testing.assert_allclose(r["variance"], variance, rtol=1e-12)
    assert np.all(r["variance"] > 0) and np.all(r["variance"] <= COLD_VARIANCE)


def test_custom_settings_zero_rounds_and_the_cap(setup):
    dt, prim, mode, target = setup
    cap = np.array([1e-2] * 8 + [1.0, 1e-6])  # a numpy array is taken as its list
    settings = {"max_rounds": 0, "velocity_spread": 0.05, "sensitivity_step": 0.02, "max_variance": cap}
    ws = pm.WarmStart(prim, dt, (JOINT, POSITION, target), settings)
    batches = drive(ws, mode, dt)
    r = ws.result
    # No correction: the plan alone, then the sensitivity batch.
    assert [len(b[0]) for b in batches] == [1, 10] and ws.rollouts == 11
    np.testing.assert_allclose(r["theta"], plan_theta(prim, dt, target[JOINT]), rtol=1e-12)
    assert (r["lambda"], r["ratio"]) == (1.0, 1.0) and len(r["rounds"]) == 1
    thetas, velocities = batches[1]
    h, s, variance = sensitivity_math(thetas, velocities, r["theta"], r["velocity"], 0.05, cap)
    np.testing.assert_allclose(h[:8], 0.02 * np.maximum(np.abs(r["theta"][:8]), 1), rtol=1e-9)
    np.testing.assert_allclose(r["variance"], variance, rtol=1e-12)
    capped = r["variance"] == cap
    assert capped.any() and not capped.all()


def test_plan_problem_and_settings_pass_through(setup):
    dt, prim, mode, target = setup
    problem = {"lam": 1.1, "mode": {"m": 5}}
    plan_settings = {"grid": 801}
    ws = pm.WarmStart(prim, dt, (JOINT, POSITION, target), plan_settings=plan_settings, **problem)
    thetas = ws.ask()
    assert thetas.shape == (3, 6)  # [alpha_2..alpha_5, T, lambda]
    np.testing.assert_allclose(thetas[0], plan_theta(prim, dt, target[JOINT], grid=801, **problem), rtol=1e-12)
    np.testing.assert_allclose(
        thetas[1], plan_theta(prim, dt, target[JOINT], plan_settings, lam=1.12, mode={"m": 5}), rtol=1e-12
    )


def test_settings_as_a_dict_or_keywords(setup):
    dt, prim, mode, target = setup
    as_dict = pm.WarmStart(prim, dt, (JOINT, POSITION, target), {"max_rounds": 0, "ratio_step": 0.02})
    as_keywords = pm.WarmStart(prim, dt, (JOINT, POSITION, target), {"max_rounds": 0}, ratio_step=0.02)
    np.testing.assert_array_equal(as_dict.ask(), as_keywords.ask())
    with pytest.raises(pm.PhasempError, match="warm start settings: max_rounds is given both"):
        pm.WarmStart(prim, dt, (JOINT, POSITION, target), {"max_rounds": 0}, max_rounds=1)
    with pytest.raises(pm.PhasempError, match="warm start settings: unknown field `surprise`"):
        pm.WarmStart(prim, dt, (JOINT, POSITION, target), surprise=1)


def test_nan_rows_are_no_crossing(setup):
    dt, prim, mode, target = setup
    nan = np.full(4, np.nan)
    ws = pm.WarmStart(prim, dt, (JOINT, POSITION, target), {"max_rounds": 3})
    first = ws.ask()
    # The plan's own theta not crossing leaves nothing to correct; the batch stays asked.
    with pytest.raises(pm.PhasempError, match="does not pass joint 1 through 0.1 rad"):
        ws.tell(np.array([nan, nan, nan]))
    np.testing.assert_array_equal(ws.ask(), first)
    assert ws.rollouts == 0

    def tamper(k, velocities):
        if k == 1:
            velocities[0] = nan  # the second trial did not cross
        if len(velocities) == 10:
            velocities[2] = nan  # stepping alpha_4 lost the crossing
            velocities[5, 3] = np.inf  # any non-finite entry counts as no crossing

    batches = drive(ws, mode, dt, tamper)
    r = ws.result
    assert r["rounds"][1]["error"] is None and not r["rounds"][1]["accepted"]
    assert ws.rollouts == sum(len(b[0]) for b in batches)
    thetas, velocities = batches[-1]
    _, s, variance = sensitivity_math(thetas, velocities, r["theta"], r["velocity"], 0.01, COLD_VARIANCE)
    np.testing.assert_allclose(r["sensitivity"], s, rtol=1e-12)
    np.testing.assert_allclose(r["variance"], variance, rtol=1e-12)
    h = np.abs(np.diag(thetas - r["theta"]))
    for i in (2, 5):
        assert r["sensitivity"][i] == pytest.approx(np.linalg.norm(r["velocity"]) / h[i], rel=1e-12)


def test_bad_input_names_the_problem(setup):
    dt, prim, mode, target = setup
    ws = pm.WarmStart(prim, dt, (JOINT, POSITION, target))
    with pytest.raises(pm.PhasempError, match="tell without a pending ask"):
        ws.tell(np.zeros((3, 4)))
    thetas = ws.ask()
    with pytest.raises(pm.PhasempError, match="tell got 2 crossing velocities for the 3 thetas"):
        ws.tell(np.zeros((2, 4)))
    with pytest.raises(pm.PhasempError, match=r"has 3 entries, expected 4: one per joint"):
        ws.tell(np.zeros((3, 3)))
    with pytest.raises(pm.PhasempError, match="velocities: expected an array of numbers"):
        ws.tell("fast")
    with pytest.raises(pm.PhasempError, match="not done"):
        ws.reward()
    # A refused tell keeps the batch.
    np.testing.assert_array_equal(ws.ask(), thetas)
    ws.tell(np.array([crossing_velocity(mode, dt, th) for th in thetas]))
    assert ws.rollouts == 3

    def make(settings=None, target=target, joint=JOINT, position=POSITION, **options):
        return pm.WarmStart(prim, dt, (joint, position, target), settings, **options)

    with pytest.raises(pm.PhasempError, match="warm start settings: unknown field `surprise`"):
        make({"surprise": 1})
    with pytest.raises(pm.PhasempError, match="plan settings: unknown field `surprise`"):
        make(plan_settings={"surprise": 1})
    # The amplitude and the mode are the problem's, not the plan settings'.
    with pytest.raises(pm.PhasempError, match="plan settings: unknown field `lambda`"):
        make(plan_settings={"lambda": 1.1})
    with pytest.raises(pm.PhasempError, match="mode settings: unknown field `surprise`"):
        make(mode={"surprise": 1})
    with pytest.raises(pm.PhasempError, match="mode settings: invalid type"):
        make(mode={"m": "nine"})
    with pytest.raises(pm.PhasempError, match="planning the warm start .*plan problem: lambda is 0"):
        make(lam=0.0).ask()
    with pytest.raises(pm.PhasempError, match="invalid type"):
        make({"max_rounds": "many"})
    with pytest.raises(pm.PhasempError, match="velocity_spread = -1"):
        make({"velocity_spread": -1.0})
    with pytest.raises(pm.PhasempError, match="max_variance"):
        make({"max_variance": [1.0] * 9})
    with pytest.raises(pm.PhasempError):
        make(target=target[:3])
    with pytest.raises(pm.PhasempError, match=r"joint 8 \(index 7\) is out of range"):
        make(joint=7)
    # A target the plan cannot meet fails at the first ask, with the plan's reason.
    with pytest.raises(pm.PhasempError, match="planning the warm start .*never crosses"):
        make(position=5.0).ask()


def test_repr(setup):
    dt, prim, mode, target = setup
    assert repr(pm.WarmStart(prim, dt, (JOINT, POSITION, target))) == (
        "WarmStart(joint=0, position=0.1, rollouts=0, done=False)"
    )


def test_a_saved_state_replays_bit_identically(setup, finished):
    dt, prim, mode, target = setup
    ws, _ = finished
    partial = pm.WarmStart(prim, dt, (JOINT, POSITION, target))
    for _ in range(2):
        thetas = partial.ask()
        partial.tell(np.array([crossing_velocity(mode, dt, th) for th in thetas]))
    state = partial.state()
    resumed = pm.WarmStart(prim, dt, (JOINT, POSITION, target))
    resumed.replay(state)
    assert resumed.rollouts == partial.rollouts
    drive(resumed, mode, dt)
    np.testing.assert_array_equal(resumed.result["theta"], ws.result["theta"])
    np.testing.assert_array_equal(resumed.result["variance"], ws.result["variance"])
    with pytest.raises(pm.PhasempError, match="does not match this one at batch 0"):
        pm.WarmStart(prim, dt, (JOINT, 0.05, target)).replay(state)
    with pytest.raises(pm.PhasempError, match="not a saved warm start state"):
        pm.WarmStart(prim, dt, (JOINT, POSITION, target)).replay("{}x")


def test_two_targets_are_corrected_on_their_stacked_velocities(setup):
    """u = (lambda, rho_1, rho_2): the first batch is the plan and its three
    forward-difference neighbours, the second trial the damped Gauss-Newton
    step of the stacked residual, written here in numpy."""
    dt, prim, mode, fast = setup
    slow = pm.target_velocity(mode.trajectory(mode.initial_mean()), dt, JOINT, -0.2, 0.5)
    positions, wanted = (POSITION, -0.2), np.concatenate([fast, slow])
    gain = np.array([1.08, 1.3, 0.8, 1.0])  # a plant that overshoots joint 1

    def stacked(theta):
        q = mode.trajectory(theta)
        crossings = [np_first_crossing(q, dt, JOINT, p) for p in positions]
        if any(c is None for c in crossings):
            return np.full(8, np.nan)
        return np.concatenate([gain * c[2] for c in crossings])

    def planned(lam=1.0, rho=(1.0, 1.0)):
        targets = [(JOINT, p, r * t[JOINT]) for p, r, t in zip(positions, rho, (fast, slow))]
        return pm.plan(prim, dt, targets, lam=lam)["theta"]

    ws = pm.WarmStart(prim, dt, [(JOINT, POSITION, fast), (JOINT, -0.2, slow)])
    first = ws.ask()
    assert first.shape == (4, 10)
    for theta, u in zip(first, [(1.0, (1, 1)), (1.02, (1, 1)), (1.0, (1.01, 1)), (1.0, (1, 1.01))]):
        np.testing.assert_allclose(theta, planned(*u), rtol=1e-12)
    with pytest.raises(pm.PhasempError, match=r"has 4 entries, expected 8: one per joint, every target.s stacked"):
        ws.tell(np.zeros((4, 4)))
    v = np.array([stacked(th) for th in first])
    ws.tell(v)
    second = ws.ask()
    jacobian = np.column_stack([(v[k] - v[0]) / h for k, h in zip((1, 2, 3), (0.02, 0.01, 0.01))])
    a, g = jacobian.T @ jacobian, jacobian.T @ (v[0] - wanted)
    # The damping starts at 1e-3 and is divided by 3 when the plan itself is kept.
    step = np.linalg.solve(a + 1e-3 / 3 * np.diag(np.diag(a)), -g)
    step = np.clip(step, [-0.3, -0.25, -0.25], [0.3, 0.25, 0.25])
    np.testing.assert_allclose(second[0], planned(1.0 + step[0], 1.0 + step[1:]), rtol=1e-9)
    ws.tell(np.array([stacked(th) for th in second]))
    while len(thetas := ws.ask()):
        ws.tell(np.array([stacked(th) for th in thetas]))
    r = ws.result
    assert len(r["later_ratios"]) == 1 and all(len(x["later_ratios"]) == 1 for x in r["rounds"])
    np.testing.assert_array_equal(r["velocity"], stacked(r["theta"]))
    assert r["error"] == pytest.approx(np.linalg.norm(r["velocity"] - wanted), rel=1e-12)
    assert r["error"] < 0.1 * r["rounds"][0]["error"]
