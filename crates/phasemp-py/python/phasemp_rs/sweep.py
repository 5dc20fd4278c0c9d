"""Sweeps of phasemp experiments, on this machine or on a Ray cluster.

A sweep file names a base experiment config and a grid of overrides by
dotted key (or explicit cases); every case is an ordinary run directory
under the sweep's directory, and ``sweep.csv`` holds the key figures of all
of them (see ``phasemp sweep --help`` and the Rust crate's ``sweep``
module: this runner uses the same pieces).

    phasemp_rs.sweep("experiments/sweeps/v_a_ratios.toml", "runs/v_a_ratios")
    phasemp_rs.sweep("...toml", "...", address="auto")   # one Ray task a case

    python -m phasemp_rs.sweep SWEEP.toml [--out DIR] [--ray ADDRESS]

Whichever way a case runs, its run directory is the same, byte for byte
(runs are deterministic whatever the thread count), and the table is
gathered from the run directories the same way.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import socket
import sys
from typing import Dict, List, Optional, Tuple

from . import _native


def _case(config: str, out: str, name: str, threads: Optional[int]) -> dict:
    """One case, where it runs (here, or in a Ray worker)."""
    return _native.sweep_run_case(config, out, name, threads)


def _run_locally(cases: List[Tuple[str, str]], out: str, threads: Optional[int]) -> List[dict]:
    return [_case(config, out, name, threads) for name, config in cases]


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """For a ``host:port`` (or ``ray://host:port``) address, that something
    listens there: Ray itself retries an unreachable address for minutes."""
    host_port = address.split("://", 1)[-1]
    host, sep, port = host_port.rpartition(":")
    if not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as e:
        raise _native.PhasempError(f"cannot reach the Ray cluster at {address!r}: {e}") from e


def _run_on_ray(cases: List[Tuple[str, str]], out: str, address: str, threads: Optional[int]) -> List[dict]:
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise _native.PhasempError("sweeps on Ray need the ray package: pip install 'phasemp-rs[ray]'") from e
    if not ray.is_initialized():
        if address != "local":
            _check_reachable(address)
        try:
            ray.init(address=None if address == "local" else address, log_to_driver=False)
        except Exception as e:  # Ray raises ConnectionError, RuntimeError, ValueError...
            raise _native.PhasempError(f"cannot reach the Ray cluster at {address!r}: {e}") from e
    # One case a task, one core a task: a case's rollouts then run on one thread,
    # and its CPU time is its own.
    run = ray.remote(num_cpus=1)(_case)
    pending = [run.remote(config, out, name, threads or 1) for name, config in cases]
    return ray.get(pending)


def sweep(
    config: str,
    out: Optional[str] = None,
    address: Optional[str] = None,
    threads: Optional[int] = None,
) -> pathlib.Path:
    """Run every case of the sweep file ``config`` into ``out`` (default
    ``runs/<sweep name>``) and return the path of its ``sweep.csv``.

    ``address``: None runs the cases here, one after the other; ``"local"``
    starts a Ray instance on this machine; any other value (e.g. ``"auto"``
    or ``"ray://head:10001"``) joins that Ray cluster. Each case runs as one
    Ray task. An initialized Ray (``ray.init`` called before) is used as it
    is. Complete cases are skipped and interrupted ones resumed; a failing
    case is reported in the table with its error while the others go on.
    Every case is checked before any runs: a bad key or value raises
    ``PhasempError`` naming it, and nothing is written. One sweep at a time
    runs in ``out`` (this one or ``phasemp sweep``): another raises
    ``PhasempError`` saying a sweep is running there.
    """
    config = os.fspath(config)
    if out is None:
        out = os.path.join("runs", pathlib.Path(config).stem)
    out = os.fspath(out)
    # The sweep's lock on `out`, the one `phasemp sweep` takes, is held until
    # the table is written: another sweep of `out` is refused meanwhile.
    lock, cases = _native.sweep_start(config, out)
    with lock:
        cases = [(name, os.fspath(path)) for name, path in cases]
        if address is None:
            outcomes = _run_locally(cases, out, threads)
        else:
            outcomes = _run_on_ray(cases, out, address, threads)
        failures: Dict[str, str] = {
            name: o.get("error", "") for (name, _), o in zip(cases, outcomes) if o["status"] == "failed"
        }
        return pathlib.Path(_native.sweep_collect(config, out, failures))


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m phasemp_rs.sweep", description=__doc__.split("\n\n")[0])
    parser.add_argument("config", help="the sweep file (TOML)")
    parser.add_argument("--out", help="the sweep directory (default runs/<sweep name>)")
    parser.add_argument("--ray", metavar="ADDRESS", help='run each case as a Ray task ("local", "auto" or an address)')
    parser.add_argument("--threads", type=int, help="rollout threads of each case")
    args = parser.parse_args(argv)
    out = args.out or os.path.join("runs", pathlib.Path(args.config).stem)
    try:
        _native.sweep_cases(args.config, out)  # every case checked before any runs
    except _native.PhasempError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        table = sweep(args.config, out, args.ray, args.threads)
    except _native.PhasempError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    rows = table.read_text().splitlines()[1:]
    failed = sum(1 for r in rows if ",failed," in r)
    print(f"{len(rows)} cases ({failed} failed): {table}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
