#!/usr/bin/env python3
"""A fake ROS 2 arm for the tests of phasemp's robot plant (`rollout.kind =
"ros2"`), made with an independent DDS implementation: Eclipse Cyclone DDS
through the `cyclonedds` Python package, speaking what a ROS 2 Jazzy robot
with rmw_cyclonedds speaks on the wire.

- A `control_msgs/action/FollowJointTrajectory` action server: the services
  `<action>/_action/send_goal`, `get_result` and `cancel_goal` (DDS topics
  `rq/<service>Request` and `rr/<service>Reply`, each sample led by
  rmw_cyclonedds's request header: the client's GUID as a uint64 and the
  request's sequence number as an int64, copied into the reply), and the
  status topic `rt/<action>/_action/status`.
- `sensor_msgs/msg/JointState` on `rt/joint_states` at 480 Hz of the robot's
  time, stamped (`header.stamp`) with a little jitter, the joints in an order
  of the robot's own after a gripper joint, and now and then a message of the
  gripper alone (which carries none of the arm's joints).
- The arm: each joint follows the goal's trajectory (cubic Hermite
  interpolation of the points' positions and velocities, as a
  JointTrajectoryController interpolates them, from the pose it is at when
  the goal arrives) with a first-order lag of time constant `--tau`.

Modes: `normal`; `reject` (every goal is rejected); `abort` (every goal is
aborted halfway with PATH_TOLERANCE_VIOLATED); `silent` (the joint states
stop after `--silent-after` goals). `--log` gets one JSON line per goal: the
SHA-256 of its trajectory as received (`digest`, so that a test can tell
whether a goal was sent again), when it arrived and when it finished on
the robot's clock (`received`, `finished`), its points and the joint states published
while it executed (in the goal's joint order), so that a test can measure
what the robot executed on its own.

The camera (`--measure TOPIC`): `--measure-delay` s after each trajectory
(a goal of more than one point) succeeded, a `std_msgs/msg/Float64` on
TOPIC: the distance of the pose the arm ended at to `--measure-pose`
(Euclidean, rad, over the goal's joints), also logged as
`{"measurement": ..., "after_goal": ...}`.
"""

import argparse
from dataclasses import dataclass
import hashlib
import json
import math
import random
import signal
import struct
import sys
import time

import cyclonedds.idl.types as t
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

# --- The messages, field by field as the ROS 2 Jazzy interface files. ---


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: t.sequence[str]
    position: t.sequence[t.float64]
    velocity: t.sequence[t.float64]
    effort: t.sequence[t.float64]


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: t.float64


@dataclass
class JointTrajectoryPoint(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectoryPoint_"):
    positions: t.sequence[t.float64]
    velocities: t.sequence[t.float64]
    accelerations: t.sequence[t.float64]
    effort: t.sequence[t.float64]
    time_from_start: Duration


@dataclass
class JointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectory_"):
    header: Header
    joint_names: t.sequence[str]
    points: t.sequence[JointTrajectoryPoint]


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: t.float64
    y: t.float64
    z: t.float64
    w: t.float64


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class MultiDOFJointTrajectoryPoint(
    IdlStruct, typename="trajectory_msgs::msg::dds_::MultiDOFJointTrajectoryPoint_"
):
    transforms: t.sequence[Transform]
    velocities: t.sequence[Twist]
    accelerations: t.sequence[Twist]
    time_from_start: Duration


@dataclass
class MultiDOFJointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::MultiDOFJointTrajectory_"):
    header: Header
    joint_names: t.sequence[str]
    points: t.sequence[MultiDOFJointTrajectoryPoint]


@dataclass
class JointTolerance(IdlStruct, typename="control_msgs::msg::dds_::JointTolerance_"):
    name: str
    position: t.float64
    velocity: t.float64
    acceleration: t.float64


@dataclass
class JointComponentTolerance(IdlStruct, typename="control_msgs::msg::dds_::JointComponentTolerance_"):
    joint_name: str
    component: t.uint16
    position: t.float64
    velocity: t.float64
    acceleration: t.float64


@dataclass
class Goal(IdlStruct, typename="control_msgs::action::dds_::FollowJointTrajectory_Goal_"):
    trajectory: JointTrajectory
    multi_dof_trajectory: MultiDOFJointTrajectory
    path_tolerance: t.sequence[JointTolerance]
    component_path_tolerance: t.sequence[JointComponentTolerance]
    goal_tolerance: t.sequence[JointTolerance]
    component_goal_tolerance: t.sequence[JointComponentTolerance]
    goal_time_tolerance: Duration


@dataclass
class Result(IdlStruct, typename="control_msgs::action::dds_::FollowJointTrajectory_Result_"):
    error_code: t.int32
    error_string: str


@dataclass
class UUID(IdlStruct, typename="unique_identifier_msgs::msg::dds_::UUID_"):
    uuid: t.array[t.uint8, 16]


@dataclass
class GoalInfo(IdlStruct, typename="action_msgs::msg::dds_::GoalInfo_"):
    goal_id: UUID
    stamp: Time


@dataclass
class GoalStatus(IdlStruct, typename="action_msgs::msg::dds_::GoalStatus_"):
    goal_info: GoalInfo
    status: t.int8


@dataclass
class GoalStatusArray(IdlStruct, typename="action_msgs::msg::dds_::GoalStatusArray_"):
    status_list: t.sequence[GoalStatus]


# The services' samples: rmw_cyclonedds's request header, then the request
# or reply of the interface.


@dataclass
class SendGoalRequest(IdlStruct, typename="control_msgs::action::dds_::FollowJointTrajectory_SendGoal_Request_"):
    client_guid: t.uint64
    sequence_number: t.int64
    goal_id: UUID
    goal: Goal


@dataclass
class SendGoalResponse(
    IdlStruct, typename="control_msgs::action::dds_::FollowJointTrajectory_SendGoal_Response_"
):
    client_guid: t.uint64
    sequence_number: t.int64
    accepted: bool
    stamp: Time


@dataclass
class GetResultRequest(
    IdlStruct, typename="control_msgs::action::dds_::FollowJointTrajectory_GetResult_Request_"
):
    client_guid: t.uint64
    sequence_number: t.int64
    goal_id: UUID


@dataclass
class GetResultResponse(
    IdlStruct, typename="control_msgs::action::dds_::FollowJointTrajectory_GetResult_Response_"
):
    client_guid: t.uint64
    sequence_number: t.int64
    status: t.int8
    result: Result


@dataclass
class CancelGoalRequest(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Request_"):
    client_guid: t.uint64
    sequence_number: t.int64
    goal_info: GoalInfo


@dataclass
class CancelGoalResponse(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Response_"):
    client_guid: t.uint64
    sequence_number: t.int64
    return_code: t.int8
    goals_canceling: t.sequence[GoalInfo]


# action_msgs/msg/GoalStatus values.
STATUS_EXECUTING, STATUS_SUCCEEDED, STATUS_CANCELED, STATUS_ABORTED = 2, 4, 5, 6
PATH_TOLERANCE_VIOLATED = -4
GRIPPER = "gripper_finger"

RATE_HZ = 480.0
STEP = 0.001  # the arm's integration step, s of robot time


def stamp_of(seconds):
    nanos = round(seconds * 1e9)
    return Time(sec=nanos // 1_000_000_000, nanosec=nanos % 1_000_000_000)


def seconds_of(duration):
    return duration.sec + 1e-9 * duration.nanosec


def valid(samples):
    """The samples that carry data (not a writer's disposal or unregistration)."""
    return [s for s in samples if not isinstance(s, InvalidSample)]


def hermite(t, knots):
    """The cubic Hermite interpolation of knots [(time, q, v)] at t (held
    before the first and after the last)."""
    if t <= knots[0][0]:
        return list(knots[0][1])
    for (t0, q0, v0), (t1, q1, v1) in zip(knots, knots[1:]):
        if t <= t1:
            h = t1 - t0
            s = (t - t0) / h
            h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
            h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
            return [h00 * a + h10 * h * va + h01 * b + h11 * h * vb for a, va, b, vb in zip(q0, v0, q1, v1)]
    return list(knots[-1][1])


def goal_digest(goal):
    """SHA-256 of a goal's trajectory as received: its joint names and every
    point's time, positions and velocities, to the last bit."""
    trajectory = goal.trajectory
    digest = hashlib.sha256(json.dumps(list(trajectory.joint_names)).encode())
    for p in trajectory.points:
        values = [*p.positions, *p.velocities]
        digest.update(struct.pack(f"<iI{len(values)}d", p.time_from_start.sec, p.time_from_start.nanosec, *values))
    return digest.hexdigest()


class Executing:
    """A goal being executed."""

    def __init__(self, number, goal_id, goal, start_time, start_pose, order):
        trajectory = goal.trajectory
        self.number = number
        self.goal_id = goal_id
        self.digest = goal_digest(goal)
        self.start = start_time
        # Trajectory joints -> the robot's joint index.
        self.columns = [order.index(name) for name in trajectory.joint_names]
        knots = [
            (seconds_of(p.time_from_start), list(p.positions), list(p.velocities) or [0.0] * len(p.positions))
            for p in trajectory.points
        ]
        if knots[0][0] > 0:
            here = [start_pose[c] for c in self.columns]
            knots.insert(0, (0.0, here, [0.0] * len(here)))
        self.knots = knots
        self.duration = knots[-1][0]
        self.samples = []
        self.points = [[k[0]] + k[1] for k in knots]

    def desired(self, now):
        return hermite(now - self.start, self.knots)


class FakeRobot:
    def __init__(self, args):
        self.args = args
        self.random = random.Random(args.seed)
        self.participant = DomainParticipant(args.domain_id)
        qos = Qos(
            Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
            Policy.History.KeepLast(100),
            Policy.DataRepresentation(use_cdrv0_representation=True),
        )
        status_qos = Qos(
            Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
            Policy.Durability.TransientLocal,
            Policy.History.KeepLast(1),
            Policy.DataRepresentation(use_cdrv0_representation=True),
        )
        base = args.action.strip("/") + "/_action/"

        def service(name, request, reply):
            rq = Topic(self.participant, f"rq/{base}{name}Request", request)
            rr = Topic(self.participant, f"rr/{base}{name}Reply", reply)
            return DataReader(self.participant, rq, qos=qos), DataWriter(self.participant, rr, qos=qos)

        self.goals, self.goal_replies = service("send_goal", SendGoalRequest, SendGoalResponse)
        self.results, self.result_replies = service("get_result", GetResultRequest, GetResultResponse)
        self.cancels, self.cancel_replies = service("cancel_goal", CancelGoalRequest, CancelGoalResponse)
        self.status = DataWriter(
            self.participant, Topic(self.participant, f"rt/{base}status", GoalStatusArray), qos=status_qos
        )
        self.measurement = None
        if args.measure:
            topic = Topic(self.participant, "rt/" + args.measure.strip("/"), Float64)
            self.measurement = DataWriter(self.participant, topic, qos=qos)
        self.measurements = []  # (robot time due, value) not published yet
        states = Topic(self.participant, "rt/" + args.joint_states.strip("/"), JointState)
        self.states = DataWriter(self.participant, states, qos=qos)
        # The robot's joint order: the arm's joints reversed after a gripper.
        self.order = [GRIPPER] + list(reversed(args.joints))
        self.pose = [0.0] + list(reversed(args.start))
        self.executing = None
        self.finished = {}  # goal id -> (status, Result)
        self.waiting = []  # result requests of goals not finished yet
        self.goal_count = 0
        self.log = open(args.log, "a") if args.log else None
        self.states_log = open(args.states_log, "a") if args.states_log else None

    def silent(self):
        return self.args.mode == "silent" and self.goal_count >= self.args.silent_after

    def serve_goals(self, now):
        for request in valid(self.goals.take(N=100)):
            self.goal_count += 1
            print(f"goal {self.goal_count} at {now:.3f} s", file=sys.stderr, flush=True)
            accepted = self.args.mode != "reject" and self.executing is None
            reply = SendGoalResponse(
                client_guid=request.client_guid,
                sequence_number=request.sequence_number,
                accepted=accepted,
                stamp=stamp_of(now),
            )
            self.goal_replies.write(reply)
            key = bytes(request.goal_id.uuid)
            if accepted:
                self.executing = Executing(self.goal_count, key, request.goal, now, self.pose, self.order)
                self.publish_status(request.goal_id, now, STATUS_EXECUTING)
            else:
                self.write_log({"goal": self.goal_count, "accepted": False, "digest": goal_digest(request.goal)})

    def serve_results(self):
        self.waiting.extend(valid(self.results.take(N=100)))
        still = []
        for request in self.waiting:
            key = bytes(request.goal_id.uuid)
            if key in self.finished:
                status, result = self.finished[key]
                reply = GetResultResponse(
                    client_guid=request.client_guid,
                    sequence_number=request.sequence_number,
                    status=status,
                    result=result,
                )
                self.result_replies.write(reply)
            else:
                still.append(request)
        self.waiting = still
        for request in valid(self.cancels.take(N=100)):
            reply = CancelGoalResponse(
                client_guid=request.client_guid,
                sequence_number=request.sequence_number,
                return_code=1,  # ERROR_REJECTED: the fake robot cancels nothing
                goals_canceling=[],
            )
            self.cancel_replies.write(reply)

    def publish_status(self, goal_id, now, status):
        info = GoalInfo(goal_id=goal_id, stamp=stamp_of(now))
        self.status.write(GoalStatusArray(status_list=[GoalStatus(goal_info=info, status=status)]))

    def finish(self, now, status, result):
        goal = self.executing
        self.executing = None
        self.finished[goal.goal_id] = (status, result)
        uuid = UUID(uuid=list(goal.goal_id))
        self.publish_status(uuid, now, status)
        if self.measurement is not None and len(goal.knots) > 2 and status == STATUS_SUCCEEDED:
            self.measure(now, goal)
        self.write_log(
            {
                "goal": goal.number,
                "accepted": True,
                "digest": goal.digest,
                "received": goal.start,
                "finished": now,
                "status": status,
                "error_code": result.error_code,
                "points": goal.points,
                "samples": goal.samples,
            }
        )

    def measure(self, now, goal):
        """The camera: `--measure-delay` s after a trajectory (a goal of more
        than one point) succeeded, the distance of the pose it ended at to
        `--measure-pose` over the goal's joints, on `--measure` (the
        `--measure-skip` first ones are never published)."""
        self.trajectories = getattr(self, "trajectories", 0) + 1
        if self.trajectories <= self.args.measure_skip:
            return
        end = [self.pose[c] for c in goal.columns]
        value = math.dist(end, self.args.measure_pose)
        self.measurements.append((now + self.args.measure_delay, value))
        if self.log:
            self.log.write(json.dumps({"measurement": value, "after_goal": goal.number}) + "\n")

    def publish_measurements(self, now):
        due = [m for m in self.measurements if m[0] <= now]
        self.measurements = [m for m in self.measurements if m[0] > now]
        for _, value in due:
            self.measurement.write(Float64(data=value))

    def write_log(self, entry):
        if self.log:
            self.log.write(json.dumps(entry) + "\n")
            self.log.flush()
        if self.states_log:
            self.states_log.flush()

    def step(self, now):
        """Advances the arm by one step to `now`."""
        goal = self.executing
        if goal is None:
            return
        desired = goal.desired(now)
        gain = 1.0 - math.exp(-STEP / self.args.tau)
        for column, value in zip(goal.columns, desired):
            self.pose[column] += gain * (value - self.pose[column])
        elapsed = now - goal.start
        if self.args.mode == "abort" and elapsed >= goal.duration / 2:
            message = "the fake robot left its path tolerance"
            self.finish(now, STATUS_ABORTED, Result(error_code=PATH_TOLERANCE_VIOLATED, error_string=message))
        elif elapsed >= goal.duration:
            self.finish(now, STATUS_SUCCEEDED, Result(error_code=0, error_string=""))

    def publish(self, sample_time):
        if self.silent():
            return
        stamp = sample_time + self.random.uniform(-1, 1) * self.args.jitter
        if self.random.random() < 0.02:
            gripper = JointState(
                header=Header(stamp=stamp_of(stamp), frame_id=""),
                name=[GRIPPER],
                position=[0.0],
                velocity=[0.0],
                effort=[0.0],
            )
            self.states.write(gripper)
        n = len(self.order)
        state = JointState(
            header=Header(stamp=stamp_of(stamp), frame_id=""),
            name=self.order,
            position=list(self.pose),
            velocity=[0.0] * n,
            effort=[0.0] * n,
        )
        self.states.write(state)
        if self.states_log:
            arm = [self.pose[self.order.index(name)] for name in self.args.joints]
            self.states_log.write(",".join(repr(v) for v in [stamp] + arm) + "\n")
        if self.executing is not None:
            goal = self.executing
            goal.samples.append([stamp] + [self.pose[c] for c in goal.columns])

    def run(self):
        if self.args.ready:
            with open(self.args.ready, "w") as ready:
                ready.write("ready\n")
        wall0 = time.monotonic()
        robot_time = self.args.clock_start
        published = 0
        steps = 0
        while True:
            target = self.args.clock_start + (time.monotonic() - wall0) * self.args.speed
            self.serve_goals(robot_time)
            while robot_time < target:
                steps += 1
                robot_time = self.args.clock_start + steps * STEP
                self.step(robot_time)
                if self.measurements:
                    self.publish_measurements(robot_time)
                while self.args.clock_start + published / RATE_HZ <= robot_time:
                    self.publish(self.args.clock_start + published / RATE_HZ)
                    published += 1
            self.serve_results()
            time.sleep(0.0005)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--action", default="/arm_controller/follow_joint_trajectory")
    parser.add_argument("--joint-states", default="/joint_states")
    parser.add_argument("--joints", nargs="+", default=["shoulder_yaw", "shoulder", "elbow", "wrist"])
    parser.add_argument("--start", nargs="+", type=float, default=None, help="the initial pose, rad")
    parser.add_argument("--domain-id", type=int, default=0)
    parser.add_argument("--mode", choices=["normal", "reject", "abort", "silent"], default="normal")
    parser.add_argument("--silent-after", type=int, default=0, help="goals before the joint states stop")
    parser.add_argument("--tau", type=float, default=0.02, help="the lag's time constant, s")
    parser.add_argument("--jitter", type=float, default=50e-6, help="the stamps' jitter, s")
    parser.add_argument("--speed", type=float, default=1.0, help="robot seconds per wall-clock second")
    parser.add_argument("--clock-start", type=float, default=1000.0, help="the robot clock at start, s")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--log", help="a JSON line per goal")
    parser.add_argument("--states-log", help="a CSV line (stamp, the arm's positions) per joint state published")
    parser.add_argument("--ready", help="a file written once the robot is up")
    parser.add_argument("--measure", help="a std_msgs/msg/Float64 topic for the camera's distance after each trajectory")
    parser.add_argument("--measure-pose", nargs="+", type=float, default=None, help="the pose measured from, rad")
    parser.add_argument("--measure-delay", type=float, default=0.05, help="the camera's latency, s")
    parser.add_argument("--measure-skip", type=int, default=0, help="trajectories measured but not published")
    args = parser.parse_args()
    if args.measure_pose is None:
        args.measure_pose = [0.0] * len(args.joints)
    if args.start is None:
        args.start = [0.0] * len(args.joints)
    if len(args.start) != len(args.joints):
        sys.exit("--start needs one value per joint")
    robot = FakeRobot(args)
    # Stopped by SIGTERM: the logs are flushed on the way out.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        robot.run()
    finally:
        for log in (robot.log, robot.states_log):
            if log:
                log.flush()


if __name__ == "__main__":
    main()
