"""The paper's 7-D delta-pose action and the safety limits applied to it.

Action a = (dx, dy, dz, dq1, dq2, dq3, dq4): the commanded plate pose moves as p_t = p_{t-1} + dp,
the quaternion (w, x, y, z) is renormalised (and kept in the hemisphere of the previous one).
Positions in metres and the plate frame's quaternion, both in the robot's base frame, as a UR5 is
commanded (paper Sec. III-C). A policy may compute its action in another frame F whose pose it
knows (the board it perceives) and send it as `frame_to_base` maps it: the same motion in the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.geometry.layout import AGENT_POS
from lerobot_fold.geometry.transforms import Pose, quat_multiply, rotation_angle, slerp
from lerobot_fold.utils.validation import require_positive, require_vector

# ``.vel``: LeRobot's naming of a rate command, the only non-joint actions `lerobot-rollout` (0.6.1) sends;
# each entry is the change over one control step.
ACTION_NAMES = tuple(f"delta_{c}.vel" for c in ("x", "y", "z", "qw", "qx", "qy", "qz"))
ACTION_DIM = len(ACTION_NAMES)
# Seconds per action: the controller's rate (10 Hz), the env's default step and the recordings' frame rate.
CONTROL_DT = 0.1
# Where a policy's delta pose is expressed: the robot's base frame (sent as it is), or the board the
# robot perceives at the episode's first frame (`frame_to_base` turns it into the base frame's).
ACTION_FRAMES = ("base", "board")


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
        require_positive(
            "ActionLimits", max_linear_step=self.max_linear_step, max_angular_step=self.max_angular_step
        )
        require_vector("ActionLimits", "workspace_low", self.workspace_low, 3)
        require_vector("ActionLimits", "workspace_high", self.workspace_high, 3)
        if any(lo >= hi for lo, hi in zip(self.workspace_low, self.workspace_high, strict=True)):
            raise ValueError(
                f"ActionLimits.workspace_low={self.workspace_low} must be below "
                f"workspace_high={self.workspace_high} in every entry"
            )


# Far beyond any step (the limits clip at centimetres), small enough that norms cannot overflow.
MAX_ACTION_ENTRY = 1e6


def validate_action(action) -> np.ndarray:
    """The action as a float64 (ACTION_DIM,) array; ``ValueError`` for a wrong shape or non-finite values."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (ACTION_DIM,):
        raise ValueError(
            f"action must have shape ({ACTION_DIM},) (dx, dy, dz, dqw, dqx, dqy, dqz), got {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action contains NaN or inf: {a.tolist()}")
    if np.max(np.abs(a)) > MAX_ACTION_ENTRY:
        raise ValueError(
            f"action {a.tolist()} has entries beyond {MAX_ACTION_ENTRY:g}: an action is one control "
            "step's delta pose (metres, quaternion delta); check the policy's output scale"
        )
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
        clipped.append(
            f"plate position {np.round(position, 3).tolist()} (base frame) outside the workspace box"
        )
        position = boxed
    return Pose(position, q), clipped


def delta_between(a: Pose, b: Pose) -> np.ndarray:
    """The action that moves commanded pose ``a`` to ``b`` (quaternion in ``a``'s hemisphere)."""
    qb = b.quat if b.quat @ a.quat >= 0 else -b.quat
    return np.concatenate([b.position - a.position, qb - a.quat])


def quat_left_matrix(q: np.ndarray) -> np.ndarray:
    """L(q) [4, 4] with L(q) b = q ⊗ b (`quat_multiply`) for every quaternion b."""
    w, x, y, z = np.asarray(q, dtype=float)
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


def frame_to_base(frame: Pose, plate_quat: np.ndarray) -> np.ndarray:
    """M [7, 7] that turns a delta pose expressed in frame F (``frame`` = T_base_F) into the same motion's
    base-frame action, for a plate whose base-frame quaternion is ``plate_quat``: dp_base = R_F dp_F and
    dq_base = s q_F ⊗ dq_F.

    A quaternion delta is added to the plate's quaternion in its w >= 0 form (`apply_delta_pose` on the
    commanded pose) and the sum normalised; in F the same holds for the plate's quaternion in F. Since
    q_base = ±q_F ⊗ q_in_F is linear in q_in_F, and left-multiplying by a unit quaternion keeps norms,
    hemispheres and rotation angles, the step integrates (and the step limits clip) alike in both frames;
    s = ±1 is the sign that relates the two w >= 0 forms (from ``plate_quat``). M is orthogonal (M.T maps
    back), so ‖u‖ and Gaussian exploration are the same in either frame. The workspace box stays a
    base-frame box."""
    q = np.asarray(frame.quat, dtype=float)
    in_frame = quat_multiply(q * [1.0, -1.0, -1.0, -1.0], np.asarray(plate_quat, dtype=float))
    M = np.zeros((ACTION_DIM, ACTION_DIM))
    M[:3, :3] = frame.rotation
    M[3:, 3:] = quat_left_matrix(q) * (1.0 if in_frame[0] >= 0 else -1.0)
    return M


def board_to_base_maps(boards: list[Pose], agent_pos: np.ndarray) -> np.ndarray:
    """M [B, 7, 7]: each board-frame action as the base-frame action the robot is sent (`frame_to_base`
    through board b, T_base_board, at the plate quaternion of the robot's state ``agent_pos`` [B, 13]).
    Training (`BoardFrameAction`) and the ``stg_pilqr`` policy both send board-frame actions through it."""
    plates = np.asarray(agent_pos, dtype=float).reshape(len(boards), -1)[:, AGENT_POS["plate_quat"]]
    return np.stack([frame_to_base(board, plate) for board, plate in zip(boards, plates, strict=True)])
