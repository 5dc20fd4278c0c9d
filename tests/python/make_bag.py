"""Writes a rosbag2 directory (metadata.yaml and one MCAP file) as
`ros2 bag record -s mcap /joint_states` writes it on a real arm, with the
`rosbags` library (an implementation of rosbag2 and the ROS 2 Humble
message types independent of phasemp).

The recording is the one a joint_state_broadcaster makes: messages at
about `rate` Hz whose `header.stamp` carries the controller's scheduling
jitter, logged by the recorder at their receive time (the stamp plus a
transport delay with jitter of its own), a message dropped now and then
(and, if asked, a run of them: a gap), the arm's joints in the
broadcaster's order with a gripper joint among them, velocity and effort
filled, and gripper-only messages from a second publisher on the same
topic. The movement is the natural cubic spline through a recording of
4 joints (by default the shipped data/original_trajectory.csv).

Run as a script to write a bag:

    python tests/python/make_bag.py OUT_DIR [--seed 1] [--from data/original_trajectory.csv]

`make_bag` returns what a reader must find, so that tests check phasemp
against it.
"""

import argparse
import pathlib

import numpy as np
from scipy.interpolate import CubicSpline

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "data" / "original_trajectory.csv"

#: The arm's joints as the broadcaster publishes them (not the file's order)
#: with the gripper among them.
BROADCAST_ORDER = ["joint3", "gripper_finger", "joint1", "joint4", "joint2"]
GRIPPER = "gripper_finger"


def read_csv(path):
    """The names, times and positions of a `time,<joints>` CSV."""
    with open(path) as f:
        names = f.readline().strip().split(",")[1:]
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return names, data[:, 0], data[:, 1:]


def make_bag(
    out,
    *,
    source=SHIPPED,
    rate=480.0,
    seed=1,
    stamp_jitter=0.03,
    delay=3e-4,
    delay_jitter=1e-4,
    drop=0.01,
    gap=None,
    gripper_every=40,
    start_sec=1_734_000_000,
    stamps=True,
    backwards_at=None,
):
    """Writes the bag directory `out` (which must not exist) and returns a
    dict of what is in it: `names` (the source's joints), `stamps` and
    `log_times` (ns, of the arm messages in receive order), `positions`
    (those messages' positions of `names`, in that order), `gripper`
    (number of gripper-only messages), `messages` (all messages on the
    topic) and `gap` (the 0-based index of the arm message before a run of
    `gap[1]` messages dropped after the arm's message `gap[0]`, or None).

    `stamp_jitter` and `delay_jitter` are standard deviations, as a
    fraction of the interval and in seconds; `drop` is the chance that a
    message is lost. `stamps=False` leaves every header.stamp zero (a driver
    that does not set it). `backwards_at=k` gives arm message k the stamp of
    message k - 1 minus 1 ms.
    """
    rng = np.random.default_rng(seed)
    names, t, q = read_csv(source)
    truth = CubicSpline(t - t[0], q, bc_type="natural")
    duration = t[-1] - t[0]
    period = 1.0 / rate
    steps = int(np.floor(duration * rate))
    nominal = np.arange(steps + 1) * period
    jitter = np.clip(rng.normal(0.0, stamp_jitter * period, nominal.size), -0.3 * period, 0.3 * period)
    jitter[0] = jitter[-1] = 0.0  # the movement's ends stay inside the source's range
    kept = rng.random(nominal.size) >= drop
    kept[0] = kept[-1] = True
    gap_before = None
    if gap is not None:
        after, length = gap
        kept[after + 1 : after + 1 + length] = False
        kept[after] = True
        gap_before = int(np.count_nonzero(kept[: after + 1]) - 1)
    sample_times = (nominal + jitter)[kept]
    positions = truth(sample_times)
    velocities = truth(sample_times, 1)

    typestore = get_typestore(Stores.ROS2_HUMBLE)
    JointState = typestore.types["sensor_msgs/msg/JointState"]
    Header = typestore.types["std_msgs/msg/Header"]
    Time = typestore.types["builtin_interfaces/msg/Time"]
    msgtype = JointState.__msgtype__

    start_ns = start_sec * 10**9
    stamp_ns = start_ns + np.round(sample_times * 1e9).astype(np.int64)
    if backwards_at is not None:
        stamp_ns[backwards_at] = stamp_ns[backwards_at - 1] - 1_000_000
    receive = stamp_ns + np.round((delay + np.abs(rng.normal(0.0, delay_jitter, stamp_ns.size))) * 1e9).astype(
        np.int64
    )
    receive = np.maximum.accumulate(receive + np.arange(receive.size))  # receive order, each ns distinct

    def message(ns, joint_names, pos, vel, eff):
        sec, nanosec = divmod(int(ns), 10**9) if stamps else (0, 0)
        return JointState(
            header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=""),
            name=list(joint_names),
            position=np.asarray(pos, dtype=np.float64),
            velocity=np.asarray(vel, dtype=np.float64),
            effort=np.asarray(eff, dtype=np.float64),
        )

    column = {n: i for i, n in enumerate(names)}
    gripper_messages = 0
    written = 0
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/joint_states", msgtype, typestore=typestore)
        for k in range(stamp_ns.size):
            finger = 0.01 * np.sin(0.7 * sample_times[k])
            pos = [finger if n == GRIPPER else positions[k, column[n]] for n in BROADCAST_ORDER]
            vel = [0.0 if n == GRIPPER else velocities[k, column[n]] for n in BROADCAST_ORDER]
            eff = rng.normal(0.0, 0.5, len(BROADCAST_ORDER))
            msg = message(stamp_ns[k], BROADCAST_ORDER, pos, vel, eff)
            writer.write(conn, int(receive[k]), typestore.serialize_cdr(msg, msgtype))
            written += 1
            if gripper_every and k % gripper_every == gripper_every // 2 and k + 1 < stamp_ns.size:
                # The gripper's own driver, between two arm messages; an
                # empty velocity, as a driver that does not measure it sends.
                at = (receive[k] + receive[k + 1]) // 2
                msg = message(at - 200_000, [GRIPPER], [finger], [], [1.5])
                writer.write(conn, int(at), typestore.serialize_cdr(msg, msgtype))
                gripper_messages += 1
                written += 1
    return {
        "names": names,
        "stamps": stamp_ns,
        "log_times": receive,
        "positions": positions,
        "gripper": gripper_messages,
        "messages": written,
        "gap": gap_before,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=pathlib.Path, help="the bag directory to write (must not exist)")
    parser.add_argument("--from", dest="source", type=pathlib.Path, default=SHIPPED)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--rate", type=float, default=480.0)
    args = parser.parse_args()
    found = make_bag(args.out, source=args.source, seed=args.seed, rate=args.rate)
    print(
        f"{args.out}: {found['messages']} messages on /joint_states, "
        f"{found['stamps'].size} of the arm, {found['gripper']} of the gripper alone"
    )


if __name__ == "__main__":
    main()
