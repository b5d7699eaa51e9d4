"""PILQR's functional core (Chebotar et al., arXiv 1703.03078) against textbook answers.

The LQR checks use the discretised double integrator below (cost ½xᵀx + 0.05u² per step, x0 = [1, 0]): its
finite-horizon Riccati gains and optimal cost, and scipy's discrete algebraic Riccati gain for long horizons.
"""

import numpy as np
import pytest
import scipy.linalg

from lerobot_fold.pilqr import (
    TVLG,
    GMMDynamicsPrior,
    LinearGaussianDynamics,
    QuadraticCost,
    backward_pass,
    expected_cost,
    fit_dynamics,
    forward_pass,
    kl_per_step,
    lqr_flm_step,
    pi2_step,
    pi2_temperature,
    pi2_weights,
)
from lerobot_fold.pilqr.cost import fit_quadratic_cost

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.0], [0.1]])
X0 = np.array([1.0, 0.0])


def textbook(T):
    dyn = LinearGaussianDynamics.linear(A, B, T, X0)
    C = np.tile(np.diag([1.0, 1.0, 0.1]), (T, 1, 1))  # ½xᵀx + 0.05u²
    cost = QuadraticCost(C, np.zeros((T, 3)))
    return dyn, cost, TVLG.initial(T, 2, 1, std=1.0)


def test_riccati_gains_and_optimal_cost():
    dyn, cost, pol = textbook(50)
    res = backward_pass(pol, dyn, cost, np.full(50, 1e-8))
    assert not res.failed
    np.testing.assert_allclose(res.policy.K[0], [[-2.584925, -3.574568]], atol=2e-5)
    np.testing.assert_allclose(res.policy.K[49], 0.0, atol=1e-6)
    assert expected_cost(res.policy, dyn, cost) == pytest.approx(6.912865, abs=1e-4)


def test_long_horizon_gain_equals_dare():
    dyn, cost, pol = textbook(200)
    res = backward_pass(pol, dyn, cost, np.full(200, 1e-8))
    P = scipy.linalg.solve_discrete_are(A, B, np.eye(2), np.array([[0.1]]))
    K_dare = -np.linalg.solve(0.1 + B.T @ P @ B, B.T @ P @ A)
    np.testing.assert_allclose(K_dare, [[-2.585307, -3.574717]], atol=2e-5)
    np.testing.assert_allclose(res.policy.K[0], K_dare, atol=2e-5)


def test_large_eta_returns_old_controller():
    dyn, cost, _ = textbook(20)
    old = TVLG(np.full((20, 1, 2), 0.3), np.full((20, 1), -0.2), np.full((20, 1, 1), 0.5))
    res = backward_pass(old, dyn, cost, np.full(20, 1e15))
    np.testing.assert_allclose(res.policy.K, old.K, atol=1e-9)
    np.testing.assert_allclose(res.policy.k, old.k, atol=1e-9)
    np.testing.assert_allclose(res.policy.cov, old.cov, atol=1e-9)


def test_kl_bound_met_per_step_and_cost_decreases_to_optimum():
    T = 50
    dyn, cost, pol = textbook(T)
    optimum = expected_cost(backward_pass(pol, dyn, cost, np.full(T, 1e-8)).policy, dyn, cost)
    costs = [expected_cost(pol, dyn, cost)]
    for i in range(40):
        new, info = lqr_flm_step(pol, dyn, cost, 0.2)
        assert not info["failed"]
        if i == 0:
            assert info["converged"]
            assert np.all(info["kl"] >= 0.9 * 0.2) and np.all(info["kl"] <= 1.1 * 0.2), info["kl"]
        pol = new
        costs.append(expected_cost(pol, dyn, cost))
    assert np.all(np.diff(costs) <= 1e-9), costs
    assert costs[-1] == pytest.approx(optimum, rel=0.02)
    assert costs[0] > 3 * optimum


def test_zero_cost_model_returns_old_controller():
    dyn, _, _ = textbook(30)
    rng = np.random.default_rng(0)
    old = TVLG(rng.normal(size=(30, 1, 2)) * 0.1, rng.normal(size=(30, 1)), np.full((30, 1, 1), 0.4))
    zero = QuadraticCost(np.zeros((30, 3, 3)), np.zeros((30, 3)))
    new, info = lqr_flm_step(old, dyn, zero, 0.2)
    np.testing.assert_allclose(new.K, old.K, atol=1e-12)
    np.testing.assert_allclose(new.k, old.k, atol=1e-12)
    np.testing.assert_allclose(new.cov, old.cov, atol=1e-12)
    np.testing.assert_allclose(info["kl"], 0.0, atol=1e-12)


def test_kl_formula_matches_monte_carlo():
    rng = np.random.default_rng(1)
    T, dX, dU = 3, 2, 2
    old = TVLG(
        rng.normal(size=(T, dU, dX)), rng.normal(size=(T, dU)), np.tile(np.diag([0.5, 0.8]), (T, 1, 1))
    )
    new = TVLG(
        rng.normal(size=(T, dU, dX)), rng.normal(size=(T, dU)), np.tile(np.diag([0.3, 0.6]), (T, 1, 1))
    )
    dyn = LinearGaussianDynamics(
        np.tile(np.concatenate([np.eye(2), 0.1 * np.eye(2)], 1), (T, 1, 1)),
        np.zeros((T, 2)),
        np.tile(0.01 * np.eye(2), (T, 1, 1)),
        np.array([0.5, -0.3]),
        0.2 * np.eye(2),
    )
    mu, sigma = forward_pass(new, dyn)
    kl = kl_per_step(new, old, mu, sigma)
    # Monte Carlo: E_x[KL of two Gaussians in u] with x ~ the state marginal at step 0.
    xs = rng.multivariate_normal(mu[0, :dX], sigma[0, :dX, :dX], size=200_000)
    us = xs @ new.K[0].T + new.k[0] + rng.multivariate_normal(np.zeros(dU), new.cov[0], size=len(xs))

    def logp(p, x, u):
        d = u - (x @ p.K[0].T + p.k[0])
        return (
            -0.5 * np.einsum("ni,ij,nj->n", d, p.inv_cov[0], d)
            - 0.5 * np.linalg.slogdet(2 * np.pi * p.cov[0])[1]
        )

    mc = np.mean(logp(new, xs, us) - logp(old, xs, us))
    assert kl[0] == pytest.approx(mc, rel=0.02)


@pytest.mark.parametrize("bad_steps", [(0,), (29,), (0, 29)])
def test_non_pd_quu_raises_eta_without_nan(bad_steps):
    T = 30
    dyn, cost, pol = textbook(T)
    C = cost.C.copy()
    for t in bad_steps:
        C[t, 2, 2] = -50.0
    bad = QuadraticCost(C, cost.c)
    res = backward_pass(pol, dyn, bad, np.full(T, 1e-6))
    assert not res.failed
    for t in bad_steps:
        assert res.eta[t] > 1e-6
    assert np.all(np.isfinite(res.policy.K)) and np.all(np.isfinite(res.policy.cov))
    new, info = lqr_flm_step(pol, dyn, bad, 0.2)
    assert np.all(np.isfinite(new.K)) and np.all(np.isfinite(info["kl"]))


def test_pi2_dual_meets_kl_and_scales_linearly():
    rng = np.random.default_rng(2)
    S = rng.normal(size=40) * 3 + 10
    eps = 0.5
    eta = pi2_temperature(S, eps)
    w = pi2_weights(S, eta)
    kl = np.sum(w * np.log(len(S) * w + 1e-300))
    assert kl == pytest.approx(eps, rel=1e-3)
    assert pi2_temperature(7 * S, eps) == pytest.approx(7 * eta, rel=1e-3)


def test_pi2_rejects_collapsing_kl_step_and_nan_costs():
    pol = TVLG.initial(5, 1, 1, 1.0)
    with pytest.raises(ValueError, match="log N"):
        pi2_step(pol, np.zeros((10, 5, 1)), np.ones((10, 5)), kl_step=np.log(10))
    costs = np.ones((10, 5))
    costs[3, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        pi2_step(pol, np.zeros((10, 5, 1)), costs, kl_step=0.5)


def test_pi2_converges_on_static_quadratic():
    rng = np.random.default_rng(3)
    T, target = 4, np.array([1.5, -0.5])
    pol = TVLG.initial(T, 1, 2, std=1.0)
    for _ in range(60):
        noise = rng.normal(size=(30, T, 2))
        U = pol.k[None] + np.einsum("ntj,tji->nti", noise, pol.chol)
        costs = np.sum((U - target) ** 2, axis=-1)
        pol, _ = pi2_step(pol, noise, costs, kl_step=0.5)
    np.testing.assert_allclose(pol.k, np.tile(target, (T, 1)), atol=0.1)


def _linear_rollouts(rng, N, T, A, Bm, noise=0.0):
    dX, dU = Bm.shape
    X = np.zeros((N, T, dX))
    U = rng.normal(size=(N, T, dU))
    X[:, 0] = rng.normal(size=(N, dX))
    for t in range(T - 1):
        X[:, t + 1] = X[:, t] @ A.T + U[:, t] @ Bm.T + noise * rng.normal(size=(N, dX))
    return X, U


def test_noiseless_linear_dynamics_recovered_from_20_rollouts():
    rng = np.random.default_rng(4)
    A3 = np.array([[1.0, 0.1, 0.0], [0.0, 0.95, 0.1], [0.05, 0.0, 0.9]])
    B3 = np.array([[0.0, 0.1], [0.1, 0.0], [0.02, 0.05]])
    X, U = _linear_rollouts(rng, 20, 15, A3, B3)
    dyn = fit_dynamics(X, U, regularization=1e-12)
    for t in range(14):
        np.testing.assert_allclose(dyn.F[t], np.concatenate([A3, B3], 1), atol=1e-5)
        np.testing.assert_allclose(dyn.f[t], 0.0, atol=1e-5)


def test_a_relative_ridge_shrinks_each_coefficient_by_one_plus_its_share():
    """x' = a x + b u from 4 rollouts whose x and u are uncorrelated: a ridge of λ times each entry's
    own variance divides each fitted coefficient by 1 + λ, whatever the units of x and u."""
    a, b, lam = 0.9, 0.3, 0.5
    x0 = np.array([1.0, -1.0, 1.0, -1.0]) * 100.0  # centimetres against an action of ±1
    u0 = np.array([1.0, 1.0, -1.0, -1.0])
    X = np.stack([x0, a * x0 + b * u0], axis=1)[..., None]
    U = np.stack([u0, u0], axis=1)[..., None]
    exact = fit_dynamics(X, U, regularization=0.0)
    shrunk = fit_dynamics(X, U, regularization=0.0, relative_regularization=lam)
    np.testing.assert_allclose(exact.F[0], [[a, b]], atol=1e-12)
    np.testing.assert_allclose(shrunk.F[0], [[a / (1 + lam), b / (1 + lam)]], atol=1e-12)
    from lerobot_fold.pilqr.algorithm import PILQRConfig

    with pytest.raises(ValueError, match="dynamics_ridge"):
        PILQRConfig(dynamics_ridge=-0.1)


def test_gmm_prior_makes_few_rollouts_solvable():
    rng = np.random.default_rng(5)
    dX, dU = 6, 3
    A6 = np.eye(dX) + 0.05 * rng.normal(size=(dX, dX))
    B6 = 0.1 * rng.normal(size=(dX, dU))
    Xp, Up = _linear_rollouts(rng, 40, 20, A6, B6, noise=1e-3)
    prior = GMMDynamicsPrior(max_clusters=4, min_samples_per_cluster=40, seed=0)
    prior.update(Xp, Up)
    X, U = _linear_rollouts(rng, 5, 20, A6, B6, noise=1e-3)  # 5 rollouts < dX + dU + 1
    with_prior = fit_dynamics(X, U, prior)
    without = fit_dynamics(X, U)
    truth = np.concatenate([A6, B6], 1)
    err_prior = np.abs(with_prior.F[:-1] - truth).mean()
    err_none = np.abs(without.F[:-1] - truth).mean()
    assert err_prior < 0.05 and err_prior < 0.5 * err_none


def test_mismatched_shapes_and_nan_rollouts_are_refused():
    dyn, cost, pol = textbook(10)
    with pytest.raises(ValueError, match="mismatched shapes"):
        lqr_flm_step(TVLG.initial(9, 2, 1, 1.0), dyn, cost, 0.2)
    with pytest.raises(ValueError, match="TVLG shapes"):
        TVLG(np.zeros((5, 1, 2)), np.zeros((4, 1)), np.ones((5, 1, 1)))
    X = np.zeros((4, 10, 2))
    X[1, 3, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fit_dynamics(X, np.zeros((4, 10, 1)))


def test_cost_regression_recovers_a_quadratic():
    rng = np.random.default_rng(6)
    X = rng.normal(size=(30, 6, 2))
    U = rng.normal(size=(30, 6, 1))
    costs = 0.5 * (2 * (X[..., 0] - 1) ** 2 + 0.5 * X[..., 1] ** 2 + 0.2 * U[..., 0] ** 2) + 3.0
    model = fit_quadratic_cost(X, U, costs, pool=0)
    np.testing.assert_allclose(model.evaluate(X, U), costs, atol=1e-6)
    np.testing.assert_allclose(
        np.diagonal(model.C, axis1=1, axis2=2), np.tile([2, 0.5, 0.2], (6, 1)), atol=1e-6
    )


def test_tracking_cost_is_zero_on_reference():
    x_ref = np.arange(12.0).reshape(6, 2)
    cost = QuadraticCost.tracking(x_ref, wx=np.array([1.0, 2.0]), wu=np.array([0.5]))
    np.testing.assert_allclose(cost.evaluate(x_ref[None], np.zeros((1, 6, 1))), 0.0, atol=1e-12)
    assert cost.evaluate(x_ref[None] + [1.0, 0.0], np.zeros((1, 6, 1)))[0, 0] == pytest.approx(0.5)


def _policy_rollouts(pol: TVLG, n: int, seed: int):
    """``n`` rollouts of ``pol`` on the double integrator (no process noise): X, U, the ε drawn."""
    rng = np.random.default_rng(seed)
    noise = rng.normal(size=(n, pol.T, pol.dU))
    X, U = np.zeros((n, pol.T, 2)), np.zeros((n, pol.T, 1))
    x = np.tile(X0, (n, 1))
    for t in range(pol.T):
        u = pol.act(t, x, noise[:, t])
        X[:, t], U[:, t] = x, u
        x = x @ A.T + u @ B.T
    return X, U, noise


def test_a_model_far_from_the_true_cost_takes_no_lqr_step_and_pi2_on_the_true_costs():
    """The fitted model's expected cost of the sampled controller against its rollouts' mean: the model is
    exact here, so the step is the paper's PILQR; a cost model that predicts a tenth of the cost (model
    error 0.9) is refused at ``model_trust=0.5``: the gains stay, and the step is PI2's on the true
    costs."""
    from lerobot_fold.pilqr.algorithm import PILQR, PILQRConfig

    T = 20
    _, cost, pol = textbook(T)
    X, U, noise = _policy_rollouts(pol, 20, seed=6)
    costs = cost.evaluate(X, U)
    exact = PILQR(pol.copy(), PILQRConfig(model_trust=0.5, damping=10.0), seed=0)
    info = exact.update(X, U, noise, costs, cost)
    assert info["model_error"] < 0.1 and info["model_trusted"]  # 20 rollouts' mean against E[J]
    paper = PILQR(pol.copy(), PILQRConfig(damping=10.0), seed=0)
    paper.update(X, U, noise, costs, cost)
    np.testing.assert_array_equal(exact.policy.K, paper.policy.K)
    assert np.abs(exact.policy.K).max() > 1e-3  # the LQR step set gains

    tenth = QuadraticCost(0.1 * cost.C, 0.1 * cost.c)
    off = PILQR(pol.copy(), PILQRConfig(model_trust=0.5, damping=10.0), seed=0)
    info = off.update(X, U, noise, costs, tenth)
    assert info["model_error"] > 0.85 and not info["model_trusted"]
    assert "kl_mean" not in info
    np.testing.assert_array_equal(off.policy.K, pol.K)
    pi2_only, _ = pi2_step(pol, noise, costs, 0.5, damping=10.0)
    np.testing.assert_allclose(off.policy.k, pi2_only.k, rtol=1e-12, atol=1e-12)
    taken = PILQR(pol.copy(), PILQRConfig(damping=10.0), seed=0)  # None: the model is always taken
    taken.update(X, U, noise, costs, tenth)
    assert np.abs(taken.policy.K - pol.K).max() > 1e-3


def test_pilqr_fits_its_dynamics_with_the_configured_ridge():
    """``dynamics_ridge`` reaches the fit the LQR step is taken on: 0 is the default's step to the bit,
    a ridge of half each entry's variance gives other gains."""
    from lerobot_fold.pilqr.algorithm import PILQR, PILQRConfig

    _, cost, pol = textbook(20)
    X, U, noise = _policy_rollouts(pol, 20, seed=6)
    costs = cost.evaluate(X, U)
    gains = {}
    for name, config in {
        "default": PILQRConfig(damping=10.0),
        "0": PILQRConfig(damping=10.0, dynamics_ridge=0.0),
        "0.5": PILQRConfig(damping=10.0, dynamics_ridge=0.5),
    }.items():
        learner = PILQR(pol.copy(), config, seed=0)
        learner.update(X, U, noise, costs, cost)
        gains[name] = learner.policy.K
    np.testing.assert_array_equal(gains["0"], gains["default"])
    assert np.abs(gains["0.5"] - gains["0"]).max() > 1e-3
