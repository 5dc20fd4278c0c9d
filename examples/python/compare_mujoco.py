"""Times one 12.4 s rollout of the arm in biorob-sim (Rapier) and in MuJoCo
on the same model file, data/biorob.xml, alternating, and prints the ratio.

The work per 1 ms physics step, on each side:

- biorob-sim (`perf_rollout` example): the default demonstration tracked by
  the whole controller of docs/arm.md §2 at 1 kHz (motor PD as Rapier's
  implicit force-based motor, link PD, gravity and stiction compensation),
  the link stops, and the 480 Hz sensor samples; 12,413 steps.
- MuJoCo, native `rollout`: the same 12,413 steps in C with the motor PD
  as a position servo (implicit damping under `implicitfast`), its targets
  precomputed open-loop from the desired trajectory (no link PD, no
  compensation: less work than ours).
- MuJoCo, Python loop: `mj_step` with a PD law on the motor and link
  angles computed in numpy before every step (closed loop, as ours).

Run by hand, not in CI (timings on a shared machine vary; it reports CPU
time next to wall time):

    cargo build --release -p biorob-sim --example perf_rollout
    python3 -m venv /tmp/venv-arm && /tmp/venv-arm/bin/pip install mujoco numpy
    /tmp/venv-arm/bin/python examples/python/compare_mujoco.py [--rounds 5]
"""

import argparse
import csv
import pathlib
import re
import resource
import subprocess
import time
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
from mujoco import rollout

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODEL = ROOT / "data" / "biorob.xml"
DEMO = ROOT / "data" / "demonstration.csv"
PERF_ROLLOUT = ROOT / "target" / "release" / "examples" / "perf_rollout"
NJ = 4


def custom_numerics():
    root = ET.parse(MODEL).getroot()
    return {e.get("name"): np.array(e.get("data").split(), dtype=float) for e in root.iter("numeric")}


def desired_at_physics_rate(dt):
    """The demonstration's joint angles and rates at every physics step
    (linear interpolation of the 480 Hz samples)."""
    with open(DEMO, newline="") as f:
        rows = np.array(list(csv.reader(f))[1:], dtype=float)
    t, q = rows[:, 0], rows[:, 1:]
    steps = int(np.ceil(t[-1] / dt - 1e-9))
    ts = np.arange(steps) * dt
    q_d = np.stack([np.interp(ts, t, q[:, j]) for j in range(NJ)], axis=1)
    qd_d = np.gradient(q_d, dt, axis=0)
    return q_d, qd_d


class MujocoArm:
    """The model with each motor a position servo on its rotor (kp_motor,
    kd_motor from the file's <custom>), saturated at the file's ctrlrange."""

    def __init__(self):
        self.m = mujoco.MjModel.from_xml_path(str(MODEL))
        self.d = mujoco.MjData(self.m)
        num = custom_numerics()
        self.kp_m, self.kd_m = num["kp_motor"], num["kd_motor"]
        self.kp_q, self.kd_q = num["kp_link"], num["kd_link"]
        m = self.m
        for j in range(NJ):
            a = m.actuator(f"tau{j + 1}").id
            m.actuator_gaintype[a] = mujoco.mjtGain.mjGAIN_FIXED
            m.actuator_biastype[a] = mujoco.mjtBias.mjBIAS_AFFINE
            m.actuator_gainprm[a, 0] = self.kp_m[j]
            m.actuator_biasprm[a, :3] = [0.0, -self.kp_m[j], -self.kd_m[j]]
            m.actuator_forcelimited[a] = 1
            m.actuator_forcerange[a] = m.actuator_ctrlrange[a]
            m.actuator_ctrllimited[a] = 0
        adr = lambda kind: np.array([m.jnt_qposadr[m.joint(f"{kind}{j + 1}").id] for j in range(NJ)])
        vadr = lambda kind: np.array([m.jnt_dofadr[m.joint(f"{kind}{j + 1}").id] for j in range(NJ)])
        self.mq, self.sq, self.mv, self.sv = adr("motor"), adr("spring"), vadr("motor"), vadr("spring")

    def reset(self, q0):
        mujoco.mj_resetData(self.m, self.d)
        self.d.qpos[self.mq] = q0
        mujoco.mj_forward(self.m, self.d)

    def initial_state(self):
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(self.m, spec))
        mujoco.mj_getState(self.m, self.d, state, spec)
        return state

    def native(self, q_d):
        """One open-loop rollout in C: the servo targets are the desired
        angles."""
        self.reset(q_d[0])
        state = self.initial_state()
        t0, c0 = time.perf_counter(), time.process_time()
        rollout.rollout(self.m, self.d, state[None, :], q_d[None, :, :])
        return time.perf_counter() - t0, time.process_time() - c0

    def python_loop(self, q_d, qd_d):
        """One closed-loop rollout: the PD law in numpy before every step."""
        self.reset(q_d[0])
        d, m = self.d, self.m
        t0, c0 = time.perf_counter(), time.process_time()
        for i in range(len(q_d)):
            theta = d.qpos[self.mq]
            q = theta + d.qpos[self.sq]
            qdot = d.qvel[self.mv] + d.qvel[self.sv]
            u_link = self.kp_q * (q_d[i] - q) + self.kd_q * (qd_d[i] - qdot)
            d.ctrl[:] = q_d[i] + u_link / self.kp_m
            mujoco.mj_step(m, d)
        return time.perf_counter() - t0, time.process_time() - c0


def ours(n):
    """`n` full rollouts in biorob-sim: wall time per rollout as the example
    measures it, and the child's CPU time per rollout (setup included)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([str(PERF_ROLLOUT), str(n)], check=True, capture_output=True, text=True).stdout
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime) / n
    wall_ms = float(re.search(r"([0-9.]+)ms per rollout", out).group(1))
    return wall_ms * 1e-3, cpu


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5, help="alternating rounds (default 5)")
    parser.add_argument("--per-round", type=int, default=3, help="rollouts per side and round (default 3)")
    args = parser.parse_args()
    if not PERF_ROLLOUT.exists():
        raise SystemExit(f"{PERF_ROLLOUT} is missing: cargo build --release -p biorob-sim --example perf_rollout")
    arm = MujocoArm()
    q_d, qd_d = desired_at_physics_rate(arm.m.opt.timestep)
    steps = len(q_d)
    results = {"biorob-sim (Rapier, closed loop)": [], "MuJoCo native rollout (servo)": [],
               "MuJoCo Python loop (PD law)": []}
    arm.native(q_d)  # warm-up: the rollout module's first call
    for r in range(args.rounds):
        results["biorob-sim (Rapier, closed loop)"].append(ours(args.per_round))
        for _ in range(args.per_round):
            results["MuJoCo native rollout (servo)"].append(arm.native(q_d))
        results["MuJoCo Python loop (PD law)"].append(arm.python_loop(q_d, qd_d))
        print(f"round {r + 1}/{args.rounds} done", flush=True)
    print(f"\nMuJoCo {mujoco.__version__}, {MODEL.name}, {steps} steps of {arm.m.opt.timestep * 1e3:g} ms per rollout")
    print(f"{'':36} {'wall ms':>9} {'us/step':>8} {'CPU ms':>8} {'us/step':>8}   (medians)")
    medians = {}
    for name, rows in results.items():
        wall, cpu = np.median(np.array(rows), axis=0)
        medians[name] = (wall, cpu)
        print(f"{name:36} {wall * 1e3:9.1f} {wall * 1e6 / steps:8.2f} {cpu * 1e3:8.1f} {cpu * 1e6 / steps:8.2f}")
    ours_wall, ours_cpu = medians["biorob-sim (Rapier, closed loop)"]
    for name in ["MuJoCo native rollout (servo)", "MuJoCo Python loop (PD law)"]:
        wall, cpu = medians[name]
        print(f"ratio biorob-sim / {name}: wall {ours_wall / wall:.2f}, CPU {ours_cpu / cpu:.2f}")


if __name__ == "__main__":
    main()
