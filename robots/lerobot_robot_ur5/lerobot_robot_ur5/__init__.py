"""LeRobot robots of lerobot-fold: `ur5` (real arm, ur_rtde), `ur5_sim` (MuJoCo twin) and
`fold_demonstrator` (the demonstrator's hand-held tool in simulation)."""

from lerobot_robot_ur5.config_ur5 import UR5Config
from lerobot_robot_ur5.config_ur5_sim import FoldDemonstratorConfig, UR5SimConfig
from lerobot_robot_ur5.ur5 import UR5
from lerobot_robot_ur5.ur5_sim import FoldDemonstrator, UR5Sim

__all__ = ["UR5", "UR5Config", "UR5Sim", "UR5SimConfig", "FoldDemonstrator", "FoldDemonstratorConfig"]
