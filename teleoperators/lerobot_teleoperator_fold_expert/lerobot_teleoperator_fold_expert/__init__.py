"""`--teleop.type=fold_expert`: the scripted expert driving a `ur5_sim` or `fold_demonstrator` robot."""

from lerobot_fold.sim import record_hook
from lerobot_teleoperator_fold_expert.config_fold_expert import FoldExpertConfig
from lerobot_teleoperator_fold_expert.fold_expert import FoldExpert

# Lets the expert end each lerobot-record episode when its fold is over (see record_hook).
record_hook.install()

__all__ = ["FoldExpertConfig", "FoldExpert"]
