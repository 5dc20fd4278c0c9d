"""The throwing task from Python (docs/arm.md §6): the flight against the
closed-form projectile, the release from the club, and a shipped throw
config run from Python as the command runs it."""

import json
import pathlib

import numpy as np
import pytest

import phasemp_rs as pm
from conftest import RATE, synthetic_putt

REPO = pathlib.Path(__file__).resolve().parents[3]
G = 9.81


def projectile(p, v, h):
    """Where z = z0 + v_z t - g t^2 / 2 comes down to h, x = x0 + v_x t."""
    t = (v[2] + np.sqrt(v[2] ** 2 + 2 * G * (p[2] - h))) / G
    return np.array([p[0] + v[0] * t, p[1] + v[1] * t]), t


@pytest.mark.parametrize(
    "p, v",
    [([0.0, 0.0, 0.5], [2.0, 0.0, 1.0]), ([0.3, -0.2, 0.0], [-1.0, 1.5, 3.0]), ([0.6, 0.06, 0.03], [0.13, 0.73, 0.06])],
)
def test_a_launched_ball_lands_at_the_projectile_range(p, v):
    throw = pm.Throw()
    flight = throw.launch(p, v)
    assert flight["end"] == "landed"
    expected, t = projectile(p, v, throw.landing_height)
    landing = np.array(flight["landing"])
    rng = np.hypot(*(expected - p[:2]))
    assert np.hypot(*(landing[:2] - expected)) < 1e-3 * rng
    assert flight["landing_time"] == pytest.approx(t, rel=1e-3)
    assert landing[2] == pytest.approx(throw.landing_height, abs=1e-9)


def test_a_throw_leaves_the_club_at_the_crossing_and_rewards_the_distance_to_its_target():
    q = synthetic_putt()
    throw = pm.Throw().aimed_along(q, RATE, 0.4)
    out = throw.execute(q, RATE, beta_distance=10.0, whole_movement=True)
    release = out["release"]
    # Released when joint 1 passes 0.1 rad: the link angles bracket it there.
    i = int(np.searchsorted(out["time"], release["time"]))
    assert out["link"][i - 1, 0] < 0.1 <= out["link"][i + 1, 0]
    layout = throw.layout
    assert np.hypot(*(np.array(layout["target"]) - layout["origin"][:2])) == pytest.approx(0.4, abs=1e-12)
    d = np.hypot(*(np.array(out["landing"][:2]) - layout["target"]))
    assert out["distance"] == pytest.approx(d, abs=1e-12)
    assert out["reward"] == pytest.approx(np.exp(-10.0 * d), abs=1e-12)
    expected, _ = projectile(release["position"], release["velocity"], throw.landing_height)
    assert np.hypot(*(np.array(out["landing"][:2]) - expected)) < 1e-3 * np.hypot(
        *(expected - release["position"][:2])
    )


def test_bad_throw_input_raises():
    with pytest.raises(pm.PhasempError, match="joint"):
        pm.Throw(joint=5)
    with pytest.raises(pm.PhasempError, match="max_flight_time"):
        pm.Throw(max_flight_time=0.0)
    with pytest.raises(pm.PhasempError, match="target_distance"):
        pm.Throw(target_distance=-0.4)
    with pytest.raises(pm.PhasempError, match="unknown field `floor`"):
        pm.Throw(floor=-1.0)
    with pytest.raises(pm.PhasempError, match="never passes"):
        pm.Throw(position=1.5).aimed_along(synthetic_putt(), RATE, 0.4)


def test_a_shipped_throw_config_run_from_python_gives_the_commands_summary(tmp_path):
    # The golden run: the shipped config at one iteration, next to the repository's data.
    (tmp_path / "experiments").mkdir()
    (tmp_path / "data").symlink_to(REPO / "data")
    text = (REPO / "experiments/throw_0_3m_multi_phase.toml").read_text()
    config = tmp_path / "experiments/throw_0_3m_multi_phase.toml"
    config.write_text(text.replace("iterations = 15", "iterations = 1"))
    summary = pm.run_experiment(str(config), str(tmp_path / "run"))
    golden = json.loads((REPO / "tests/golden/throw_0_3m_multi_phase/summary.json").read_text())
    written = (tmp_path / "run/summary.json").read_text().replace(str((REPO / "data").resolve().parent), "<repo>")
    assert summary["throw"] == golden["throw"]
    assert json.loads(written) == golden
