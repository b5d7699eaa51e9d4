"""Config of the scripted expert teleoperator."""

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig

from lerobot_fold.sim.session import DEFAULT_ID


@TeleoperatorConfig.register_subclass("fold_expert")
@dataclass
class FoldExpertConfig(TeleoperatorConfig):
    """Args:
    robot_id: id of the simulated robot it drives (``--robot.id``; both default to the same).
    hold_steps: steps to keep still after the fold before the episode ends (lets the cloth settle).
    """

    robot_id: str = DEFAULT_ID
    hold_steps: int = 5

    def __post_init__(self):
        if self.hold_steps < 0:
            raise ValueError(f"--teleop.hold_steps={self.hold_steps} must be >= 0")
