"""`--env.type=fold` for `lerobot-eval`: one fold of the lerobot-fold MuJoCo world."""

from lerobot_env_fold.configuration_fold import FoldEnvConfig
from lerobot_fold.utils import cli_hook

# Our config errors as one line under LeRobot's commands (see lerobot_fold.utils.cli_hook).
cli_hook.install(__name__)

__all__ = ["FoldEnvConfig"]
