"""Rigid transforms: poses as (position, unit quaternion w-x-y-z), as MuJoCo stores them."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# The quaternion maths below reproduces MuJoCo's (mju_mat2Quat, mju_quat2Mat, mju_mulQuat) to the
# bit, evaluation order included, so a world built from these poses simulates exactly as one built
# with MuJoCo's own functions (cloth folding is chaotic enough for a last-bit difference to show).


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) with w >= 0 of a 3x3 rotation matrix (from its largest component)."""
    m = [float(v) for v in np.asarray(R, dtype=float).ravel()]
    if m[0] + m[4] + m[8] > 0:
        w = 0.5 * math.sqrt(1 + m[0] + m[4] + m[8])
        q = [w, 0.25 * (m[7] - m[5]) / w, 0.25 * (m[2] - m[6]) / w, 0.25 * (m[3] - m[1]) / w]
    elif m[0] > m[4] and m[0] > m[8]:
        x = 0.5 * math.sqrt(1 + m[0] - m[4] - m[8])
        q = [0.25 * (m[7] - m[5]) / x, x, 0.25 * (m[1] + m[3]) / x, 0.25 * (m[2] + m[6]) / x]
    elif m[4] > m[8]:
        y = 0.5 * math.sqrt(1 - m[0] + m[4] - m[8])
        q = [0.25 * (m[2] - m[6]) / y, 0.25 * (m[1] + m[3]) / y, y, 0.25 * (m[5] + m[7]) / y]
    else:
        z = 0.5 * math.sqrt(1 - m[0] - m[4] + m[8])
        q = [0.25 * (m[3] - m[1]) / z, 0.25 * (m[2] + m[6]) / z, 0.25 * (m[5] + m[7]) / z, z]
    q = np.array(q)
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if abs(norm - 1) > 1e-15:
        q = q * (1 / norm)
    return q if q[0] >= 0 else -q


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (w, x, y, z); normalised first."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = (float(v) for v in q / np.linalg.norm(q))
    ww, wx, wy, wz = w * w, w * x, w * y, w * z
    xx, xy, xz, yy, yz, zz = x * x, x * y, x * z, y * y, y * z, z * z
    return np.array(
        [
            [(ww - yy) + (xx - zz), 2 * (xy - wz), 2 * (xz + wy)],
            [2 * (xy + wz), (ww + yy) - (xx + zz), 2 * (yz - wx)],
            [2 * (xz - wy), 2 * (yz + wx), (ww - yy) - (xx - zz)],
        ]
    )


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of two quaternions (w, x, y, z): rotate by ``b``, then by ``a``."""
    aw, ax, ay, az = np.asarray(a, dtype=float)
    bw, bx, by, bz = np.asarray(b, dtype=float)
    return np.array(
        [
            (aw * bw - ax * bx) - (ay * by + az * bz),
            (aw * bx + ax * bw) + (ay * bz - az * by),
            (aw * by - ax * bz) + (ay * bw + az * bx),
            (aw * bz + ax * by) + (az * bw - ay * bx),
        ]
    )


def slerp(q0: np.ndarray, q1: np.ndarray, s: float, linear_cos: float = 0.9995) -> np.ndarray:
    """Spherical linear interpolation from unit quaternion ``q0`` (s = 0) to ``q1`` (s = 1).

    Takes the short way (``q1`` flipped into ``q0``'s hemisphere); quaternions whose dot product
    exceeds ``linear_cos`` (nearly equal) are interpolated linearly and renormalised.
    """
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    if not (np.isfinite(s) and np.all(np.isfinite(q0)) and np.all(np.isfinite(q1))):
        raise ValueError(f"slerp needs finite quaternions and phase, got q0={q0}, q1={q1}, s={s}")
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > linear_cos:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    th = np.arccos(d)
    return (np.sin((1 - s) * th) * q0 + np.sin(s * th) * q1) / np.sin(th)


def minimum_jerk(s):
    """Minimum-jerk time scaling 10 s^3 - 15 s^4 + 6 s^5 of a phase ``s`` in [0, 1] (rest to rest)."""
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle (radians) of the relative rotation between two rotation matrices."""
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` radians about ``axis`` (Rodrigues' formula; the axis is normalised)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rigid fit: rotation R (d x d, det +1) and translation t with b ≈ a R^T + t in least squares.

    ``a`` and ``b`` are matching point sets (N x d, d = 2 or 3), N >= d.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.ndim != 2 or a.shape != b.shape or a.shape[1] not in (2, 3) or len(a) < a.shape[1]:
        raise ValueError(
            f"kabsch needs two matching N x d point sets (d = 2 or 3, N >= d), got {a.shape} and {b.shape}"
        )
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("kabsch's point sets contain NaN or inf")
    ca, cb = a.mean(0), b.mean(0)
    U, _, Vt = np.linalg.svd((a - ca).T @ (b - cb))
    D = np.eye(a.shape[1])
    D[-1, -1] = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ D @ U.T
    return R, cb - ca @ R.T


@dataclass(frozen=True)
class Pose:
    """A rigid pose: ``position`` (metres) and ``quat`` (w, x, y, z) of a frame in a parent frame."""

    position: np.ndarray
    quat: np.ndarray

    def __post_init__(self):
        position = np.asarray(self.position, dtype=float)
        q = np.asarray(self.quat, dtype=float)
        if position.size != 3 or q.size != 4:
            raise ValueError(
                f"Pose needs a 3-vector position and a (w, x, y, z) quaternion, got shapes "
                f"{position.shape} and {q.shape}"
            )
        norm = np.linalg.norm(q)
        if not (np.all(np.isfinite(position)) and np.isfinite(norm) and norm > 1e-9):
            raise ValueError(
                f"Pose(position={position.ravel()}, quat={q.ravel()}) must be finite with a non-zero "
                "quaternion: a NaN or zero pose came from a failed estimate upstream"
            )
        object.__setattr__(self, "position", position.reshape(3))
        object.__setattr__(self, "quat", q.reshape(4) / norm)

    @classmethod
    def from_matrix(cls, T: np.ndarray) -> "Pose":
        return cls(T[:3, 3], quat_from_matrix(T[:3, :3]))

    @property
    def rotation(self) -> np.ndarray:
        return matrix_from_quat(self.quat)

    def matrix(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.position
        return T

    def __matmul__(self, other: "Pose") -> "Pose":
        return Pose.from_matrix(self.matrix() @ other.matrix())

    def inverse(self) -> "Pose":
        R = self.rotation
        return Pose(-R.T @ self.position, quat_from_matrix(R.T))

    def transform(self, points: np.ndarray) -> np.ndarray:
        """Map points (..., 3) from this frame into the parent frame."""
        return np.asarray(points) @ self.rotation.T + self.position
