"""Drive phasemp's optimizer from any simulator or robot.

Each iteration, `ask()` gives the parameter vectors to try; you turn each
into a trajectory (`mode.trajectory(theta)`, decompressed to your robot's
rate), execute it, measure the velocity where joint 1 passes 0.1 rad, and
`tell()` the rewards. The optimizer state is saved after every iteration,
so a run on a real arm (~30 s a rollout) survives interruption:
run this script again and it resumes where it stopped, bit-identically.

    python examples/python/ask_tell.py [state.json] [--iterations N] [--samples S]
"""

import argparse
import os

import numpy as np

import phasemp_rs as pm

RATE = 480.0  # the robot's control / recording rate, Hz


def demonstration():
    """Stand-in for your recording: (samples, joints) at RATE. Here a minimum-jerk putt."""
    t = np.arange(5959) / RATE
    knots = [(0, 0), (2, 0), (6, -0.35), (6.4, -0.35), (7.6, 0.4), (8.5, 0.4), (t[-1], 0)]
    q = np.zeros((len(t), 4))
    for (t0, q0), (t1, q1) in zip(knots[:-1], knots[1:]):
        inside = (t >= t0) & (t <= t1)
        s = (t[inside] - t0) / (t1 - t0)
        q[inside, 0] = q0 + (q1 - q0) * s**3 * (10 - 15 * s + 6 * s * s)
    q[:, 1:] = [0.6, -0.9, 0.3]
    return q


def execute(trajectory_at_robot_rate):
    """Replace with your robot or simulator: run the trajectory, return what was executed.
    Here: perfect tracking."""
    return trajectory_at_robot_rate


def main(state_path="ask_tell_state.json", iterations=pm.SEC_V_B.iterations, samples=pm.SEC_V_B.samples):
    recording = demonstration()  # what the robot executed when it was taught
    dt, compressed = pm.compress(recording, RATE, 500)
    mode = pm.MultiPhase(pm.fit(compressed), dt=dt)
    # Twice the velocity that was recorded where joint 1 passes 0.1 rad
    # (docs/method.md §2.5), the other joints as recorded.
    target = pm.target_velocity(recording, 1 / RATE, joint=0, position=0.1, ratio=2.0)

    if os.path.exists(state_path):
        with open(state_path) as f:
            rwr = pm.Rwr.from_state(f.read())
        print(f"resuming at iteration {rwr.iteration}")
    else:
        lower, upper, integer = mode.bounds()
        variance = pm.SEC_V_B.variance(9)  # the paper's Sec. V-B exploration
        rwr = pm.Rwr(mode.initial_mean(), variance, samples, 1, lower, upper, integer)

    def rollout(theta):
        executed = execute(pm.decompress(mode.trajectory(theta), dt, RATE))
        crossing = pm.first_crossing(executed, 1 / RATE, joint=0, position=0.1)
        return 0.0 if crossing is None else pm.reward(crossing[2], target)

    while rwr.iteration < iterations:
        rewards = [rollout(theta) for theta in rwr.ask()]
        stats = rwr.tell(rewards)
        with open(state_path + ".tmp", "w") as f:  # atomic checkpoint
            f.write(rwr.state())
        os.replace(state_path + ".tmp", state_path)
        print(f"iteration {stats['iteration']:3d}: mean reward {stats['mean_reward']:.3f} "
              f"+- {stats['std_reward']:.3f}, best {stats['best_reward']:.3f}")

    theta = rwr.projected_mean()
    print("optimized parameters:", dict(zip(mode.names, np.round(theta, 3))))
    print("reward of the mean:", rollout(theta))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("state", nargs="?", default="ask_tell_state.json", help="checkpoint file")
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--samples", type=int, default=30)
    args = parser.parse_args()
    main(args.state, args.iterations, args.samples)
