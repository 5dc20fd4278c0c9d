"""Cross-check of the Rust/Rapier arm (crates/biorob-sim) against MuJoCo on
the same model file, data/biorob.xml.

(a) Released from rest at a non-equilibrium pose with the motors off, the
    link and motor angles of both engines agree per joint over the first
    0.3 s; MuJoCo given Rapier's spring integrator and friction stiffness
    agrees several times closer still.
(b) The controller of docs/arm.md §2, re-implemented here on the MuJoCo
    side, tracking the default demonstration: the executed link angles of
    both engines agree per joint (RMS), and so do the crossing of joint 1
    through 0.1 rad and the velocity of every joint there (docs/method.md
    §2.5, at the 480 Hz sensor rate), which is what every arm experiment
    optimizes.

Each tolerance is about three times the agreement measured, stated next to
it, and well below the effect of the arm's elasticity: one comparison
function per check is run on the real MuJoCo arm, which must agree, and on
wrong arms (rigid springs, no rotor inertia, stiffer springs, a perfect
tracker), which it must report as disagreeing.

The Rust side is produced by `cargo run -p biorob-sim --example crosscheck`.
Needs: numpy, mujoco, pytest, and cargo on PATH.
"""

import csv
import dataclasses
import os
import pathlib
import subprocess
import tempfile
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODEL = ROOT / "data" / "biorob.xml"
NJ = 4

# The crossing every arm experiment measures: joint 1 through 0.1 rad.
CROSS_JOINT = 0
CROSS_POSITION = 0.1

# Every tolerance below is about 3x the agreement measured on 2026-12-16
# (tree at commit 1d1a506, MuJoCo 4.1.0) between MuJoCo and the crosscheck
# example of biorob-sim; the tests print every number, re-measure them when
# the model file, the controller or the demonstration changes.

# (a) Release, max |mujoco - rapier| per joint over 0.3 s, the links taking
# a Rapier step every 2 ms (docs/arm.md §1, "the link step"; at every 1 ms
# step they agreed within 0.0035 / 0.00061 / 0.00048 / 0.0014 rad).
# Link angles, measured 2026-12-16: 0.0036 / 0.0020 / 0.0030 / 0.00068 rad.
# The release moves the links 0.012 / 0.82 / 0.67 / 0.31 rad and swings the
# spring deflections over 0.12 / 0.009 / 0.016 / 0.036 rad. Joint 1's link
# hardly moves (its yaw inertia is the whole arm's); its rotor carries the
# check, through the motor angles.
RELEASE_Q_TOL = np.array([0.011, 0.006, 0.009, 0.002])
# Motor angles, measured 2026-12-16: 0.0059 / 0.0020 / 0.0031 / 0.00055 rad;
# the rotors move 0.11 / 0.82 / 0.66 / 0.27 rad.
RELEASE_THETA_TOL = np.array([0.018, 0.006, 0.0095, 0.0017])

# (b) Tracking the demonstration.
# RMS |q_mujoco - q_rapier| per joint, measured 2026-12-16: 0.00032 / 0.00054
# / 0.00060 / 0.00096 rad. Each engine's own RMS error against the desired
# trajectory: 0.0043 / 0.0036-0.0038 / 0.0051-0.0052 / 0.0095-0.0097 rad.
TRACK_RMS_TOL = np.array([0.001, 0.0016, 0.0018, 0.003])
# Crossing time by the rule of docs/method.md §2.5 (whole samples), measured
# 2026-12-16: the same sample in both engines, 7 samples (14.6 ms) after the
# desired trajectory's, so the tolerance is the same sample.
CROSS_SAMPLE_TOL = 0
# The crossing time interpolated linearly inside the sample, measured
# 2026-12-16: 0.038 ms apart; each engine lags the desired one by 14.05 ms.
CROSS_TIME_TOL = 0.12e-3
# Velocity of every joint at the crossing, |v_mujoco - v_rapier|, measured
# 2026-12-16: 0.0006 / 0.0072 / 0.0055 / 0.0077 rad/s (the velocities are
# 1.184 / -0.026 / -0.070 / -0.086 rad/s); each engine's own |v - v_desired|
# there: 0.035 / 0.040-0.047 / 0.057-0.062 / 0.122-0.130 rad/s.
CROSS_VEL_TOL = np.array([0.002, 0.022, 0.017, 0.023])


def crosscheck_command():
    """The example built by `cargo test --workspace` if it is there (a `cargo
    run -p biorob-sim` would resolve features for that crate alone and
    rebuild every dependency), else `cargo run`."""
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    built = target / "debug" / "examples" / "crosscheck"
    if built.exists():
        return [str(built)]
    return ["cargo", "run", "--quiet", "-p", "biorob-sim", "--example", "crosscheck", "--"]


def rust_csv(mode, links_every=None):
    """Runs the Rust example and returns its CSV as a dict of arrays; the
    links take a Rapier step every `links_every` physics steps (the
    shipped arm's choice if None)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / f"{mode}.csv"
        cmd = crosscheck_command() + [mode, str(out), str(MODEL)]
        if links_every is not None:
            cmd.append(str(links_every))
        subprocess.run(cmd, cwd=ROOT, check=True)
        with open(out, newline="") as f:
            rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    return {name: data[:, i] for i, name in enumerate(header)}


def stack(cols, prefix):
    return np.stack([cols[f"{prefix}{j + 1}"] for j in range(NJ)], axis=1)


def rigid_xml():
    """The model file with every spring joint locked at zero deflection by an
    equality constraint as stiff as MuJoCo accepts (time constant 2 dt): the
    same arm without its elasticity."""
    root = ET.parse(MODEL).getroot()
    dt = float(root.find("option").get("timestep"))
    eq = ET.SubElement(root, "equality")
    for j in range(NJ):
        ET.SubElement(eq, "joint", joint1=f"spring{j + 1}", solref=f"{2 * dt} 1")
    return ET.tostring(root, encoding="unicode")


class Arm:
    """The model in MuJoCo, with the indices the controller needs. `rigid`
    locks the springs (a negative control)."""

    def __init__(self, rigid=False):
        if rigid:
            self.m = mujoco.MjModel.from_xml_string(rigid_xml())
        else:
            self.m = mujoco.MjModel.from_xml_path(str(MODEL))
        self.rigid = rigid
        self.d = mujoco.MjData(self.m)
        jq = lambda name: self.m.jnt_qposadr[self.m.joint(name).id]
        jv = lambda name: self.m.jnt_dofadr[self.m.joint(name).id]
        self.mq = [jq(f"motor{j + 1}") for j in range(NJ)]
        self.sq = [jq(f"spring{j + 1}") for j in range(NJ)]
        self.mv = [jv(f"motor{j + 1}") for j in range(NJ)]
        self.sv = [jv(f"spring{j + 1}") for j in range(NJ)]
        self.dt = self.m.opt.timestep

    def set_state(self, q, theta):
        self.d.qpos[:] = 0.0
        self.d.qvel[:] = 0.0
        self.d.qpos[self.mq] = theta
        self.d.qpos[self.sq] = np.asarray(q) - np.asarray(theta)
        mujoco.mj_forward(self.m, self.d)

    def state(self):
        theta = self.d.qpos[self.mq].copy()
        q = theta + self.d.qpos[self.sq]
        thetadot = self.d.qvel[self.mv].copy()
        qdot = thetadot + self.d.qvel[self.sv]
        return q, qdot, theta, thetadot


def custom(m):
    """The <custom> numerics and texts of the model file."""
    root = ET.parse(MODEL).getroot()
    num = {e.get("name"): np.array(e.get("data").split(), dtype=float)
           for e in root.iter("numeric")}
    txt = {e.get("name"): e.get("data").split() for e in root.iter("text")}
    return num, txt


def no_rotor_inertia(m):
    """Negative control: the reflected rotor inertia (armature) removed."""
    for j in range(NJ):
        m.dof_armature[m.jnt_dofadr[m.joint(f"motor{j + 1}").id]] = 0.0


def stiffer_springs(m):
    """Negative control: every series spring twice as stiff."""
    for j in range(NJ):
        m.jnt_stiffness[m.joint(f"spring{j + 1}").id] *= 2.0


# --- (a) Release from rest -------------------------------------------------


@pytest.fixture(scope="module")
def release_csv():
    return rust_csv("release")


@pytest.fixture(scope="module")
def release_every_step_csv():
    """The release with the links stepped at every physics step, as MuJoCo
    steps its joints."""
    return rust_csv("release", links_every=1)


def release_mujoco(rust, adjust=None, rigid=False):
    """MuJoCo released from the Rust side's first state (a rigid arm from its
    link angles), every physics step: link and motor angles."""
    q_rust, theta_rust = stack(rust, "q"), stack(rust, "theta")
    arm = Arm(rigid)
    if adjust:
        adjust(arm.m)
    arm.set_state(q_rust[0], q_rust[0] if rigid else theta_rust[0])
    q_mj, theta_mj = [], []
    for _ in range(len(q_rust)):
        q, _, theta, _ = arm.state()
        q_mj.append(q)
        theta_mj.append(theta)
        mujoco.mj_step(arm.m, arm.d)
    return np.array(q_mj), np.array(theta_mj)


def release_error(rust, adjust=None):
    """Max |q_mujoco - q_rapier| per joint over the release."""
    q_mj, _ = release_mujoco(rust, adjust)
    return np.abs(q_mj - stack(rust, "q")).max(axis=0)


@dataclasses.dataclass
class ReleaseComparison:
    q_err: np.ndarray  # max |q - q_ref| per joint
    theta_err: np.ndarray  # max |theta - theta_ref| per joint
    failures: list

    def __str__(self):
        return (f"max |dq| {self.q_err}, max |dtheta| {self.theta_err}, "
                f"disagreements: {self.failures or 'none'}")


def compare_release(q, theta, q_ref, theta_ref):
    """Compares a release with the reference one, against the tolerances of
    (a). `failures` lists every tolerance exceeded (empty: they agree)."""
    q_err = np.abs(q - q_ref).max(axis=0)
    theta_err = np.abs(theta - theta_ref).max(axis=0)
    failures = [f"link angle of joint {j + 1}: {q_err[j]:.3g} rad >= {RELEASE_Q_TOL[j]}"
                for j in range(NJ) if not q_err[j] < RELEASE_Q_TOL[j]]
    failures += [f"motor angle of joint {j + 1}: {theta_err[j]:.3g} rad >= {RELEASE_THETA_TOL[j]}"
                 for j in range(NJ) if not theta_err[j] < RELEASE_THETA_TOL[j]]
    return ReleaseComparison(q_err, theta_err, failures)


def compare_release_with_rust(rust, adjust=None, rigid=False):
    q_mj, theta_mj = release_mujoco(rust, adjust, rigid)
    return compare_release(q_mj, theta_mj, stack(rust, "q"), stack(rust, "theta"))


def test_release_from_rest_agrees(release_csv):
    q_rust, theta_rust = stack(release_csv, "q"), stack(release_csv, "theta")
    moved = np.abs(q_rust - q_rust[0]).max(axis=0)
    deflection = q_rust - theta_rust
    swing = deflection.max(axis=0) - deflection.min(axis=0)
    result = compare_release_with_rust(release_csv)
    print("release:", result)
    print("release: link motion", moved, "spring deflection swing", swing)
    assert moved.max() > 0.1, "the release must move the arm noticeably"
    assert not result.failures


# Measured 2026-12-16, max |dq| and |dtheta| per joint: rigid springs 0.012 /
# 0.0044 / 0.012 / 0.027 and 0.10 / 0.0060 / 0.026 / 0.010 rad; springs twice
# as stiff 0.0026 / 0.0016 / 0.0061 / 0.0076 and 0.048 / 0.0041 / 0.013 /
# 0.010 rad (inside the former single bound of 0.01 rad on the link angles);
# no rotor inertia 0.065-0.17 rad.
@pytest.mark.parametrize("name, adjust, rigid", [
    ("rigid springs", None, True),
    ("springs twice as stiff", stiffer_springs, False),
    ("no rotor inertia", no_rotor_inertia, False),
])
def test_release_comparison_detects_a_wrong_arm(release_csv, name, adjust, rigid):
    result = compare_release_with_rust(release_csv, adjust, rigid)
    print(f"release, {name}:", result)
    assert result.failures, f"the release comparison does not tell the arm with {name} apart"


def rapier_like(m):
    """The two known integrator differences, made equal on the MuJoCo side:
    Rapier integrates the joint springs by backward Euler (an extra damping
    of k * dt on top of MuJoCo's explicit spring) and solves dry friction
    as a nearly rigid constraint (MuJoCo's default solref is 0.02 s; 2 dt
    is the stiffest it accepts)."""
    for j in range(NJ):
        jid = m.joint(f"spring{j + 1}").id
        m.dof_damping[m.jnt_dofadr[jid]] += m.jnt_stiffness[jid] * m.opt.timestep
    m.dof_solref[:] = [2 * m.opt.timestep, 1.0]


# Measured, max |dq| per joint: as shipped (links every 2 ms) 0.0036 / 0.0020
# / 0.0030 / 0.00068 rad; links every step, against MuJoCo made Rapier-like,
# 0.00013 / 0.00016 / 0.00060 / 0.00021 rad. What the link step itself adds
# is bounded on the Rust side (tests/arm.rs, the release stepped both ways).
def test_release_difference_is_the_integrators_and_friction_softness(release_csv, release_every_step_csv):
    base = release_error(release_csv)
    adjusted = release_error(release_every_step_csv, rapier_like)
    print("release: max error as shipped", base,
          "links every step, with Rapier's spring and friction", adjusted)
    assert adjusted.max() < 0.001
    assert adjusted.max() < base.max() / 3


# --- (b) Tracking the demonstration ----------------------------------------


class Controller:
    """The controller of docs/arm.md §2, written independently of the Rust code.

    The motor PD is a MuJoCo position servo (solved with implicit damping by
    the implicitfast integrator) whose target absorbs the link-side PD,
    gravity and stiction terms, sampled once per control tick, exactly as on
    the Rust side. Rapier's force-based motor is backward Euler in position
    as well, which equals an extra damping of kp * dt; it is added to kv.

    On a rigid arm the controller knows the springs are rigid: no
    pre-deflection, theta_des = q_des (the best a rigid arm can do).
    """

    def __init__(self, arm):
        num, txt = custom(arm.m)
        self.arm = arm
        self.kp_m, self.kd_m = num["kp_motor"], num["kd_motor"]
        self.kp_q, self.kd_q = num["kp_link"], num["kd_link"]
        self.k_est, self.tau_s = num["est_spring_stiffness"], num["est_stiction"]
        if arm.rigid:
            self.k_est = np.full(NJ, np.inf)
        self.deadband = num["stiction_deadband"][0]
        self.q_min, self.q_max = num["q_min"], num["q_max"]
        self.ticks = int(round(1.0 / (num["ctrl_rate_hz"][0] * arm.dt)))
        self.gravity = self._gravity_model(num["est_body_mass"], txt["est_body_names"])
        m = arm.m
        for j in range(NJ):
            a = m.actuator(f"tau{j + 1}").id
            m.actuator_gaintype[a] = mujoco.mjtGain.mjGAIN_FIXED
            m.actuator_biastype[a] = mujoco.mjtBias.mjBIAS_AFFINE
            m.actuator_gainprm[a, 0] = self.kp_m[j]
            m.actuator_biasprm[a, :3] = [0.0, -self.kp_m[j], -(self.kd_m[j] + self.kp_m[j] * arm.dt)]
            m.actuator_forcelimited[a] = 1
            m.actuator_forcerange[a] = m.actuator_ctrlrange[a]
            m.actuator_ctrllimited[a] = 0

    def _gravity_model(self, masses, names):
        """A copy of the model carrying only the controller's mass estimates."""
        g = mujoco.MjModel.from_xml_path(str(MODEL))
        g.body_mass[:] = 0.0
        for name, mass in zip(names, masses):
            g.body_mass[g.body(name).id] = mass
        return g, mujoco.MjData(g)

    def g_est(self, q):
        """Holding torque of the estimated gravity at link angles q."""
        g, d = self.gravity
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qpos[self.arm.mq] = q
        mujoco.mj_forward(g, d)
        return d.qfrc_bias[self.arm.sv].copy()

    def command(self, q_des, qd_des):
        q, qdot, _, _ = self.arm.state()
        q_d = np.clip(q_des, self.q_min, self.q_max)
        qd = np.where(q_d != q_des, 0.0, qd_des)
        g = self.g_est(q_d)
        theta_des = q_d + g / self.k_est
        sign = np.where(qd > self.deadband, 1.0, np.where(qd < -self.deadband, -1.0, 0.0))
        u_ff = self.kp_q * (q_d - q) + self.kd_q * (qd - qdot) + g + self.tau_s * sign
        self.arm.d.ctrl[:] = theta_des + u_ff / self.kp_m


class Desired:
    """Cubic Hermite reading of samples with Catmull-Rom slopes."""

    def __init__(self, rate, p):
        self.rate, self.p = rate, p
        m = np.empty_like(p)
        m[1:-1] = (p[2:] - p[:-2]) / 2.0
        m[0], m[-1] = p[1] - p[0], p[-1] - p[-2]
        self.m = m

    def at(self, t):
        last = len(self.p) - 1
        s = t * self.rate
        if s <= 0.0:
            return self.p[0], np.zeros(NJ)
        if s >= last:
            return self.p[last], np.zeros(NJ)
        i = min(int(np.floor(s)), last - 1)
        u = s - i
        p0, p1, m0, m1 = self.p[i], self.p[i + 1], self.m[i], self.m[i + 1]
        h = (2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2)
        dh = (6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u)
        pos = h[0] * p0 + h[1] * m0 + h[2] * p1 + h[3] * m1
        vel = (dh[0] * p0 + dh[1] * m0 + dh[2] * p1 + dh[3] * m1) * self.rate
        return pos, vel


def track_mujoco(arm, ctrl, desired, times):
    """Runs the controller from the desired start at static equilibrium and
    samples the link angles at `times` (linear between physics steps)."""
    q0 = np.clip(desired.p[0], ctrl.q_min, ctrl.q_max)
    if arm.rigid:
        theta0 = q0
    else:
        k_true = arm.m.jnt_stiffness[[arm.m.joint(f"spring{j + 1}").id for j in range(NJ)]]
        true_g = Arm()
        true_g.set_state(q0, q0)
        theta0 = q0 + true_g.d.qfrc_bias[true_g.sv] / k_true
    arm.set_state(q0, theta0)
    out, prev, step = [], arm.state()[0], 0
    while len(out) < len(times):
        t0 = step * arm.dt
        if step % ctrl.ticks == 0:
            ctrl.command(*desired.at(t0))
        mujoco.mj_step(arm.m, arm.d)
        step += 1
        cur = arm.state()[0]
        while len(out) < len(times) and times[len(out)] <= step * arm.dt + 1e-12:
            u = np.clip((times[len(out)] - t0) / arm.dt, 0.0, 1.0)
            out.append(prev + (cur - prev) * u)
        prev = cur
    return np.array(out)


def sensor_rate():
    return custom(None)[0]["sensor_rate_hz"][0]


def first_crossing(x, p):
    """docs/method.md §2.5: the first sample t with (x_t - p)(x_{t+1} - p) <= 0
    and x_t != x_{t+1} (signs compared, not the product); None if there is
    none or x has a NaN."""
    x = np.asarray(x, dtype=float)
    if np.isnan(x).any():
        return None
    a, b = np.sign(x[:-1] - p), np.sign(x[1:] - p)
    hit = np.flatnonzero((a * b <= 0) & (x[:-1] != x[1:]))
    return int(hit[0]) if len(hit) else None


@dataclasses.dataclass
class Crossing:
    sample: int  # t of the rule; the crossing time is t / rate
    time: float  # interpolated linearly inside [t, t + 1], s
    velocity: np.ndarray  # (q_{t+1} - q_t) * rate, every joint


def crossing(q, rate):
    """The crossing of joint 1 through 0.1 rad and the velocities there."""
    t = first_crossing(q[:, CROSS_JOINT], CROSS_POSITION)
    if t is None:
        return None
    x0, x1 = q[t, CROSS_JOINT], q[t + 1, CROSS_JOINT]
    return Crossing(t, (t + (CROSS_POSITION - x0) / (x1 - x0)) / rate, (q[t + 1] - q[t]) * rate)


@dataclasses.dataclass
class TrackingComparison:
    rms: np.ndarray  # RMS |q - q_ref| per joint
    cross: Crossing  # of q (None: no crossing)
    cross_ref: Crossing  # of q_ref
    failures: list

    def __str__(self):
        s = f"RMS |dq| {self.rms}"
        if self.cross and self.cross_ref:
            s += (f", crossing sample {self.cross.sample} vs {self.cross_ref.sample}"
                  f", time {1e3 * (self.cross.time - self.cross_ref.time):+.3f} ms"
                  f", velocity {self.cross.velocity} vs {self.cross_ref.velocity}"
                  f" (diff {self.cross.velocity - self.cross_ref.velocity})")
        return s + f", disagreements: {self.failures or 'none'}"


def compare_tracking(q, q_ref, rate):
    """Compares executed link angles q with the reference q_ref (the same
    sensor samples), against the tolerances of (b): RMS per joint, the
    crossing of joint 1 through 0.1 rad (sample of the rule and interpolated
    time) and the velocity of every joint there. `failures` lists every
    tolerance exceeded (empty: they agree)."""
    rms = np.sqrt(((q - q_ref) ** 2).mean(axis=0))
    failures = [f"RMS link angle of joint {j + 1}: {rms[j]:.3g} rad >= {TRACK_RMS_TOL[j]}"
                for j in range(NJ) if not rms[j] < TRACK_RMS_TOL[j]]
    c, c_ref = crossing(q, rate), crossing(q_ref, rate)
    if c is None or c_ref is None:
        failures.append(f"crossing: {c} vs {c_ref}")
        return TrackingComparison(rms, c, c_ref, failures)
    if not abs(c.sample - c_ref.sample) <= CROSS_SAMPLE_TOL:
        failures.append(f"crossing sample: {c.sample} vs {c_ref.sample}")
    dt = abs(c.time - c_ref.time)
    if not dt < CROSS_TIME_TOL:
        failures.append(f"interpolated crossing time: {1e3 * dt:.3g} ms >= {1e3 * CROSS_TIME_TOL:.3g} ms")
    dv = np.abs(c.velocity - c_ref.velocity)
    failures += [f"crossing velocity of joint {j + 1}: {dv[j]:.3g} rad/s >= {CROSS_VEL_TOL[j]}"
                 for j in range(NJ) if not dv[j] < CROSS_VEL_TOL[j]]
    return TrackingComparison(rms, c, c_ref, failures)


@pytest.fixture(scope="module")
def track_csv():
    return rust_csv("track")


def mujoco_tracking(rust, adjust=None, rigid=False):
    """MuJoCo's arm (optionally altered) tracking the Rust side's desired
    trajectory, sampled at the Rust side's sensor times."""
    arm = Arm(rigid)
    if adjust:
        adjust(arm.m)
    ctrl = Controller(arm)
    return track_mujoco(arm, ctrl, Desired(sensor_rate(), stack(rust, "qd")), rust["time"])


def test_tracking_agrees(track_csv):
    rate = sensor_rate()
    q_rust, q_des = stack(track_csv, "q"), stack(track_csv, "qd")
    q_mj = mujoco_tracking(track_csv)
    result = compare_tracking(q_mj, q_rust, rate)
    print("tracking, MuJoCo vs Rapier:", result)
    for name, q in (("Rapier", q_rust), ("MuJoCo", q_mj)):
        own = compare_tracking(q, q_des, rate)
        print(f"tracking, {name} vs desired:", own)
    assert not result.failures


# Measured 2026-12-16 against Rapier. Rigid springs: RMS |dq| 0.0021 / 0.0031 /
# 0.0048 / 0.0086 rad, crossing one sample (1.7 ms) early, |dv| 0.028 / 0.053
# / 0.056 / 0.113 rad/s. No rotor inertia: RMS |dq| 0.0012 / 0.0011 / 0.0017 /
# 0.0029 rad, same crossing sample (+0.09 ms), |dv| 0.0024 / 0.022 / 0.063 /
# 0.057 rad/s. Both were inside the former bound of 0.01 rad RMS.
@pytest.mark.parametrize("name, adjust, rigid", [
    ("rigid springs", None, True),
    ("no rotor inertia", no_rotor_inertia, False),
])
def test_tracking_comparison_detects_a_wrong_arm(track_csv, name, adjust, rigid):
    q_mj = mujoco_tracking(track_csv, adjust, rigid)
    result = compare_tracking(q_mj, stack(track_csv, "q"), sensor_rate())
    print(f"tracking, MuJoCo with {name} vs Rapier:", result)
    assert result.failures, f"the tracking comparison does not tell the arm with {name} apart"


def test_tracking_comparison_detects_a_perfect_tracker(track_csv):
    """An arm without any lag, executing the desired trajectory exactly: it
    differs from Rapier by the arm's own tracking error (measured 2026-12-16:
    RMS 0.0043 / 0.0036 / 0.0051 / 0.0095 rad, crossing 7 samples early,
    |dv| 0.035 / 0.047 / 0.057 / 0.122 rad/s), inside the former bound of
    0.01 rad RMS."""
    result = compare_tracking(stack(track_csv, "qd"), stack(track_csv, "q"), sensor_rate())
    print("tracking, desired trajectory vs Rapier:", result)
    assert result.failures, "the tracking comparison does not tell a perfect tracker apart"
