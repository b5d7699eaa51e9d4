"""lerobot-fold: a UR5 learns to fold clothes on a folding board from one demonstration video."""

import gymnasium as _gym

from lerobot_fold.utils.logs import quiet_torchcodec_fallback as _quiet_torchcodec_fallback

__version__ = "0.1.0"

# `gymnasium.make("lerobot_fold/Fold-v0", task=..., garment=...)` after `import lerobot_fold`.
if "lerobot_fold/Fold-v0" not in _gym.registry:
    _gym.register(
        id="lerobot_fold/Fold-v0", entry_point="lerobot_fold.sim.env:FoldEnv", disable_env_checker=True
    )

_quiet_torchcodec_fallback()
