"""`--robot.type=ur5_sim`: the UR5's MuJoCo twin; `--robot.type=fold_demonstrator`: the demonstrator's rig.

Same features as the real `ur5`, named as LeRobot's `lerobot-rollout` passes them to a policy:
``observation.state`` holds the joint angles and the plate pose, then each camera's calibration
(`lerobot_fold.geometry.layout.robot_state_names`); each camera sends RGB and depth (``<cam>_depth``,
uint16 millimetres). Actions: the 7-D delta pose, or joint positions (``<joint>.pos``: LeRobot's
return to the initial position), driven at most `MAX_JOINT_STEP` per command.

Episodes: the arm sent back to its home joints (`lerobot-rollout`'s reset and teardown) ends one, and
the garment is laid out again there and then (seed + 1, world reset), as an operator does in the reset
phase between two runs on the bench: the next episode's time goes to the policy, not to laying out
its world (a mid fold's start is two folds of the expert's). The `fold_expert` teleoperator marks
its fold as over; the next observation then finds the next world.
With ``verdicts_file`` each finished episode's verdict is appended there
(`lerobot_fold.evaluation.sim_verdicts`): the score of a run, kept out of the observation.
"""

from __future__ import annotations

import numpy as np
from lerobot.robots import Robot

from lerobot_fold.evaluation.sim_verdicts import append_verdict, verdict_of
from lerobot_fold.geometry.action import ACTION_NAMES
from lerobot_fold.geometry.camera import MM_PER_M
from lerobot_fold.geometry.layout import JOINT_FEATURE_NAMES, calibration_feature_names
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
from lerobot_robot_ur5.ur5 import STATE_NAMES, joint_command, split_action

# Under lerobot-record: the expert ends its episodes (see `lerobot_fold.sim.record_hook`).
record_hook.install()
# Joint-position commands: LeRobot streams them at 50 Hz when it returns a robot to its initial position;
# each is simulated for that period and moves every joint at most MAX_JOINT_STEP (1 rad/s).
JOINT_COMMAND_DT = 0.02
MAX_JOINT_STEP = 0.02
# A command whose target is this close to the home joints (rad) ends the episode: the next observation
# finds the arm home and the garment laid out again.
HOME_TOLERANCE = 1e-3


class UR5Sim(SimulatedDeviceMixin, Robot):
    config_class = UR5SimConfig
    name = "ur5_sim"

    def __init__(self, config: UR5SimConfig):
        super().__init__(config)
        self.config = config
        self.key = config.id or DEFAULT_ID
        self.cameras = {}  # simulated cameras render inside the world, not through LeRobot cameras
        self._connected = False
        self._logged: int | None = None  # the last episode whose verdict was logged

    @property
    def observation_features(self) -> dict:
        c = self.config
        feats = dict.fromkeys(STATE_NAMES, float)
        for cam in c.camera_names:
            feats |= dict.fromkeys(calibration_feature_names(cam), float)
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
        if self._connected:
            self._log_verdict(get_session(self.key))  # the last episode
        close_session(self.key)
        self._connected = False

    def _log_verdict(self, session) -> None:
        """Append the finished episode's verdict to ``verdicts_file`` (if set and the episode acted)."""
        steps = session.env.steps
        if self.config.verdicts_file and steps > 0 and self._logged != session.episode:
            self._logged = session.episode
            verdict = verdict_of(
                session.info,
                session.episode,
                session.world_seed,
                steps,
                session.success_info,
                session.success_step,
            )
            append_verdict(self.config.verdicts_file, verdict)

    # ------------------------------------------------------------------ the bench's own steps
    max_joint_step = MAX_JOINT_STEP

    def lay_out_garment(self, seed: int | None = None) -> None:
        """Between two runs: the world laid out again (the arm home, the garment flat), from ``seed``
        (default: the next episode's), as `lerobot-fold-train --robot.type=ur5_sim` asks for each rollout."""
        session = get_session(self.key)
        self._log_verdict(session)
        session.next_episode(seed)

    def episode_verdict(self) -> dict:
        """The simulator's verdict on the episode so far (a `FoldEnv` step's info): a metric for logs and
        the rollouts dataset, never an input of the learner."""
        return dict(get_session(self.key).info)

    def get_observation(self) -> dict:
        if not self._connected:
            raise ConnectionError(f"{self} is not connected: call connect() first")
        session = get_session(self.key)
        if session.episode_over:
            self._log_verdict(session)
            session.next_episode()
        if session.observation is None:  # moved without a delta action (joint commands): look again
            session.observation = session.env.observe()
        obs, world = session.observation, session.env.world
        out = dict(zip(STATE_NAMES, map(float, obs["agent_pos"]), strict=True))
        K = world.intrinsics()
        for cam in self.config.camera_names:
            T = world.camera_in_base(cam)
            values = [K.fx, K.fy, K.cx, K.cy, *T.position, *T.quat]
            out |= dict(zip(calibration_feature_names(cam), map(float, values), strict=True))
        for cam in self.config.camera_names:
            out[cam] = obs["pixels"][cam]
            if self.config.depth:
                # whole millimetres, floored (a depth sensor's): the shipped recipes were measured so, and
                # rounding instead moves the main job's encoded board by up to 3.3 cm
                # (docs/experiments/depth_quantization.md)
                out[f"{cam}_depth"] = np.clip(obs["depth"][cam] * MM_PER_M, 0, 65535).astype(np.uint16)
        return out

    def send_action(self, action: dict) -> dict:
        """A delta pose steps the world one control period; joint positions drive the arm there
        (`MAX_JOINT_STEP` per action); sent home, the episode ends and the next world is laid out."""
        if not self._connected:
            raise ConnectionError(f"{self} is not connected: call connect() first")
        session = get_session(self.key)
        delta, joints = split_action(action, self.name)
        if joints is not None:
            return self._drive_joints(session, joints)
        a = np.asarray(delta, dtype=np.float32)
        observation, _, terminated, _, info = session.env.step(a)
        session.stepped(observation, terminated, info)
        return dict(zip(ACTION_NAMES, map(float, a), strict=True))

    def _drive_joints(self, session, target: np.ndarray) -> dict:
        env = session.env
        if self.config.embodiment != "robot":
            raise ValueError(f"{self.name} has no joints to drive: send the delta pose {list(ACTION_NAMES)}")
        world = env.world
        q = joint_command(world.joint_target, target, MAX_JOINT_STEP)
        world.set_joint_target(q)
        world.step(max(1, int(round(JOINT_COMMAND_DT / world.model.opt.timestep))))
        session.observation = None
        # home after an episode that acted: once, however often the home command is repeated there
        if env.steps > 0 and np.max(np.abs(target - world.home_q)) < HOME_TOLERANCE:
            self._log_verdict(session)
            session.next_episode()
        return dict(zip(JOINT_FEATURE_NAMES, map(float, q), strict=True))


class FoldDemonstrator(UR5Sim):
    config_class = FoldDemonstratorConfig
    name = "fold_demonstrator"
