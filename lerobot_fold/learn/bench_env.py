"""A fold robot as PILQR's training env: the LeRobot Robot API (connect, get_observation, send_action).

`RobotFoldEnv` is a gymnasium env with `FoldEnv`'s observation (``flat_keys``: ``agent_pos``,
``pixels``, ``depth.<cam>`` in metres, ``intrinsics.<cam>``, ``extrinsics.<cam>``, ``frame_index``),
built from what the robot sends: its joints and plate pose, its camera's RGB-D frames and the
calibration it sends with them (`lerobot_fold.geometry.layout.robot_state_names`). So the training
transforms, costs and rollouts dataset run on a robot as on the simulated workspace.

Between two rollouts (``reset``) the garment is laid out again: a robot that can do it itself does
(`ur5_sim`'s ``lay_out_garment(seed)``: the seeded world, its arm home); otherwise the arm goes home at
its own joint speed (``max_joint_step`` rad per command, the robot's rate) and the operator lays it
out, while the env waits ``reset_time_s`` or for Enter (as `lerobot-record`'s reset phase). A robot
that fails (a protective stop, a lost link, a refused command) raises `BenchStopError`, which the
trainer does not take for a crashed simulation: the run stops, with every rollout done so far kept.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_fold.geometry.action import ACTION_NAMES, ActionLimits
from lerobot_fold.geometry.camera import MM_PER_M
from lerobot_fold.geometry.layout import (
    AGENT_POS_DIM,
    AGENT_POS_NAMES,
    JOINT_FEATURE_NAMES,
    calibration_feature_names,
)
from lerobot_fold.geometry.tasks import PHASES

log = logging.getLogger(__name__)
# How close to home is home (rad).
HOME_TOLERANCE = 1e-3


class BenchStopError(Exception):
    """The robot stopped or failed mid-run (not a crashed simulation): stop the run, keep what is done."""


def wait_for_operator(reset_time_s: float | None) -> None:
    """The operator lays the garment out: ``reset_time_s`` seconds, or until Enter (None)."""
    if reset_time_s is None:
        input("Lay the garment out on the board, clear the workspace, then press Enter ")
    else:
        log.info("laying the garment out: %.0f s", reset_time_s)
        time.sleep(reset_time_s)


class RobotFoldEnv(gym.Env):
    """``make_robot()`` (a LeRobot `Robot`, connected at the first reset) as a fold env of ``camera``."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        make_robot: Callable[[], object],
        camera: str = "workspace",
        reset_time_s: float | None = None,
        limits: ActionLimits | None = None,
    ):
        self.camera, self.reset_time_s = camera, reset_time_s
        self.robot = make_robot()  # connected at the first reset
        self.connected = False
        self.home: np.ndarray | None = None
        self._steps = 0
        features = self.robot.observation_features
        needed = [*AGENT_POS_NAMES, *calibration_feature_names(camera), camera, f"{camera}_depth"]
        missing = [k for k in needed if k not in features]
        if missing:
            raise ValueError(
                f"the robot {self.robot.name} does not send {missing}: training on a robot needs its "
                f"camera {camera!r} with depth and its calibration (a ur5: --robot.cameras with "
                "use_depth and --robot.hand_eye_files from lerobot-fold-hand-eye)"
            )
        self.observation_space = self._spaces(features[camera])
        limits = limits or ActionLimits()
        lim = np.array([limits.max_linear_step] * 3 + [1.0] * 4, dtype=np.float32)
        self.action_space = spaces.Box(-lim, lim, dtype=np.float32)

    # ------------------------------------------------------------------ robot
    def _connect(self) -> None:
        self._guard(self.robot.connect)
        self.connected = True
        self.home = self._joints(self._guard(self.robot.get_observation))

    def _spaces(self, shape: tuple) -> spaces.Dict:
        h, w = shape[:2]
        c = self.camera
        return spaces.Dict(
            {
                "agent_pos": spaces.Box(-np.inf, np.inf, (AGENT_POS_DIM,), np.float32),
                "pixels": spaces.Dict({c: spaces.Box(0, 255, (h, w, 3), np.uint8)}),
                "frame_index": spaces.Box(0, np.iinfo(np.int64).max, (1,), np.int64),
                f"depth.{c}": spaces.Box(0, np.inf, (h, w, 1), np.float32),
                f"intrinsics.{c}": spaces.Box(0, np.inf, (4,), np.float32),
                f"extrinsics.{c}": spaces.Box(-np.inf, np.inf, (7,), np.float32),
            }
        )

    def _guard(self, fn, *args):
        """``fn(*args)``; a robot's failure as `BenchStopError` naming it."""
        try:
            return fn(*args)
        except (ConnectionError, RuntimeError, OSError) as e:
            raise BenchStopError(f"the robot stopped the run: {e}") from e

    @staticmethod
    def _joints(observation: dict) -> np.ndarray:
        return np.array([float(observation[n]) for n in JOINT_FEATURE_NAMES])

    def go_home(self) -> None:
        """Joint commands to the joints the robot had when it connected, each at most its
        ``max_joint_step``, at its command rate."""
        q = self._joints(self._guard(self.robot.get_observation))
        step = float(getattr(self.robot, "max_joint_step", 0.02))
        n = int(np.ceil(np.max(np.abs(self.home - q)) / step - HOME_TOLERANCE))
        # a real arm takes one command per control period (its config's frequency); a simulated one at once
        rate = getattr(getattr(self.robot, "config", None), "frequency", None)
        for i in range(1, max(n, 1) + 1):
            target = q + (self.home - q) * i / max(n, 1)
            self._guard(
                self.robot.send_action, dict(zip(JOINT_FEATURE_NAMES, map(float, target), strict=True))
            )
            if rate:
                time.sleep(1.0 / rate)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        # the world a simulated bench lays out: `FoldEnv`'s (the seed given, else one drawn from it)
        world_seed = seed if seed is not None else int(self.np_random.integers(2**31 - 1))
        if not self.connected:
            self._connect()
        if hasattr(self.robot, "lay_out_garment"):
            self._guard(self.robot.lay_out_garment, world_seed)
        elif self._steps:  # once per rollout, however often the trainer resets before it
            self.go_home()
            wait_for_operator(self.reset_time_s)
        self._steps = 0
        return self._observation(), self._info()

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        self._guard(self.robot.send_action, dict(zip(ACTION_NAMES, map(float, a), strict=True)))
        self._steps += 1
        info = self._info()
        return self._observation(), float(info["sub_processes"]) / 4, False, False, info

    def _observation(self) -> dict:
        raw = self._guard(self.robot.get_observation)
        c = self.camera
        calibration = np.array([raw[n] for n in calibration_feature_names(c)], np.float32)
        depth = np.asarray(raw[f"{c}_depth"])
        depth = depth.astype(np.float32) / MM_PER_M if depth.dtype.kind in "iu" else depth.astype(np.float32)
        return {
            "agent_pos": np.array([raw[n] for n in AGENT_POS_NAMES], np.float32),
            "pixels": {c: np.asarray(raw[c], np.uint8)},
            "frame_index": np.array([self._steps], np.int64),
            f"depth.{c}": depth.reshape(*depth.shape[:2], 1),
            f"intrinsics.{c}": calibration[:4],
            f"extrinsics.{c}": calibration[4:],
        }

    def _info(self) -> dict:
        """The robot's verdict where it has one (`ur5_sim`: the simulator's, for logs and the rollouts
        dataset only); a real bench's sub-processes are scored by its operator."""
        verdict = self.robot.episode_verdict() if hasattr(self.robot, "episode_verdict") else {}
        phases = {p: bool(verdict.get("phases", {}).get(p, False)) for p in PHASES}
        return {
            "is_success": bool(verdict.get("is_success", False)),
            "phases": phases,
            "sub_processes": int(verdict.get("sub_processes", 0)),
        }

    def close(self):
        if self.connected:
            self.connected = False
            if self.robot.is_connected:
                self.robot.disconnect()
