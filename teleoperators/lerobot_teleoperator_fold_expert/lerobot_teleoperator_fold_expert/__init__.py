"""`--teleop.type=fold_expert`: the scripted expert driving a `ur5_sim` or `fold_demonstrator` robot;
`--teleop.type=fold_hold`: the arm holding still while a person works (bench recordings)."""

from lerobot_fold.sim import record_hook
from lerobot_fold.utils import cli_hook
from lerobot_teleoperator_fold_expert.config_fold_expert import FoldExpertConfig
from lerobot_teleoperator_fold_expert.fold_expert import FoldExpert
from lerobot_teleoperator_fold_expert.fold_hold import FoldHold, FoldHoldConfig

# Our config errors as one line under LeRobot's commands (see lerobot_fold.utils.cli_hook).
cli_hook.install(__name__)

# Lets the expert end each lerobot-record episode when its fold is over (see record_hook).
record_hook.install()

__all__ = ["FoldExpertConfig", "FoldExpert", "FoldHoldConfig", "FoldHold"]
