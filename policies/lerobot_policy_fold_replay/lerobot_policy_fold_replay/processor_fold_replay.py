"""Processors of the replay policy: LeRobot's defaults (identity normalisation), saved with it."""

from lerobot.processor import make_default_pre_post_processors

from lerobot_policy_fold_replay.configuration_fold_replay import FoldReplayConfig


def make_fold_replay_pre_post_processors(config: FoldReplayConfig, dataset_stats=None):
    return make_default_pre_post_processors(config, dataset_stats, normalizer_device=config.device)
