"""Requests too large to allocate, and arguments that do not fit, raise
ValueError naming them; none aborts the interpreter or panics.

Each call that once aborted (allocation failure) or panicked runs in a
child interpreter, so that a regression fails its own test instead of
taking pytest down with it."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import phasemp_rs as pm

# limits::MAX_VALUES of phasemp-core.
LIMIT = 1 << 28

PRELUDE = """
import json, numpy as np, phasemp_rs as pm
def rwr(samples, p=3):
    return pm.Rwr(np.zeros(p), np.ones(p), samples, 1)
"""


def raised_in_child(call):
    """Runs `call` in a fresh interpreter; the ValueError it raises (type
    name and message), or fails if it returned, raised anything else or
    died."""
    code = PRELUDE + textwrap.dedent(f"""
        try:
            {call}
        except ValueError as e:
            print(json.dumps([type(e).__name__, str(e)]))
        else:
            print(json.dumps(None))
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{call}: exit {done.returncode}\n{done.stderr[-2000:]}"
    raised = json.loads(done.stdout.strip().splitlines()[-1])
    assert raised is not None, f"{call} returned instead of raising"
    return raised


STATE_WITH_HUGE_SAMPLES = (
    "json.dumps(dict(json.loads(rwr(5).state()), samples=10**9))"
)


@pytest.mark.parametrize("call,named", [
    ("pm.uniform_phase(10**12)", ["T = 1000000000000"]),
    ("pm.phase([1, 1], 10**10, 0.01)", ["T = 10000000000"]),
    ("pm.phase([1, 1], 2**63, 0.01)", [f"T = {2**63}"]),
    ("pm.shape_basis([0.0, 50.0], n=10**9)", ["n = 1000000000"]),
    ("pm.shape_basis([], n=10**9)", ["n = 1000000000"]),
    ("pm.phase_rate_basis(10**9)", ["T = 1000000000"]),
    ("pm.phase_rate_basis(10, m=10**9)", ["m = 1000000000"]),
    ("rwr(10**9).ask()", ["samples = 1000000000"]),
    (f"pm.Rwr.from_state({STATE_WITH_HUGE_SAMPLES})", ["samples = 1000000000"]),
    ("pm.Cmaes(np.zeros(10**6), np.ones(10**6), 10, 1)", ["parameters = 1000000"]),
    ("pm.Rwr(np.zeros(10**6), np.ones(10**6), 10, 1)", ["parameters = 1000000"]),
    ("pm.Arm().track(np.zeros((2, 4)), 1e-6)", ["rate 0.000001 Hz"]),
])
def test_a_request_too_large_raises_value_error_naming_it_and_the_limit(call, named):
    kind, message = raised_in_child(call)
    assert kind == "PhasempError", message
    for part in named + [str(LIMIT)]:
        assert part in message, f"{call}: {part!r} not in {message!r}"


def test_ideal_rewards_of_wrongly_shaped_thetas_raise_naming_the_shape(putt):
    dt, demo = pm.compress(putt, 480.0, 200)
    mode = pm.MultiPhase(pm.fit(demo), dt=dt)
    target = pm.target_velocity(putt, 1 / 480.0, 0, 0.1, 2.0)
    p = len(mode.initial_mean())
    good = np.tile(mode.initial_mean(), (3, 1))
    assert pm.ideal_rewards(mode, good, target).shape == (3,)
    for bad in [good[:, :3], np.hstack([good, good])]:
        with pytest.raises(ValueError, match=rf"thetas: expected shape \(S, {p}\).*got \(3, {bad.shape[1]}\)"):
            pm.ideal_rewards(mode, bad, target)


@pytest.mark.parametrize("Optimizer", [pm.Rwr, pm.Cmaes])
def test_rewards_whose_sum_overflows_update_as_their_ratios_do(Optimizer):
    """Eq. (10) weighs sample i by R_i / sum_j R_j: scaling every reward by
    one factor changes nothing (and CMA-ES uses only their order), so
    rewards near the largest float must update the policy as the same
    rewards scaled down do."""
    rewards = np.array([1.0, 0.5, 0.25, 1.0, 0.75])
    big, small = Optimizer([1.0, -2.0], [4.0, 1.0], 5, 3), Optimizer([1.0, -2.0], [4.0, 1.0], 5, 3)
    thetas = big.ask()
    np.testing.assert_array_equal(thetas, small.ask())
    stats = big.tell(rewards * 1e308)
    small.tell(rewards)
    assert np.isfinite(big.mean).all()
    np.testing.assert_allclose(big.mean, small.mean, rtol=1e-15)
    np.testing.assert_allclose(big.cov, small.cov, rtol=1e-14)
    if Optimizer is pm.Rwr:
        np.testing.assert_allclose(big.mean, np.average(thetas, axis=0, weights=rewards), rtol=1e-14)
    assert stats["mean_reward"] == pytest.approx(rewards.mean() * 1e308, rel=1e-15)
    assert stats["std_reward"] == pytest.approx(rewards.std() * 1e308, rel=1e-14)
    # The state with those statistics is a valid checkpoint.
    assert Optimizer.from_state(big.state()).state() == big.state()


def test_equal_rewards_at_the_largest_float_give_the_samples_mean():
    rwr = pm.Rwr([0.0, 0.0], [1.0, 1.0], 5, 1)
    thetas = rwr.ask()
    rwr.tell([1e308] * 5)
    np.testing.assert_allclose(rwr.mean, thetas.mean(axis=0), rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("name", ["../../x", "../x", "a/b", "/abs", "..", ".", "", "x/"])
def test_sweep_run_case_refuses_a_name_that_is_not_one_path_component(tmp_path, name):
    out = tmp_path / "out"
    out.mkdir()
    config = tmp_path / "case.toml"
    config.write_text("[demonstration]\nresample = 100\n")
    with pytest.raises(ValueError, match="expected one plain path component"):
        pm.sweep_run_case(str(config), str(out), name)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml", "out"]
    assert list(out.iterdir()) == []
    assert not (tmp_path.parent / "x").exists()
