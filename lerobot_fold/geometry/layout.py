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
JOINT_FEATURE_NAMES = tuple(f"{j}.pos" for j in JOINT_NAMES)  # LeRobot's motor naming
PLATE_POSE_NAMES = ("plate_x", "plate_y", "plate_z", "plate_qw", "plate_qx", "plate_qy", "plate_qz")
# The names of observation.state's entries in every dataset we record (robot, twin, demonstrator).
AGENT_POS_NAMES = JOINT_FEATURE_NAMES + PLATE_POSE_NAMES

# A camera's calibration as recorded beside its frames: intrinsics (pixels) and T_base_cam, the
# camera calibrated to the robot's base (position in metres, quaternion w-x-y-z; OpenCV camera frame).
INTRINSICS_NAMES = ("fx", "fy", "cx", "cy")
POSE_NAMES = ("x", "y", "z", "qw", "qx", "qy", "qz")
CALIBRATION_NAMES = INTRINSICS_NAMES + POSE_NAMES

# Plate position (m) and quaternion (w >= 0), then the two free-edge corners of the folded panel
# (2 x 3, m), all in the board frame.
N_ANCHORS = 2
GRAPH_STATE = _slices({"plate_position": 3, "plate_quat": 4, "anchors": 3 * N_ANCHORS})
GRAPH_STATE_DIM = GRAPH_STATE["anchors"].stop  # 13
