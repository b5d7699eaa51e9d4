"""LeRobot robots of lerobot-fold: `ur5` (real arm, ur_rtde), `ur5_sim` (MuJoCo twin) and
`fold_demonstrator` (the demonstrator's hand-held tool in simulation), and the `fold_replay` camera
(a recording's RGB-D frames, for a dry run of `ur5` without a camera).

Importing the package registers the three configs and loads neither MuJoCo nor OpenGL: the simulated
robots' classes are imported when first asked for (LeRobot's factory looks them up by name here).
"""

import importlib

from lerobot_fold.utils import cli_hook
from lerobot_robot_ur5.config_ur5 import UR5Config
from lerobot_robot_ur5.config_ur5_sim import FoldDemonstratorConfig, UR5SimConfig
from lerobot_robot_ur5.replay_camera import ReplayCamera, ReplayCameraConfig
from lerobot_robot_ur5.ur5 import UR5

# Our config errors as one line under LeRobot's commands (see lerobot_fold.utils.cli_hook).
cli_hook.install(__name__)

_SIMULATED = {"UR5Sim": "lerobot_robot_ur5.ur5_sim", "FoldDemonstrator": "lerobot_robot_ur5.ur5_sim"}


def __getattr__(name: str):
    if name in _SIMULATED:
        return getattr(importlib.import_module(_SIMULATED[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "UR5",
    "UR5Config",
    "UR5Sim",
    "UR5SimConfig",
    "FoldDemonstrator",
    "FoldDemonstratorConfig",
    "ReplayCamera",
    "ReplayCameraConfig",
]
