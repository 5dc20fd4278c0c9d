"""Python's `Putt` and `Throw` are the `putt` and `throw` plants: built by
the plant's code with the plant's defaults, they agree with the command's
run of the same config.

Needs the `phasemp` binary (see cli_binary.py) and `phasemp_rs`."""

import json
import re
import subprocess

import numpy as np
import phasemp_rs as pm

from cli_binary import ROOT, phasemp_binary


def shipped(tmp_path, name, options=True):
    """experiments/<name>.toml at 1 iteration of 2 samples in tmp_path/experiments/
    (beside a link to data/), without its [rollout.options] unless `options`."""
    (tmp_path / "data").symlink_to(ROOT / "data")
    (tmp_path / "experiments").mkdir()
    text = (ROOT / "experiments" / f"{name}.toml").read_text()
    text = re.sub(r"(?m)^iterations = \d+", "iterations = 1", text)
    text = re.sub(r"(?m)^samples = \d+", "samples = 2", text)
    if not options:
        text, n = re.subn(r"(?ms)^\[rollout\.options\]\n.*?(?=^\[|\Z)", "", text)
        assert n == 1
    config = tmp_path / "experiments" / f"{name}.toml"
    config.write_text(text)
    return config


def optimize(config, out):
    subprocess.run([phasemp_binary(), "optimize", "--config", str(config), "--out", str(out), "--quiet"], check=True)
    return json.loads((out / "summary.json").read_text())


def recording():
    table = np.loadtxt(ROOT / "data" / "original_trajectory.csv", delimiter=",", skiprows=1)
    return table[:, 1:]


def test_a_python_putt_of_a_config_putts_as_the_commands_run_of_it(tmp_path):
    config = shipped(tmp_path, "putt_1_5m_multi_phase")
    summary = optimize(config, tmp_path / "run")["putt"]
    putt, q_des, rate = pm.Putt.from_config(str(config))
    assert putt.options == summary["green"]
    for key in ["ball", "direction", "hole"]:
        assert putt.layout[key] == summary["layout"][key]
    # mu_0 putted in Python ends where the run's summary says it did.
    original = putt.execute(q_des, rate, whole_movement=True)
    assert original["final_distance"] == summary["original"]["final_distance"]
    assert original["aim_error"] == summary["original"]["aim_error"]
    # The constructor places the ball by the same code: from the recording,
    # with the config's options, aimed along mu_0, it is the same putt.
    own = pm.Putt(recording(), 480.0, **summary["green"]).aimed_along(q_des, rate)
    for key in ["ball", "direction", "hole"]:
        np.testing.assert_allclose(own.layout[key], summary["layout"][key], rtol=0, atol=1e-12)


def test_python_putts_and_throws_default_to_the_plants_options(tmp_path):
    (tmp_path / "putt").mkdir()
    putt = optimize(shipped(tmp_path / "putt", "putt_1_5m_multi_phase", options=False), tmp_path / "putt" / "run")
    assert pm.Putt(recording(), 480.0).options == putt["putt"]["green"]
    (tmp_path / "throw").mkdir()
    config = shipped(tmp_path / "throw", "throw_0_3m_multi_phase", options=False)
    throw = optimize(config, tmp_path / "throw" / "run")["throw"]
    assert pm.Throw().options == throw["options"]
    # And the throw of that config, in Python, flies as the run's did.
    python, q_des, rate = pm.Throw.from_config(str(config))
    assert python.layout == throw["layout"]
    flight = python.execute(q_des, rate, whole_movement=True)
    assert flight["distance"] == throw["original"]["distance"]
    aimed = pm.Throw().aimed_along(q_des, rate)
    np.testing.assert_allclose(aimed.layout["target"], throw["layout"]["target"], rtol=0, atol=1e-12)
