#!/usr/bin/env python3
"""The ROS 2 plant's overhead per rollout beyond the movements themselves.

Runs one iteration of N rollouts (N - 1 samples and the policy mean) of
`phasemp optimize` over the fake robot (tests/python/fake_robot.py) in a
network namespace of their own with only loopback, as the tests do, and
measures on the fake robot's clock, from its goal log (when each goal
arrived and when it finished):

    overhead of rollout k = (arrival of its trajectory goal
                             - end of its move to the start pose - settle_time)
                          + (arrival of rollout k+1's move goal
                             - end of its trajectory)

that is everything a rollout spends outside the two movements and the
configured settling: both goals' round trips (sending, acceptance,
result), the recording's resampling and the measurement, the
checkpoint of the rollout (fsynced), the task's reward, the next ask's
checks and points. The last rollout has no next one and is left out.
Prints the median and the range in milliseconds.

    PHASEMP_BIN=target/release/phasemp python3 scripts/bench_ros2_overhead.py --rollouts 21

Needs what tests/python/test_ros2_plant.py needs (cyclonedds, numpy,
`unshare -n` and `ip`); not part of the test run.
"""

import argparse
import json
import pathlib
import statistics
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
from test_ros2_plant import netns_allowed, run_in_netns, write_config  # noqa: E402

SETTLE = 0.1  # the settle_time of write_config


def overheads(goals):
    """The overhead of each rollout but the last, s: goals alternate the
    move to the start pose (one point) and the trajectory."""
    moves, trajectories = goals[0::2], goals[1::2]
    assert all(len(m["points"]) <= 2 for m in moves), "a move goal has one point"
    result = []
    for k in range(len(trajectories) - 1):
        before = trajectories[k]["received"] - moves[k]["finished"] - SETTLE
        after = moves[k + 1]["received"] - trajectories[k]["finished"]
        result.append(before + after)
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rollouts", type=int, default=21, help="rollouts of the iteration (samples + 1)")
    args = parser.parse_args()
    if not netns_allowed():
        sys.exit("`unshare -n` is not allowed here: the fake robot runs only in a network namespace of its own")
    with tempfile.TemporaryDirectory() as tmp:
        dir = pathlib.Path(tmp)
        config = write_config(dir, iterations=2, samples=args.rollouts - 1)
        ran = run_in_netns(dir, ["optimize", "--config", config, "--out", dir / "run", "--quiet", "--stop-after", "1"])
        if ran.code != 0:
            sys.exit(ran.stderr + ran.robot)
        goals = [g for g in ran.goals if g["accepted"]][: 2 * args.rollouts]
        ms = [1000 * o for o in overheads(goals)]
        movement = goals[1]["points"][-1][0]
    # A sample over the limits is not sent (no goal): the overhead of the
    # rollout before it then includes that one's checks too.
    print(
        f"{len(goals) // 2} of {args.rollouts} rollouts sent, trajectories of {movement:.3f} s (move 0.3 s, "
        f"settle {SETTLE} s): overhead per rollout over {len(ms)}: median {statistics.median(ms):.1f} ms, "
        f"range {min(ms):.1f} to {max(ms):.1f} ms"
    )


if __name__ == "__main__":
    main()
