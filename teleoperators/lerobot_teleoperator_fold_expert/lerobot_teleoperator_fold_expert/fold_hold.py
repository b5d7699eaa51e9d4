"""`--teleop.type=fold_hold`: the arm holds its pose while a person works (no device).

`lerobot-record` needs a teleoperator. On the bench two recordings have none: the hand-eye poses
(the arm moved in freedrive, recorded with ``--robot.dry_run=true`` so nothing is commanded) and a
person's demonstration filmed by the robot's camera. This one sends the zero delta pose every step.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig
from lerobot.teleoperators.teleoperator import Teleoperator

from lerobot_fold.geometry.action import ACTION_NAMES


@TeleoperatorConfig.register_subclass("fold_hold")
@dataclass
class FoldHoldConfig(TeleoperatorConfig):
    """No settings: the zero delta pose, every step."""


class FoldHold(Teleoperator):
    config_class = FoldHoldConfig
    name = "fold_hold"

    def __init__(self, config: FoldHoldConfig):
        super().__init__(config)
        self._connected = False

    @property
    def action_features(self) -> dict:
        return dict.fromkeys(ACTION_NAMES, float)

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        self._connected = True

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def disconnect(self) -> None:
        self._connected = False

    def send_feedback(self, feedback: dict) -> None:
        pass

    def get_action(self) -> dict:
        return dict.fromkeys(ACTION_NAMES, 0.0)
