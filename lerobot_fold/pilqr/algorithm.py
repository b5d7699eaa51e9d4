"""One PILQR iteration on a batch of rollouts: dynamics fit, LQR-FLM step, PI2 on the residual.

PILQR: Chebotar et al., arXiv 1703.03078; the paper's Sec. III-C minimises Eq. (8) with it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.dynamics import GMMDynamicsPrior, LinearGaussianDynamics, fit_dynamics
from lerobot_fold.pilqr.lqr_flm import expected_cost, lqr_flm_step
from lerobot_fold.pilqr.pi2 import pi2_step
from lerobot_fold.pilqr.step_size import ResidualStepRule, residual_costs
from lerobot_fold.pilqr.tvlg import TVLG, check_finite
from lerobot_fold.utils.validation import (
    require_choice,
    require_integer,
    require_non_negative,
    require_positive,
)

MODES = ("pilqr", "lqr_flm", "pi2")


@dataclass
class PILQRConfig:
    """Args:
    mode: pilqr (LQR-FLM then PI2 on the residual), lqr_flm or pi2 (ablations).
    pi2_kl_step: ε_PI2, KL(w ‖ uniform) of the PI2 weights; < log(rollouts per iteration).
    damping: PI2 covariance damping exponent (2; 10 on contact tasks).
    step_rule: the residual step-size rule of the LQR-FLM KL bound.
    gmm_max_clusters, gmm_min_samples_per_cluster, gmm_max_rollouts, gmm_strength: dynamics prior.
    model_trust: the largest model error (`model_error`: the fitted model's expected cost of the sampled
        controller against its rollouts' mean cost, as a share of it) at which an iteration takes the
        fitted model's steps (LQR-FLM, the step rule, PI2 on the residual); an iteration whose model is
        further off (fitted dynamics that diverge over the horizon) takes PI2 on the true costs alone.
        None: every model is taken (the paper's PILQR).
    dynamics_ridge: the dynamics fit's ridge in shares of each state and action entry's own variance
        (`fit_dynamics`' ``relative_regularization``; 0: its fixed 1e-6 alone, the paper's).
    """

    mode: str = "pilqr"
    pi2_kl_step: float = 0.5
    damping: float = 2.0
    step_rule: ResidualStepRule = field(default_factory=ResidualStepRule)
    gmm_max_clusters: int = 20
    gmm_min_samples_per_cluster: int = 40
    gmm_max_rollouts: int = 40
    gmm_strength: float = 1.0
    model_trust: float | None = None
    dynamics_ridge: float = 0.0

    def __post_init__(self):
        owner = "PILQRConfig"
        require_choice("mode", self.mode, MODES)
        require_non_negative(owner, dynamics_ridge=self.dynamics_ridge)
        if self.model_trust is not None:
            require_positive(owner, model_trust=self.model_trust)
        require_positive(
            owner, pi2_kl_step=self.pi2_kl_step, damping=self.damping, gmm_strength=self.gmm_strength
        )
        require_integer(owner, 2, gmm_max_clusters=self.gmm_max_clusters)
        require_integer(
            owner,
            1,
            gmm_min_samples_per_cluster=self.gmm_min_samples_per_cluster,
            gmm_max_rollouts=self.gmm_max_rollouts,
        )
        if not isinstance(self.step_rule, ResidualStepRule):
            raise ValueError(
                f"{owner}.step_rule must be a ResidualStepRule, got {type(self.step_rule).__name__}"
            )

    def dynamics_prior(self, seed: int = 0) -> GMMDynamicsPrior:
        """A fresh GMM dynamics prior with these settings."""
        return GMMDynamicsPrior(
            self.gmm_max_clusters,
            self.gmm_min_samples_per_cluster,
            self.gmm_max_rollouts,
            self.gmm_strength,
            seed,
        )


def model_error(expected: float, sampled: float) -> float:
    """|E[J] − J̄| / |J̄|: how far the fitted model's expected cost of the sampled controller (Eq. (8) under
    the fitted dynamics) is from its rollouts' mean total cost J̄, as a share of it; inf where the
    model's trajectory diverged."""
    with np.errstate(invalid="ignore", over="ignore"):
        err = abs(expected - sampled) / max(abs(sampled), 1e-12)
    return float(err) if np.isfinite(err) else float("inf")


class PILQR:
    """The learner's state (controller, step multipliers, dynamics prior) and its update."""

    def __init__(self, policy: TVLG, config: PILQRConfig | None = None, seed: int = 0):
        if not isinstance(policy, TVLG):
            raise ValueError(f"PILQR policy must be a TVLG, got {type(policy).__name__}")
        self.config = config or PILQRConfig()
        self.policy = policy
        self.step_mult = self.config.step_rule.initial(policy.T)
        self.prior = self.config.dynamics_prior(seed)
        self.iteration = 0

    def update(
        self, X: np.ndarray, U: np.ndarray, noise: np.ndarray, costs: np.ndarray, cost_model: QuadraticCost
    ) -> dict:
        """Improve ``self.policy`` from rollouts sampled with it: X [N, T, dX], U, noise [N, T, dU],
        costs [N, T]."""
        X, U, noise, costs = (np.asarray(a, dtype=np.float64) for a in (X, U, noise, costs))
        pol = self.policy
        if not (
            X.ndim == U.ndim == noise.ndim == 3
            and X.shape[:2] == U.shape[:2] == noise.shape[:2] == costs.shape
        ):
            raise ValueError(
                f"rollout arrays disagree: X {X.shape}, U {U.shape}, noise {noise.shape}, costs {costs.shape}"
            )
        if X.shape[1:] != (pol.T, pol.dX) or U.shape[2] != pol.dU or noise.shape[2] != pol.dU:
            raise ValueError(
                f"rollouts X {X.shape}, U {U.shape}, noise {noise.shape} do not fit the controller: X "
                f"[N, {pol.T}, {pol.dX}], U and noise [N, {pol.T}, {pol.dU}]"
            )
        for name, rollout_array in (("X", X), ("U", U), ("noise", noise), ("costs", costs)):
            check_finite(
                f"PILQR.update {name}", rollout_array, hint="drop crashed rollouts and NaN costs first"
            )
        N = len(X)
        cfg = self.config
        if N < 2:
            raise ValueError(f"PILQR.update needs at least 2 rollouts, got {N}")
        if cfg.mode != "pi2" and not isinstance(cost_model, QuadraticCost):
            raise ValueError(
                f"PILQR.update cost_model must be a QuadraticCost, got {type(cost_model).__name__}"
            )
        info: dict = {
            "iteration": self.iteration,
            "rollouts": N,
            "mean_cost": float(costs.sum(axis=1).mean()),
        }
        new, residual = self.policy, None  # residual: the model's share, once a model is taken
        if cfg.mode != "pi2":
            self.prior.update(X, U)
            dynamics = fit_dynamics(X, U, self.prior, relative_regularization=cfg.dynamics_ridge)
            with np.errstate(invalid="ignore", over="ignore"):  # a diverging model: judged just below
                info["model_cost_before"] = expected_cost(new, dynamics, cost_model)
            info["model_error"] = model_error(info["model_cost_before"], info["mean_cost"])
            trusted = cfg.model_trust is None or info["model_error"] <= cfg.model_trust
            info["model_trusted"] = trusted
            if trusted:
                residual = residual_costs(new, dynamics, cost_model, noise, costs)
                new = self._lqr_flm_step(new, dynamics, cost_model, residual, costs, info)
        if cfg.mode != "lqr_flm":
            new, pi2_info = pi2_step(
                new,
                noise,
                costs,
                cfg.pi2_kl_step,
                residual_costs=residual,
                damping=cfg.damping,
            )
            info["pi2_eta_mean"] = float(pi2_info["eta"].mean())
        self.policy = new
        self.iteration += 1
        return info

    def _lqr_flm_step(
        self,
        old: TVLG,
        dynamics: LinearGaussianDynamics,
        cost_model: QuadraticCost,
        residual: np.ndarray,
        costs: np.ndarray,
        info: dict,
    ) -> TVLG:
        """The LQR-FLM step of ``old`` on the fitted model, its KL bound from the residual step rule;
        ``info`` gets its figures (``model_cost_before``, ``old``'s expected cost, it has already)."""
        cfg = self.config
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
            model_cost_after=expected_cost(new, dynamics, cost_model),
        )
        return new
