"""LQR-FLM: the model-based TVLG update under one KL bound per time step (Chebotar et al. 2017, arXiv
1703.03078)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.dynamics import LinearGaussianDynamics
from lerobot_fold.pilqr.tvlg import TVLG, symmetrize
from lerobot_fold.utils.validation import require_integer, require_positive

ETA_MIN, ETA_MAX = 1e-8, 1e16


def check_shapes(policy: TVLG, dynamics: LinearGaussianDynamics, cost: QuadraticCost | None) -> None:
    """``ValueError`` unless the three are a TVLG, dynamics and a cost (None: not needed) of one T, dX
    and dU."""
    expected = {"policy": (policy, TVLG), "dynamics": (dynamics, LinearGaussianDynamics)}
    if cost is not None:
        expected["cost"] = (cost, QuadraticCost)
    for name, (value, kind) in expected.items():
        if not isinstance(value, kind):
            raise ValueError(f"{name} must be a {kind.__name__}, got {type(value).__name__}")
    if (policy.T, policy.dX, policy.dU) != (dynamics.T, dynamics.dX, dynamics.dU) or (
        cost is not None and (cost.T != policy.T or cost.C.shape[1] != policy.dX + policy.dU)
    ):
        raise ValueError(
            f"mismatched shapes: policy T={policy.T} dX={policy.dX} dU={policy.dU}, dynamics "
            f"T={dynamics.T} dX={dynamics.dX} dU={dynamics.dU}"
            + ("" if cost is None else f", cost C {cost.C.shape}")
        )


def forward_pass(policy: TVLG, dynamics: LinearGaussianDynamics) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian marginals of y_t = [x_t; u_t] under ``policy`` and ``dynamics``: mu [T, n], sigma [T, n, n].

    The trajectory distribution π(τ) of Eq. (9) of the paper, with linear-Gaussian dynamics.
    """
    check_shapes(policy, dynamics, None)
    T, dX, dU = policy.T, policy.dX, policy.dU
    mu = np.zeros((T, dX + dU))
    sigma = np.zeros((T, dX + dU, dX + dU))
    mx, Sx = dynamics.x0_mean.copy(), dynamics.x0_cov.copy()
    for t in range(T):
        K = policy.K[t]
        mu[t] = np.concatenate([mx, K @ mx + policy.k[t]])
        SxK = Sx @ K.T
        sigma[t] = np.block([[Sx, SxK], [SxK.T, K @ SxK + policy.cov[t]]])
        if t < T - 1:
            mx = dynamics.F[t] @ mu[t] + dynamics.f[t]
            Sx = symmetrize(dynamics.F[t] @ sigma[t] @ dynamics.F[t].T + dynamics.cov[t])
    return mu, sigma


def expected_cost(policy: TVLG, dynamics: LinearGaussianDynamics, cost: QuadraticCost) -> float:
    """E[Σ_t l_t] under the Gaussian trajectory distribution (cost units): J of Eq. (8) of the paper."""
    check_shapes(policy, dynamics, cost)
    mu, sigma = forward_pass(policy, dynamics)
    per_step = (
        cost.cc
        + 0.5 * np.einsum("ti,tij,tj->t", mu, cost.C, mu)
        + np.einsum("ti,ti->t", mu, cost.c)
        + 0.5 * np.einsum("tij,tji->t", cost.C, sigma)
    )
    return float(per_step.sum())


def kl_per_step(new: TVLG, old: TVLG, mu: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """KL(new(u|x) ‖ old(u|x)) averaged over the state marginal (mu, sigma of [x; u] under ``new``), [T]."""
    if not (isinstance(new, TVLG) and isinstance(old, TVLG)):
        raise ValueError(f"kl_per_step compares two TVLG, got {type(new).__name__} and {type(old).__name__}")
    T, n = new.T, new.dX + new.dU
    mu, sigma = np.asarray(mu), np.asarray(sigma)
    if (old.T, old.dX, old.dU) != (T, new.dX, new.dU) or mu.shape != (T, n) or sigma.shape != (T, n, n):
        raise ValueError(
            f"kl_per_step needs controllers of one shape and the marginals mu [{T}, {n}], sigma "
            f"[{T}, {n}, {n}]: got new T={T} dX={new.dX} dU={new.dU}, old T={old.T} dX={old.dX} "
            f"dU={old.dU}, mu {mu.shape}, sigma {sigma.shape}"
        )
    dX, dU = new.dX, new.dU
    kl = np.zeros(new.T)
    P_old = old.inv_cov
    for t in range(new.T):
        mx, Sx = mu[t, :dX], sigma[t, :dX, :dX]
        dK = old.K[t] - new.K[t]
        dk = old.k[t] - new.k[t]
        P = P_old[t]
        _, logdet_old = np.linalg.slogdet(old.cov[t])
        _, logdet_new = np.linalg.slogdet(new.cov[t])
        M = dK.T @ P @ dK
        kl[t] = 0.5 * (
            logdet_old
            - logdet_new
            - dU
            + np.trace(P @ new.cov[t])
            + dk @ P @ dk
            + mx @ M @ mx
            + np.trace(M @ Sx)
            + 2 * dk @ P @ dK @ mx
        )
    return np.maximum(kl, 0.0)


@dataclass
class BackwardResult:
    policy: TVLG | None
    eta: np.ndarray  # the η actually used per step (raised where P_t was not positive definite)
    failed: bool
    failed_step: int | None = None


def backward_pass(
    old: TVLG, dynamics: LinearGaussianDynamics, cost: QuadraticCost, eta: np.ndarray
) -> BackwardResult:
    """New TVLG minimising the cost's Q-function at each step plus η_t·KL to ``old``.

    Q_t = C_t + F_tᵀ V_{t+1} F_t (V of the original cost under the new controller); P_t = Q_uu/η_t + Σ̄⁻¹.
    Where P_t is not positive definite η_t is raised (δ from 1e-4, doubling) until it is; past 1e16
    the pass stops with ``failed=True`` (no NaN is ever returned).
    """
    check_shapes(old, dynamics, cost)
    T, dX, dU = old.T, old.dX, old.dU
    ix, iu = slice(0, dX), slice(dX, dX + dU)
    eta = np.array(eta, dtype=np.float64)
    if eta.shape != (T,) or not np.all(np.isfinite(eta) & (eta > 0)):
        raise ValueError(
            f"backward_pass eta must be [T] = [{T}] finite values > 0 (one multiplier per step), got "
            f"shape {eta.shape}" + (f": {eta.tolist()}" if eta.size <= 8 else "")
        )
    P_old = old.inv_cov
    K = np.zeros_like(old.K)
    k = np.zeros_like(old.k)
    cov = np.zeros_like(old.cov)
    V = np.zeros((dX, dX))
    v = np.zeros(dX)
    for t in range(T - 1, -1, -1):
        Q = cost.C[t].copy()
        q = cost.c[t].copy()
        if t < T - 1:
            Ft, ft = dynamics.F[t], dynamics.f[t]
            Q += Ft.T @ V @ Ft
            q += Ft.T @ (v + V @ ft)
        Q = symmetrize(Q)
        delta = 1e-4
        while True:
            P = symmetrize(Q[iu, iu] / eta[t] + P_old[t])
            try:
                L = np.linalg.cholesky(P)
                break
            except np.linalg.LinAlgError:
                eta[t] += delta
                delta *= 2
                if eta[t] > ETA_MAX:
                    return BackwardResult(None, eta, True, t)
        Linv = np.linalg.inv(L)
        Sigma = symmetrize(Linv.T @ Linv)
        K[t] = -Sigma @ (Q[iu, ix] / eta[t] - P_old[t] @ old.K[t])
        k[t] = -Sigma @ (q[iu] / eta[t] - P_old[t] @ old.k[t])
        cov[t] = Sigma
        Quu, Qux = Q[iu, iu], Q[iu, ix]
        V = symmetrize(Q[ix, ix] + K[t].T @ Quu @ K[t] + Qux.T @ K[t] + K[t].T @ Qux)
        v = q[ix] + K[t].T @ q[iu] + K[t].T @ Quu @ k[t] + Qux.T @ k[t]
        if not (np.all(np.isfinite(V)) and np.all(np.isfinite(v))):
            return BackwardResult(None, eta, True, t)
    return BackwardResult(TVLG(K, k, cov), eta, False)


def lqr_flm_step(
    policy: TVLG,
    dynamics: LinearGaussianDynamics,
    cost: QuadraticCost,
    kl_step: float | np.ndarray,
    max_iterations: int = 100,
    tolerance: float = 0.1,
    eta_init: float = 1.0,
) -> tuple[TVLG, dict]:
    """One LQR-FLM update: the TVLG minimising the model cost with KL_t ≤ ε_t at every step t.

    LQR-FLM of PILQR (Chebotar et al., arXiv 1703.03078), one KL bound per step.

    η_t is searched per step (bracketed geometric bisection with a log-log secant guess) until every
    |KL_t − ε_t| < tolerance·ε_t, or KL_t < ε_t at the smallest η (that step's bound is inactive).
    Returns the new policy and ``info``: ``kl`` [T], ``eta`` [T], ``converged``, ``failed`` (True when no
    positive-definite update exists; the old policy is returned then), ``iterations``.
    """
    check_shapes(policy, dynamics, cost)
    T = policy.T
    eps = np.asarray(kl_step, dtype=np.float64)
    if eps.shape not in ((), (T,)):
        raise ValueError(f"lqr_flm_step kl_step has shape {eps.shape}: give one bound or one per step [{T}]")
    eps = np.broadcast_to(eps, (T,)).copy()
    if not np.all(np.isfinite(eps) & (eps > 0)):
        shown = float(eps[0]) if np.ndim(kl_step) == 0 else eps.tolist()
        raise ValueError(f"lqr_flm_step kl_step={shown} must be finite and > 0 at every step")
    require_integer("lqr_flm_step", 1, max_iterations=max_iterations)
    require_positive("lqr_flm_step", tolerance=tolerance, eta_init=eta_init)
    log_eta = np.full(T, np.log(eta_init))
    lo = np.full(T, np.log(ETA_MIN))  # η known to give KL > ε (too small)
    hi = np.full(T, np.log(ETA_MAX))  # η known to give KL < ε (too large)
    prev: tuple[np.ndarray, np.ndarray] | None = None
    best = None
    for it in range(1, max_iterations + 1):
        res = backward_pass(policy, dynamics, cost, np.exp(log_eta))
        if res.failed:
            return policy.copy(), {
                "kl": np.zeros(T),
                "eta": res.eta,
                "converged": False,
                "failed": True,
                "failed_step": res.failed_step,
                "iterations": it,
            }
        log_eta = np.log(res.eta)
        mu, sigma = forward_pass(res.policy, dynamics)
        kl = kl_per_step(res.policy, policy, mu, sigma)
        at_floor = log_eta <= np.log(ETA_MIN) + 1e-9
        ok = (np.abs(kl - eps) < tolerance * eps) | ((kl < eps) & at_floor)
        best = (res.policy, kl, np.exp(log_eta))
        if np.all(ok):
            return res.policy, {
                "kl": kl,
                "eta": np.exp(log_eta),
                "converged": True,
                "failed": False,
                "iterations": it,
            }
        too_small = kl > eps
        lo = np.where(too_small, np.maximum(lo, log_eta), lo)
        hi = np.where(~too_small, np.minimum(hi, log_eta), hi)
        bad = lo >= hi  # coupling between steps moved the root: reopen the bracket around it
        lo = np.where(bad, log_eta - 5.0, lo)
        hi = np.where(bad, log_eta + 5.0, hi)
        # KL ~ η^-2 for large η: secant in log-log space from the previous iterate, else that slope.
        log_kl = np.log(np.maximum(kl, 1e-300))
        slope = np.full(T, -2.0)
        if prev is not None:
            d = log_eta - prev[0]
            with np.errstate(divide="ignore", invalid="ignore"):
                s = (log_kl - prev[1]) / d
            slope = np.where((np.abs(d) > 1e-9) & (s < -1e-3) & np.isfinite(s), s, slope)
        guess = log_eta + (np.log(eps) - log_kl) / slope
        mid = 0.5 * (lo + hi)
        inside = (guess > lo) & (guess < hi)
        new = np.where(inside, guess, mid)
        prev = (log_eta, log_kl)
        log_eta = np.where(ok, log_eta, np.clip(new, np.log(ETA_MIN), np.log(ETA_MAX)))
    pol, kl, eta = best
    return pol, {"kl": kl, "eta": eta, "converged": False, "failed": False, "iterations": max_iterations}
