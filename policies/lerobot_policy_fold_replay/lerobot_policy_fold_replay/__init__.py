"""`--policy.type=fold_replay`: the mean recorded action per time step, with zero feedback."""

from lerobot_fold.utils import cli_hook
from lerobot_policy_fold_replay.configuration_fold_replay import FoldReplayConfig
from lerobot_policy_fold_replay.modeling_fold_replay import FoldReplayPolicy
from lerobot_policy_fold_replay.processor_fold_replay import make_fold_replay_pre_post_processors

# Our config errors as one line under LeRobot's commands (see lerobot_fold.utils.cli_hook).
cli_hook.install(__name__)

__all__ = ["FoldReplayConfig", "FoldReplayPolicy", "make_fold_replay_pre_post_processors"]
