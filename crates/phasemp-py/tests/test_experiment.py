"""run_experiment: a whole TOML experiment from Python, as the CLI runs it."""

import pathlib

import numpy as np
import pytest

import phasemp_rs as pm
from conftest import RATE, synthetic_putt

NAMES = ["joint1", "joint2", "joint3", "joint4"]


def write_config(tmp_path, iterations=30, extra=""):
    q = synthetic_putt()
    pm.save_trajectory(str(tmp_path / "putt.mcap"), np.arange(len(q)) / RATE, q, NAMES)
    config = tmp_path / "exp.toml"
    config.write_text(f"""
[demonstration]
path = "putt.mcap"

[optimizer]
mode = "multi_phase"
iterations = {iterations}
samples = 50
seed = 1
{extra}
""")
    return config


def test_run_experiment_returns_the_summary(tmp_path):
    config = write_config(tmp_path)
    out = tmp_path / "run"
    summary = pm.run_experiment(str(config), str(out))
    assert summary["mode"] == "multi_phase" and summary["iterations"] == 30
    assert (out / "summary.json").exists() and (out / "history.csv").exists()
    target = summary["target"]["velocity"][0]
    achieved = summary["optimized"]["crossing_velocity"][0]
    # The paper's target: twice the original crossing velocity of joint 1.
    assert target == pytest.approx(2 * summary["original"]["crossing_velocity"][0], rel=1e-12)
    assert abs(achieved / target - 1) < 0.05
    with pytest.raises(pm.PhasempError, match="exists"):
        pm.run_experiment(str(config), str(out))


def test_bad_configs_raise_with_the_place(tmp_path):
    config = write_config(tmp_path, extra="surprise = 1")
    with pytest.raises(pm.PhasempError, match=r"exp.toml:\d+"):
        pm.run_experiment(str(config), str(tmp_path / "run"))
    assert not (tmp_path / "run").exists()
    with pytest.raises(pm.PhasempError, match="missing.toml"):
        pm.run_experiment(str(tmp_path / "missing.toml"), str(tmp_path / "run2"))
