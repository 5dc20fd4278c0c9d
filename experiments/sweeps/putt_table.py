#!/usr/bin/env python3
"""The README's golf table from a run of experiments/sweeps/putt_distances.toml.

    python3 experiments/sweeps/putt_table.py runs/putt_distances [TIME_LOG]

Reads every case's summary.json and config.toml and the sweep's sweep.csv
(the standard library only) and prints Markdown: per mode and hole distance
the seeds whose final policy mean holed and the median putts (rollouts, the
warm start's included) to the first holed policy mean; per mode the
positive work and torque effort of the holed runs (median and range), the
rollouts a run and the cases that failed (sweep.csv's error); the warm
start's first putt, its distance to the hole over the hole's distance (the
largest over the seeds), per warm-started mode and distance; and, given the output of
`/usr/bin/time -v phasemp sweep ...` as TIME_LOG, the sweep's wall and CPU
time.
"""

import csv
import json
import math
import re
import statistics
import sys
import tomllib
from collections import defaultdict
from pathlib import Path

MODES = ["multi_phase_shape", "multi_phase", "uniform_phase", "shape_only"]


def cases(sweep):
    """(case directory, summary, config) of every complete case."""
    for summary_path in sorted(sweep.glob("*/summary.json")):
        case = summary_path.parent
        summary = json.loads(summary_path.read_text())
        config = tomllib.loads((case / "config.toml").read_text())
        yield case, summary, config


def span(values, fmt):
    """Median and range of `values`, formatted."""
    if not values:
        return "-"
    lo, hi = min(values), max(values)
    return f"{fmt(statistics.median(values))} ({fmt(lo)}-{fmt(hi)})"


def main(sweep):
    sweep = Path(sweep)
    runs = defaultdict(list)
    for case, summary, config in cases(sweep):
        distance = config["rollout"]["options"]["hole_distance"]
        beta = config["task"]["options"]["beta_distance"]
        init = summary["initialization"]
        warm_error = None
        if init["init"] == "convex":
            # The warm policy is iteration 1's policy mean: its reward is
            # 1 when holed, else exp(-beta d).
            reward = init["reward"]
            warm_error = (-math.log(reward) / beta if reward < 1.0 else 0.0) / distance
        runs[summary["mode"]].append(
            {
                "distance": distance,
                "seed": summary["seed"],
                "holed": summary["putt"]["optimized"]["holed"],
                "to_first": summary["stop"]["rollouts_to_first_success"],
                "rollouts": summary["stop"]["rollouts"],
                "work": summary["energy"]["optimized"]["positive_work"],
                "effort": summary["energy"]["optimized"]["torque_squared"],
                "warm_error": warm_error,
            }
        )
    distances = sorted({r["distance"] for rs in runs.values() for r in rs})
    modes = [m for m in MODES if m in runs]
    print("| hole distance | " + " | ".join(f"`{m}`: holed, putts to the first holed mean" for m in modes) + " |")
    print("|---|" + "---|" * len(modes))
    for d in distances:
        cells = []
        for m in modes:
            at = [r for r in runs[m] if r["distance"] == d]
            holed = sum(r["holed"] for r in at)
            firsts = [r["to_first"] for r in at if r["to_first"] is not None]
            median = f"{statistics.median(firsts):.0f}" if firsts else "-"
            cells.append(f"{holed}/{len(at)}, {median}")
        print(f"| {d:.1f} m | " + " | ".join(cells) + " |")
    cells = []
    for m in modes:
        holed = sum(r["holed"] for r in runs[m])
        firsts = [r["to_first"] for r in runs[m] if r["to_first"] is not None]
        median = f"{statistics.median(firsts):.0f}" if firsts else "-"
        cells.append(f"**{holed}/{len(runs[m])}**, {median}")
    print("| all | " + " | ".join(cells) + " |")
    print()
    failed = defaultdict(list)
    with open(sweep / "sweep.csv", newline="") as f:
        for row in csv.DictReader(f):
            if row["error"]:
                failed[row["optimizer.mode"] or "multi_phase_shape"].append(row["error"])
    print("| mode | positive work W of the holed runs, J | torque effort of the holed runs, N^2 m^2 s | rollouts a run | failed runs |")
    print("|---|---|---|---|---|")
    for m in modes:
        holed = [r for r in runs[m] if r["holed"]]
        work = span([r["work"] for r in holed], lambda x: f"{x:.3f}")
        effort = span([r["effort"] for r in holed], lambda x: f"{x:.0f}")
        rollouts = span([r["rollouts"] for r in runs[m]], lambda x: f"{x:.0f}")
        errors = "; ".join(failed[m]) or "none"
        print(f"| `{m}` | {work} | {effort} | {rollouts} | {len(failed[m])}: {errors} |")
    warm = {m: [r for r in runs[m] if r["warm_error"] is not None] for m in modes}
    if any(warm.values()):
        print()
        print("| warm start's first putt: distance to the hole over the hole's distance, largest of the seeds | " + " | ".join(f"{d:.1f} m" for d in distances) + " |")
        print("|---|" + "---|" * len(distances))
        for m in modes:
            if not warm[m]:
                continue
            worst = []
            for d in distances:
                errors = [r["warm_error"] for r in warm[m] if r["distance"] == d]
                worst.append(f"{100 * max(errors):.1f} %" if errors else "-")
            print(f"| `{m}` | " + " | ".join(worst) + " |")


def timing(log):
    """The wall and CPU time of `/usr/bin/time -v`'s output."""
    text = Path(log).read_text()
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", text).group(1)
    cpu = sum(float(re.search(rf"{k} time \(seconds\): (\S+)", text).group(1)) for k in ["User", "System"])
    print()
    print(f"The sweep: {wall} wall, {cpu:.0f} s of CPU.")


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    main(sys.argv[1])
    if len(sys.argv) == 3:
        timing(sys.argv[2])
