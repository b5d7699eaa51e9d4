"""The board frame in a new view from a reference view, by dense descriptor matches (paper Sec. III-A-2).

The paper finds the same board points in the demonstrator's and the robot's workspace with the dense
descriptor, then the Harris corners and the board's structure. Here:

1. Reference view: board pixels (board-coloured, not garment) on a grid, cast onto the reference's
   board plane: their board-frame coordinates.
2. Each is matched into the new view by descriptor (nearest neighbour over the new view's board region)
   and cast onto the new view's board plane (from its depth).
3. The new view's depth gives the board's plane and outline rectangle (`BoardVertexTracker.coarse_pose`),
   which fixes the board frame up to a half turn (the outline is a rectangle). The matches vote: the
   frame, or the frame turned half about the outline's centre, under which more matches land within
   ``vote_m`` of where the reference puts them. So the descriptor decides what the outline cannot,
   even where single matches are too coarse to place a corner (most of the board is blank white).
4. `BoardVertexTracker.initialize(coarse_pose=...)` then snaps the key points to Harris corners.

Metres and radians; poses map the board frame to the world.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.geometry.camera import CameraIntrinsics, intersect_plane, require_depth, require_extrinsics
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.perception.board_vertices import BoardVertexTracker, BoardVertices, outline_extent
from lerobot_fold.perception.descriptor import DenseDescriptor
from lerobot_fold.perception.garment_mask import board_region, garment_mask
from lerobot_fold.perception.images import require_rgb, require_size
from lerobot_fold.utils.validation import (
    require_at_least,
    require_instance,
    require_integer,
    require_positive,
)


@dataclass(frozen=True)
class BoardTransferConfig:
    """Args:
    grid_px: reference board pixels are sampled on this grid.
    max_queries: at most this many reference pixels are matched (a seeded random subset).
    vote_m: a match votes for a board frame when it lands this close to its reference position.
    min_margin, min_ratio: the winning frame needs this many more votes than the other, and this many
        times as many (else ``ValueError``: better no transfer than a board back to front).
    seed: the subset's random generator.
    """

    grid_px: int = 6
    max_queries: int = 600
    vote_m: float = 0.04
    min_margin: int = 5
    min_ratio: float = 2.0
    seed: int = 0

    def __post_init__(self):
        owner = "BoardTransferConfig"
        require_integer(owner, 1, grid_px=self.grid_px, max_queries=self.max_queries)
        require_at_least(owner, 1, min_ratio=self.min_ratio)
        require_positive(owner, vote_m=self.vote_m)
        require_integer(owner, 0, min_margin=self.min_margin, seed=self.seed)


@dataclass
class BoardTransfer:
    """The new view's board vertices (Harris-refined), the frame the matches chose, and their votes."""

    vertices: BoardVertices
    descriptor_pose: Pose
    votes: tuple[int, int]  # for the chosen frame, for the other
    matches: int


@dataclass
class View:
    """One calibrated view: uint8 RGB, intrinsics, camera pose (OpenCV frame), metric depth (m; the new
    view needs it, the reference does not)."""

    rgb: np.ndarray
    intrinsics: CameraIntrinsics
    T_world_cam: Pose
    depth: np.ndarray | None = None

    def __post_init__(self):
        require_instance("View.intrinsics", self.intrinsics, CameraIntrinsics)
        require_instance("View.T_world_cam", self.T_world_cam, Pose)
        require_extrinsics(self.T_world_cam)
        require_size(
            require_rgb(self.rgb, "View.rgb"), self.intrinsics.width, self.intrinsics.height, "View.rgb"
        )
        if self.depth is not None:
            require_depth(self.depth, self.intrinsics, "View.depth")


def transfer_board_pose(
    descriptor: DenseDescriptor,
    reference: View,
    reference_board: Pose,
    view: View,
    tracker: BoardVertexTracker,
    config: BoardTransferConfig = BoardTransferConfig(),
) -> BoardTransfer:
    """Board vertices in ``view`` from ``reference`` (whose board pose is ``reference_board``).

    ``tracker`` is the new view's `BoardVertexTracker`; it is initialised from the transferred pose.
    ``ValueError`` when the board is not in either view or too few matches agree.
    """
    owner = "transfer_board_pose"
    if not callable(getattr(descriptor, "compute", None)):  # a DenseDescriptor, or any D(I) of its kind
        raise ValueError(
            f"{owner} descriptor must have a compute(rgb) method (a DenseDescriptor), "
            f"got {type(descriptor).__name__}"
        )
    for name, value in (("reference", reference), ("view", view)):
        require_instance(f"{owner} {name}", value, View)
    require_instance(f"{owner} reference_board", reference_board, Pose)
    require_instance(f"{owner} tracker", tracker, BoardVertexTracker)
    require_instance(f"{owner} config", config, BoardTransferConfig)
    depth = require_depth(view.depth, view.intrinsics, "view.depth")
    ref_board_px = board_region(reference.rgb) & ~garment_mask(reference.rgb)
    v, u = np.nonzero(ref_board_px[:: config.grid_px, :: config.grid_px])
    uv_ref = np.stack([u, v], -1) * config.grid_px
    rng = np.random.default_rng(config.seed)
    if len(uv_ref) > config.max_queries:
        uv_ref = uv_ref[rng.choice(len(uv_ref), config.max_queries, replace=False)]
    if len(uv_ref) < 2 * config.min_margin:
        raise ValueError(f"only {len(uv_ref)} bare board pixels in the reference view: is the board in view?")
    ref_board = _on_plane(uv_ref, reference.intrinsics, reference.T_world_cam, reference_board)

    region = board_region(view.rgb)
    coarse = tracker.coarse_pose(region, depth)
    uv = DenseDescriptor.match(
        descriptor.compute(reference.rgb), uv_ref, descriptor.compute(view.rgb), region
    )
    found = _on_plane(uv, view.intrinsics, view.T_world_cam, coarse)
    centre = np.array([0.0, outline_extent(tracker.geom)[2]])
    turned = Pose.from_matrix(coarse.matrix() @ _half_turn_about(centre))
    votes = [
        int((np.linalg.norm(found - ref_board, axis=1) < config.vote_m).sum()),
        int((np.linalg.norm(2 * centre - found - ref_board, axis=1) < config.vote_m).sum()),
    ]
    best = int(np.argmax(votes))
    if votes[best] - votes[1 - best] < config.min_margin or votes[best] < config.min_ratio * votes[1 - best]:
        raise ValueError(
            f"the descriptor matches do not tell the board's two ends apart ({votes[0]} vs {votes[1]}"
            f" of {len(uv)} votes): the views may not share the board, or the descriptor does not fit"
            " this scene (retrain it: lerobot-fold-descriptor train)"
        )
    pose = (coarse, turned)[best]
    vertices = tracker.initialize(view.rgb, depth, coarse_pose=pose)
    return BoardTransfer(vertices, pose, (votes[best], votes[1 - best]), len(uv))


def _on_plane(uv: np.ndarray, K: CameraIntrinsics, T_world_cam: Pose, board: Pose) -> np.ndarray:
    """Pixels cast onto the board plane of ``board``, in its frame (N x 2, metres)."""
    world = intersect_plane(np.asarray(uv, float), K, T_world_cam, board.position, board.rotation[:, 2])
    return board.inverse().transform(world)[:, :2]


def _half_turn_about(centre: np.ndarray) -> np.ndarray:
    """4 x 4: a half turn about the board's z axis through ``centre`` (board xy)."""
    T = np.diag([-1.0, -1.0, 1.0, 1.0])
    T[:2, 3] = 2 * centre
    return T
