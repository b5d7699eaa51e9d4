"""The residual step-size rule of PILQR: shrink the LQR-FLM KL step where the model mispredicts.

Chebotar et al., arXiv 1703.03078, and their reference implementation (cbfinn/gps, ``traj_opt_pilqr.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.dynamics import LinearGaussianDynamics
from lerobot_fold.pilqr.lqr_flm import check_shapes
from lerobot_fold.pilqr.pi2 import cost_to_go
from lerobot_fold.pilqr.tvlg import TVLG, check_finite
from lerobot_fold.utils.validation import (
    require_integer,
    require_non_negative,
    require_positive,
    require_vector,
)


def _noise(owner: str, policy: TVLG, noise) -> np.ndarray:
    """The stored ε as float64 [N, T, dU] of ``policy``'s T and dU, finite; ``ValueError`` otherwise."""
    noise = np.asarray(noise, dtype=np.float64)
    if noise.ndim != 3 or noise.shape[0] < 1 or noise.shape[1:] != (policy.T, policy.dU):
        raise ValueError(
            f"{owner} noise has shape {noise.shape}, the controller's is [N, {policy.T}, {policy.dU}]"
        )
    check_finite(f"{owner} noise", noise, hint="replay the ε stored with finite rollouts")
    return noise


def replay_noise(
    policy: TVLG, dynamics: LinearGaussianDynamics, noise: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """States and actions [N, T, ·] of the stored noise ε [N, T, dU] run on the mean fitted dynamics
    from x0_mean."""
    check_shapes(policy, dynamics, None)
    noise = _noise("replay_noise", policy, noise)
    N, T, dU = noise.shape
    X = np.zeros((N, T, policy.dX))
    U = np.zeros((N, T, dU))
    x = np.tile(dynamics.x0_mean, (N, 1))
    for t in range(T):
        u = policy.act(t, x, noise[:, t])
        X[:, t], U[:, t] = x, u
        x = np.concatenate([x, u], axis=1) @ dynamics.F[t].T + dynamics.f[t]
    return X, U


def residual_costs(
    policy: TVLG, dynamics: LinearGaussianDynamics, cost: QuadraticCost, noise: np.ndarray, costs: np.ndarray
) -> np.ndarray:
    """r = true costs − the model's costs of the same noise replayed on the fitted dynamics, [N, T]."""
    check_shapes(policy, dynamics, cost)
    noise = _noise("residual_costs", policy, noise)
    costs = np.asarray(costs, dtype=np.float64)
    if costs.shape != noise.shape[:2]:
        raise ValueError(
            f"residual_costs costs {costs.shape} must be [N, T] = {noise.shape[:2]}, as the noise"
        )
    check_finite("residual_costs costs", costs, hint="drop rollouts with NaN costs first")
    Xh, Uh = replay_noise(policy, dynamics, noise)
    return costs - cost.evaluate(Xh, Uh)


def _step_mult(step_mult) -> np.ndarray:
    """step_mult as float64 [T >= 1], finite and > 0; ``ValueError`` naming it otherwise."""
    mult = np.asarray(step_mult, dtype=np.float64)
    if mult.ndim != 1 or len(mult) == 0 or not np.all(np.isfinite(mult) & (mult > 0)):
        raise ValueError(
            f"step_mult must be [T >= 1] finite multipliers > 0 (ResidualStepRule.initial), got "
            f"shape {mult.shape}" + (f": {mult.tolist()}" if 0 < mult.size <= 8 else "")
        )
    return mult


@dataclass
class ResidualStepRule:
    """γ_t = mean_i Σ_{τ≥t}|r| / mean_i Σ_{τ≥t}|cs|: halve step_mult_t above ``high``, double it below
    ``low``.

    ε_t = linspace(*base_kl_step, T)_t · step_mult_t, step_mult_t clipped to
    [linspace(*min_mult, T)_t, linspace(*max_mult, T)_t].
    """

    base_kl_step: tuple[float, float] = (0.4, 0.2)
    min_mult: tuple[float, float] = (0.01, 0.5)
    max_mult: tuple[float, float] = (10.0, 5.0)
    high: float = 0.2
    low: float = 0.05

    def __post_init__(self):
        owner = "ResidualStepRule"
        for name in ("base_kl_step", "min_mult", "max_mult"):  # (at t = 0, at t = T - 1)
            value = getattr(self, name)
            require_vector(owner, name, value, 2)
            if min(value) <= 0:
                raise ValueError(
                    f"{owner}.{name}={value!r} must be > 0 (its values at the first and last step)"
                )
        if any(lo > hi for lo, hi in zip(self.min_mult, self.max_mult, strict=True)):
            raise ValueError(
                f"{owner}.min_mult={self.min_mult!r} must be <= max_mult={self.max_mult!r} entry by entry"
            )
        require_non_negative(owner, low=self.low)
        require_positive(owner, high=self.high)
        if self.low >= self.high:
            raise ValueError(
                f"{owner}.low={self.low} must be below high={self.high} (γ thresholds of the step rule)"
            )

    def initial(self, T: int) -> np.ndarray:
        require_integer("ResidualStepRule.initial", 1, T=T)
        return np.ones(T)

    def kl_step(self, step_mult: np.ndarray) -> np.ndarray:
        step_mult = _step_mult(step_mult)
        return np.linspace(*self.base_kl_step, len(step_mult)) * step_mult

    def update(
        self, step_mult: np.ndarray, residual: np.ndarray, costs: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """New step_mult [T] and γ [T] from residuals and true costs [N, T]."""
        step_mult = _step_mult(step_mult)
        T = len(step_mult)
        residual, costs = np.asarray(residual, dtype=np.float64), np.asarray(costs, dtype=np.float64)
        if residual.ndim != 2 or residual.shape[1] != T or costs.shape != residual.shape or len(costs) == 0:
            raise ValueError(
                f"ResidualStepRule.update needs residual and costs [N >= 1, T = {T}] of one shape, got "
                f"residual {residual.shape} and costs {costs.shape}"
            )
        check_finite("ResidualStepRule.update residual", residual, hint="drop crashed rollouts first")
        check_finite("ResidualStepRule.update costs", costs, hint="drop crashed rollouts first")
        num = cost_to_go(np.abs(residual)).mean(axis=0)
        den = cost_to_go(np.abs(costs)).mean(axis=0)
        gamma = num / np.maximum(den, 1e-12)
        mult = np.where(
            gamma > self.high, step_mult / 2, np.where(gamma < self.low, step_mult * 2, step_mult)
        )
        mult = np.clip(mult, np.linspace(*self.min_mult, T), np.linspace(*self.max_mult, T))
        return mult, gamma
