"""A `FoldEnv` as PILQR samples it: no early termination, and a crashed simulation turned into NaN costs."""

from __future__ import annotations

import logging

import gymnasium as gym
import numpy as np

from lerobot_fold.geometry.layout import AGENT_POS_NAMES
from lerobot_fold.geometry.tasks import PHASES, task_description
from lerobot_fold.pilqr.rollout_dataset import RolloutRecord

log = logging.getLogger(__name__)
# The per-step ``info`` entries a training rollout carries for the rollouts dataset: each sub-process
# (Table I), solved by this step.
PHASE_KEYS = tuple(f"phase_{name}" for name in PHASES)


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
        return self._obs, training_info(info)

    def step(self, action):
        failed = {"crashed": True, **training_info({})}
        if self._crashed:
            return self._obs, float("nan"), False, False, failed
        try:
            self._obs, reward, _, _, info = self.env.step(np.asarray(action, np.float32))
        except (RuntimeError, ValueError) as exc:
            log.warning("rollout crashed (%s): the rest of this rollout is skipped", exc, exc_info=True)
            self._crashed = True
            return self._obs, float("nan"), False, False, failed
        return self._obs, float(reward), False, False, training_info(info)


def training_info(info: dict) -> dict:
    """``info`` with ``is_success`` and one ``phase_<name>`` flag per sub-process as numpy booleans,
    the entries TorchRL's info reader copies into a rollout (a crashed step: all False)."""
    phases = info.get("phases", {})
    return {
        **info,
        "is_success": np.asarray(bool(info.get("is_success", False))),
        **{
            key: np.asarray(bool(phases.get(name, False)))
            for key, name in zip(PHASE_KEYS, PHASES, strict=True)
        },
    }


def fold_rollout_record(
    task: str, fps: float, camera: str | None = None, extra: dict | None = None, garment: str | None = None
) -> RolloutRecord:
    """What a fold's training rollouts store (`RolloutRecord`): the sub-process flags of each step and,
    with a ``camera``, the robot's proprioception (``observation.state``, as the robot plugins record
    it) and that camera's frames; ``extra``: more observation features (name -> (key, names))."""
    outcomes = {f"next.phase.{name}": (key, (name,)) for key, name in zip(PHASE_KEYS, PHASES, strict=True)}
    observations = dict(extra or {})
    videos = {}
    if camera is not None:
        observations = {"observation.state": ("agent_pos", AGENT_POS_NAMES), **observations}
        videos = {f"observation.images.{camera}": ("pixels", camera)}
    return RolloutRecord(
        fps=fps,
        task=task_description(task, garment),
        robot_type="ur5_sim",
        observations=observations,
        outcomes=outcomes,
        videos=videos,
    )
