"""phasemp_rs.Cmaes against an independent numpy implementation of Hansen's
tutorial update (docs/method.md §4.3), whose weights are checked against pycma's."""

import json

import numpy as np
import pytest

import phasemp_rs as pm


def np_parameters(n, lam):
    """The tutorial's Table 1 for n parameters and population lam, positive weights only."""
    mu = lam // 2
    w = np.log((lam + 1) / 2) - np.log(np.arange(1, mu + 1))
    w = w / w.sum()
    mueff = 1 / np.sum(w**2)
    cs = (mueff + 2) / (n + mueff + 5)
    ds = 1 + 2 * max(0.0, np.sqrt((mueff - 1) / (n + 1)) - 1) + cs
    cc = (4 + mueff / n) / (n + 4 + 2 * mueff / n)
    c1 = 2 / ((n + 1.3) ** 2 + mueff)
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((n + 2) ** 2 + mueff))
    chi = np.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n**2))
    return mu, w, mueff, cs, ds, cc, c1, cmu, chi


def np_generation(m, sigma, C, ps, pc, g, x, rewards):
    """One generation from the state before it, the asked samples x and their rewards."""
    n, lam = len(m), len(x)
    mu, w, mueff, cs, ds, cc, c1, cmu, chi = np_parameters(n, lam)
    best = np.argsort(-np.asarray(rewards), kind="stable")[:mu]
    y = (x[best] - m) / sigma
    yw = w @ y
    mean = m + sigma * yw
    d, B = np.linalg.eigh(C)
    ps = (1 - cs) * ps + np.sqrt(cs * (2 - cs) * mueff) * (B @ ((B.T @ yw) / np.sqrt(d)))
    grown = np.linalg.norm(ps) / np.sqrt(1 - (1 - cs) ** (2 * (g + 1)))
    h = 1.0 if grown < (1.4 + 2 / (n + 1)) * chi else 0.0
    pc = (1 - cc) * pc + h * np.sqrt(cc * (2 - cc) * mueff) * yw
    C = (1 - c1 - cmu + c1 * (1 - h) * cc * (2 - cc)) * C + c1 * np.outer(pc, pc) + cmu * (y.T * w) @ y
    sigma = sigma * np.exp(cs / ds * (np.linalg.norm(ps) / chi - 1))
    return mean, sigma, C, ps, pc


def rotated_quadratic(n, seed=0):
    """f(x) = (x - c)^T Q^T D Q (x - c): an ill-conditioned, rotated bowl."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    h = q.T @ np.diag(10.0 ** np.linspace(0, 3, n)) @ q
    c = rng.standard_normal(n)
    return lambda x: np.einsum("ki,ij,kj->k", x - c, h, x - c)


def test_the_reference_weights_are_pycmas_positive_weights():
    cma = pytest.importorskip("cma")
    for lam in [6, 9, 30, 50]:
        _, w, mueff, *_ = np_parameters(10, lam)
        pycma = cma.recombination_weights.RecombinationWeights(lam)
        positive = np.asarray(pycma.positive_weights)
        np.testing.assert_allclose(w, positive / positive.sum(), rtol=1e-12)
        np.testing.assert_allclose(mueff, pycma.mueff, rtol=1e-12)


def test_every_generation_is_the_tutorials_update():
    n, lam = 4, 9
    f = rotated_quadratic(n)
    es = pm.Cmaes(np.full(n, 1.0), [0.5, 1.0, 2.0, 0.25], lam, 7, sigma=0.8)
    for g in range(12):
        m, sigma, C = es.mean, es.sigma, es.cov_matrix
        ps, pc = es.paths
        x = es.ask()
        rewards = 1 / (1 + f(x))
        stats = es.tell(rewards)
        want = np_generation(m, sigma, C, ps, pc, g, x, rewards)
        got = (es.mean, es.sigma, es.cov_matrix, *es.paths)
        for name, a, b in zip(["mean", "sigma", "C", "p_sigma", "p_c"], got, want):
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-13, err_msg=f"generation {g}: {name}")
        assert stats["step_size"] == es.sigma
    np.testing.assert_allclose(es.cov, es.sigma**2 * es.cov_matrix, rtol=1e-15)
    # By now C is far from diagonal: the updates were exercised in full.
    C = es.cov_matrix
    assert np.abs(C - np.diag(np.diag(C))).max() > 0.05 * np.abs(np.diag(C)).max()


def test_samples_are_drawn_from_sigma_squared_c():
    n = 3
    f = rotated_quadratic(n, seed=3)
    es = pm.Cmaes(np.zeros(n), np.ones(n), 4000, 2)
    for _ in range(3):
        es.tell(1 / (1 + f(es.ask())))
    m, sigma, C = es.mean, es.sigma, es.cov_matrix
    x = es.ask()
    # Whitened by numpy's own square root of C, the samples are standard normal.
    d, B = np.linalg.eigh(C)
    z = ((x - m) / sigma) @ B / np.sqrt(d)
    np.testing.assert_allclose(z.mean(axis=0), 0.0, atol=0.06)
    np.testing.assert_allclose(np.cov(z.T), np.eye(n), atol=0.08)


def test_samples_are_projected_and_the_state_resumes_bit_for_bit():
    lower, upper, integer = [0.001, 10.0, 0.001], [np.inf, 10000.0, 1000.0], [False, True, False]
    es = pm.Cmaes([1.0, 500.0, 1.0], [10.0, 1000.0, 0.1], 12, 5, lower, upper, integer)
    f = lambda x: np.exp(-np.abs(x[:, 0] - 3.0) - np.abs(x[:, 1] - 400.0) / 100 - np.abs(x[:, 2] - 1.5))
    for _ in range(4):
        es.tell(f(es.ask()))
    x = es.ask()
    assert np.all(x[:, 0] >= 0.001) and np.all(x[:, 1] == np.round(x[:, 1])) and np.all(x[:, 1] >= 10)
    back = pm.Cmaes.from_state(es.state())
    assert back.state() == es.state()
    np.testing.assert_array_equal(back.ask(), x)
    for opt in (es, back):
        for _ in range(3):
            opt.tell(f(opt.ask()))
    np.testing.assert_array_equal(back.ask(), es.ask())
    assert back.state() == es.state()
    state = json.loads(es.state())
    assert state["iteration"] == 7 and state["samples"] == 12
    state["sigma"] = -1.0
    with pytest.raises(pm.PhasempError, match="sigma"):
        pm.Cmaes.from_state(json.dumps(state))
    with pytest.raises(pm.PhasempError, match="at least 2"):
        pm.Cmaes([0.0], [1.0], 1, 1)


def test_cmaes_meets_the_sec_v_a_target_under_ideal_tracking(putt):
    dt, demo = pm.compress(putt, 480.0, 500)
    mode = pm.MultiPhase(pm.fit(demo), dt=dt)
    target = pm.target_velocity(putt, 1 / 480.0, joint=0, position=0.1, ratio=2.0)
    lower, upper, integer = mode.bounds()
    es = pm.Cmaes(mode.initial_mean(), [10.0] * 8 + [1000.0, 0.1], 50, 1, lower, upper, integer)
    for _ in range(60):
        es.tell(pm.ideal_rewards(mode, es.ask(), target))
    crossing = mode.first_crossing(es.projected_mean(), 0, 0.1)
    assert abs(crossing[2][0] - target[0]) / abs(target[0]) < 0.02


def test_a_cmaes_experiment_is_the_ask_tell_loop_by_hand(tmp_path):
    """optimizer.method = "cmaes" from a config gives the theta of pm.Cmaes driven by hand."""
    from conftest import RATE, synthetic_putt

    q = synthetic_putt()
    pm.save_trajectory(str(tmp_path / "putt.mcap"), np.arange(len(q)) / RATE, q, ["j1", "j2", "j3", "j4"])
    config = tmp_path / "exp.toml"
    config.write_text(
        '[demonstration]\npath = "putt.mcap"\n[optimizer]\nmethod = "cmaes"\niterations = 15\n'
        "samples = 20\nseed = 4\n[optimizer.cmaes]\nsigma = 0.5\n[output]\nfigures = false\n"
    )
    summary = pm.run_experiment(str(config), str(tmp_path / "run"))
    assert summary["method"] == "cmaes" and summary["initialization"]["step_size"] == 0.5
    dt, demo = pm.compress(q, RATE, 500)
    mode = pm.MultiPhase(pm.fit(demo), dt=dt)
    target = pm.target_velocity(q, 1 / RATE, joint=0, position=0.1, ratio=2.0)
    es = pm.Cmaes(mode.initial_mean(), [10.0] * 8 + [1000.0, 0.1], 20, 4, *mode.bounds(), sigma=0.5)
    for _ in range(15):
        es.tell(pm.ideal_rewards(mode, es.ask(), target))
    assert list(summary["optimized"]["theta"].values()) == list(es.projected_mean())
    config.write_text(config.read_text().replace("sigma = 0.5", "sigma = -0.5"))
    with pytest.raises(pm.PhasempError, match=r"exp.toml:\d+:\d+: optimizer.cmaes.sigma: is -0.5"):
        pm.run_experiment(str(config), str(tmp_path / "bad"))
