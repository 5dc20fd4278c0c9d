"""Movement primitives with multiple phase parameters (phasemp), for Python.

Joint indices are 0-based; arrays are float64 with time along axis 0.
Every error raises PhasempError (a ValueError) with the library's message.
"""

from typing import Any, Callable, Dict, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
Array = npt.NDArray[np.float64]

__version__: str

class PhasempError(ValueError):
    """An error reported by phasemp (bad input or a failed run)."""

def phase(alpha: ArrayLike, T: int, dt: float, k_phi: float = 1.0) -> Array:
    """The multi-parameter phase z_1..z_T (0 to 100): zdot = Phi alpha, Euler, normalized. Shape (T,)."""

def uniform_phase(T: int) -> Array:
    """The uniform phase 100 (t-1)/(T-1), t = 1..T. Shape (T,)."""

def shape_basis(z: ArrayLike, n: int = 20, variance: float = 100.0) -> Array:
    """Normalized Gaussian shape basis Psi at phases z: shape (len(z), n)."""

def phase_rate_basis(T: int, m: int = 9, k_phi: float = 1.0) -> Array:
    """Normalized Gaussian phase-rate basis Phi at time steps 1..T-1: shape (T-1, m)."""

class Primitive:
    """A fitted movement primitive: shape weights over the shape basis."""

    @property
    def weights(self) -> Array:
        """Shape weights, (n, D)."""
    @property
    def joints(self) -> int: ...
    @property
    def samples(self) -> int:
        """Samples of the demonstration it was fitted to (T0)."""
    @property
    def rank(self) -> int:
        """Numerical rank of the least-squares fit."""
    @property
    def rms_residual(self) -> float: ...
    def trajectory(self, z: ArrayLike, lam: float = 1.0) -> Array:
        """lam * Psi(z) w: shape (len(z), D)."""

def fit(
    trajectory: ArrayLike,
    settings: Optional[dict] = None,
    *,
    n: int = 20,
    variance: float = 100.0,
    ridge: float = 0.0,
) -> Primitive:
    """Least-squares shape weights of a trajectory (T, D) on its uniform phase.

    The settings are the keys of a config's [primitive] section, as the dict `settings` or
    as keyword arguments (not both for one key); an unknown key raises PhasempError naming it."""

def first_crossing(
    trajectory: ArrayLike, dt: float, joint: int = 0, position: float = 0.1
) -> Optional[Tuple[int, float, Array]]:
    """None, or (index, time = index * dt, velocity of every joint) at the first crossing."""

def nth_crossing(
    trajectory: ArrayLike, dt: float, joint: int = 0, position: float = 0.1, n: int = 1
) -> Optional[Tuple[int, float, Array]]:
    """As first_crossing, at the n-th crossing (from 1): after a crossing the count resumes at the
    first sample not exactly at the position."""

def reward(velocity: ArrayLike, target: ArrayLike, beta: float = 10.0) -> float:
    """exp(-beta ||velocity - target||)."""

def target_velocity(
    trajectory: ArrayLike,
    dt: float,
    joint: int = 0,
    position: float = 0.1,
    ratio: float = 2.0,
    *,
    crossing: int = 1,
) -> Array:
    """The paper's target: `joint` at ratio x its original crossing velocity, the others unchanged,
    at the crossing-th crossing of `position` (from 1)."""

def resample(times: ArrayLike, values: ArrayLike, new_times: ArrayLike) -> Array:
    """Natural cubic spline through (times, values), values (n,) or (n, D), at new_times."""

def compress(recording: ArrayLike, rate: float, T0: int = 500) -> Tuple[float, Array]:
    """A recording (n, D) at `rate` Hz resampled to T0 samples: (dt, positions)."""

def decompress(positions: ArrayLike, dt: float, rate: float) -> Array:
    """T samples at step dt resampled to `rate` Hz over [0, (T-1) dt]."""

class Mode:
    """What theta means: parameters -> trajectory at the fixed step dt."""

    @property
    def names(self) -> list[str]: ...
    @property
    def dt(self) -> float: ...
    def initial_mean(self) -> Array:
        """The theta that reproduces the demonstration (the paper's mu_0)."""
    def bounds(self) -> Tuple[Array, Array, list[bool]]:
        """(lower, upper, integer) of the feasible set."""
    def phase(self, theta: ArrayLike) -> Array: ...
    def trajectory(self, theta: ArrayLike) -> Array: ...
    def first_crossing(
        self, theta: ArrayLike, joint: int = 0, position: float = 0.1
    ) -> Optional[Tuple[int, float, Array]]: ...
    def nth_crossing(
        self, theta: ArrayLike, joint: int = 0, position: float = 0.1, n: int = 1
    ) -> Optional[Tuple[int, float, Array]]: ...

class MultiPhase(Mode):
    """theta = [alpha_2..alpha_m, T, lambda], alpha_1 = 1 (the paper's mode).

    The settings are the keys of a config's [phase] section (t_min None: max(m + 1, 10);
    t_max None: 20 T0; amplitude "zero" is the paper's lambda Psi(z) w, "start" scales the
    movement about its start pose; amplitude_joints: the 1-based joints lambda scales, [] for
    all), as the dict `settings` or as keyword arguments; an unknown key raises PhasempError
    naming it."""

    def __init__(
        self,
        primitive: Primitive,
        settings: Optional[dict] = None,
        *,
        dt: float,
        m: int = 9,
        k_phi: float = 1.0,
        alpha_min: float = 1e-3,
        t_min: Optional[int] = None,
        t_max: Optional[int] = None,
        lambda_min: float = 1e-3,
        lambda_max: float = 1e3,
        amplitude: Literal["zero", "start"] = "zero",
        amplitude_joints: Sequence[int] = (),
    ) -> None: ...

class UniformPhase(Mode):
    """theta = [T]: the uniform-phase baseline. Settings t_min (None: 10) and t_max
    (None: 20 T0), as the dict `settings` or as keyword arguments."""

    def __init__(
        self,
        primitive: Primitive,
        settings: Optional[dict] = None,
        *,
        dt: float,
        t_min: Optional[int] = None,
        t_max: Optional[int] = None,
    ) -> None: ...

class ShapeOnly(Mode):
    """theta = every shape weight, joint by joint: the shape-only baseline."""

    def __init__(self, primitive: Primitive, *, dt: float) -> None: ...

class MultiPhaseShape(Mode):
    """Shape with phase: theta = [alpha_2..alpha_m, T, lambda, d_1,j..d_K,j for each chosen
    joint j]. `phase` holds MultiPhase's settings ([phase]), `shape` the shape offset's
    ([shape]: joints, 1-based, [] for every joint; functions = 5; bound = 0.05 rad). The
    offset sum_k (phi_k(z) - phi_k(0)) d_k,j keeps the start pose and moves a joint by at
    most 2 * bound."""

    def __init__(
        self, primitive: Primitive, *, dt: float, phase: Optional[dict] = None, shape: Optional[dict] = None
    ) -> None: ...

def ideal_reward(
    mode: Mode,
    theta: ArrayLike,
    target: Optional[ArrayLike] = None,
    joint: int = 0,
    position: float = 0.1,
    beta: float = 10.0,
    *,
    crossing: int = 1,
    targets: Optional[Sequence[tuple]] = None,
) -> float:
    """Reward of one theta under ideal tracking (0 if it misses a crossing). One target:
    target (every joint's velocity) at joint's crossing-th crossing of position (from 1).
    Several: targets, a list of (joint, position, velocity[, crossing]), rewarded by
    exp(-beta sqrt(sum of every target's squared velocity error))."""

def ideal_rewards(
    mode: Mode,
    thetas: ArrayLike,
    target: Optional[ArrayLike] = None,
    joint: int = 0,
    position: float = 0.1,
    beta: float = 10.0,
    *,
    crossing: int = 1,
    targets: Optional[Sequence[tuple]] = None,
) -> Array:
    """Rewards of every row of thetas, in parallel without the GIL; targets as ideal_reward."""

class Optimizer:
    """What Rwr and Cmaes share (their base class): ask/tell, the mean, the samples' covariance, the state."""

    def ask(self) -> Array:
        """Projected samples of this iteration, (samples, P); the same until tell()."""
    def tell(self, rewards: ArrayLike, mean_reward: Optional[float] = None) -> dict[str, Union[int, float, bool, None]]:
        """Update with one reward (finite, >= 0, higher is better) per sample; returns the
        iteration's statistics (step_size: CMA-ES's new sigma)."""
    @property
    def mean(self) -> Array: ...
    @property
    def cov(self) -> Array:
        """The samples' covariance: RWR's Sigma, CMA-ES's sigma^2 C."""
    @property
    def iteration(self) -> int: ...
    @property
    def best(self) -> Optional[Tuple[Array, float, int]]: ...
    def projected_mean(self) -> Array: ...
    def state(self) -> str: ...

class Rwr(Optimizer):
    """Reward-weighted regression with ask/tell; state() / from_state() resume bit-identically."""

    def __init__(
        self,
        mean: ArrayLike,
        cov_diag: ArrayLike,
        samples: int,
        seed: int,
        lower: Optional[ArrayLike] = None,
        upper: Optional[ArrayLike] = None,
        integer: Optional[Sequence[bool]] = None,
        min_variance: float = 0.0,
    ) -> None: ...
    @staticmethod
    def from_state(state: str) -> "Rwr": ...

class Cmaes(Optimizer):
    """CMA-ES over N(mean, sigma^2 C), ranked by reward, with the ask/tell, bounds and state of Rwr.

    cov_diag is the diagonal of the initial C, sigma the initial step size: the first samples
    have covariance sigma^2 diag(cov_diag), as Rwr's with the same cov_diag at sigma = 1.
    """

    def __init__(
        self,
        mean: ArrayLike,
        cov_diag: ArrayLike,
        samples: int,
        seed: int,
        lower: Optional[ArrayLike] = None,
        upper: Optional[ArrayLike] = None,
        integer: Optional[Sequence[bool]] = None,
        sigma: float = 1.0,
    ) -> None: ...
    @property
    def cov_matrix(self) -> Array:
        """The covariance matrix C."""
    @property
    def sigma(self) -> float: ...
    @property
    def paths(self) -> Tuple[Array, Array]:
        """The evolution paths (p_sigma, p_c)."""
    @staticmethod
    def from_state(state: str) -> "Cmaes": ...

class Preset:
    """One experiment of the paper: the multi-phase mode's initial variances and the budget."""

    @property
    def alpha_variance(self) -> float: ...
    @property
    def t_variance(self) -> float:
        """Initial variance of T, in steps^2."""
    @property
    def lambda_variance(self) -> float: ...
    @property
    def iterations(self) -> int: ...
    @property
    def samples(self) -> int: ...
    def variance(self, m: int = 9) -> Array:
        """The initial covariance diagonal [alpha_2..alpha_m, T, lambda]."""

SEC_V_A: Preset
"""Sec. V-A, ideal tracking: variances 10 (alpha), 1000 (T), 0.1 (lambda); 100 x 50."""
SEC_V_B: Preset
"""Sec. V-B, on the arm: variances 10 (alpha), 50000 (T), 0.25 (lambda); 20 x 30."""

def load_trajectory(path: str, topic: str = "/joint_states") -> Tuple[Array, Array, list[str]]:
    """Read a .mcap (sensor_msgs/msg/JointState on `topic`) or .csv trajectory: (times, positions, names)."""

def save_trajectory(
    path: str, times: ArrayLike, positions: ArrayLike, names: Sequence[str], topic: str = "/joint_states"
) -> None:
    """Write a .mcap or .csv trajectory atomically (the file appears whole or not at all)."""

class Arm:
    """The simulated elastic 4-joint arm of a model file (default: the shipped data/biorob.xml)."""

    def __init__(self, model_path: Optional[str] = None) -> None: ...
    def track(self, q_des: ArrayLike, rate: float) -> dict[str, Union[Array, float, bool]]:
        """Track desired link angles (T, 4) given at `rate` Hz from rest at their first pose.
        Returns time (n,), link, motor, torque, desired (n, 4) at 480 Hz, rate, and flagged."""

class Putt:
    """The golf task on the simulated arm (docs/arm.md §5), set up by the `putt` plant's code: a
    ball where the putter's face meets it when `joint` (1-based) passes `position` for the
    `crossing`-th time in `reference` (link angles (T, 4) at `rate` Hz), a hole `hole_distance` m
    along the face's normal. `options` are the plant's [rollout.options] (hole_distance,
    stimpmeter, length, width, max_roll_time), with its defaults."""

    def __init__(
        self,
        reference: ArrayLike,
        rate: float,
        joint: int = 1,
        position: float = 0.1,
        crossing: int = 1,
        model_path: Optional[str] = None,
        *,
        hole_distance: float = 2.0,
        stimpmeter: float = 3.05,
        length: float = 8.0,
        width: float = 4.0,
        max_roll_time: float = 10.0,
    ) -> None: ...
    @staticmethod
    def from_config(path: str) -> Tuple["Putt", np.ndarray, float]:
        """The putt a run of the config `path` plays (its `putt` plant's), the config's original
        movement (mu_0) as the desired link angles (T, 4) the plant gives the arm, and their rate
        in Hz."""
    @property
    def options(self) -> dict[str, float]:
        """The green's settings (the plant's [rollout.options])."""
    @property
    def layout(self) -> dict[str, Any]:
        """ball (x, y, z), direction (unit, horizontal), hole (x, y), impact_time, head_speed."""
    def aimed_along(self, q_des: ArrayLike, rate: float) -> "Putt":
        """This putt with the hole on the line executing q_des sends the ball along."""
    def execute(
        self, q_des: ArrayLike, rate: float, beta_distance: float = 2.0, whole_movement: bool = False
    ) -> dict[str, Any]:
        """Execute desired link angles (T, 4) at `rate` Hz with the ball on the green. Returns end,
        holed, final_distance, aim_error, launch_speed, impact_time, reward, ball (n, 4: t, x, y, z),
        time, link, torque, positive_work and torque_squared (per joint), flagged."""

class Throw:
    """The throwing task on the simulated arm (docs/arm.md §6): the ball leaves the club's end
    when `joint` (1-based) passes `position` (its `crossing`-th crossing) and flies onto a floor at
    `floor_height` m; `aimed_along` places the target. Set up by the `throw` plant's code;
    `options` are its [rollout.options] (target_distance, lateral_offset, floor_height,
    max_flight_time), with its defaults."""

    def __init__(
        self,
        joint: int = 1,
        position: float = 0.1,
        crossing: int = 1,
        model_path: Optional[str] = None,
        *,
        target_distance: float = 0.4,
        lateral_offset: float = 0.0,
        floor_height: float = -1.0,
        max_flight_time: float = 3.0,
    ) -> None: ...
    @staticmethod
    def from_config(path: str) -> Tuple["Throw", np.ndarray, float]:
        """The throw a run of the config `path` plays (its `throw` plant's), the config's original
        movement (mu_0) as the desired link angles (T, 4) the plant gives the arm, and their rate
        in Hz."""
    @property
    def options(self) -> dict[str, float]:
        """The plant's [rollout.options] of this throw."""
    @property
    def layout(self) -> dict[str, Any]:
        """origin (x, y, z: the release the target is measured from), direction (unit,
        horizontal), target (x, y)."""
    @property
    def landing_height(self) -> float:
        """The height of the ball's centre when it lands: the floor's plus the ball's radius, m."""
    def aimed_along(
        self, q_des: ArrayLike, rate: float, distance: Optional[float] = None, lateral: Optional[float] = None
    ) -> "Throw":
        """This throw with the target `distance` m (default: options' target_distance) along the
        direction executing q_des releases the ball in, `lateral` m (default: lateral_offset) to
        its left."""
    def launch(
        self, position: Sequence[float], velocity: Sequence[float], beta_distance: float = 2.0
    ) -> dict[str, Any]:
        """The ball's flight from `position` at `velocity` without the arm, in a throw's world.
        Returns end, landed, release, landing, landing_time, distance, reward, flight (n, 4)."""
    def execute(
        self, q_des: ArrayLike, rate: float, beta_distance: float = 2.0, whole_movement: bool = False
    ) -> dict[str, Any]:
        """Execute desired link angles (T, 4) at `rate` Hz with the ball on the club. Returns end,
        landed, release (time, position, velocity, or None), landing, landing_time, distance,
        reward, flight (n, 4: t, x, y, z), time, link, torque, positive_work and torque_squared
        (per joint), flagged."""

def run_experiment(
    config_path: str,
    out_dir: str,
    threads: Optional[int] = None,
    force: bool = False,
    plants: Optional[Dict[str, Callable[[np.ndarray, float], Any]]] = None,
) -> dict:
    """Run a TOML experiment into out_dir as `phasemp optimize` does (without the figures:
    `phasemp report DIR` draws them); returns the summary.json content.

    plants: extra plant kinds for `rollout.kind`, each a callable that gets the desired
    trajectory (positions (T, D), step dt in s) and returns what was executed: positions
    (n, D) at the same step, or (positions, step). It must be pure (the same input gives the
    same output) and is called from several threads, one call at a time under the GIL; an
    exception makes that rollout "failed" (reward 0) and fails the run if it happens when
    the optimum is executed for the outputs."""

def plan(
    primitive: Primitive,
    dt: float,
    targets: Sequence[
        Union[Tuple[int, float, Union[float, ArrayLike]], Tuple[int, float, Union[float, ArrayLike], int]]
    ],
    settings: Optional[dict] = None,
    *,
    lam: float = 1.0,
    mode: Optional[dict] = None,
    grid: int = 1001,
    min_rate_ratio: float = 0.1,
    speed_limits: Optional[Sequence[float]] = None,
    accel_limits: Optional[Sequence[float]] = None,
    accel_weight: float = 1.0,
    rate_weight: float = 1e-2,
    smooth_weight: float = 1e-5,
    duration_weight: float = 0.0,
    hold_steps: float = 1.5,
    refine_iterations: int = 6,
    refine_tolerance: float = 1e-4,
    fit_steps_range: float = 0.1,
) -> dict:
    """Convex phase planning: the timing that meets (joint, position, velocity) targets under
    ideal tracking, and its fit to [alpha_2..alpha_M, T, lambda] ("theta").

    The plan constrains only each target joint's own velocity (the path sets the others'):
    velocity is that scalar, or every joint's velocity (as target_velocity() returns) of which
    the joint's entry is read. A scalar v stands for v at the joint and 0 elsewhere (entries
    that change nothing but must be finite, so not NaN). A fourth entry says which crossing of
    the position is meant (from 1, default the first). lam: the path's amplitude; mode: the
    multi-phase mode the plan is fitted to, keys of a config's [phase] section (default the
    paper's). The plan's settings are the keys of a config's [plan] section, as the dict
    `settings` or as keyword arguments. Unknown keys raise PhasempError naming them."""

class WarmStart:
    """A warm start for Rwr from the convex plan of velocity targets, corrected on the plant.

    The plan's amplitude lambda and the velocity it asks of the target joint
    (ratio x target) are corrected by Levenberg-Marquardt on the crossing
    velocities the plant measures (three rollouts a round: the trial and its
    two forward-difference neighbours); then one batch of P rollouts, each
    stepping one parameter, measures the sensitivities s_i = ||dv/dtheta_i||
    and sets the initial covariance diagonal to
    min((velocity_spread / s_i)^2, max_variance_i).

    target: (joint, position, velocity), joint 0-based, velocity the target
    crossing velocity of every joint (as target_velocity() returns); or a list
    of such tuples, several targets: then lambda and each target's ratio are
    corrected on every target's crossing velocity, stacked (tell() takes rows
    of K x D entries, K + 2 rollouts a round).
    The warm start's settings are the keys of a config's [warm_start] section, as the dict
    `settings` or as keyword arguments. plan_settings: the keys of [plan], as plan() takes
    them; mode: the keys of [phase], the multi-phase mode of theta (default the paper's);
    lam: the starting amplitude. Unknown keys raise PhasempError naming them.
    """

    def __init__(
        self,
        primitive: Primitive,
        dt: float,
        target: Union[
            Tuple[int, float, ArrayLike],
            Tuple[int, float, ArrayLike, int],
            Sequence[Union[Tuple[int, float, ArrayLike], Tuple[int, float, ArrayLike, int]]],
        ],
        settings: Optional[dict] = None,
        *,
        plan_settings: Optional[dict] = None,
        mode: Optional[dict] = None,
        lam: float = 1.0,
        max_rounds: int = 8,
        tolerance: float = 1e-3,
        lambda_step: float = 0.02,
        ratio_step: float = 0.01,
        max_lambda_change: float = 0.3,
        max_ratio_change: float = 0.25,
        velocity_spread: float = 0.01,
        sensitivity_step: float = 0.01,
        max_variance: Optional[Sequence[float]] = None,
    ) -> None: ...
    def ask(self) -> Array:
        """Thetas to execute next, (n, P); the same until tell(); (0, P) once done."""
    def tell(self, velocities: ArrayLike) -> None:
        """The crossing velocity each asked theta measured, (n, D), in order; a row with a NaN
        (any non-finite entry) where the target joint did not cross."""
    @property
    def done(self) -> bool: ...
    @property
    def rollouts(self) -> int:
        """Rollouts told so far."""
    @property
    def result(self) -> Optional[dict]:
        """None until done; then theta and variance (the initial mean and covariance diagonal
        for Rwr), sensitivity, lambda, ratio (the first target's), later_ratios (the other
        targets', empty for one), velocity (theta's crossing velocity on the plant, every
        target's stacked), error (||velocity - target||), rollouts, and rounds (dicts of
        lambda, ratio, later_ratios, error or None, accepted, rollouts: 0 where no plan could
        be made)."""
    def reward(self, beta: float = 10.0) -> float:
        """exp(-beta error): the result theta's reward on the plant (raises until done)."""
    def state(self) -> str:
        """What the warm start was told so far, as JSON (a checkpoint)."""
    def replay(self, state: str) -> None:
        """Restore state() on this fresh WarmStart built the same way, bit for bit, without a rollout."""
