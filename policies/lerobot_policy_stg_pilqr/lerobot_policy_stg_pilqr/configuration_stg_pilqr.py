"""What an stg_pilqr policy is: a TVLG controller of horizon T over the 21-D fold state."""

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PolicyFeature, PreTrainedConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from lerobot_fold.geometry.action import ACTION_DIM, ACTION_FRAMES
from lerobot_fold.geometry.layout import AGENT_POS_DIM, GRAPH_STATE_DIM
from lerobot_fold.geometry.tasks import GARMENTS
from lerobot_fold.stg.encoder import require_quat_reference
from lerobot_fold.stg.state import FOLD_STATE_DIM
from lerobot_fold.utils.lerobot_policy import TrajectoryPolicyConfigMixin, identity_normalization
from lerobot_fold.utils.validation import require_choice
from lerobot_policy_stg_pilqr.keys import camera_keys

# perception: the robot's camera through the stg_encoder step; oracle: simulator state (the ablation).
GRAPH_SOURCES = ("perception", "oracle")
# graph: refined Eq. (1) from pixels; stg: pure STG (every edge); tcn: the TCN baseline; oracle_video:
# the video protocol with its cost from simulator state (Table I's reference); oracle: the simulator-state
# ablation.
COSTS = ("graph", "stg", "tcn", "oracle_video", "oracle")


@PreTrainedConfig.register_subclass("stg_pilqr")
@dataclass
class StgPilqrConfig(TrajectoryPolicyConfigMixin, PreTrainedConfig):
    """Args:
    horizon: T, the controller's time steps; past T the policy sends zero deltas (holds the pose).
    state_dim: dX = 21 (`lerobot_fold.stg.state`), assembled by the preprocessor.
    action_dim: 7, the delta pose.
    graph_source: where the graph state comes from: ``perception`` (the robot's RGB-D camera and
        kinematics through the ``stg_encoder`` preprocessor step, or a dataset's
        ``observation.stg.state``), or ``oracle`` (observation.environment_state from simulator state,
        ``--env.graph_state=oracle``: the ablation).
    camera: the camera the stg_encoder reads (perception).
    cost: the cost the controller was trained with (`COSTS`; informative).
    sample: draw u ~ N(K x + k, Σ) instead of the mean action (evaluation uses the mean).
    task: the fold the controller was trained for (an episode of another fold is refused).
    garment: the garment it was trained on (an episode's task string naming another is named in a
        warning: Table I scores the T-shirt's policies on the shorts on purpose); None: not recorded.
    quat_reference: the hemisphere of the plate quaternion in the state (`StgEncoderConfig`), the
        training run's (`DemoGraph.quat_reference`); (1, 0, 0, 0), w >= 0, for older folders.
    action_frame: where K_t x_t + k_t is a delta pose: ``base`` (sent as it is) or ``board`` (the board
        the stg_encoder perceives at the episode's first frame; the policy sends the same motion in the
        base frame, `lerobot_fold.geometry.action.frame_to_base`). Perception only.
    """

    horizon: int = 80
    state_dim: int = FOLD_STATE_DIM
    action_dim: int = ACTION_DIM
    graph_source: str = "perception"
    camera: str = "workspace"
    cost: str = "graph"
    sample: bool = False
    task: str = "left_fold"
    garment: str | None = None
    quat_reference: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0])
    action_frame: str = "base"
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=identity_normalization)

    def __post_init__(self):
        super().__post_init__()
        require_choice("graph_source", self.graph_source, GRAPH_SOURCES)
        require_choice("cost", self.cost, COSTS)
        require_choice("action_frame", self.action_frame, ACTION_FRAMES)
        if self.garment is not None:
            require_choice("garment", self.garment, GARMENTS)
        if self.action_frame == "board" and self.graph_source != "perception":
            raise ValueError(
                "action_frame=board needs graph_source=perception: the board is the one the "
                "robot's camera perceives"
            )
        self.quat_reference = list(require_quat_reference(self.quat_reference))
        if self.horizon < 1:
            raise ValueError(f"horizon={self.horizon} must be >= 1")
        if self.state_dim != FOLD_STATE_DIM or self.action_dim != ACTION_DIM:
            raise ValueError(
                f"state_dim={self.state_dim}, action_dim={self.action_dim}: stg_pilqr acts on the "
                f"{FOLD_STATE_DIM}-D fold state with the {ACTION_DIM}-D delta pose"
            )
        if not self.input_features:
            self.input_features = {OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(AGENT_POS_DIM,))}
            if self.graph_source == "oracle":
                self.input_features[OBS_ENV_STATE] = PolicyFeature(
                    type=FeatureType.ENV, shape=(GRAPH_STATE_DIM,)
                )
            else:
                keys = camera_keys(self.camera)
                self.input_features |= {
                    keys["rgb"]: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 240, 320)),
                    keys["depth"]: PolicyFeature(type=FeatureType.ENV, shape=(240, 320, 1)),
                    keys["intrinsics"]: PolicyFeature(type=FeatureType.ENV, shape=(4,)),
                    keys["extrinsics"]: PolicyFeature(type=FeatureType.ENV, shape=(7,)),
                }
        if not self.output_features:
            self.output_features = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(self.action_dim,))}

    def validate_features(self) -> None:
        action = self.output_features.get(ACTION)
        if action is None or tuple(action.shape) != (self.action_dim,):
            raise ValueError(f"stg_pilqr needs a ({self.action_dim},) action feature, got {action}")
        if self.graph_source == "oracle":
            missing = [k for k in (OBS_STATE, OBS_ENV_STATE) if k not in self.input_features]
            if missing:
                raise ValueError(
                    f"stg_pilqr (graph_source=oracle) needs input features {missing}: evaluate it "
                    "with --env.type=fold --env.graph_state=oracle (the env then sends "
                    "observation.environment_state)"
                )
            return
        missing = [k for k in (OBS_STATE, *camera_keys(self.camera).values()) if k not in self.input_features]
        if missing:
            raise ValueError(
                f"stg_pilqr (graph_source=perception) needs input features {missing}: the camera "
                f"{self.camera!r} with depth and calibration, as --env.type=fold sends them"
            )
