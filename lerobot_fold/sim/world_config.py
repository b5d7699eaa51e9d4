"""What folding world to build: the robot's workspace in the world frame, the seeded randomisation of
each world, and `WorldConfig`.

World frame: z up, origin on the table top under the board's nominal reference point. The robot's
workspace is fixed in it: the UR5's base (`ROBOT_BASE_IN_WORLD`), the cameras and the home pose,
50 cm above the board's nominal place. The board (`lerobot_fold.geometry.board`'s frame) is put down
on the table with a seeded offset and yaw (the paper's protocol: nothing but perception can find it),
the garment on the board with its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_fold.geometry.camera import IMAGE_HEIGHT_RANGE, IMAGE_WIDTH_RANGE
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.sim.cameras import DEMONSTRATOR_CAMERA, ROBOT_CAMERA
from lerobot_fold.sim.garments import GARMENT_COLOURS, GARMENTS
from lerobot_fold.sim.variations import VARIATIONS
from lerobot_fold.utils.validation import require_at_least, require_choice, require_positive

EMBODIMENTS = ("robot", "human")
# UR5 base_link on the table in front of the board's nominal place (world frame, metres; yaw 90°:
# the base's x axis points at the board). The demonstrator's rig has no arm: this frame is still
# the one its actions and plate pose are reported in, so both embodiments speak the same frame.
ROBOT_BASE_IN_WORLD = Pose([0.0, -0.40, 0.0], [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
# Home: plate horizontal, 50 cm above the board (the paper's home position), leading edge to +y;
# in the board's frame at its nominal place (`HOME_IN_BOARD`), fixed in the world (`FoldWorld.home_pose`).
HOME_IN_BOARD = Pose([0.0, 0.0, 0.50], [1.0, 0.0, 0.0, 0.0])
# Seeded randomisation (`sample_randomization`): each is the half-width of a uniform draw. In the
# robot's workspace the board moves on the table relative to the robot and its camera (the paper's
# protocol: ±5 cm and ±10°; every fold of the scripted expert stays within the UR5's reach there,
# docs/world.md). The demonstrator's workspace is another table: its board moves less, as a person
# lays it out in front of a camera that frames it.
BOARD_OFFSET_M = 0.05  # board position on the table, per axis
BOARD_YAW_DEG = 10.0
DEMONSTRATOR_BOARD_OFFSET_M = 0.02
DEMONSTRATOR_BOARD_YAW_DEG = 4.0
GARMENT_OFFSET_M = 0.02  # garment position on the board, per axis
GARMENT_YAW_DEG = 5.0
CAMERA_JITTER_M = 0.03  # camera eye position, per axis
TABLE_RGB_JITTER = 0.08  # table colour, per channel (0..1), around TABLE_RGB
TABLE_RGB = (0.55, 0.42, 0.3)  # the nominal table colour
# The longest physics step cloth stays stable at (s); the rendered sizes WorldConfig accepts are
# IMAGE_WIDTH_RANGE / IMAGE_HEIGHT_RANGE (geometry.camera).
MAX_CLOTH_TIMESTEP_S = 0.005


@dataclass(frozen=True)
class Randomization:
    """What a seed changes in the world (all sampled in `sample_randomization`)."""

    colour: str = "navy"
    board_offset: tuple[float, float] = (0.0, 0.0)  # metres, table plane
    board_yaw: float = 0.0  # radians
    table_height: float = (
        0.0  # metres, the table top (the board on it) above its nominal height (`variations`)
    )
    garment_offset: tuple[float, float] = (0.0, 0.0)  # metres, board plane
    garment_yaw: float = 0.0  # radians
    camera_jitter: dict = field(default_factory=dict)  # camera name -> eye offset (3,) metres
    table_rgb: tuple[float, float, float] = TABLE_RGB


def sample_randomization(seed: int, enabled: bool = True, embodiment: str = "robot") -> Randomization:
    """Seeded randomisation of colour, board pose, garment pose, camera pose and table colour; the
    board's placement ranges are the ``embodiment``'s workspace's."""
    if not enabled:
        return Randomization()
    require_choice("embodiment", embodiment, EMBODIMENTS)
    offset, yaw = (
        (BOARD_OFFSET_M, BOARD_YAW_DEG)
        if embodiment == "robot"
        else (DEMONSTRATOR_BOARD_OFFSET_M, DEMONSTRATOR_BOARD_YAW_DEG)
    )
    rng = np.random.default_rng(seed)
    colour = list(GARMENT_COLOURS)[rng.integers(len(GARMENT_COLOURS))]
    return Randomization(
        colour=colour,
        board_offset=tuple(rng.uniform(-offset, offset, 2)),
        board_yaw=float(rng.uniform(-np.deg2rad(yaw), np.deg2rad(yaw))),
        garment_offset=tuple(rng.uniform(-GARMENT_OFFSET_M, GARMENT_OFFSET_M, 2)),
        garment_yaw=float(rng.uniform(-np.deg2rad(GARMENT_YAW_DEG), np.deg2rad(GARMENT_YAW_DEG))),
        camera_jitter={
            c.name: tuple(rng.uniform(-CAMERA_JITTER_M, CAMERA_JITTER_M, 3))
            for c in (ROBOT_CAMERA, DEMONSTRATOR_CAMERA)
        },
        table_rgb=tuple(
            np.clip(np.array(TABLE_RGB) + rng.uniform(-TABLE_RGB_JITTER, TABLE_RGB_JITTER, 3), 0, 1)
        ),
    )


@dataclass
class WorldConfig:
    """What world to build.

    Args:
        garment: ``tshirt`` or ``shorts``.
        embodiment: ``robot`` (UR5 with the tool) or ``human`` (the tool alone, welded to a moving
            hand target, as held by the demonstrator).
        seed: seeds the randomisation.
        randomize: if False, the nominal world (navy garment, board square on the table).
        image_width, image_height: rendered size in pixels (the L515's native size is 640x480).
        timestep: physics step in seconds (cloth needs <= 5 ms).
        solver_iterations, solver_tolerance: CG solver budget (20 iterations keep a three-layer stack
            of folded cloth stable, 10 do not; see docs/experiments/physics_settings.md).
        cloth_spacing: garment mesh spacing in metres (3 cm: 244 T-shirt vertices; 2.5 cm stretches
            edges by up to 23% in a fold against 10% at 3 cm).
        cloth_radius: collision radius of each cloth vertex in metres (4 mm: at 3 mm, vertices of
            a three-layer stack slip through each other and the board).
        render_forearm: draw the demonstrator's forearm behind the tool.
        wrist_camera: mount an RGB-D camera ``wrist`` on the UR5's wrist (`WRIST_CAMERA_IN_TOOL0`), as
            the paper does to collect the descriptor's training views.
        variation: a generalisation condition on top of the seed's randomisation (`sim.variations`):
            none, viewpoint, colours, placement or table.
    """

    garment: str = "tshirt"
    embodiment: str = "robot"
    seed: int = 0
    randomize: bool = True
    image_width: int = 320
    image_height: int = 240
    timestep: float = 0.005
    solver_iterations: int = 20
    solver_tolerance: float = 1e-6
    cloth_spacing: float = 0.03
    cloth_radius: float = 0.004
    render_forearm: bool = True
    wrist_camera: bool = False
    variation: str = "none"

    def __post_init__(self):
        require_choice("garment", self.garment, GARMENTS)
        require_choice("embodiment", self.embodiment, EMBODIMENTS)
        require_choice("variation", self.variation, VARIATIONS)
        (w_lo, w_hi), (h_lo, h_hi) = IMAGE_WIDTH_RANGE, IMAGE_HEIGHT_RANGE
        if not (w_lo <= self.image_width <= w_hi and h_lo <= self.image_height <= h_hi):
            raise ValueError(
                f"image size {self.image_width}x{self.image_height} is outside "
                f"{w_lo}..{w_hi} x {h_lo}..{h_hi}"
            )
        if not (0 < self.timestep <= MAX_CLOTH_TIMESTEP_S):
            raise ValueError(
                f"timestep={self.timestep} s: cloth needs 0 < timestep <= {MAX_CLOTH_TIMESTEP_S}"
            )
        require_at_least("WorldConfig", 1, solver_iterations=self.solver_iterations)
        require_positive(
            "WorldConfig",
            solver_tolerance=self.solver_tolerance,
            cloth_spacing=self.cloth_spacing,
            cloth_radius=self.cloth_radius,
        )
