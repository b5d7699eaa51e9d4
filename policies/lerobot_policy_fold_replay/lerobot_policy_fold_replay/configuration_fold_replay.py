"""What the replay policy is: a horizon of T time steps of 7-D delta-pose actions."""

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PolicyFeature, PreTrainedConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_fold.geometry.action import ACTION_DIM
from lerobot_fold.geometry.layout import AGENT_POS_DIM
from lerobot_fold.utils.lerobot_policy import TrajectoryPolicyConfigMixin, identity_normalization


@PreTrainedConfig.register_subclass("fold_replay")
@dataclass
class FoldReplayConfig(TrajectoryPolicyConfigMixin, PreTrainedConfig):
    """Args:
    horizon: number of time steps T the policy holds an action for; past T it sends zero deltas
        (hold the commanded pose).
    action_dim: 7 (dx, dy, dz, dqw, dqx, dqy, dqz).
    state_dim: 13 (6 joint angles, plate position, plate quaternion); observed, not used.
    """

    horizon: int = 120
    action_dim: int = ACTION_DIM
    state_dim: int = AGENT_POS_DIM
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=identity_normalization)

    def __post_init__(self):
        super().__post_init__()
        if self.horizon < 1:
            raise ValueError(f"horizon={self.horizon} must be >= 1")
        if self.action_dim != ACTION_DIM:
            raise ValueError(
                f"action_dim={self.action_dim}: the fold action is the {ACTION_DIM}-D delta pose"
            )
        if not self.input_features:
            self.input_features = {OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(self.state_dim,))}
        if not self.output_features:
            self.output_features = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(self.action_dim,))}

    def validate_features(self) -> None:
        action = self.output_features.get(ACTION)
        if action is None or tuple(action.shape) != (self.action_dim,):
            raise ValueError(f"fold_replay needs a ({self.action_dim},) action feature, got {action}")
