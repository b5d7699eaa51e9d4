"""What every non-gradient LeRobot policy of this project answers to LeRobot's config interface."""

from lerobot.optim.optimizers import AdamConfig


class TrajectoryPolicyConfigMixin:
    """A policy that acts on the current observation only and is not trained by gradient descent.

    Put it before ``PreTrainedConfig`` in the bases: no delta indices, a zero-rate Adam preset
    (LeRobot's interface asks for one), no scheduler.
    """

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=0.0)

    def get_scheduler_preset(self) -> None:
        return None
