"""The documented own-robot path, examples/python/ask_tell.py, runs, checkpoints
every iteration, and resumes to exactly the state of an uninterrupted run."""

import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "python" / "ask_tell.py"


def run(state, iterations, samples=6):
    out = subprocess.run(
        [sys.executable, str(SCRIPT), str(state), "--iterations", str(iterations), "--samples", str(samples)],
        check=True,
        capture_output=True,
        text=True,
    )
    return out.stdout


def test_ask_tell_example_resumes_bit_identically(tmp_path):
    whole, parts = tmp_path / "whole.json", tmp_path / "parts.json"
    printed = run(whole, 3)
    assert printed.count("iteration ") == 3 and "reward of the mean:" in printed
    run(parts, 2)
    resumed = run(parts, 3)
    assert "resuming at iteration 2" in resumed
    assert json.loads(parts.read_text()) == json.loads(whole.read_text())
    assert parts.read_text() == whole.read_text()
    # The last iteration's line is the same whether or not the run was interrupted.
    assert resumed.splitlines()[-3] == printed.splitlines()[-3]


def test_ray_rollouts_equal_the_in_process_run(tmp_path):
    """examples/python/ray_rollouts.py: the actors' arms give the optimizer
    the same rewards as this process's, so the state is the same, bit for bit."""
    import pytest

    pytest.importorskip("ray")
    script = ROOT / "examples" / "python" / "ray_rollouts.py"
    digests = []
    for extra in (["--local"], ["--actors", "2"]):
        state = tmp_path / f"state{len(digests)}.json"
        args = [sys.executable, str(script), "--iterations", "2", "--samples", "6", "--state", str(state), *extra]
        out = subprocess.run(args, check=True, capture_output=True, text=True, timeout=600).stdout
        digests.append([line for line in out.splitlines() if line.startswith("state digest:")])
    assert digests[0] == digests[1] and len(digests[0]) == 1, digests
