"""`--env.type=fold` for `lerobot-eval`: one fold of the lerobot-fold MuJoCo world."""

from lerobot_env_fold.configuration_fold import FoldEnvConfig

__all__ = ["FoldEnvConfig"]
