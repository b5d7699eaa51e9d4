"""PILQR (Chebotar et al. 2017, arXiv 1703.03078): TVLG controllers improved by LQR-FLM and PI2, trained on
TorchRL; the paper's Sec. III-C (its policy is Eq. (10))."""

from lerobot_fold.pilqr.algorithm import MODES, PILQR, PILQRConfig
from lerobot_fold.pilqr.cost import QuadraticCost, fit_quadratic_cost
from lerobot_fold.pilqr.dynamics import GMMDynamicsPrior, LinearGaussianDynamics, fit_dynamics
from lerobot_fold.pilqr.lqr_flm import backward_pass, expected_cost, forward_pass, kl_per_step, lqr_flm_step
from lerobot_fold.pilqr.pi2 import pi2_step, pi2_temperature, pi2_weights
from lerobot_fold.pilqr.step_size import ResidualStepRule, residual_costs
from lerobot_fold.pilqr.tvlg import TVLG

__all__ = [
    "MODES",
    "PILQR",
    "PILQRConfig",
    "QuadraticCost",
    "fit_quadratic_cost",
    "GMMDynamicsPrior",
    "LinearGaussianDynamics",
    "fit_dynamics",
    "backward_pass",
    "expected_cost",
    "forward_pass",
    "kl_per_step",
    "lqr_flm_step",
    "pi2_step",
    "pi2_temperature",
    "pi2_weights",
    "ResidualStepRule",
    "residual_costs",
    "TVLG",
]
