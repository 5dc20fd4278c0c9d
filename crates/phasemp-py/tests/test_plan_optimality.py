"""The convex plan is the minimizer of its documented program, solved again
here by a different method.

The timing program of docs/method.md §4.1 is written out in numpy from the
text alone: the path's derivatives q'(z), q''(z) from the normalized
Gaussian basis of §2.1 (analytically, checked against finite differences),
the crossing phase z* of the target along the path, the window of held grid
points, and the objective in the scaled squared rate x = b / b_0. Its
minimizer under the bounds (the minimum rate, the speed limits) is found
here by a primal-dual active-set method with exact linear solves (the
library uses Clarabel's interior point; scipy's bounded-variable least
squares gives the same minimizer within 5e-13, but takes seconds), and must
equal the plan's `b`.
The plan's `b` must also satisfy the KKT conditions of the program written
here, and no feasible perturbation of it may lower the objective.

The plans are made with refine_iterations = 0, so the held velocity is the
target itself (the refinement's corrected targets are not public).
"""

import numpy as np
import pytest
from scipy.optimize import brentq

import phasemp_rs as pm
from conftest import RATE, Z

GRID = 201
N, H = 20, 100.0


def basis_derivatives(z, n=N, h=H):
    """psi(z), psi'(z), psi''(z) of the normalized Gaussian basis (docs/method.md
    §2.1-2.2: centers (k-1) Z/(N-1), variance h), each (len(z), n)."""
    z = np.asarray(z, dtype=float)[:, None]
    c = np.linspace(0.0, Z, n)[None, :]
    e = -((z - c) ** 2) / (2 * h)
    g = np.exp(e - e.max(axis=1, keepdims=True))
    g1 = -(z - c) / h * g
    g2 = ((z - c) ** 2 / h**2 - 1 / h) * g
    s, s1, s2 = g.sum(1, keepdims=True), g1.sum(1, keepdims=True), g2.sum(1, keepdims=True)
    psi = g / s
    psi1 = g1 / s - g * s1 / s**2
    psi2 = g2 / s - 2 * g1 * s1 / s**2 - g * s2 / s**2 + 2 * g * s1**2 / s**3
    return psi, psi1, psi2


class Program:
    """The timing program of docs/method.md §4.1 on a grid of `grid` points,
    for one target (joint j through position p at velocity v), amplitude 1."""

    def __init__(self, prim, dt, t0, target, settings):
        self.s = {"min_rate_ratio": 0.1, "accel_weight": 1.0, "rate_weight": 1e-2, "smooth_weight": 1e-5,
                  "duration_weight": 0.0, "hold_steps": 1.5, "speed_limits": None, **settings}
        w = prim.weights
        self.w, self.g = w, settings["grid"]
        self.z = np.linspace(0.0, Z, self.g)
        self.dz = Z / (self.g - 1)
        psi, psi1, psi2 = basis_derivatives(self.z)
        self.q, self.d1, self.d2 = psi @ w, psi1 @ w, psi2 @ w
        self.rate0 = Z / ((t0 - 1) * dt)
        self.b0 = self.rate0**2
        self.tau = self.dz / self.rate0
        self.unit = (t0 - 1) ** 2 * dt**2 / Z
        self.dt = dt
        j, p, v = target
        self.j, self.v = j, v
        # z*: the first crossing of p along the continuous path.
        side = self.q[:, j] - p
        i = np.flatnonzero(np.sign(side[:-1]) * np.sign(side[1:]) <= 0)[0]
        self.z_star = brentq(lambda x: (basis_derivatives([x])[0] @ w)[0, j] - p, self.z[i], self.z[i + 1],
                             xtol=1e-13)
        # The held window: the grid points covering the phases within
        # hold_steps time steps of z* at the target's phase rate v / q_j'(z*).
        slope = (basis_derivatives([self.z_star])[1] @ w)[0, j]
        assert np.sign(slope) == np.sign(v), "the path moves the way the target asks"
        half = self.s["hold_steps"] * dt * abs(v / slope)
        lo = np.flatnonzero(self.z <= self.z_star - half)
        hi = np.flatnonzero(self.z >= self.z_star + half)
        first = lo[-1] if len(lo) else 0
        last = hi[0] if len(hi) else self.g - 1
        self.held = np.zeros(self.g, dtype=bool)
        self.held[first:last + 1] = True
        self.x_held = (v / self.d1[self.held, j]) ** 2 / self.b0
        # Bounds on x: the minimum rate, and each speed limit q_d'^2 b <= vmax_d^2.
        self.lower = np.full(self.g, self.s["min_rate_ratio"] ** 2)
        self.upper = np.full(self.g, np.inf)
        for d, vmax in enumerate(self.s["speed_limits"] or []):
            with np.errstate(divide="ignore"):
                self.upper = np.minimum(self.upper, vmax**2 / (self.b0 * self.d1[:, d] ** 2))

    def residuals(self):
        """The objective as ||A x - c||^2 + const: every term of §4.1 is a
        weighted square, the duration term completed into the rate term's
        square (rw (x-1)^2 - dw x / 2 = rw (x - 1 - dw / (4 rw))^2 + const)."""
        s, g, b0, dz = self.s, self.g, self.b0, self.dz
        rows, rhs = [], []
        rw, dw = s["rate_weight"] * self.tau, s["duration_weight"] * self.tau
        rows.append(np.sqrt(rw) * np.eye(g))
        rhs.append(np.sqrt(rw) * np.full(g, 1.0 + dw / (4 * rw)))
        # zddot_i = (b_{i+1} - b_i) / (2 dz), in units of the original movement.
        diff = (np.eye(g, k=1) - np.eye(g))[:-1] / (2 * dz)
        ws = np.sqrt(s["smooth_weight"] * self.tau)
        rows.append(ws * self.unit * b0 * diff)
        rhs.append(np.zeros(g - 1))
        # a_i - q''(z_i) b_0 with a_i = q''(z_i) b_i + q'(z_i) (b_{i+1} - b_i) / (2 dz).
        wa = np.sqrt(s["accel_weight"] * self.tau)
        for d in range(self.w.shape[1]):
            a = b0 * (self.d2[:-1, d, None] * np.eye(g)[:-1] + self.d1[:-1, d, None] * diff)
            rows.append(wa * a)
            rhs.append(wa * b0 * self.d2[:-1, d])
        return np.vstack(rows), np.concatenate(rhs)

    def value(self, x):
        """The objective of §4.1 term by term (not through `residuals`)."""
        s, b = self.s, x * self.b0
        zddot = np.diff(b) / (2 * self.dz)
        accel = self.d2[:-1] * b[:-1, None] + self.d1[:-1] * zddot[:, None]
        return self.tau * (
            s["rate_weight"] * ((x - 1) ** 2).sum()
            + s["duration_weight"] * ((1 - x) / 2).sum()
            + s["smooth_weight"] * ((zddot * self.unit) ** 2).sum()
            + s["accel_weight"] * ((accel - self.d2[:-1] * self.b0) ** 2).sum()
        )

    def solve(self):
        """The minimizer, by a primal-dual active-set method (exact linear
        solves; the library uses Clarabel's interior point) on the normal
        equations over the points not held: guess which bounds are active
        from the last solution and its multipliers, fix those points on
        their bounds, solve for the others, repeat until the guess holds."""
        a, c = self.residuals()
        free = ~self.held
        c = c - a[:, self.held] @ self.x_held
        a = a[:, free]
        q, p = a.T @ a, a.T @ c
        lower, upper = self.lower[free], self.upper[free]
        k = np.mean(np.diag(q))
        x, mu = np.clip(np.linalg.solve(q, p), lower, upper), np.zeros(len(p))
        sets = None
        for _ in range(100):
            at_lower = mu + k * (lower - x) > 0
            at_upper = mu + k * (upper - x) < 0
            if sets is not None and (sets[0] == at_lower).all() and (sets[1] == at_upper).all():
                break
            sets = (at_lower, at_upper)
            inner = ~(at_lower | at_upper)
            x = np.where(at_lower, lower, np.where(at_upper, upper, 0.0))
            x[inner] = np.linalg.solve(q[np.ix_(inner, inner)], p[inner] - q[np.ix_(inner, ~inner)] @ x[~inner])
            mu = q @ x - p
            mu[inner] = 0.0
        else:
            raise AssertionError("the active-set iteration did not settle")
        out = np.empty(self.g)
        out[self.held], out[free] = self.x_held, x
        return out


@pytest.fixture(scope="module")
def putt_setup(putt):
    dt, tau = pm.compress(putt, RATE, 500)
    prim = pm.fit(tau, n=N, variance=H)
    original = prim.trajectory(pm.uniform_phase(500))
    target = pm.target_velocity(original, dt, 0, 0.1, 2.0)
    return dt, prim, (0, 0.1, target[0])


def test_the_path_derivatives_are_those_of_the_basis(putt_setup):
    """The analytic psi', psi'' above against central differences of psi."""
    z, e = np.linspace(0.0, Z, 57), 1e-4
    psi, psi1, psi2 = basis_derivatives(z)
    plus, minus = basis_derivatives(z + e)[0], basis_derivatives(z - e)[0]
    np.testing.assert_allclose(psi1, (plus - minus) / (2 * e), atol=1e-9)
    np.testing.assert_allclose(psi2, (plus - 2 * psi + minus) / e**2, atol=1e-5)
    _, prim, _ = putt_setup
    np.testing.assert_allclose(psi @ prim.weights, prim.trajectory(z), atol=1e-9)


def planned(setup, **settings):
    dt, prim, target = setup
    settings = {"grid": GRID, "refine_iterations": 0, **settings}
    p = pm.plan(prim, dt, [target], settings)
    program = Program(prim, dt, 500, target, settings)
    np.testing.assert_allclose(p["z_grid"], program.z, atol=1e-12)
    return p["b"] / program.b0, program


def kkt_residual(program, x):
    """Largest KKT residual at the points not held, relative to the largest
    gradient term. The only constraints of such a point are its bounds, so
    the gradient g_i must be a multiplier >= 0 of an active lower bound,
    minus one of an active upper bound, or 0. An interior-point solution sits
    a little inside its active bounds, so each bound's complementarity is
    weighed by its relative slack: the residual is the smaller of
    max(0, -g) + max(0, g) s_lower and max(0, g) + max(0, -g) s_upper,
    with s_lower = 1 - lower / x and s_upper = 1 - x / upper in [0, 1]
    (far from both bounds, |g|). Also returns how many points are within
    1e-6 of each bound."""
    a, c = program.residuals()
    r = a @ x - c
    grad = 2 * a.T @ r
    # The largest term of the gradient, the scale its cancellation is measured against.
    scale = (2 * np.abs(a.T) @ np.abs(r)).max()
    g = grad / scale
    free = ~program.held
    s_lower = 1 - program.lower / x
    s_upper = 1 - x / program.upper
    assert (s_lower[free] >= -1e-9).all() and (s_upper[free] >= -1e-9).all(), "x is infeasible"
    s_lower, s_upper = np.clip(s_lower, 0, 1), np.clip(s_upper, 0, 1)
    lower = np.maximum(-g, 0) + np.maximum(g, 0) * s_lower
    upper = np.maximum(g, 0) + np.maximum(-g, 0) * s_upper
    res = np.minimum(lower, upper)
    return res[free].max(), (s_lower[free] < 1e-6).sum(), (s_upper[free] < 1e-6).sum()


def largest_decrease(program, x, rng, count=300):
    """Largest relative decrease of the objective over random feasible
    perturbations: smooth bumps and random vectors, zero on the held points,
    scaled into the bounds."""
    f0 = program.value(x)
    worst = -np.inf
    free = ~program.held
    idx = np.arange(program.g)
    for k in range(count):
        if k % 2:
            c, width = rng.integers(0, program.g), rng.integers(2, 30)
            d = np.clip(1 - ((idx - c) / width) ** 2, 0, None)
        else:
            d = rng.standard_normal(program.g)
        d[~free] = 0.0
        for eps in (1e-3, -1e-3, 1e-6, -1e-6):
            y = np.clip(x + eps * d * np.maximum(x, 1e-3), program.lower, program.upper)
            y[program.held] = x[program.held]
            worst = max(worst, (f0 - program.value(y)) / f0)
    return worst


def test_the_plan_is_the_minimizer_of_its_documented_program(putt_setup):
    x_plan, program = planned(putt_setup)
    x_ref = program.solve()
    held = program.held.sum()
    assert held >= 3
    # The held values are the target itself (no refinement).
    # (Measured within 8e-12 relative, Clarabel's equality tolerance.)
    np.testing.assert_allclose(x_plan[program.held], program.x_held, rtol=5e-11)
    diff = np.abs(x_plan - x_ref).max()
    kkt, at_lower, at_upper = kkt_residual(program, x_plan)
    decrease = largest_decrease(program, x_plan, np.random.default_rng(7))
    gap = (program.value(x_plan) - program.value(x_ref)) / program.value(x_ref)
    print(f"plan vs active set: max |dx| {diff:.2e} (x from {x_ref.min():.3f} to {x_ref.max():.3f}), "
          f"objective gap {gap:.2e}, KKT {kkt:.2e}, held {held}, at bounds {at_lower}/{at_upper}, "
          f"largest decrease {decrease:.2e}")
    # Measured: max |dx| 2.0e-8 (the active-set solution's own KKT residual
    # is 6e-16: the difference is Clarabel's tolerance), objective gap -2.0e-11
    # (the plan meets its equalities to 8e-12 only), KKT 5.6e-12, no
    # decrease beyond -7e-16 (rounding). The tolerances are ~5 times those.
    assert diff < 1e-7
    assert abs(gap) < 1e-10
    assert kkt < 3e-11
    assert decrease < 1e-14


def test_with_a_duration_term_and_a_speed_limit_the_plan_is_still_the_minimizer(putt_setup):
    """The duration term pulls the timing faster (about 2.6 times the original
    peak speeds of joints 2-4 without limits) until speed limits of 1.8 times
    those peaks hold it over stretches of the path: upper bounds are active."""
    dt, prim, target = putt_setup
    original = prim.trajectory(pm.uniform_phase(500))
    peaks = np.abs(np.diff(original, axis=0)).max(axis=0) / dt
    limits = [10.0, *(1.8 * peaks[1:])]
    x_plan, program = planned(putt_setup, duration_weight=0.3, speed_limits=limits)
    x_ref = program.solve()
    diff = np.abs(x_plan - x_ref).max()
    kkt, at_lower, at_upper = kkt_residual(program, x_ref)
    kkt, _, _ = kkt_residual(program, x_plan)
    decrease = largest_decrease(program, x_plan, np.random.default_rng(8))
    gap = (program.value(x_plan) - program.value(x_ref)) / program.value(x_ref)
    print(f"limited plan vs active set: max |dx| {diff:.2e}, objective gap {gap:.2e}, KKT {kkt:.2e}, "
          f"at bounds {at_lower}/{at_upper}, largest decrease {decrease:.2e}")
    assert at_upper >= 5, "the speed limits bite"
    # Measured: the active set puts 8 points on a limit; the plan sits inside
    # them (max |dx| 4.4e-6; the active-set solution's KKT residual is 5e-16), objective
    # gap 2.4e-10, KKT 1.1e-10 with the slacks, largest decrease 2.0e-10
    # (moving onto the limits). The tolerances are ~4-5 times those.
    assert diff < 2e-5
    assert abs(gap) < 1e-9
    assert kkt < 5e-10
    assert decrease < 1e-9
