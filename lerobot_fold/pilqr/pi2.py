"""PI2: the model-free TVLG update by reward-weighted averaging under a KL (temperature) bound.

As PILQR (Chebotar et al., arXiv 1703.03078) runs it: temperatures from the total cost-to-go, weights on
the residual cost after the LQR-FLM step.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize
from scipy.special import logsumexp

from lerobot_fold.pilqr.tvlg import TVLG, check_finite
from lerobot_fold.utils.validation import require_positive

ETA_FLOOR = 1e-3


def cost_to_go(costs: np.ndarray) -> np.ndarray:
    """S[i, t] = Σ_{τ≥t} costs[i, τ] for costs [N, T]."""
    costs = np.asarray(costs)
    if costs.ndim != 2:
        raise ValueError(f"cost_to_go needs per-step costs [N, T], got shape {costs.shape}")
    return np.cumsum(costs[:, ::-1], axis=1)[:, ::-1]


def pi2_temperature(S: np.ndarray, kl_step: float) -> float:
    """η minimising the dual g(η) = η ε + η log mean_i exp(−S_i/η), η ≥ 1e-3 (L-BFGS-B on log η)."""
    S = np.asarray(S, dtype=np.float64)
    if S.ndim != 1 or len(S) < 2 or not np.all(np.isfinite(S)):
        raise ValueError(
            f"pi2_temperature needs finite costs-to-go of N >= 2 rollouts [N], got shape {S.shape}"
            f"{' with NaN or inf' if S.size and not np.all(np.isfinite(S)) else ''}"
        )
    if not (np.isfinite(kl_step) and kl_step > 0):
        raise ValueError(f"pi2_temperature kl_step={kl_step} must be finite and > 0")
    N = len(S)
    shifted = S - S.min()

    def dual(log_eta):
        eta = np.exp(log_eta[0])
        lse = logsumexp(-shifted / eta) - np.log(N)
        g = eta * kl_step + eta * lse
        w = np.exp(-shifted / eta - logsumexp(-shifted / eta))
        dg = kl_step + lse + (w @ shifted) / eta  # dg/dη
        return g, np.array([dg * eta])

    scale = max(float(np.std(shifted)), 1e-12)
    res = minimize(
        dual,
        np.array([np.log(scale)]),
        jac=True,
        method="L-BFGS-B",
        bounds=[(np.log(ETA_FLOOR), np.log(1e16))],
    )
    return float(np.exp(res.x[0]))


def pi2_weights(S: np.ndarray, eta: float) -> np.ndarray:
    """w_i ∝ exp(−(S_i − min S)/η), normalised."""
    S = np.asarray(S, dtype=np.float64)
    if S.ndim != 1 or len(S) == 0 or not np.all(np.isfinite(S)):
        raise ValueError(f"pi2_weights needs finite costs-to-go S [N >= 1], got shape {S.shape}")
    if not (np.isfinite(eta) and eta > 0):
        raise ValueError(f"pi2_weights eta={eta} must be finite and > 0 (a temperature)")
    z = -(S - S.min()) / eta
    return np.exp(z - logsumexp(z))


def pi2_step(
    policy: TVLG,
    noise: np.ndarray,
    costs: np.ndarray,
    kl_step: float = 0.5,
    residual_costs: np.ndarray | None = None,
    damping: float = 2.0,
) -> tuple[TVLG, dict]:
    """One PI2 update of the feedforward terms and covariances of ``policy`` (gains K kept).

    PILQR's PI2 step on the residual cost (Chebotar et al., arXiv 1703.03078).

    Args:
        policy: the controller whose covariance shapes the exploration (after an LQR-FLM step in PILQR).
        noise: the stored ε [N, T, dU] of each rollout.
        costs: true per-step costs [N, T]; the temperatures come from their cost-to-go.
        kl_step: ε_PI2, the bound on KL(w ‖ uniform); must be < log N (log N collapses to one sample).
        residual_costs: per-step costs [N, T] the weights are computed on (PILQR: true minus model
            cost); None uses ``costs`` (pure PI2).
        damping: Σ_t = (tr(Σ_old⁻¹ Σ̂)/dU)^(1/damping) Σ_old.
    Returns the new policy and ``info`` with ``eta`` [T] and ``weights`` [T, N].
    """
    if not isinstance(policy, TVLG):
        raise ValueError(f"pi2_step policy must be a TVLG, got {type(policy).__name__}")
    noise, costs = np.asarray(noise, dtype=np.float64), np.asarray(costs, dtype=np.float64)
    if noise.ndim != 3 or noise.shape[1:] != (policy.T, policy.dU) or costs.shape != noise.shape[:2]:
        raise ValueError(
            f"pi2_step: noise {noise.shape} and costs {costs.shape} must be [N, {policy.T}, "
            f"{policy.dU}] and [N, {policy.T}]"
        )
    N, T, dU = noise.shape
    if N < 2:
        raise ValueError(f"pi2_step needs N >= 2 rollouts to weight, got {N}")
    if not 0 < kl_step < np.log(N):
        raise ValueError(
            f"PI2 kl_step={kl_step} must lie in (0, log N = {np.log(N):.3f}) for N={N} rollouts: "
            "at log N all weight collapses onto one sample"
        )
    require_positive("pi2_step", damping=damping)
    check_finite("PI2 costs (drop rollouts with NaN costs first)", costs, noise)
    residual = costs if residual_costs is None else np.asarray(residual_costs, dtype=np.float64)
    if residual.shape != costs.shape:
        raise ValueError(f"pi2_step residual_costs {residual.shape} must have the costs' shape {costs.shape}")
    check_finite("PI2 residual costs", residual)
    S = cost_to_go(costs)
    S_res = cost_to_go(residual)
    if not (np.all(np.isfinite(S)) and np.all(np.isfinite(S_res))):
        raise ValueError(
            "PI2 costs overflow when summed to their cost-to-go: the per-step costs are too large "
            "(rescale the cost's weights)"
        )
    chol = policy.chol
    k = policy.k.copy()
    cov = policy.cov.copy()
    etas = np.zeros(T)
    weights = np.zeros((T, N))
    for t in range(T):
        eta = pi2_temperature(S[:, t], kl_step)
        w = pi2_weights(S_res[:, t], eta)
        a = policy.k[t] + noise[:, t] @ chol[t]  # actions relative to the feedback term K_t x
        k[t] = w @ a
        d = a - k[t]
        cov_hat = (w[:, None] * d).T @ d
        ratio = np.trace(policy.inv_cov[t] @ cov_hat) / dU
        cov[t] = max(ratio, 1e-12) ** (1.0 / damping) * policy.cov[t]
        etas[t], weights[t] = eta, w
    return TVLG(policy.K.copy(), k, cov), {"eta": etas, "weights": weights}
