"""One PILQR iteration on a batch of rollouts: dynamics fit, LQR-FLM step, PI2 on the residual.

PILQR: Chebotar et al., arXiv 1703.03078; the paper's Sec. III-C minimises Eq. (8) with it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.dynamics import GMMDynamicsPrior, fit_dynamics
from lerobot_fold.pilqr.lqr_flm import expected_cost, lqr_flm_step
from lerobot_fold.pilqr.pi2 import pi2_step
from lerobot_fold.pilqr.step_size import ResidualStepRule, residual_costs
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.validation import require_choice

MODES = ("pilqr", "lqr_flm", "pi2")


@dataclass
class PILQRConfig:
    """Args:
    mode: pilqr (LQR-FLM then PI2 on the residual), lqr_flm or pi2 (ablations).
    pi2_kl_step: ε_PI2, KL(w ‖ uniform) of the PI2 weights; < log(rollouts per iteration).
    damping: PI2 covariance damping exponent (2; 10 on contact tasks).
    step_rule: the residual step-size rule of the LQR-FLM KL bound.
    gmm_max_clusters, gmm_min_samples_per_cluster, gmm_max_rollouts, gmm_strength: dynamics prior.
    """

    mode: str = "pilqr"
    pi2_kl_step: float = 0.5
    damping: float = 2.0
    step_rule: ResidualStepRule = field(default_factory=ResidualStepRule)
    gmm_max_clusters: int = 20
    gmm_min_samples_per_cluster: int = 40
    gmm_max_rollouts: int = 40
    gmm_strength: float = 1.0

    def __post_init__(self):
        require_choice("mode", self.mode, MODES)
        if self.pi2_kl_step <= 0 or self.damping <= 0:
            raise ValueError(f"pi2_kl_step={self.pi2_kl_step} and damping={self.damping} must be > 0")


class PILQR:
    """The learner's state (controller, step multipliers, dynamics prior) and its update."""

    def __init__(self, policy: TVLG, config: PILQRConfig | None = None, seed: int = 0):
        self.config = config or PILQRConfig()
        self.policy = policy
        self.step_mult = self.config.step_rule.initial(policy.T)
        self.prior = GMMDynamicsPrior(
            self.config.gmm_max_clusters,
            self.config.gmm_min_samples_per_cluster,
            self.config.gmm_max_rollouts,
            self.config.gmm_strength,
            seed,
        )
        self.iteration = 0

    def update(
        self, X: np.ndarray, U: np.ndarray, noise: np.ndarray, costs: np.ndarray, cost_model: QuadraticCost
    ) -> dict:
        """Improve ``self.policy`` from rollouts sampled with it: X [N, T, dX], U, noise [N, T, dU],
        costs [N, T]."""
        N = len(X)
        if not (X.shape[:2] == U.shape[:2] == noise.shape[:2] == costs.shape):
            raise ValueError(
                f"rollout arrays disagree: X {X.shape}, U {U.shape}, noise {noise.shape}, costs {costs.shape}"
            )
        cfg = self.config
        info: dict = {
            "iteration": self.iteration,
            "rollouts": N,
            "mean_cost": float(costs.sum(axis=1).mean()),
        }
        old = self.policy
        if cfg.mode == "pi2":
            new, pi2_info = pi2_step(old, noise, costs, cfg.pi2_kl_step, damping=cfg.damping)
            info["pi2_eta_mean"] = float(pi2_info["eta"].mean())
        else:
            self.prior.update(X, U)
            dynamics = fit_dynamics(X, U, self.prior)
            residual = residual_costs(old, dynamics, cost_model, noise, costs)
            if self.iteration > 0:
                self.step_mult, gamma = cfg.step_rule.update(self.step_mult, residual, costs)
                info["residual_ratio_mean"] = float(gamma.mean())
            kl_step = cfg.step_rule.kl_step(self.step_mult)
            new, lqr_info = lqr_flm_step(old, dynamics, cost_model, kl_step)
            info.update(
                kl_mean=float(lqr_info["kl"].mean()),
                kl_target_mean=float(kl_step.mean()),
                lqr_converged=bool(lqr_info["converged"]),
                lqr_failed=bool(lqr_info["failed"]),
                model_cost_before=expected_cost(old, dynamics, cost_model),
                model_cost_after=expected_cost(new, dynamics, cost_model),
            )
            if cfg.mode == "pilqr":
                new, pi2_info = pi2_step(
                    new, noise, costs, cfg.pi2_kl_step, residual_costs=residual, damping=cfg.damping
                )
                info["pi2_eta_mean"] = float(pi2_info["eta"].mean())
        self.policy = new
        self.iteration += 1
        return info
