"""`--robot.type=ur5_sim`: the UR5's MuJoCo twin; `--robot.type=fold_demonstrator`: the demonstrator's rig.

Same feature names as the real `ur5` (joint angles, plate pose, cameras with depth, the 7-D delta
pose), plus each camera's intrinsics and extrinsics as named floats: `lerobot-record` writes them as
`observation.intrinsics.<cam>` / `observation.extrinsics.<cam>` (`lerobot_fold.sim.record_hook`), so
`observation.state` holds the 13 proprioceptive entries, as the env sends. Episodes: the `fold_expert`
teleoperator marks a fold as over; the next observation starts a new episode (seed + 1, world reset).
"""

from __future__ import annotations

import numpy as np
from lerobot.robots import Robot

from lerobot_fold.geometry.action import ACTION_NAMES
from lerobot_fold.geometry.layout import CALIBRATION_NAMES
from lerobot_fold.sim import record_hook
from lerobot_fold.sim.env import FoldEnv
from lerobot_fold.sim.session import (
    DEFAULT_ID,
    SimulatedDeviceMixin,
    close_session,
    get_session,
    open_session,
)
from lerobot_robot_ur5.config_ur5_sim import FoldDemonstratorConfig, UR5SimConfig
from lerobot_robot_ur5.ur5 import STATE_NAMES

# Under lerobot-record (which builds the robot before its dataset's features): the cameras' calibration
# as features of its own, not state entries.
record_hook.install()


class UR5Sim(SimulatedDeviceMixin, Robot):
    config_class = UR5SimConfig
    name = "ur5_sim"

    def __init__(self, config: UR5SimConfig):
        super().__init__(config)
        self.config = config
        self.key = config.id or DEFAULT_ID
        self.cameras = {}  # simulated cameras render inside the world, not through LeRobot cameras
        self._connected = False

    @property
    def observation_features(self) -> dict:
        c = self.config
        feats = dict.fromkeys(STATE_NAMES, float)
        for cam in c.camera_names:
            feats |= {f"{cam}.{n}": float for n in CALIBRATION_NAMES}
        for cam in c.camera_names:
            feats[cam] = (c.image_height, c.image_width, 3)
            if c.depth:
                feats[f"{cam}_depth"] = (c.image_height, c.image_width, 1)
        return feats

    @property
    def action_features(self) -> dict:
        return dict.fromkeys(ACTION_NAMES, float)

    def connect(self, calibrate: bool = True) -> None:
        c = self.config
        env = FoldEnv(
            task=c.task,
            garment=c.garment,
            embodiment=c.embodiment,
            seed=c.seed,
            randomize=c.randomize,
            cameras=c.camera_names,
            image_width=c.image_width,
            image_height=c.image_height,
            depth=c.depth,
        )
        open_session(self.key, env, c.seed)
        self._connected = True

    def disconnect(self) -> None:
        close_session(self.key)
        self._connected = False

    def get_observation(self) -> dict:
        if not self._connected:
            raise ConnectionError(f"{self} is not connected: call connect() first")
        session = get_session(self.key)
        if session.episode_over:
            session.next_episode()
        obs, world = session.observation, session.env.world
        out = dict(zip(STATE_NAMES, map(float, obs["agent_pos"]), strict=True))
        K = world.intrinsics()
        for cam in self.config.camera_names:
            T = world.camera_in_base(cam)
            values = [K.fx, K.fy, K.cx, K.cy, *T.position, *T.quat]
            out |= {f"{cam}.{n}": float(v) for n, v in zip(CALIBRATION_NAMES, values, strict=True)}
            out[cam] = obs["pixels"][cam]
            if self.config.depth:
                out[f"{cam}_depth"] = np.clip(obs["depth"][cam] * 1000.0, 0, 65535).astype(np.uint16)
        return out

    def send_action(self, action: dict) -> dict:
        if not self._connected:
            raise ConnectionError(f"{self} is not connected: call connect() first")
        missing = [n for n in ACTION_NAMES if n not in action]
        if missing:
            raise ValueError(f"action lacks {missing}; {self.name} takes {list(ACTION_NAMES)}")
        session = get_session(self.key)
        a = np.array([float(action[n]) for n in ACTION_NAMES], dtype=np.float32)
        session.observation, _, terminated, _, session.info = session.env.step(a)
        session.terminated = terminated
        return dict(zip(ACTION_NAMES, map(float, a), strict=True))


class FoldDemonstrator(UR5Sim):
    config_class = FoldDemonstratorConfig
    name = "fold_demonstrator"
