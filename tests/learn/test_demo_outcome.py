"""A demonstration the scripted demonstrator recorded is judged, its world replayed, before learning."""

import numpy as np
import pytest

from lerobot_fold.learn.demo_outcome import replayed_demonstration, require_folded


def test_an_unfolded_episode_is_refused_naming_what_failed_and_the_flag():
    info = {
        "is_success": False,
        "phases": {"approaching": True, "lifting": True, "rotating": True, "pushing": False},
        "classifier_accepted": None,
        "fold_error_m": 0.0487,
    }
    with pytest.raises(ValueError, match=r"mid_fold of seed 0 did not fold.*pushing.*4\.9 cm.*--demo_seed"):
        require_folded(info, "mid_fold", 0)
    require_folded({**info, "is_success": True}, "mid_fold", 0)  # a fold that worked passes


@pytest.mark.slow
def test_the_main_jobs_left_fold_demonstration_replays_as_a_fold():
    """The replay of `lerobot-fold-demo`'s default left-fold demonstration (seed 0) folds, and the replay
    is deterministic (the frames a recording of that seed holds, twice the same)."""
    from lerobot_fold.cli.demo import DEMO_SEEDS

    seed = DEMO_SEEDS["left_fold"]
    agent, info = replayed_demonstration("left_fold", "tshirt", seed)
    again, _ = replayed_demonstration("left_fold", "tshirt", seed)
    assert info["is_success"] and all(info["phases"].values())
    assert agent.shape[1] == 13 and len(agent) > 20 and np.array_equal(agent, again)
    require_folded(info, "left_fold", seed)
