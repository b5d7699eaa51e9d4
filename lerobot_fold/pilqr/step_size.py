"""The residual step-size rule of PILQR: shrink the LQR-FLM KL step where the model mispredicts.

Chebotar et al., arXiv 1703.03078, and their reference implementation (cbfinn/gps, ``traj_opt_pilqr.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.dynamics import LinearGaussianDynamics
from lerobot_fold.pilqr.pi2 import cost_to_go
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.validation import require_non_negative, require_positive, require_vector


def replay_noise(
    policy: TVLG, dynamics: LinearGaussianDynamics, noise: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """States and actions [N, T, ·] of the stored noise ε [N, T, dU] run on the mean fitted dynamics
    from x0_mean."""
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
    Xh, Uh = replay_noise(policy, dynamics, noise)
    return costs - cost.evaluate(Xh, Uh)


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
        return np.ones(T)

    def kl_step(self, step_mult: np.ndarray) -> np.ndarray:
        return np.linspace(*self.base_kl_step, len(step_mult)) * step_mult

    def update(
        self, step_mult: np.ndarray, residual: np.ndarray, costs: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """New step_mult [T] and γ [T] from residuals and true costs [N, T]."""
        T = len(step_mult)
        num = cost_to_go(np.abs(residual)).mean(axis=0)
        den = cost_to_go(np.abs(costs)).mean(axis=0)
        gamma = num / np.maximum(den, 1e-12)
        mult = np.where(
            gamma > self.high, step_mult / 2, np.where(gamma < self.low, step_mult * 2, step_mult)
        )
        mult = np.clip(mult, np.linspace(*self.min_mult, T), np.linspace(*self.max_mult, T))
        return mult, gamma
