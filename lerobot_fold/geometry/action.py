"""The paper's 7-D delta-pose action and the safety limits applied to it.

Action a = (dx, dy, dz, dq1, dq2, dq3, dq4): the commanded plate pose moves as p_t = p_{t-1} + dp,
the quaternion (w, x, y, z) is renormalised (and kept in the hemisphere of the previous one).
Positions in metres and the plate frame's quaternion, both in the robot's base frame, as a UR5 is
commanded (paper Sec. III-C).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.geometry.transforms import Pose, rotation_angle, slerp
from lerobot_fold.utils.validation import require_positive, require_vector

ACTION_NAMES = ("delta_x", "delta_y", "delta_z", "delta_qw", "delta_qx", "delta_qy", "delta_qz")
ACTION_DIM = len(ACTION_NAMES)


@dataclass(frozen=True)
class ActionLimits:
    """Safety limits of one action (one control step).

    Args:
        max_linear_step: metres per action.
        max_angular_step: radians per action.
        workspace_low, workspace_high: box for the plate centre, robot base frame, metres. The
            default is the simulated UR5's: its base 40 cm in front of the board's nominal place,
            x towards the board; the box holds every fold of a board moved by up to ±5 cm and
            ±10°, and its floor is 2.2 cm under the board's top (the plate slides under a panel).
    """

    max_linear_step: float = 0.05
    max_angular_step: float = 0.3
    workspace_low: tuple[float, float, float] = (0.0, -0.65, 0.008)
    workspace_high: tuple[float, float, float] = (1.10, 0.65, 0.73)

    def __post_init__(self):
        require_positive("ActionLimits", max_linear_step=self.max_linear_step,
                         max_angular_step=self.max_angular_step)
        require_vector("ActionLimits", "workspace_low", self.workspace_low, 3)
        require_vector("ActionLimits", "workspace_high", self.workspace_high, 3)
        if any(lo >= hi for lo, hi in zip(self.workspace_low, self.workspace_high, strict=True)):
            raise ValueError(f"ActionLimits.workspace_low={self.workspace_low} must be below "
                             f"workspace_high={self.workspace_high} in every entry")


# Far beyond any step (the limits clip at centimetres), small enough that norms cannot overflow.
MAX_ACTION_ENTRY = 1e6


def validate_action(action) -> np.ndarray:
    """The action as a float64 (ACTION_DIM,) array; ``ValueError`` for a wrong shape or non-finite values."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"action must have shape ({ACTION_DIM},) (dx, dy, dz, dqw, dqx, dqy, dqz), "
                         f"got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action contains NaN or inf: {a.tolist()}")
    if np.max(np.abs(a)) > MAX_ACTION_ENTRY:
        raise ValueError(f"action {a.tolist()} has entries beyond {MAX_ACTION_ENTRY:g}: an action is one control "
                         "step's delta pose (metres, quaternion delta); check the policy's output scale")
    return a


def apply_delta_pose(previous: Pose, action: np.ndarray, limits: ActionLimits) -> tuple[Pose, list[str]]:
    """Integrate ``action`` onto the ``previous`` commanded pose (base frame) under ``limits``.

    Returns the new commanded pose and the list of reasons it was clipped (empty if not).
    """
    a = validate_action(action)
    clipped: list[str] = []
    dp = a[:3]
    n = np.linalg.norm(dp)
    if n > limits.max_linear_step:
        dp = dp * (limits.max_linear_step / n)
        clipped.append(f"linear step {n:.4f} m > max_linear_step {limits.max_linear_step} m")
    q_prev = previous.quat
    q = q_prev + a[3:]
    if np.linalg.norm(q) < 1e-6:
        clipped.append("quaternion delta cancels the orientation: orientation kept")
        q = q_prev
    q = q / np.linalg.norm(q)
    if q @ q_prev < 0:
        q = -q
    angle = rotation_angle(previous.rotation, Pose(np.zeros(3), q).rotation)
    if angle > limits.max_angular_step:
        s = limits.max_angular_step / angle
        q = slerp(q_prev, q, s, linear_cos=1.0)  # spherical however small the limit
        clipped.append(f"angular step {angle:.3f} rad > max_angular_step {limits.max_angular_step} rad")
    position = previous.position + dp
    boxed = np.clip(position, limits.workspace_low, limits.workspace_high)
    if not np.allclose(boxed, position):
        clipped.append(f"plate position {np.round(position, 3).tolist()} (base frame) outside the workspace box")
        position = boxed
    return Pose(position, q), clipped


def delta_between(a: Pose, b: Pose) -> np.ndarray:
    """The action that moves commanded pose ``a`` to ``b`` (quaternion in ``a``'s hemisphere)."""
    qb = b.quat if b.quat @ a.quat >= 0 else -b.quat
    return np.concatenate([b.position - a.position, qb - a.quat])
