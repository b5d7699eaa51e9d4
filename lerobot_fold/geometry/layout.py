"""The layouts of the flat vectors the env, the datasets and the policies exchange, named once.

- ``agent_pos`` / ``observation.state``: the robot's proprioception, `AGENT_POS` slices.
- ``environment_state`` (the oracle graph state): the graph's end-effector and anchor vertices in the
  board frame, `GRAPH_STATE` slices.
- ``action``: the paper's 7-D delta pose, `lerobot_fold.geometry.action.ACTION_DIM`.
"""

from __future__ import annotations

from lerobot_fold.geometry.ur5 import JOINT_NAMES


def _slices(sizes: dict[str, int]) -> dict[str, slice]:
    out, start = {}, 0
    for name, size in sizes.items():
        out[name] = slice(start, start + size)
        start += size
    return out


# 6 UR5 joint angles (rad; zeros for the demonstrator's arm-less tool), plate position (m) and
# plate quaternion (w, x, y, z) in the robot's base frame.
AGENT_POS = _slices({"joint_angles": len(JOINT_NAMES), "plate_position": 3, "plate_quat": 4})
AGENT_POS_DIM = AGENT_POS["plate_quat"].stop  # 13
# LeRobot's naming of a robot's float features: ``<name>.pos`` (and ``.vel``), the only floats
# `lerobot-rollout` (0.6.1) hands a policy as ``observation.state`` and records.
JOINT_FEATURE_NAMES = tuple(f"{j}.pos" for j in JOINT_NAMES)
PLATE_POSE_NAMES = tuple(f"plate_{c}.pos" for c in ("x", "y", "z", "qw", "qx", "qy", "qz"))
# The names of observation.state's entries in every dataset we record (robot, twin, demonstrator).
AGENT_POS_NAMES = JOINT_FEATURE_NAMES + PLATE_POSE_NAMES

# A camera's calibration as recorded beside its frames: intrinsics (pixels) and T_base_cam, the
# camera calibrated to the robot's base (position in metres, quaternion w-x-y-z; OpenCV camera frame).
INTRINSICS_NAMES = ("fx", "fy", "cx", "cy")
POSE_NAMES = ("x", "y", "z", "qw", "qx", "qy", "qz")
CALIBRATION_NAMES = INTRINSICS_NAMES + POSE_NAMES
CALIBRATION_DIM = len(CALIBRATION_NAMES)  # 11


def calibration_feature_names(camera: str) -> tuple[str, ...]:
    """A robot's float features of ``camera``'s calibration, ``<camera>.fx.pos`` .. ``<camera>.qz.pos``:
    LeRobot's `lerobot-rollout` passes a robot's floats to the policy only under ``.pos``/``.vel`` names,
    so the calibration travels in ``observation.state`` after the proprioception (`robot_state_names`)."""
    return tuple(f"{camera}.{n}.pos" for n in CALIBRATION_NAMES)


def robot_state_names(cameras: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """``observation.state`` of the fold robots (`ur5`, `ur5_sim`): the 13 proprioceptive entries, then
    each calibrated camera's 11 calibration entries, in camera order."""
    return AGENT_POS_NAMES + tuple(n for cam in cameras for n in calibration_feature_names(cam))


def legacy_name(name: str) -> str:
    """The name an entry had in recordings before 2026-12-24 (no ``.pos`` on plate pose and calibration)."""
    if name in JOINT_FEATURE_NAMES:
        return name
    return name.removesuffix(".pos")


def state_index_of(index: dict[str, int], name: str) -> int | None:
    """Where ``name`` (or its `legacy_name`) sits in a dataset's observation.state names ``index``."""
    if name in index:
        return index[name]
    return index.get(legacy_name(name))


def agent_pos_of(state, names) -> object:
    """The 13 proprioceptive entries (`AGENT_POS_NAMES`) of recorded ``observation.state`` rows [..., D]
    named ``names`` (a robot's also hold its cameras' calibration); ValueError naming what lacks."""
    index = {n: i for i, n in enumerate(names or [])}
    columns = [state_index_of(index, n) for n in AGENT_POS_NAMES]
    if names is None and state.shape[-1] == AGENT_POS_DIM:
        return state
    missing = [n for n, c in zip(AGENT_POS_NAMES, columns, strict=True) if c is None]
    if missing:
        raise ValueError(
            f"observation.state lacks {missing} (its names: {names}): not a recording of a fold robot"
        )
    return state[..., columns]


# Plate position (m) and quaternion (w >= 0), then the two free-edge corners of the folded panel
# (2 x 3, m), all in the board frame.
N_ANCHORS = 2
GRAPH_STATE = _slices({"plate_position": 3, "plate_quat": 4, "anchors": 3 * N_ANCHORS})
GRAPH_STATE_DIM = GRAPH_STATE["anchors"].stop  # 13
