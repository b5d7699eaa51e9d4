"""The UR5 description shipped by ``example-robot-data`` (offline), patched for MuJoCo.

MuJoCo cannot resolve ``package://`` URIs nor read the COLLADA visual meshes, so a copy of the URDF
is written with absolute mesh paths and the STL collision meshes used for visuals too. Pinocchio
loads the same patched file, so both simulators see one kinematic model.
"""

from __future__ import annotations

import functools
import re
import tempfile
from pathlib import Path

import numpy as np

from lerobot_fold.geometry.transforms import Pose

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
# URDF fixed joint wrist_3_link -> tool0 (xyz 0 0.0823 0, rpy -pi/2 0 0).
T_WRIST3_TOOL0 = Pose([0.0, 0.0823, 0.0], [np.cos(-np.pi / 4), np.sin(-np.pi / 4), 0.0, 0.0])


def robots_dir() -> Path:
    """``share/example-robot-data/robots`` inside the installed cmeel prefix."""
    try:
        import cmeel

        prefix = Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix"
    except ImportError:  # pragma: no cover
        prefix = None
    candidates = [prefix] if prefix else []
    import sys

    candidates += [Path(p) / "cmeel.prefix" for p in sys.path]
    for c in candidates:
        d = c / "share" / "example-robot-data" / "robots"
        if (d / "ur_description").is_dir():
            return d
    raise FileNotFoundError(
        "example-robot-data is not installed (no share/example-robot-data/robots/ur_description in "
        "the cmeel prefix): `pip install example-robot-data`."
    )


@functools.cache
def ur5_urdf_path() -> Path:
    """Path to a patched copy of ``ur5_robot.urdf`` with absolute STL mesh paths."""
    root = robots_dir()
    text = (root / "ur_description" / "urdf" / "ur5_robot.urdf").read_text()
    text = text.replace("package://example-robot-data/robots/", f"{root}/")
    text = re.sub(r"visual/(\w+)\.dae", r"collision/\1.stl", text)
    out = Path(tempfile.mkdtemp(prefix="lerobot_fold_ur5_")) / "ur5_robot.urdf"
    out.write_text(text)
    return out
