"""phasemp_rs.sweep: a sweep run here and one run as Ray tasks on a local Ray
instance give the same run directories and the same table."""

import csv
import subprocess
import sys
import time

import numpy as np
import pytest

import phasemp_rs as pm
from conftest import RATE, synthetic_putt

NAMES = ["joint1", "joint2", "joint3", "joint4"]
GRID = '[grid]\n"target.ratio" = [1.5, 2.0]\n"optimizer.seed" = [1, 2]\n'


def write_sweep(tmp_path, body=GRID):
    q = synthetic_putt()
    pm.save_trajectory(str(tmp_path / "putt.mcap"), np.arange(len(q)) / RATE, q, NAMES)
    (tmp_path / "base.toml").write_text(
        '[demonstration]\npath = "putt.mcap"\n[optimizer]\nmode = "multi_phase"\niterations = 4\nsamples = 10\n'
    )
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "base.toml"\n{body}')
    return sweep


def table(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def without_timings(rows):
    return [{k: v for k, v in r.items() if k not in ("wall_s", "cpu_s")} for r in rows]


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_a_sweep_on_ray_equals_the_local_one(tmp_path, local_ray):
    sweep = write_sweep(tmp_path)
    here = pm.sweep(str(sweep), str(tmp_path / "here"))
    on_ray = pm.sweep(str(sweep), str(tmp_path / "ray"), address="auto")
    rows_here, rows_ray = table(here), table(on_ray)
    assert len(rows_here) == 4 and all(r["status"] == "complete" for r in rows_here)
    assert without_timings(rows_here) == without_timings(rows_ray)
    for r in rows_here:
        a = (tmp_path / "here" / r["case"] / "summary.json").read_bytes()
        b = (tmp_path / "ray" / r["case"] / "summary.json").read_bytes()
        assert a.replace(b"/here/", b"/ray/") == b, r["case"]
        # Every case ran once, alone in its process: its CPU time is measured.
        assert float(r["cpu_s"]) > 0 and float(r["wall_s"]) > 0
    # Run again: every case is complete already, the table is the same.
    assert without_timings(table(pm.sweep(str(sweep), str(tmp_path / "ray"), address="auto"))) == without_timings(
        rows_ray
    )


def test_bad_sweeps_raise_before_anything_is_written(tmp_path):
    sweep = write_sweep(tmp_path, '[grid]\n"target.ratoi" = [1.0]\n')
    with pytest.raises(pm.PhasempError, match="case ratoi-1.0: target: unknown field `ratoi`"):
        pm.sweep(str(sweep), str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()
    empty = write_sweep(tmp_path, '[grid]\n"target.ratio" = []\n')
    with pytest.raises(pm.PhasempError, match="expected a non-empty list of values"):
        pm.sweep(str(empty), str(tmp_path / "out"))
    cli = subprocess.run(
        [sys.executable, "-m", "phasemp_rs.sweep", str(empty), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
    )
    assert cli.returncode == 2 and "non-empty list" in cli.stderr, cli.stderr
    assert not (tmp_path / "out").exists()


def test_an_unreachable_ray_cluster_is_an_error(tmp_path):
    pytest.importorskip("ray")
    sweep = write_sweep(tmp_path)
    cli = subprocess.run(
        [sys.executable, "-m", "phasemp_rs.sweep", str(sweep), "--out", str(tmp_path / "out"), "--ray", "127.0.0.1:1"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert cli.returncode == 1 and "cannot reach the Ray cluster at '127.0.0.1:1'" in cli.stderr, cli.stderr
    # The case configs are written (they were checked), but no case ran.
    assert not any(p.name.endswith(".partial") or (p / "summary.json").exists() for p in (tmp_path / "out").iterdir())


def test_two_sweeps_into_one_directory_exclude_each_other(tmp_path):
    """While a sweep holds its directory (the lock `phasemp sweep` takes),
    another sweep of it, in this process or another, is refused, saying so
    and running nothing; once the first is done, the next runs."""
    from phasemp_rs import _native

    sweep = write_sweep(tmp_path)
    out = tmp_path / "one"
    lock, cases = _native.sweep_start(str(sweep), str(out))
    with lock:
        with pytest.raises(pm.PhasempError, match=f"another sweep is running in {out}"):
            pm.sweep(str(sweep), str(out))
        other = subprocess.run(
            [sys.executable, "-m", "phasemp_rs.sweep", str(sweep), "--out", str(out)],
            capture_output=True,
            text=True,
        )
        assert other.returncode != 0 and f"another sweep is running in {out}" in other.stderr, other.stderr
        assert not (out / "sweep.csv").exists()
        assert not any((out / name).exists() or (out / f"{name}.partial").exists() for name, _ in cases)
    rows = table(pm.sweep(str(sweep), str(out)))
    assert len(rows) == 4 and all(r["status"] == "complete" for r in rows)


def test_a_running_sweep_holds_its_directory_until_its_table_is_written(tmp_path):
    """`phasemp_rs.sweep` holds the lock while its cases run, not only while
    it writes their configs: a sweep started meanwhile is refused."""
    sweep = write_sweep(tmp_path)
    base = tmp_path / "base.toml"
    base.write_text(base.read_text().replace("iterations = 4", "iterations = 400"))
    out = tmp_path / "busy"
    first = subprocess.Popen(
        [sys.executable, "-m", "phasemp_rs.sweep", str(sweep), "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # The first case is running once its working directory appears.
        while not any(p.name.endswith(".partial") for p in out.glob("*")) and first.poll() is None:
            time.sleep(0.01)
        assert first.poll() is None, "the first sweep ended before the second could start"
        with pytest.raises(pm.PhasempError, match=f"another sweep is running in {out}"):
            pm.sweep(str(sweep), str(out))
    finally:
        _, stderr = first.communicate(timeout=600)
    assert first.returncode == 0, stderr
    assert len(table(out / "sweep.csv")) == 4
