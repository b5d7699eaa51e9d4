"""Keep a process on the scheduling policy it had while LeRobot encodes video.

LeRobot 0.6.1 encodes dataset videos with SVT-AV1 (``libsvtav1``). Run as root, SVT-AV1 moves the
thread that opens an encoder to the real-time policy SCHED_FIFO, priority 99, and leaves it there
(measured 2026-12-18: `encode_video_frames` on 10 frames). Every process that thread starts later
inherits the policy, and a real-time process that busy-waits (ParallelEnv's wait for its workers, a
Ray agent) then starves the rest of a small machine: a test run stalled on it.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def kept_scheduling() -> Iterator[None]:
    """Run the block, then put the calling thread back on the policy and priority it had before."""
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        yield
    finally:
        if (os.sched_getscheduler(0), os.sched_getparam(0)) != (policy, param):
            os.sched_setscheduler(0, policy, param)
