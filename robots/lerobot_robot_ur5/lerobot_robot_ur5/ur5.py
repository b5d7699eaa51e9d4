"""The real UR5 with the folding tool, through ur_rtde (RTDEControlInterface / RTDEReceiveInterface).

The TCP is set to the plate frame (the tool calibration `ToolGeometry.flange_pose()`), so poses
read and commanded are plate poses in the robot base frame. Each action is the paper's 7-D delta
pose, integrated onto the commanded plate pose and limited here, not by the caller: maximum linear
and angular step, workspace box, servoL speed and acceleration. Joint positions (``<joint>.pos``, as
LeRobot's commands send to return a robot to its initial position) are servoed with servoJ at most
``max_joint_step`` per command. A protective stop or a lost connection stops the arm (as far as the
controller still listens) and raises with what to do.

A camera listed in ``hand_eye_files`` sends its calibration with every frame: its intrinsics (given,
or read from the camera) and T_base_cam (`lerobot-fold-hand-eye`), as ``<cam>.fx.pos`` ..
``<cam>.qz.pos`` after the proprioception (`lerobot_fold.geometry.layout.robot_state_names`).
"""

from __future__ import annotations

import importlib
import json
import logging
from functools import cached_property
from pathlib import Path

import numpy as np
from lerobot.cameras import make_cameras_from_configs
from lerobot.robots import Robot

from lerobot_fold.geometry.action import ACTION_NAMES, ActionLimits, apply_delta_pose
from lerobot_fold.geometry.hand_eye import load_hand_eye
from lerobot_fold.geometry.kinematics import UR5Kinematics
from lerobot_fold.geometry.layout import AGENT_POS_NAMES, JOINT_FEATURE_NAMES, calibration_feature_names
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


def split_action(action: dict, robot: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(delta pose, None) for a 7-D delta action, (None, joint angles) for joint positions; ValueError
    naming what lacks otherwise. Entries beyond either (a plate pose or calibration ``.pos`` that
    LeRobot's return to the initial position interpolates too) are ignored."""
    if all(n in action for n in ACTION_NAMES):
        return np.array([float(action[n]) for n in ACTION_NAMES]), None
    if all(n in action for n in JOINT_FEATURE_NAMES):
        return None, np.array([float(action[n]) for n in JOINT_FEATURE_NAMES])
    missing = [n for n in ACTION_NAMES if n not in action]
    raise ValueError(
        f"action lacks {missing}; {robot} takes the delta pose {list(ACTION_NAMES)} or joint positions "
        f"{list(JOINT_FEATURE_NAMES)} (got {sorted(action)})"
    )


def joint_command(current: np.ndarray, target: np.ndarray, max_step: float) -> np.ndarray:
    """The next joint command towards ``target``: each joint moves at most ``max_step`` rad."""
    current, target = np.asarray(current, dtype=float), np.asarray(target, dtype=float)
    if not np.all(np.isfinite(target)):
        raise ValueError(f"joint target {target.tolist()} is not finite")
    return current + np.clip(target - current, -max_step, max_step)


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
        self.commanded_q: np.ndarray | None = None
        self.kinematics = UR5Kinematics(ToolGeometry().flange_pose().inverse())
        self.hand_eye = {cam: load_hand_eye(path, cam) for cam, path in config.hand_eye_files.items()}
        self.intrinsics: dict[str, tuple[float, ...]] = {}

    @property
    def max_joint_step(self) -> float:
        """Radians per joint-position command (a bench's return home paces itself by it)."""
        return self.config.max_joint_step

    # ------------------------------------------------------------------ features
    @cached_property
    def observation_features(self) -> dict:
        feats = dict.fromkeys(STATE_NAMES, float)
        for cam in self.config.cameras:
            if cam in self.hand_eye:
                feats |= dict.fromkeys(calibration_feature_names(cam), float)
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
        from lerobot_robot_ur5.camera_intrinsics import camera_intrinsics

        for cam in self.hand_eye:
            given = self.config.camera_intrinsics.get(cam)
            self.intrinsics[cam] = tuple(given) if given else camera_intrinsics(self.cameras[cam])
        logger.info("%s connected (dry_run=%s)", self, self.config.dry_run)

    def configure(self) -> None:
        plate_in_flange = ToolGeometry().flange_pose().inverse()
        self.control.setTcp(pose_to_rotvec(plate_in_flange))
        self.commanded = rotvec_to_pose(self.receive.getActualTCPPose())
        self.commanded_q = np.asarray(self.receive.getActualQ(), dtype=float)
        p = self.commanded.position
        if np.any(p < self.limits.workspace_low) or np.any(p > self.limits.workspace_high):
            raise ValueError(
                f"the plate is at {np.round(p, 3).tolist()} (base frame), outside --robot.workspace_low="
                f"{list(self.limits.workspace_low)} .. workspace_high={list(self.limits.workspace_high)}: "
                "jog the arm into the box with the pendant, or measure the box of your bench"
            )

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
        for cam, T in self.hand_eye.items():
            values = [*self.intrinsics[cam], *T.position, *T.quat]
            obs |= dict(zip(calibration_feature_names(cam), map(float, values), strict=True))
        for name, cam in self.cameras.items():
            obs[name] = cam.read_latest()
            if f"{name}_depth" in self.observation_features:
                obs[f"{name}_depth"] = cam.read_latest_depth()
        return obs

    def send_action(self, action: dict) -> dict:
        """A delta pose: integrated under the limits and servoed there (servoL). Joint positions: servoJ
        at most ``max_joint_step`` towards them. Returns what was sent."""
        delta, joints = split_action(action, self.name)
        if joints is not None:
            return self._servo_joints(joints)
        target, clipped = apply_delta_pose(self.commanded, delta, self.limits)
        if clipped:
            logger.warning("UR5 action limited: %s", "; ".join(clipped))
        self._check_link()
        self._send("servoL", pose_to_rotvec(target), self.config.speed, self.config.acceleration)
        sent = target.position - self.commanded.position
        q_prev = self.commanded.quat
        self.commanded = target
        return dict(zip(ACTION_NAMES, map(float, [*sent, *(target.quat - q_prev)]), strict=True))

    def _servo_joints(self, target: np.ndarray) -> dict:
        q = joint_command(self.commanded_q, target, self.config.max_joint_step)
        plate = self.kinematics.fk(q)
        outside = (plate.position < self.limits.workspace_low) | (plate.position > self.limits.workspace_high)
        if np.any(outside):
            raise ValueError(
                f"joint target {np.round(q, 4).tolist()} puts the plate at {np.round(plate.position, 3)}, "
                f"outside the workspace {self.limits.workspace_low}..{self.limits.workspace_high}: "
                "nothing was sent"
            )
        self._check_link()
        # joint speed and acceleration: the servoL ceilings' numbers, in rad/s and rad/s^2
        self._send("servoJ", q.tolist(), self.config.speed, self.config.acceleration)
        self.commanded_q, self.commanded = q, plate
        return dict(zip(JOINT_FEATURE_NAMES, map(float, q), strict=True))

    def _send(self, command: str, target: list[float], speed: float, acceleration: float) -> None:
        """One servoL / servoJ over 1/frequency s (only logged in a dry run); stops the arm and raises
        if the link fails or the controller refuses."""
        c = self.config
        if c.dry_run:
            logger.info("dry run: %s(%s)", command, np.round(target, 4).tolist())
            if c.dry_run_log:
                entry = {"command": command, "target": list(map(float, target)), "speed": speed}
                entry |= {"acceleration": acceleration, "time": 1.0 / c.frequency}
                Path(c.dry_run_log).parent.mkdir(parents=True, exist_ok=True)
                with open(c.dry_run_log, "a") as f:
                    f.write(json.dumps(entry) + "\n")
            return
        try:
            ok = getattr(self.control, command)(
                target, speed, acceleration, 1.0 / c.frequency, c.servo_lookahead_s, c.servo_gain
            )
        except Exception as e:
            self._emergency_stop()
            raise ConnectionError(
                f"sending to the UR5 at {c.robot_ip} failed ({e}); the arm was told to stop"
            ) from e
        if ok is False:
            self._check_link()
            raise RuntimeError(
                f"the UR5 controller refused {command} (not in Remote Control, or a stop): "
                "check the pendant, then reconnect"
            )
