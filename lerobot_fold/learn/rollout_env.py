"""A `FoldEnv` as PILQR samples it: no early termination, and a crashed simulation turned into NaN costs."""

from __future__ import annotations

import logging

import gymnasium as gym
import numpy as np

log = logging.getLogger(__name__)


class TrainingRollout(gym.Wrapper):
    """A `FoldEnv` as PILQR samples it: it never terminates (the horizon is the trainer's), and a step
    that raises (a diverged simulation) is logged and ends the rollout's usefulness: the last
    observation is repeated with NaN rewards, which the trainer skips."""

    def __init__(self, env):
        super().__init__(env)
        self._obs, self._crashed = None, False

    def reset(self, **kwargs):
        self._obs, info = self.env.reset(**kwargs)
        self._crashed = False
        return self._obs, _numpy_success(info)

    def step(self, action):
        failed = {"crashed": True, "is_success": np.asarray(False)}
        if self._crashed:
            return self._obs, float("nan"), False, False, failed
        try:
            self._obs, reward, _, _, info = self.env.step(np.asarray(action, np.float32))
        except (RuntimeError, ValueError) as exc:
            log.warning("rollout crashed (%s): the rest of this rollout is skipped", exc, exc_info=True)
            self._crashed = True
            return self._obs, float("nan"), False, False, failed
        return self._obs, float(reward), False, False, _numpy_success(info)


def _numpy_success(info: dict) -> dict:
    return {**info, "is_success": np.asarray(bool(info.get("is_success", False)))}
