#!/usr/bin/env python3
"""Writes the figures of shipped experiments into README.md and docs/*.md.

A figure block is `<!-- figures:NAME -->...<!-- /figures -->` (a table or
a phrase); this script rewrites its content from the runs' `summary.json`
and `history.csv`:

- the blocks of GOLDEN come from `tests/golden/<experiment>/`, the
  committed outputs of the shipped configs that
  `crates/phasemp-cli/tests/cli/golden.rs` reproduces byte for byte (the
  Sec. V-A configs run there at their shipped length);
- the blocks of FULL come from full-length runs of the arm experiments
  (the goldens run those at fewer iterations), from the run directories
  under `--runs DIR` (`DIR/<experiment>/`, e.g. `runs/` after the README's
  commands); without `--runs` they are left as they are, and `--check`
  compares what the goldens cover of them (the first iterations' mean
  rewards: a golden run is the same run stopped earlier; the original
  movement's figures, the same at any length).

    python3 scripts/readme_figures.py                 # rewrite the GOLDEN blocks
    python3 scripts/readme_figures.py --runs runs     # and the FULL blocks from runs/
    python3 scripts/readme_figures.py --check         # exit 1 if a GOLDEN block differs

Standard library only.
"""

import argparse
import csv
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"<!-- figures:([a-z_]+) -->(.*?)<!-- /figures -->", re.S)


def documents(root):
    """The files that may hold figure blocks."""
    return [root / "README.md"] + sorted((root / "docs").glob("*.md"))


def summary(source, name):
    return json.loads((source / name / "summary.json").read_text())


def percent(x, digits=2):
    return f"{100 * x:.{digits}f} %"


def joint1(s):
    """The index of the target's joint."""
    return s["target"]["joint"] - 1


def result_row(s, label):
    j = joint1(s)
    o = s["optimized"]
    return (
        f"| {label} | {budget(s)} | {o['crossing_velocity'][j]:.4f} rad/s ({s['target']['velocity'][j]:.4f}) "
        f"| {percent(o['target_error'])} | {o['reward']:.3f} | {s['peak_speed_far_ratio'][j]:.2f} "
        f"| {o['path_deviation']:.3f} |"
    )


RESULT_HEADER = (
    "| experiment | iterations x samples | joint-1 velocity at 0.1 rad (target) | error | reward "
    "| far-speed ratio, joint 1 | path deviation (rad) |\n|---|---|---|---|---|---|---|"
)


def budget(s):
    b = f"{s['iterations']} x {s['samples']}"
    init = s.get("initialization") or {}
    return f"convex warm start + {b}" if init.get("init") == "convex" else b


def v_a(source):
    rows = [result_row(summary(source, n), f"`{n}`") for n in ["v_a_multi_phase", "v_a_uniform_phase", "v_a_shape_only"]]
    return "\n" + RESULT_HEADER + "\n" + "\n".join(rows) + "\n"


def v_b(source):
    rows = [result_row(summary(source, n), f"`{n}` (arm)") for n in ["v_b_half", "v_b_double", "v_b_double_convex"]]
    return "\n" + RESULT_HEADER + "\n" + "\n".join(rows) + "\n"


def v_b_rewards(source):
    """Mean sample reward per iteration, from each run's history.csv."""
    columns = [1, 2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 18, 20]
    lines = ["| iteration | " + " | ".join(map(str, columns)) + " |", "|---" * (len(columns) + 1) + "|"]
    for name in ["v_b_half", "v_b_double", "v_b_double_convex"]:
        with open(source / name / "history.csv", newline="") as f:
            mean = {int(r["iteration"]): float(r["mean_reward"]) for r in csv.DictReader(f)}
        cells = [f" {mean[i]:.3f} " if i in mean else " " for i in columns]
        lines.append(f"| `{name}` |" + "|".join(cells) + "|")
    return "\n" + "\n".join(lines) + "\n"


def table(text):
    """The rows of a markdown table, as lists of stripped cells."""
    return [[c.strip() for c in line.strip().strip("|").split("|")] for line in text.strip().splitlines()]


def v_b_rewards_covered(text, golden):
    """The cells of the `v_b_rewards` block that differ from the goldens'
    iterations, as messages."""
    ours, theirs = table(text), table(v_b_rewards(golden))
    iterations = ours[0]
    problems = []
    for row in theirs[2:]:
        mine = next((r for r in ours[2:] if r[0] == row[0]), None)
        if mine is None:
            problems.append(f"no row {row[0]}")
            continue
        for i, (have, want) in enumerate(zip(mine, row)):
            if want and have != want:
                problems.append(f"{row[0]} at iteration {iterations[i]}: {have or 'empty'}, the golden run has {want}")
    return problems


THROWS = ["throw_0_3m_multi_phase", "throw_0_3m_uniform_phase", "throw_0_4m_multi_phase", "throw_0_4m_uniform_phase"]


def first_policy_reward(source, name):
    """The reward of mu_0, the policy mean of the first iteration (history.csv)."""
    with open(source / name / "history.csv", newline="") as f:
        return float(next(csv.DictReader(f))["policy_mean_reward"])


def throw(source):
    lines = [
        "| experiment | landing distance to the target, original -> optimized | reward, original -> optimized "
        "| positive work W, optimized (x original) | movement |",
        "|---|---|---|---|---|",
    ]
    for name in THROWS:
        s = summary(source, name)
        t, w = s["throw"], s["energy"]
        work, ratio = w["optimized"]["positive_work"], w["optimized"]["positive_work"] / w["original"]["positive_work"]
        lines.append(
            f"| `{name}` | {t['original']['distance']:.3f} m -> {t['optimized']['distance']:.3f} m "
            f"| {first_policy_reward(source, name):.3f} -> {s['optimized']['reward']:.3f} "
            f"| {work:.3f} J (x{ratio:.2f}) | {s['optimized']['duration']:.1f} s |"
        )
    return "\n" + "\n".join(lines) + "\n"


def throw_covered(text, golden):
    """The original movement's landing distance and reward of the `throw` block (those of mu_0,
    the same at any length of run) that differ from the goldens', as messages."""
    ours, theirs = table(text), table(throw(golden))
    problems = []
    for row in theirs[2:]:
        mine = next((r for r in ours[2:] if r[0] == row[0]), None)
        if mine is None:
            problems.append(f"no row {row[0]}")
            continue
        for c, what in [(1, "original landing distance"), (2, "original reward")]:
            have, want = mine[c].split("->")[0].strip(), row[c].split("->")[0].strip()
            if have != want:
                problems.append(f"{row[0]}: {what} {have}, the golden run has {want}")
    return problems


def start(source):
    lines = [
        "| Sec. V-A, 2x at 0.1 rad | lambda | joint-1 error | path deviation (rad) | far-speed ratio, joint 1 | duration (s) |",
        "|---|---|---|---|---|---|",
    ]
    for name, label in [
        ("v_a_multi_phase", "`v_a_multi_phase` (paper's form)"),
        ("v_a_multi_phase_start", "`v_a_multi_phase_start` (`\"start\"`, `lambda_max = 1.1`, {it} iterations)"),
    ]:
        s = summary(source, name)
        o, j = s["optimized"], joint1(s)
        lines.append(
            f"| {label.format(it=s['iterations'])} | {o['theta']['lambda']:.2f} | {percent(o['target_error'])} "
            f"| {o['path_deviation']:.3f} | {s['peak_speed_far_ratio'][j]:.2f} | {o['duration']:.1f} |"
        )
    return "\n" + "\n".join(lines) + "\n"


def two_targets(source):
    errors = [percent(t["target_error"]) for t in summary(source, "v_a_two_targets")["targets"]]
    return " and ".join(errors)


def cmaes(source):
    c = summary(source, "v_a_multi_phase_cmaes")["optimized"]
    r = summary(source, "v_a_multi_phase")["optimized"]
    return (
        f"the path deviation is {c['path_deviation']:.2f} rad against RWR's {r['path_deviation']:.2f} "
        f"(`v_a_multi_phase.toml`), the movement {c['duration']:.1f} s long"
    )


def shape(source):
    o = summary(source, "v_a_multi_phase_shape")["optimized"]
    return f"{percent(o['velocity_error'])} of the whole velocity at a path deviation of {o['path_deviation']:.3f} rad"


GOLDEN = {"v_a": v_a, "start": start, "two_targets": two_targets, "cmaes": cmaes, "shape": shape}
FULL = {"v_b": v_b, "v_b_rewards": v_b_rewards, "throw": throw}
COVERED = {"v_b_rewards": v_b_rewards_covered, "throw": throw_covered}


def rewritten(text, golden, runs):
    """`text` with its blocks rewritten, and the names of the blocks it has."""
    found = []

    def block(match):
        name = match.group(1)
        found.append(name)
        if name in GOLDEN:
            return f"<!-- figures:{name} -->{GOLDEN[name](golden)}<!-- /figures -->"
        if name in FULL:
            return match.group(0) if runs is None else f"<!-- figures:{name} -->{FULL[name](runs)}<!-- /figures -->"
        raise SystemExit(f"unknown figure block {name!r}, expected one of {sorted(GOLDEN) + sorted(FULL)}")

    return BLOCK.sub(block, text), found


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", type=Path, default=ROOT, help="the repository (default: this script's)")
    p.add_argument("--runs", type=Path, help="a directory of full-length run directories, for the FULL blocks")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 if a GOLDEN block differs")
    args = p.parse_args(argv)
    golden = args.root / "tests" / "golden"
    problems, seen = [], set()
    for doc in documents(args.root):
        text = doc.read_text()
        new, found = rewritten(text, golden, None if args.check else args.runs)
        seen.update(found)
        if new == text:
            continue
        if args.check:
            for old, now in zip(BLOCK.finditer(text), BLOCK.finditer(new)):
                if old.group(0) != now.group(0):
                    problems.append(f"{doc.relative_to(args.root)}: block {old.group(1)} differs from the goldens:\n"
                                    f"  is:     {old.group(2).strip()}\n  golden: {now.group(2).strip()}")
        else:
            doc.write_text(new)
            print(f"rewrote {doc.relative_to(args.root)}")
    if args.check:
        for doc in documents(args.root):
            for block in BLOCK.finditer(doc.read_text()):
                if block.group(1) in COVERED:
                    problems += [f"{doc.relative_to(args.root)}: block {block.group(1)}: {p}"
                                 for p in COVERED[block.group(1)](block.group(2), golden)]
    missing = sorted((set(GOLDEN) | set(COVERED)) - seen)
    if missing:
        problems.append(f"no block of {', '.join(missing)} in README.md or docs/*.md")
    for problem in problems:
        print(problem, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
