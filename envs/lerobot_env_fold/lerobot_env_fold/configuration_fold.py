"""Config of the fold env for LeRobot (`--env.type=fold`)."""

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE, OBS_STR

# Registers lerobot_fold/Fold-v0; the simulator picks its GL backend before anything imports mujoco.
import lerobot_fold.sim  # noqa: F401
from lerobot_fold.geometry.action import ACTION_DIM
from lerobot_fold.geometry.layout import AGENT_POS_DIM, CALIBRATION_DIM, GRAPH_STATE_DIM
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.sim.variations import VARIATIONS
from lerobot_fold.sim.world import EMBODIMENTS, IMAGE_HEIGHT_RANGE, IMAGE_WIDTH_RANGE
from lerobot_fold.utils.validation import require_choice, require_in_range, require_non_negative

CAMERAS = ("workspace", "demonstrator")
GRAPH_STATES = ("none", "oracle")


@EnvConfig.register_subclass("fold")
@dataclass
class FoldEnvConfig(EnvConfig):
    """Args:
    task: left_fold, right_fold or mid_fold (mid starts from the garment the side folds left).
    garment: tshirt or shorts.
    embodiment: robot (UR5) or human (the demonstrator's arm-less tool).
    camera: the viewpoint the policy sees: workspace (the robot's) or demonstrator.
    seed: world seed for a reset without one (lerobot-eval seeds every episode itself).
    randomize: randomise colour, board pose, garment pose and cameras from the seed.
    observation_width, observation_height: rendered size in pixels.
    episode_length: steps before truncation (10 Hz).
    depth: also send the camera's metric depth, ``observation.depth.<camera>`` (H, W, 1) metres.
    graph_state: none, or oracle: also send ``environment_state`` (13,), the plate position and
        quaternion and the folded panel's two free-edge corners in the board frame, from simulator
        state (the explicit oracle ablation; an stg_pilqr policy trained from pixels reads the
        camera instead, through its ``stg_encoder`` step).

    success_classifier: Table I's success, the four sub-processes in order and the clothing-state
        classifier accepting the garment (True), or the sub-processes alone (False).
    variation: a generalisation condition (the paper's Sec. IV-B) on top of the seed's world: none,
        viewpoint (the robot's camera moved), colours (a garment colour no training world has),
        placement (the garment's offset and yaw doubled) or table (the work table, the board on it, up
        to 3 cm higher or lower than the robot's base).
    ``observation.state`` is the fold robots' (`ur5`, `ur5_sim`): the 13 proprioceptive entries, then
    the camera's calibration (fx, fy, cx, cy, T_base_cam), so a policy trained on robot recordings runs
    here. Every episode also sends that calibration as ``observation.intrinsics.<camera>`` and
    ``observation.extrinsics.<camera>`` (T_base_cam, to the robot's base), and
    ``observation.frame_index``. Actions and the plate pose are in the robot's base frame; each
    episode starts at the home pose, with the board where the seed put it. The reward is the share of
    the four sub-processes solved in order, so ``lerobot-eval``'s per-episode ``max_reward`` x 4 is
    how many the run solved.
    """

    task: str | None = "left_fold"
    fps: int = 10
    garment: str = "tshirt"
    embodiment: str = "robot"
    camera: str = "workspace"
    seed: int = 0
    randomize: bool = True
    observation_width: int = 320
    observation_height: int = 240
    episode_length: int = 120
    depth: bool = True
    graph_state: str = "none"
    success_classifier: bool = True
    variation: str = "none"
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        require_choice("--env.task", self.task, TASKS)
        require_choice("--env.garment", self.garment, GARMENTS)
        require_choice("--env.embodiment", self.embodiment, EMBODIMENTS)
        require_choice("--env.camera", self.camera, CAMERAS)
        require_choice("--env.graph_state", self.graph_state, GRAPH_STATES)
        require_choice("--env.variation", self.variation, VARIATIONS)
        if self.fps != 10:
            raise ValueError(f"--env.fps={self.fps}: the fold env acts at 10 Hz (control_dt 0.1 s)")
        if self.episode_length < 1:
            raise ValueError(f"--env.episode_length={self.episode_length} must be >= 1")
        require_non_negative("--env", seed=self.seed)
        require_in_range("--env", "observation_width", self.observation_width, *IMAGE_WIDTH_RANGE)
        require_in_range("--env", "observation_height", self.observation_height, *IMAGE_HEIGHT_RANGE)
        pixels = f"pixels/{self.camera}"
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(ACTION_DIM,)),
            # the fold robots' observation.state: proprioception, then the camera's calibration
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(AGENT_POS_DIM + CALIBRATION_DIM,)),
            pixels: PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.observation_height, self.observation_width, 3)
            ),
        }
        self.features_map = {ACTION: ACTION, "agent_pos": OBS_STATE, pixels: f"{OBS_IMAGES}.{self.camera}"}
        flat = {f"intrinsics.{self.camera}": (4,), f"extrinsics.{self.camera}": (7,), "frame_index": (1,)}
        if self.depth:
            flat[f"depth.{self.camera}"] = (self.observation_height, self.observation_width, 1)
        for key, shape in flat.items():
            self.features[key] = PolicyFeature(type=FeatureType.ENV, shape=shape)
            self.features_map[key] = f"{OBS_STR}.{key}"
        if self.graph_state == "oracle":
            self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=(GRAPH_STATE_DIM,))
            self.features_map["environment_state"] = OBS_ENV_STATE

    @property
    def package_name(self) -> str:
        return "lerobot_fold"

    @property
    def gym_id(self) -> str:
        return "lerobot_fold/Fold-v0"

    @property
    def gym_kwargs(self) -> dict:
        return {
            "task": self.task,
            "garment": self.garment,
            "embodiment": self.embodiment,
            "seed": self.seed,
            "randomize": self.randomize,
            "cameras": (self.camera,),
            "image_width": self.observation_width,
            "image_height": self.observation_height,
            "depth": self.depth,
            "max_episode_steps": self.episode_length,
            "oracle_state": self.graph_state == "oracle",
            "flat_keys": True,
            "robot_state": True,
            "success_classifier": self.success_classifier,
            "variation": self.variation,
        }
