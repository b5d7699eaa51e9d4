"""What an stg_pilqr policy is: a TVLG controller of horizon T over the 21-D fold state."""

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PolicyFeature, PreTrainedConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from lerobot_fold.geometry.action import ACTION_DIM
from lerobot_fold.geometry.layout import AGENT_POS_DIM, GRAPH_STATE_DIM
from lerobot_fold.stg.state import FOLD_STATE_DIM
from lerobot_fold.utils.lerobot_policy import TrajectoryPolicyConfigMixin, identity_normalization
from lerobot_fold.utils.validation import require_choice

GRAPH_SOURCES = ("oracle",)


@PreTrainedConfig.register_subclass("stg_pilqr")
@dataclass
class StgPilqrConfig(TrajectoryPolicyConfigMixin, PreTrainedConfig):
    """Args:
    horizon: T, the controller's time steps; past T the policy sends zero deltas (holds the pose).
    state_dim: dX = 21 (`lerobot_fold.stg.state`), assembled by the preprocessor.
    action_dim: 7, the delta pose.
    graph_source: where observation.environment_state (plate and anchor vertices, board frame) comes
        from: ``oracle`` (simulator state, ``--env.graph_state=oracle``); perception replaces it.
    sample: draw u ~ N(K x + k, Σ) instead of the mean action (evaluation uses the mean).
    task: the fold the controller was trained for (informative).
    """

    horizon: int = 80
    state_dim: int = FOLD_STATE_DIM
    action_dim: int = ACTION_DIM
    graph_source: str = "oracle"
    sample: bool = False
    task: str = "left_fold"
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=identity_normalization)

    def __post_init__(self):
        super().__post_init__()
        require_choice("graph_source", self.graph_source, GRAPH_SOURCES)
        if self.horizon < 1:
            raise ValueError(f"horizon={self.horizon} must be >= 1")
        if self.state_dim != FOLD_STATE_DIM or self.action_dim != ACTION_DIM:
            raise ValueError(f"state_dim={self.state_dim}, action_dim={self.action_dim}: stg_pilqr acts on the "
                             f"{FOLD_STATE_DIM}-D fold state with the {ACTION_DIM}-D delta pose")
        if not self.input_features:
            self.input_features = {
                OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(AGENT_POS_DIM,)),
                OBS_ENV_STATE: PolicyFeature(type=FeatureType.ENV, shape=(GRAPH_STATE_DIM,)),
            }
        if not self.output_features:
            self.output_features = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(self.action_dim,))}

    def validate_features(self) -> None:
        action = self.output_features.get(ACTION)
        if action is None or tuple(action.shape) != (self.action_dim,):
            raise ValueError(f"stg_pilqr needs a ({self.action_dim},) action feature, got {action}")
        missing = [k for k in (OBS_STATE, OBS_ENV_STATE) if k not in self.input_features]
        if missing:
            raise ValueError(f"stg_pilqr needs input features {missing}: evaluate it with --env.type=fold "
                             "--env.graph_state=oracle (the env then sends observation.environment_state)")
