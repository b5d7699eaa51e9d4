"""`--policy.type=stg_pilqr`: u_t = K_t x_t + k_t (+ chol Σ_t ε when sampling), x the paper's STG state."""

from lerobot_fold.utils import cli_hook
from lerobot_policy_stg_pilqr.configuration_stg_pilqr import StgPilqrConfig
from lerobot_policy_stg_pilqr.modeling_stg_pilqr import StgPilqrPolicy
from lerobot_policy_stg_pilqr.processor_stg_pilqr import (
    PilqrStateProcessorStep,
    make_stg_pilqr_pre_post_processors,
)

# Our config errors as one line under LeRobot's commands (see lerobot_fold.utils.cli_hook).
cli_hook.install(__name__)

__all__ = [
    "StgPilqrConfig",
    "StgPilqrPolicy",
    "PilqrStateProcessorStep",
    "make_stg_pilqr_pre_post_processors",
]
