"""One expensive run, its rollouts spread over a Ray cluster.

Each Ray actor holds its own simulated arm (and the fitted primitive); every
iteration the driver asks the optimizer for its samples, has the actors
execute them on their arms, tells the rewards, and checkpoints. Rollouts
are pure, so the result is the same, bit for bit, as running them in this
process (`--local`), whatever the number of actors.

    python examples/python/ray_rollouts.py [--address auto] [--actors 2] [--iterations 3] [--samples 8] [--local]
"""

import argparse
import hashlib
import os
import pathlib

import numpy as np

import phasemp_rs as pm

DATA = pathlib.Path(__file__).resolve().parents[2] / "data"
RATE = 480.0


class Rollouts:
    """The Sec. V-B rollout: theta -> trajectory -> the arm tracks it -> reward at
    joint 1's crossing of 0.1 rad, against twice the recorded velocity there."""

    def __init__(self):
        recording = np.loadtxt(DATA / "original_trajectory.csv", delimiter=",", skiprows=1)[:, 1:]
        self.dt, compressed = pm.compress(recording, RATE, 500)
        self.mode = pm.MultiPhase(pm.fit(compressed), dt=self.dt)
        self.target = pm.target_velocity(recording, 1 / RATE, joint=0, position=0.1, ratio=2.0)
        self.arm = pm.Arm(str(DATA / "biorob.xml"))

    def evaluate(self, thetas):
        rewards = []
        for theta in thetas:
            desired = pm.decompress(self.mode.trajectory(theta), self.dt, RATE)
            executed = self.arm.track(desired, RATE)["link"]
            crossing = pm.first_crossing(executed, 1 / RATE, joint=0, position=0.1)
            rewards.append(0.0 if crossing is None else pm.reward(crossing[2], self.target))
        return rewards


def optimize(evaluate_batch, mode, iterations, samples, state_path):
    lower, upper, integer = mode.bounds()
    variance = pm.SEC_V_B.variance(9)  # the paper's Sec. V-B exploration
    rwr = pm.Rwr(mode.initial_mean(), variance, samples, 1, lower, upper, integer)
    while rwr.iteration < iterations:
        stats = rwr.tell(evaluate_batch(rwr.ask()))
        with open(state_path + ".tmp", "w") as f:  # a checkpoint every iteration
            f.write(rwr.state())
        os.replace(state_path + ".tmp", state_path)
        print(f"iteration {stats['iteration']}: mean reward {stats['mean_reward']:.4f}")
    return rwr


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--address", default="local", help='Ray address ("local" starts one here)')
    parser.add_argument("--actors", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument("--local", action="store_true", help="evaluate in this process instead")
    parser.add_argument("--state", default="ray_rollouts_state.json")
    args = parser.parse_args()

    here = Rollouts()
    if args.local:
        evaluate_batch = here.evaluate
    else:
        import ray

        ray.init(address=None if args.address == "local" else args.address, log_to_driver=False)
        actors = [ray.remote(num_cpus=1)(Rollouts).remote() for _ in range(args.actors)]

        def evaluate_batch(thetas):
            # Sample i goes to actor i mod K; the rewards come back in sample order.
            parts = [actor.evaluate.remote(thetas[k :: len(actors)]) for k, actor in enumerate(actors)]
            done = ray.get(parts)
            rewards = [0.0] * len(thetas)
            for k, part in enumerate(done):
                rewards[k :: len(actors)] = part
            return rewards

    rwr = optimize(evaluate_batch, here.mode, args.iterations, args.samples, args.state)
    theta = rwr.projected_mean()
    print("optimized parameters:", dict(zip(here.mode.names, np.round(theta, 4))))
    print("state digest:", hashlib.sha256(rwr.state().encode()).hexdigest())


if __name__ == "__main__":
    main()
