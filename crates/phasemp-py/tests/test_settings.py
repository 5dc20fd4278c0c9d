"""Settings from Python: every function that takes settings accepts the keys
of its config section as a dict or as keyword arguments, with the Rust
defaults, and the type stubs list exactly those keys with those defaults."""

import ast
import pathlib
import re

import numpy as np
import pytest

import phasemp_rs as pm
from conftest import RATE

STUB = pathlib.Path(__file__).resolve().parents[1] / "python" / "phasemp_rs" / "_native.pyi"
# Keyword arguments of the stubs that are not settings of the section.
NOT_SETTINGS = {"dt", "lam", "mode", "plan_settings"}


def stub_keywords(name):
    """The keyword-only parameters of a stub function or class __init__ that have defaults."""
    for node in ast.parse(STUB.read_text()).body:
        if getattr(node, "name", None) != name:
            continue
        if isinstance(node, ast.ClassDef):
            node = next(f for f in node.body if isinstance(f, ast.FunctionDef) and f.name == "__init__")
        args = node.args
        return {a.arg: ast.literal_eval(d) for a, d in zip(args.kwonlyargs, args.kw_defaults) if d is not None}
    raise KeyError(name)


def accepted_keys(call):
    """The fields a settings struct accepts, as serde names them for an unknown key."""
    with pytest.raises(pm.PhasempError, match="unknown field `zzz`") as e:
        call(zzz=1)
    return set(re.findall(r"`(\w+)`", str(e.value).split("expected", 1)[1]))


@pytest.fixture(scope="module")
def setup(putt):
    dt, tau = pm.compress(putt, RATE, 500)
    prim = pm.fit(tau)
    original = prim.trajectory(pm.uniform_phase(500))
    return dt, tau, prim, pm.target_velocity(original, dt, 0, 0.1, 2.0)


def same_bounds(a, b):
    for x, y in zip(a.bounds(), b.bounds()):
        np.testing.assert_array_equal(x, y)


def settings_of(name):
    return {k: v for k, v in stub_keywords(name).items() if k not in NOT_SETTINGS}


def test_fit(setup):
    dt, tau, prim, target = setup
    defaults = settings_of("fit")
    assert accepted_keys(lambda **kw: pm.fit(tau, **kw)) == set(defaults)
    np.testing.assert_array_equal(pm.fit(tau, **defaults).weights, prim.weights)
    np.testing.assert_array_equal(pm.fit(tau, {"n": 8}).weights, pm.fit(tau, n=8).weights)


def test_modes(setup):
    dt, tau, prim, target = setup
    for mode in (pm.MultiPhase, pm.UniformPhase):
        defaults = settings_of(mode.__name__)
        assert accepted_keys(lambda **kw: mode(prim, dt=dt, **kw)) == set(defaults), mode.__name__
        a, b = mode(prim, dt=dt), mode(prim, dt=dt, **defaults)
        assert a.names == b.names
        same_bounds(a, b)
        np.testing.assert_array_equal(a.trajectory(a.initial_mean()), b.trajectory(b.initial_mean()))
    a, b = pm.MultiPhase(prim, {"m": 5, "t_max": 900}, dt=dt), pm.MultiPhase(prim, dt=dt, m=5, t_max=900)
    assert len(a.names) == 6 and a.bounds()[1][-2] == 900
    same_bounds(a, b)
    with pytest.raises(pm.PhasempError, match="multi-phase settings: m is given both"):
        pm.MultiPhase(prim, {"m": 5}, dt=dt, m=5)


def test_plan(setup):
    dt, tau, prim, target = setup
    defaults = settings_of("plan")
    targets = [(0, 0.1, target[0])]
    assert accepted_keys(lambda **kw: pm.plan(prim, dt, targets, **kw)) == set(defaults)
    explicit = pm.plan(prim, dt, targets, lam=1.0, mode=None, **defaults)
    np.testing.assert_array_equal(explicit["theta"], pm.plan(prim, dt, targets)["theta"])


def test_warm_start(setup):
    dt, tau, prim, target = setup
    defaults = settings_of("WarmStart")
    tgt = (0, 0.1, target)
    assert accepted_keys(lambda **kw: pm.WarmStart(prim, dt, tgt, **kw)) == set(defaults)
    explicit = pm.WarmStart(prim, dt, tgt, plan_settings=None, mode=None, lam=1.0, **defaults)
    np.testing.assert_array_equal(explicit.ask(), pm.WarmStart(prim, dt, tgt).ask())


def test_putt_and_throw_options_are_the_plants_with_the_stubs_defaults():
    # The keywords are the plants' [rollout.options]; the stubs list them with the defaults the
    # plants have (what `options` reports of a putt or throw built without any).
    data = pathlib.Path(__file__).resolve().parents[3] / "data" / "original_trajectory.csv"
    recording = np.loadtxt(data, delimiter=",", skiprows=1)[:, 1:]
    for name, build in [("Putt", lambda **kw: pm.Putt(recording, RATE, **kw)), ("Throw", lambda **kw: pm.Throw(**kw))]:
        defaults = settings_of(name)
        assert accepted_keys(build) == set(defaults), name
        assert build().options == defaults, name
        changed = dict(defaults, **{next(iter(defaults)): 1.25})
        assert build(**changed).options == changed, name
