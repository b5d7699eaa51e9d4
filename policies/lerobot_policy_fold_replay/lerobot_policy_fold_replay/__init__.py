"""`--policy.type=fold_replay`: the mean recorded action per time step, with zero feedback."""

from lerobot_policy_fold_replay.configuration_fold_replay import FoldReplayConfig
from lerobot_policy_fold_replay.modeling_fold_replay import FoldReplayPolicy
from lerobot_policy_fold_replay.processor_fold_replay import make_fold_replay_pre_post_processors

__all__ = ["FoldReplayConfig", "FoldReplayPolicy", "make_fold_replay_pre_post_processors"]
