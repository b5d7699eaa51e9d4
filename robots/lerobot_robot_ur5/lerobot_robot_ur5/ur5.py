"""The real UR5 with the folding tool, through ur_rtde (RTDEControlInterface / RTDEReceiveInterface).

The TCP is set to the plate frame (the tool calibration `ToolGeometry.flange_pose()`), so poses
read and commanded are plate poses in the robot base frame. Each action is the paper's 7-D delta
pose, integrated onto the commanded plate pose and limited here, not by the caller: maximum linear
and angular step, workspace box, servoL speed and acceleration. A protective stop or a lost
connection stops the arm (as far as the controller still listens) and raises with what to do.
"""

from __future__ import annotations

import importlib
import logging
from functools import cached_property

import numpy as np
from lerobot.cameras import make_cameras_from_configs
from lerobot.robots import Robot

from lerobot_fold.geometry.action import ACTION_NAMES, ActionLimits, apply_delta_pose
from lerobot_fold.geometry.layout import AGENT_POS_NAMES
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose, quat_from_matrix
from lerobot_robot_ur5.config_ur5 import UR5Config

logger = logging.getLogger(__name__)
# The arm's float features, shared by the real arm and its twin: joint angles, then the plate pose.
STATE_NAMES = AGENT_POS_NAMES


def pose_to_rotvec(pose: Pose) -> list[float]:
    """UR pose vector [x, y, z, rx, ry, rz] (axis-angle) of a pose."""
    import cv2

    rvec, _ = cv2.Rodrigues(pose.rotation)
    return [*map(float, pose.position), *map(float, rvec.ravel())]


def rotvec_to_pose(v) -> Pose:
    import cv2

    R, _ = cv2.Rodrigues(np.asarray(v[3:6], dtype=float))
    return Pose(np.asarray(v[:3], dtype=float), quat_from_matrix(R))


def _default_rtde(robot_ip: str):
    try:
        import rtde_control
        import rtde_receive
    except ImportError as e:
        raise ImportError(
            "--robot.type=ur5 needs ur_rtde: `pip install ur_rtde` (or the plugin's [hardware] extra)"
        ) from e
    return rtde_control.RTDEControlInterface(robot_ip), rtde_receive.RTDEReceiveInterface(robot_ip)


class UR5(Robot):
    config_class = UR5Config
    name = "ur5"

    def __init__(self, config: UR5Config):
        super().__init__(config)
        self.config = config
        self.cameras = make_cameras_from_configs(config.cameras)
        self.limits = ActionLimits(
            config.max_linear_step,
            config.max_angular_step,
            tuple(config.workspace_low),
            tuple(config.workspace_high),
        )
        self.control = self.receive = None
        self.commanded: Pose | None = None

    # ------------------------------------------------------------------ features
    @cached_property
    def observation_features(self) -> dict:
        feats = dict.fromkeys(STATE_NAMES, float)
        for cam, cfg in self.config.cameras.items():
            feats[cam] = (cfg.height, cfg.width, 3)
            if getattr(cfg, "use_depth", False):
                feats[f"{cam}_depth"] = (cfg.height, cfg.width, 1)
        return feats

    @cached_property
    def action_features(self) -> dict:
        return dict.fromkeys(ACTION_NAMES, float)

    # ------------------------------------------------------------------ lifecycle
    @property
    def is_connected(self) -> bool:
        return (
            self.control is not None
            and self.receive is not None
            and all(c.is_connected for c in self.cameras.values())
        )

    @property
    def is_calibrated(self) -> bool:
        return True  # joint encoders are absolute; the tool calibration is `ToolGeometry`

    def calibrate(self) -> None:
        pass

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise RuntimeError(f"{self} is already connected")
        factory = _default_rtde
        if self.config.rtde_factory:
            module, _, fn = self.config.rtde_factory.partition(":")
            factory = getattr(importlib.import_module(module), fn)
        self.control, self.receive = factory(self.config.robot_ip)
        self.configure()
        for cam in self.cameras.values():
            cam.connect()
        logger.info("%s connected (dry_run=%s)", self, self.config.dry_run)

    def configure(self) -> None:
        plate_in_flange = ToolGeometry().flange_pose().inverse()
        self.control.setTcp(pose_to_rotvec(plate_in_flange))
        self.commanded = rotvec_to_pose(self.receive.getActualTCPPose())

    def disconnect(self) -> None:
        if self.control is not None:
            try:
                self.control.servoStop()
                self.control.stopScript()
                self.control.disconnect()
            except Exception as e:  # the link may already be gone
                logger.warning("stopping the UR5 on disconnect failed: %s", e)
        if self.receive is not None:
            try:
                self.receive.disconnect()
            except Exception as e:
                logger.warning("closing RTDE receive failed: %s", e)
        for cam in self.cameras.values():
            if cam.is_connected:
                cam.disconnect()
        self.control = self.receive = None

    # ------------------------------------------------------------------ I/O
    def _check_link(self) -> None:
        if self.control is None or self.receive is None:
            raise ConnectionError(f"{self} is not connected: call connect() first")
        if not (self.receive.isConnected() and self.control.isConnected()):
            self._emergency_stop()
            raise ConnectionError(
                f"RTDE connection to the UR5 at {self.config.robot_ip} was lost mid-episode; "
                "the arm was told to stop. Check the network cable and the controller's Remote Control "
                "mode, then reconnect."
            )
        if self.receive.isProtectiveStopped():
            self._emergency_stop()
            raise RuntimeError(
                "the UR5 is in a protective stop: clear it on the teach pendant, check the "
                "workspace, then reconnect"
            )

    def _emergency_stop(self) -> None:
        try:
            self.control.servoStop()
            self.control.stopScript()
        except Exception as e:
            logger.error("could not stop the UR5 (%s): press the emergency stop if it still moves", e)

    def get_observation(self) -> dict:
        self._check_link()
        q = self.receive.getActualQ()
        plate = rotvec_to_pose(self.receive.getActualTCPPose())
        obs = dict(zip(STATE_NAMES, map(float, [*q, *plate.position, *plate.quat]), strict=True))
        for name, cam in self.cameras.items():
            obs[name] = cam.read_latest()
            if f"{name}_depth" in self.observation_features:
                obs[f"{name}_depth"] = cam.read_latest_depth()
        return obs

    def send_action(self, action: dict) -> dict:
        """Integrate the delta pose under the limits and servo the plate there; returns what was sent."""
        missing = [n for n in ACTION_NAMES if n not in action]
        if missing:
            raise ValueError(f"action lacks {missing}; the UR5 takes {list(ACTION_NAMES)}")
        a = np.array([float(action[n]) for n in ACTION_NAMES])
        target, clipped = apply_delta_pose(self.commanded, a, self.limits)
        if clipped:
            logger.warning("UR5 action limited: %s", "; ".join(clipped))
        self._check_link()
        command = pose_to_rotvec(target)
        if self.config.dry_run:
            logger.info("dry run: servoL(%s)", np.round(command, 4).tolist())
        else:
            try:
                ok = self.control.servoL(
                    command,
                    self.config.speed,
                    self.config.acceleration,
                    1.0 / self.config.frequency,
                    self.config.servo_lookahead_s,
                    self.config.servo_gain,
                )
            except Exception as e:
                self._emergency_stop()
                raise ConnectionError(
                    f"sending to the UR5 at {self.config.robot_ip} failed ({e}); the arm was told to stop"
                ) from e
            if ok is False:
                self._check_link()
                raise RuntimeError(
                    "the UR5 controller refused servoL (not in Remote Control, or a stop): "
                    "check the pendant, then reconnect"
                )
        sent = target.position - self.commanded.position
        q_prev = self.commanded.quat
        self.commanded = target
        return dict(zip(ACTION_NAMES, map(float, [*sent, *(target.quat - q_prev)]), strict=True))
