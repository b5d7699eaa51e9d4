"""The video encoder's real-time scheduling does not leak into the processes we start."""

import os

import numpy as np
import pytest
from PIL import Image

from lerobot_fold.utils.scheduling import kept_scheduling


def _can_go_real_time() -> bool:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except PermissionError:
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


def test_the_policy_is_put_back_after_a_block_that_went_real_time():
    if not _can_go_real_time():
        pytest.skip("this user may not set a real-time policy")
    before = os.sched_getscheduler(0)
    with kept_scheduling():
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
        assert os.sched_getscheduler(0) == os.SCHED_FIFO
    assert os.sched_getscheduler(0) == before == os.SCHED_OTHER


def test_lerobots_video_encoding_leaves_the_policy_as_it_was(tmp_path):
    """SVT-AV1 moves a root caller to SCHED_FIFO 99; under kept_scheduling the caller keeps its policy."""
    from lerobot.datasets.video_utils import encode_video_frames

    rng = np.random.default_rng(0)
    for i in range(6):
        Image.fromarray(rng.integers(0, 255, (32, 32, 3), dtype=np.uint8)).save(
            tmp_path / f"frame-{i:06d}.png"
        )
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    with kept_scheduling():
        encode_video_frames(tmp_path, tmp_path / "out.mp4", fps=10)
    assert (tmp_path / "out.mp4").stat().st_size > 0
    assert (os.sched_getscheduler(0), os.sched_getparam(0)) == before
