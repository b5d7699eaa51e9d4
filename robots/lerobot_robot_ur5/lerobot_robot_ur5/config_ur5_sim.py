"""Configs of the simulated benches: the UR5 twin (`ur5_sim`) and the demonstrator's rig."""

from dataclasses import dataclass

from lerobot.robots import RobotConfig

from lerobot_fold.geometry.camera import IMAGE_HEIGHT_RANGE, IMAGE_WIDTH_RANGE
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.utils.validation import require_choice, require_in_range, require_non_negative

CAMERAS = ("workspace", "demonstrator")


@RobotConfig.register_subclass("ur5_sim")
@dataclass(kw_only=True)
class UR5SimConfig(RobotConfig):
    """Args:
    task: the fold the world is set up for (mid_fold starts from the side folds' result).
    garment: tshirt or shorts.
    seed: seed of the first episode; episode k uses seed + k.
    randomize: randomise colour, board pose, garment pose and cameras from the seed.
    camera_names: which simulated cameras are observed (RGB and depth each).
    image_width, image_height: rendered size in pixels.
    depth: also observe metric depth (as uint16 millimetres, LeRobot's depth convention).
    verdicts_file: append each finished episode's verdict (sub-processes, success) to this JSON-lines
        file (`lerobot_fold.evaluation.sim_verdicts`; `lerobot-fold-score` reads it beside a recording).
    """

    task: str = "left_fold"
    garment: str = "tshirt"
    seed: int = 0
    randomize: bool = True
    # (not `cameras`: LeRobot reads that name as a dict of camera configs)
    camera_names: tuple[str, ...] = ("workspace",)
    image_width: int = 320
    image_height: int = 240
    depth: bool = True
    verdicts_file: str | None = None

    embodiment = "robot"

    def __post_init__(self):
        super().__post_init__()
        require_choice("--robot.task", self.task, TASKS)
        require_choice("--robot.garment", self.garment, GARMENTS)
        if not self.camera_names:
            raise ValueError("--robot.camera_names must name at least one camera")
        for cam in self.camera_names:
            require_choice("--robot.camera_names", cam, CAMERAS)
        require_non_negative("--robot", seed=self.seed)
        require_in_range("--robot", "image_width", self.image_width, *IMAGE_WIDTH_RANGE)
        require_in_range("--robot", "image_height", self.image_height, *IMAGE_HEIGHT_RANGE)


@RobotConfig.register_subclass("fold_demonstrator")
@dataclass(kw_only=True)
class FoldDemonstratorConfig(UR5SimConfig):
    """The demonstrator's rig: the arm-less tool held by the "human", filmed by the demonstrator camera."""

    camera_names: tuple[str, ...] = ("demonstrator",)

    embodiment = "human"
