"""RWR against phasemp's CMA-ES and pycma on the paper's Sec. V-A and V-B experiments.

Each optimizer runs the shipped experiment's budget (iterations x samples),
initial mean mu_0 and initial variances (CMA-ES: its initial covariance
matrix, step size 1; pycma: `CMA_stds`, the same thing), from several seeds,
all driven by ask/tell through the Python API with the same rollouts:

- Sec. V-A (`experiments/v_a_multi_phase.toml`): ideal tracking,
  `pm.ideal_rewards`;
- Sec. V-B (`experiments/v_b_double.toml`): each theta's trajectory
  decompressed to 480 Hz and tracked by the simulated arm (`pm.Arm`) until
  1 s after its own crossing, the reward measured on the executed link
  angles at 480 Hz.

pycma's samples are projected onto the mode's bounds (T rounded) for the
rollout and told unprojected, as its documentation suggests for a repair;
phasemp's optimizers project them themselves (docs/method.md §2.7, §4.3).
After every iteration the projected mean is rolled out once more to measure
joint 1's crossing-velocity error; those rollouts are not counted.

    python examples/python/compare_optimizers.py                     # 5 seeds each
    python examples/python/compare_optimizers.py --arm-seeds 2       # fewer on the (slow) arm
    python examples/python/compare_optimizers.py --skip-arm --out table.md
    python examples/python/compare_optimizers.py --cache runs.jsonl   # continues an interrupted comparison

Needs `pip install cma` beside phasemp_rs.
"""

import argparse
import json
import pathlib
import sys
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import phasemp_rs as pm

ROOT = pathlib.Path(__file__).resolve().parents[2]
RATE = 480.0  # the recording's rate, Hz
OPTIMIZERS = ["rwr", "cmaes", "pycma"]


class Experiment:
    """A shipped config's demonstration, mode, target, budget and initial policy."""

    def __init__(self, name):
        self.name = name
        config = tomllib.loads((ROOT / "experiments" / f"{name}.toml").read_text())
        self.arm = config["rollout"]["kind"] == "arm"
        opt, var, target = config["optimizer"], config["optimizer"]["variance"], config["target"]
        self.iterations, self.samples = opt["iterations"], opt["samples"]
        self.beta = config["task"]["beta"]
        self.joint, self.position = target["joint"] - 1, target["position"]
        _, recording, _ = pm.load_trajectory(str(ROOT / "data" / "original_trajectory.mcap"))
        self.dt, demo = pm.compress(recording, RATE, config["demonstration"]["resample"])
        primitive = pm.fit(demo, n=config["primitive"]["n"], variance=config["primitive"]["variance"])
        m = config["phase"]["m"]
        self.mode = pm.MultiPhase(primitive, dt=self.dt, m=m, k_phi=config["phase"]["k_phi"])
        self.target = pm.target_velocity(recording, 1 / RATE, self.joint, self.position, target["ratio"])
        self.mean = np.asarray(self.mode.initial_mean())
        self.variance = np.array([var["alpha"]] * (m - 1) + [var["t"], var["lambda"]])
        self.lower, self.upper, self.integer = (np.asarray(b) for b in self.mode.bounds())
        self.model = pm.Arm(str(ROOT / "data" / "biorob.xml")) if self.arm else None
        self.pool = ThreadPoolExecutor(2)

    def project(self, theta):
        theta = np.where(self.integer, np.round(theta), theta)
        return np.clip(theta, self.lower, self.upper)

    def crossing(self, theta):
        """The crossing (index, time, velocity) of the rollout of theta, or None."""
        if not self.arm:
            return self.mode.first_crossing(theta, self.joint, self.position)
        desired = pm.decompress(self.mode.trajectory(theta), self.dt, RATE)
        if not np.all(np.isfinite(desired)):
            return None
        # Only the crossing is rewarded: track until 1 s after the desired
        # trajectory's own crossing (the arm lags it by far less). The desired
        # curve between samples is local (Catmull-Rom), so cutting it changes
        # nothing before the cut; this saves about 40 % of the physics.
        ideal = pm.first_crossing(desired, 1 / RATE, self.joint, self.position)
        if ideal is not None:
            desired = desired[: ideal[0] + int(RATE) + 2]
        executed = self.model.track(desired, RATE)["link"]
        return pm.first_crossing(executed, 1 / RATE, self.joint, self.position)

    def reward_of(self, crossing):
        if crossing is None or not np.all(np.isfinite(crossing[2])):
            return 0.0
        return pm.reward(crossing[2], self.target, self.beta)

    def rewards(self, thetas):
        if not self.arm:
            return pm.ideal_rewards(self.mode, thetas, self.target, self.joint, self.position, self.beta)
        return np.array(list(self.pool.map(lambda th: self.reward_of(self.crossing(th)), thetas)))

    def error(self, theta):
        """Joint 1's relative crossing-velocity error at theta, and its reward."""
        crossing = self.crossing(theta)
        wanted = self.target[self.joint]
        error = np.inf if crossing is None else abs(crossing[2][self.joint] - wanted) / abs(wanted)
        return error, self.reward_of(crossing)


class PyCma:
    """pycma behind phasemp's ask/tell: samples projected for the rollout, rewards maximized."""

    def __init__(self, ex, seed):
        import warnings

        warnings.filterwarnings("ignore", message="Could not import matplotlib")
        import cma

        options = {"CMA_stds": np.sqrt(ex.variance), "popsize": ex.samples, "seed": seed, "verbose": -9}
        self.es = cma.CMAEvolutionStrategy(ex.mean, 1.0, options)
        self.ex = ex

    def ask(self):
        self.asked = np.array(self.es.ask())
        return np.array([self.ex.project(x) for x in self.asked])

    def tell(self, rewards):
        self.es.tell(list(self.asked), list(-np.asarray(rewards)))

    def projected_mean(self):
        return self.ex.project(self.es.mean)


def optimizer(ex, name, seed):
    bounds = (ex.lower, ex.upper, [bool(i) for i in ex.integer])
    if name == "rwr":
        return pm.Rwr(ex.mean, ex.variance, ex.samples, seed, *bounds)
    if name == "cmaes":
        return pm.Cmaes(ex.mean, ex.variance, ex.samples, seed, *bounds, sigma=1.0)
    return PyCma(ex, seed)


def run(ex, name, seed):
    """One run: the counted rollouts when the mean first met 2 %, the final mean's reward and error."""
    opt, reached, start = optimizer(ex, name, seed), None, time.perf_counter()
    for k in range(1, ex.iterations + 1):
        opt.tell(ex.rewards(opt.ask()))
        error, reward = ex.error(opt.projected_mean())
        if reached is None and error < 0.02:
            reached = k * ex.samples
    lam = float(opt.projected_mean()[-1])
    wall = time.perf_counter() - start
    return {"reached": reached, "reward": float(reward), "error": float(error), "lambda": lam, "wall": wall}


def row(ex, name, runs):
    reached = [r["reached"] for r in runs if r["reached"] is not None]
    spread = f"{int(np.median(reached))} ({min(reached)}-{max(reached)})" if reached else "-"
    rewards = np.array([r["reward"] for r in runs])
    errors = 100 * np.array([r["error"] for r in runs])
    return (
        f"| {ex.name} | {name} | {len(runs)} | {len(reached)}/{len(runs)} | {spread} | "
        f"{rewards.mean():.3f} ± {rewards.std():.3f} | {np.median(errors):.2f} % | "
        f"{np.median([r['lambda'] for r in runs]):.2f} | "
        f"{np.mean([r['wall'] for r in runs]):.2f} s |"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds 1..N on Sec. V-A")
    parser.add_argument("--arm-seeds", type=int, default=5, help="seeds 1..N on Sec. V-B (about a minute a run)")
    parser.add_argument("--skip-arm", action="store_true", help="Sec. V-A only")
    parser.add_argument("--out", type=pathlib.Path, help="also write the table here (markdown)")
    parser.add_argument("--cache", type=pathlib.Path, help="runs done (JSON lines): kept, and skipped when run again")
    args = parser.parse_args()
    experiments = [("v_a_multi_phase", args.seeds)] + ([] if args.skip_arm else [("v_b_double", args.arm_seeds)])
    lines = [
        "| experiment | optimizer | seeds | reached 2 % | rollouts to 2 %, median (range) | "
        "final reward of the mean, mean ± std | final error, median | final lambda, median | wall per run |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    print("\n".join(lines), flush=True)
    done = {}
    if args.cache:
        args.cache.parent.mkdir(parents=True, exist_ok=True)
    if args.cache and args.cache.exists():
        for line in args.cache.read_text().splitlines():
            r = json.loads(line)
            done[(r["experiment"], r["optimizer"], r["seed"])] = r
    for name, seeds in experiments:
        ex = Experiment(name)
        runs = {opt: [] for opt in OPTIMIZERS}
        # Seed by seed, so that an interrupted comparison has as many runs of each.
        for seed in range(1, seeds + 1):
            for opt in OPTIMIZERS:
                r = done.get((name, opt, seed))
                if r is None:
                    r = {"experiment": name, "optimizer": opt, "seed": seed, **run(ex, opt, seed)}
                    if args.cache:
                        with args.cache.open("a") as f:
                            f.write(json.dumps(r) + "\n")
                runs[opt].append(r)
                print(f"  {r}", file=sys.stderr, flush=True)
        for opt in OPTIMIZERS:
            lines.append(row(ex, opt, runs[opt]))
            print(lines[-1], flush=True)
    if args.out:
        args.out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
