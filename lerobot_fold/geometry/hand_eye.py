"""Eye-to-hand calibration: the fixed camera's pose in the robot's base frame, ``T_base_cam``.

Each recorded pose pairs the plate pose the robot reports (``T_base_plate``) with the one the camera
measures from the ArUco cube (``T_cam_plate``); each gives ``T_base_cam = T_base_plate @ inv(T_cam_plate)``
(docs/real_robot.md, "Camera to robot base"). They are averaged: the rotation by the quaternion mean
(the principal eigenvector of sum q q^T, blind to each quaternion's sign), the position as the one that
puts every measured plate where the robot says it is, given that rotation (least squares:
p = mean(p_base_plate - R t_cam_plate)). Averaging the per-pose positions themselves would carry each
pose's rotation error over the camera's lever arm (1 degree at 1 m moves the camera 17 mm).

The calibration is stored as JSON (`save_hand_eye`) and read back by the robot's config (`load_hand_eye`).
Positions in metres, rotations in radians, quaternions (w, x, y, z); the camera frame is OpenCV's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_fold.geometry.transforms import Pose, matrix_from_quat, quat_from_matrix, rotation_angle
from lerobot_fold.utils.files import read_json, write_json

MIN_POSES = 3
MAX_RESIDUAL_M = 0.005  # docs/real_robot.md: the residuals stay below about 5 mm
FRAME = "T_base_cam, OpenCV camera frame"
QUAT_UNIT_TOL = 1e-6
RIGID_TOL = 1e-6  # how far a 4 x 4 input's rotation may be from orthonormal
FIELDS = ("frame", "camera", "position_m", "quaternion_wxyz", "n", "residuals")


@dataclass(frozen=True)
class HandEyeResult:
    """``T_base_cam`` and how well each pose agrees with it.

    position_residuals_m[i]: distance between pose i's plate placed through the solved camera
    (``T_base_cam @ T_cam_plate[i]``) and the robot's ``T_base_plate[i]``; rotation_residuals_rad[i]: the
    angle between pose i's own ``T_base_cam`` rotation and the solved one. n: the number of poses.
    """

    T_base_cam: Pose
    position_residuals_m: np.ndarray
    rotation_residuals_rad: np.ndarray
    n: int

    @property
    def worst_pose(self) -> int:
        """Index of the pose with the largest position residual."""
        return int(np.argmax(self.position_residuals_m))

    def stats(self) -> dict[str, float]:
        """RMS and maximum of the residuals (metres, radians)."""
        p, r = self.position_residuals_m, self.rotation_residuals_rad
        return {
            "position_rms_m": float(np.sqrt(np.mean(p**2))),
            "position_max_m": float(p.max()),
            "rotation_rms_rad": float(np.sqrt(np.mean(r**2))),
            "rotation_max_rad": float(r.max()),
        }


class HandEyeResidualError(ValueError):
    """The solved calibration leaves a pose further off than allowed; ``result`` holds it anyway."""

    def __init__(self, message: str, result: HandEyeResult):
        super().__init__(message)
        self.result = result


def quaternion_mean(quats: np.ndarray) -> np.ndarray:
    """Mean rotation (w, x, y, z; w >= 0) of unit quaternions (N x 4): the principal eigenvector of
    sum q q^T, so q and -q count as the same rotation."""
    q = np.asarray(quats, float)
    _, vectors = np.linalg.eigh(q.T @ q)
    mean = vectors[:, -1]
    return mean if mean[0] >= 0 else -mean


def _as_pose(value, name: str, i: int) -> Pose:
    """``value`` (a Pose or a 4 x 4 rigid transform) as a Pose; ValueError naming ``name[i]`` otherwise."""
    if isinstance(value, Pose):
        T = value.matrix()
    else:
        T = np.asarray(value, dtype=float)
        if T.shape != (4, 4):
            raise ValueError(f"{name}[{i}] must be a Pose or a 4 x 4 transform, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ValueError(
            f"{name}[{i}] contains NaN or inf: a failed estimate or reading; drop that pose and solve again"
        )
    R = T[:3, :3]
    rigid = np.allclose(T[3], [0, 0, 0, 1]) and np.allclose(R.T @ R, np.eye(3), atol=RIGID_TOL)
    if not rigid or np.linalg.det(R) <= 0:
        raise ValueError(f"{name}[{i}] is not a rigid transform (its rotation is not orthonormal)")
    return value if isinstance(value, Pose) else Pose.from_matrix(T)


def solve_camera_in_base(
    T_base_plate: list[Pose], T_cam_plate: list[Pose], max_residual_m: float = MAX_RESIDUAL_M
) -> HandEyeResult:
    """``T_base_cam`` from matching plate poses in the robot's base frame and in the camera frame.

    Each entry is a `Pose` or a 4 x 4 rigid transform. Raises ValueError for fewer than 3 poses,
    lists of different lengths, a NaN or inf, and (`HandEyeResidualError`) a pose whose position
    residual exceeds ``max_residual_m`` (metres; ``math.inf`` to accept any).
    """
    if not (max_residual_m > 0):
        raise ValueError(f"max_residual_m={max_residual_m!r} must be > 0 (metres; math.inf accepts any)")
    if len(T_base_plate) != len(T_cam_plate):
        raise ValueError(
            f"{len(T_base_plate)} robot plate poses (T_base_plate) but {len(T_cam_plate)} camera ones "
            "(T_cam_plate): pass one pair per recorded pose, in the same order"
        )
    n = len(T_base_plate)
    if n < MIN_POSES:
        raise ValueError(
            f"{n} poses: the calibration needs at least {MIN_POSES} (10-20 advised), each with the "
            "cube seen by the camera; record more tool poses"
        )
    base = [_as_pose(T, "T_base_plate", i) for i, T in enumerate(T_base_plate)]
    cam = [_as_pose(T, "T_cam_plate", i) for i, T in enumerate(T_cam_plate)]
    R_each = [b.rotation @ c.rotation.T for b, c in zip(base, cam, strict=True)]
    q_mean = quaternion_mean(np.array([quat_from_matrix(R) for R in R_each]))
    R = matrix_from_quat(q_mean)
    p_base = np.array([b.position for b in base])
    p_cam = np.array([c.position for c in cam])
    position = np.mean(p_base - p_cam @ R.T, axis=0)
    result = HandEyeResult(
        T_base_cam=Pose(position, q_mean),
        position_residuals_m=np.linalg.norm(p_cam @ R.T + position - p_base, axis=1),
        rotation_residuals_rad=np.array([rotation_angle(R, R_i) for R_i in R_each]),
        n=n,
    )
    worst = result.worst_pose
    if result.position_residuals_m[worst] > max_residual_m:
        raise HandEyeResidualError(
            f"pose {worst} is {result.position_residuals_m[worst] * 1000:.1f} mm off the solved camera "
            f"(allowed {max_residual_m * 1000:.1f} mm; RMS over all {n} poses "
            f"{result.stats()['position_rms_m'] * 1000:.1f} mm): check that pose's marker detection "
            "(a wrong or flipped face), that the camera and the robot were read at the same moment (the "
            "tool at rest), that the camera did not move while recording and that the intrinsics are the "
            "camera's; then drop that pose or record again",
            result,
        )
    return result


def save_hand_eye(path: str | Path, result: HandEyeResult, camera: str) -> Path:
    """Write ``result`` for ``camera`` as JSON at ``path`` (atomically); returns the path."""
    if not camera:
        raise ValueError("camera must name the calibrated camera (the robot config's key, e.g. workspace)")
    T = result.T_base_cam
    return write_json(
        path,
        {
            "frame": FRAME,
            "camera": camera,
            "position_m": [float(v) for v in T.position],
            "quaternion_wxyz": [float(v) for v in T.quat],
            "n": int(result.n),
            "residuals": result.stats(),
        },
    )


def load_hand_eye(path: str | Path, camera: str | None = None) -> Pose:
    """``T_base_cam`` saved by `save_hand_eye` at ``path``; ``camera``: refuse a file of another camera.

    FileNotFoundError for a missing file, ValueError for a damaged one or a wrong camera.
    """
    path = Path(path)
    todo = "run lerobot-fold-hand-eye again to write it"
    if not path.is_file():
        raise FileNotFoundError(f"hand-eye calibration {path} does not exist: {todo} (docs/real_robot.md)")
    data = read_json(path, todo, "hand-eye calibration ")
    if not isinstance(data, dict) or any(k not in data for k in FIELDS):
        found = sorted(data) if isinstance(data, dict) else type(data).__name__
        raise ValueError(
            f"hand-eye calibration {path} is not one: it needs the fields {list(FIELDS)}, found {found}; "
            f"{todo}"
        )
    if data["frame"] != FRAME:
        raise ValueError(f"hand-eye calibration {path} gives {data['frame']!r}, expected {FRAME!r}; {todo}")
    position, quat = _floats(data["position_m"], 3), _floats(data["quaternion_wxyz"], 4)
    if position is None or quat is None:
        raise ValueError(
            f"hand-eye calibration {path}: position_m must be 3 finite numbers (metres) and "
            f"quaternion_wxyz 4 (w, x, y, z), got {data['position_m']!r} and {data['quaternion_wxyz']!r}; "
            f"{todo}"
        )
    norm = math.sqrt(sum(v * v for v in quat))
    if abs(norm - 1) > QUAT_UNIT_TOL:
        raise ValueError(
            f"hand-eye calibration {path}: quaternion_wxyz {quat} has norm {norm:.6f}, not 1 (edited by hand "
            f"or damaged); {todo}"
        )
    if camera is not None and data["camera"] != camera:
        raise ValueError(
            f"hand-eye calibration {path} is for camera {data['camera']!r}, not {camera!r}: give the file "
            f"of camera {camera!r} (lerobot-fold-hand-eye --camera={camera}) or rename the camera to match"
        )
    return Pose(np.array(position), np.array(quat))


def _floats(value, size: int) -> list[float] | None:
    """``value`` as ``size`` finite floats, or None."""
    if not isinstance(value, list) or len(value) != size:
        return None
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        return None
    return [float(v) for v in value]
