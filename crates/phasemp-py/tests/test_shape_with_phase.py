"""Shape with phase (docs/method.md §4.4) against numpy: the offset is the
documented sum, and the shipped experiment's target is out of reach of every
timing and amplitude of the multi-phase mode, but not of multi_phase_shape."""

import json
from pathlib import Path

import numpy as np
import pytest

import phasemp_rs as pm
from conftest import RATE, Z, gaussian_rows, np_shape_basis

REPO = Path(__file__).resolve().parents[3]


def np_offset(z, functions, d):
    """sum_k (phi_k(z) - phi_k(0)) d_k, phi: `functions` Gaussians over [0, Z], std one spacing."""
    centers = np.linspace(0, Z, functions)
    h = (Z / (functions - 1)) ** 2
    return (gaussian_rows(z, centers, h) - gaussian_rows([0.0], centers, h)) @ d


def test_the_offset_is_the_documented_sum_on_top_of_the_phase(putt):
    dt, positions = pm.compress(putt, RATE, 500)
    primitive = pm.fit(positions)
    shape = {"joints": [4, 2], "functions": 7, "bound": 0.06}
    mode = pm.MultiPhaseShape(primitive, dt=dt, phase={"amplitude": "start"}, shape=shape)
    multi = pm.MultiPhase(primitive, dt=dt, amplitude="start")
    assert mode.names[10:12] == ["offset[1,4]", "offset[2,4]"] and len(mode.names) == 10 + 14
    lower, upper, integer = mode.bounds()
    assert np.all(lower[10:] == -0.06) and np.all(upper[10:] == 0.06) and not any(integer[10:])
    rng = np.random.default_rng(3)
    theta = mode.initial_mean()
    theta[:8] = rng.uniform(0.3, 2.5, 8)
    theta[9] = 0.9
    theta[10:] = rng.uniform(-0.06, 0.06, 14)
    q, base, z = mode.trajectory(theta), multi.trajectory(theta[:10]), mode.phase(theta)
    d = theta[10:].reshape(2, 7)
    assert np.abs(q[:, 3] - base[:, 3] - np_offset(z, 7, d[0])).max() < 1e-12
    assert np.abs(q[:, 1] - base[:, 1] - np_offset(z, 7, d[1])).max() < 1e-12
    assert np.array_equal(q[:, [0, 2]], base[:, [0, 2]]) and np.array_equal(q[0], base[0])
    with pytest.raises(pm.PhasempError, match="shape joints"):
        pm.MultiPhaseShape(primitive, dt=dt, shape={"joints": [9]})
    with pytest.raises(pm.PhasempError, match="unknown field `bounds`"):
        pm.MultiPhaseShape(primitive, dt=dt, shape={"bounds": 0.1})


def lowest_error_of_any_timing(weights, wanted, position=0.1, joint=0):
    """The smallest ||s a - v*|| / ||v*|| over every scale s > 0 and every
    amplitude lambda, with a the tangent of the path q_0 + lambda (q(z) - q_0)
    where it first passes `position`: a multi-phase velocity there is the
    phase rate times that tangent, whatever the timing (the velocity of a
    sampled movement is a chord, which tends to it)."""
    z = np.linspace(0, Z, 200001)
    q = np_shape_basis(z) @ weights
    tangent = np.gradient(q, z, axis=0)
    lowest = np.inf
    for lam in np.concatenate([np.linspace(1e-3, 3, 3000), np.geomspace(3, 1e3, 200)]):
        path = q[0] + lam * (q - q[0])
        side = np.sign(path[:, joint] - position)
        hits = np.nonzero(side[1:] != side[:-1])[0]
        if len(hits) == 0:
            continue
        a = lam * tangent[hits[0]]
        along = max(0.0, a @ wanted) ** 2 / (a @ a)
        lowest = min(lowest, np.sqrt(max(0.0, wanted @ wanted - along)) / np.linalg.norm(wanted))
    return lowest


def test_the_shipped_target_needs_the_shape_offset(tmp_path):
    config = REPO / "experiments" / "v_a_multi_phase_shape.toml"
    _, recording, _ = pm.load_trajectory(str(REPO / "data" / "original_trajectory.mcap"))
    _, positions = pm.compress(recording, RATE, 500)
    wanted = np.array([2.37, 0.0, 0.0, 0.08])
    # Measured 3.105%: no timing and amplitude of the demonstration's path gets closer.
    bound = lowest_error_of_any_timing(np.asarray(pm.fit(positions).weights), wanted)
    assert bound > 0.03
    summary = pm.run_experiment(str(config), str(tmp_path / "run"))
    assert summary["mode"] == "multi_phase_shape"
    v = np.array(summary["optimized"]["crossing_velocity"])
    error = np.linalg.norm(v - wanted) / np.linalg.norm(wanted)
    assert error == pytest.approx(summary["optimized"]["velocity_error"], abs=1e-12)
    # Measured 0.6-1.0% over seeds 1-3.
    assert error < 0.02 < bound
    assert json.loads((tmp_path / "run" / "summary.json").read_text()) == summary
