"""Graph sources: the spatio-temporal graph of one video, frame by frame, with one interface.

- `PerceptionGraphSource`: from RGB-D frames and the camera's calibration only (Sec. III-A, III-B):
  the plate from the ArUco cube (`ToolPoseTracker`), the board's corners (`BoardVertexTracker`,
  structure prior and, for the mid fold, the garment's average normal), the garment's contour
  (`garment_mask`, `garment_geometry`) and the edge flags from the refined flow.
- `OracleGraphSource`: the same graph from simulator state (the labelled ablation, for tests and
  comparison); it reads a world object's accessors and imports no simulator module.

Both return `GraphFrame` in the board's frame. The rules they share (docs/stg.md):

- Board vertices: the 16 panel corners in `PANELS` order, ids ``<panel>.<k>`` (k as
  `geometry.board.panel_corners` orders them: the hinge-side corners, then the free edge).
- Cloth vertices: the garment's outline resampled by arc length to ``n_cloth`` points.
- Lost vertices keep their last estimate and count their age in frames.
- Edge flags F (plate, board vertex j): True while vertex j moves, i.e. it lay on what moved within
  the last ``flag_window`` frames (perception: the refined flow's moving pixels, dilated by
  ``flag_radius_px``; oracle: the corner moved more than ``move_threshold_m``). Before anything on the
  board has moved, the anchor edges (to the free edge of the panel the task folds, the edge "that
  moves in the nearest future", Sec. III-A) are the ones kept.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from lerobot_fold.geometry.board import BOARD_VERTEX_IDS, HINGED, PANELS, board_corners
from lerobot_fold.geometry.camera import CameraIntrinsics, project
from lerobot_fold.geometry.tasks import TASK_PANEL, TASKS
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.perception.board_vertices import BoardVertexTracker
from lerobot_fold.perception.garment_geometry import garment_geometry
from lerobot_fold.perception.garment_mask import garment_mask
from lerobot_fold.perception.refined_flow import RefinedFlowConfig, points_on_mask, refined_flow
from lerobot_fold.perception.tool_pose import ToolPoseTracker
from lerobot_fold.stg.graph import GraphFrame
from lerobot_fold.utils.validation import require_choice, require_integer, require_positive

BOARD_IDS = BOARD_VERTEX_IDS
MAX_DEPTH_M = 20.0  # beyond any RGB-D camera's range: a median above it is depth in millimetres


def require_depth_in_metres(depth) -> None:
    """``ValueError`` when ``depth``'s valid (finite, positive) values look like millimetres (their
    median, on every fourth pixel each way, is above `MAX_DEPTH_M`); None and an all-invalid image are
    left to the depth readers, which name them."""
    if depth is None:
        return
    d = np.asarray(depth)
    sample = d[::4, ::4] if d.ndim >= 2 else d
    valid = sample[np.isfinite(sample) & (sample > 0)]
    if valid.size and np.median(valid) > MAX_DEPTH_M:
        raise ValueError(
            f"depth looks like millimetres (dtype {d.dtype}, median of its valid pixels "
            f"{float(np.median(valid)):.0f}): the graph takes depth in metres; divide it by 1000 "
            "(LeRobot records depth as uint16 millimetres)"
        )


def anchor_mask(task: str) -> np.ndarray:
    """bool [16]: the board vertices of the anchor edge, the free edge of the panel ``task`` folds."""
    require_choice("task", task, TASKS)
    panel = TASK_PANEL[task]
    return np.array([bid in (f"{panel}.2", f"{panel}.3") for bid in BOARD_IDS])


def resample_polyline(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points spread evenly by arc length along the closed polygon ``points`` [m, 3]."""
    require_integer("resample_polyline", 1, n=n)
    p = np.asarray(points, np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0 or not np.all(np.isfinite(p)):
        raise ValueError(f"resample_polyline needs finite points [m >= 1, 3], got shape {p.shape}")
    closed = np.concatenate([p, p[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(p[:1], n, axis=0)
    at = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.stack([np.interp(at, s, closed[:, k]) for k in range(3)], axis=1)


@dataclass(frozen=True)
class GraphSourceConfig:
    """Args:
    task: the fold filmed (its panel's free edge is the anchor edge).
    n_cloth: cloth vertices per frame.
    flag_window: frames a board vertex stays flagged after it was last seen moving.
    flag_radius_px: the refined flow's moving mask is dilated by this before vertices are looked up.
    move_threshold_m: the oracle's "moving": a corner displaced more than this in one frame.
    refined: the refined flow (λ, ε, flow method).
    edge_flags: compute F from the refined flow; False skips the flow, and the flags then say that
        nothing moved (the anchor edge alone): for a graph whose flags nothing reads, as the robot's
        own in training, whose Eq. (1) takes the demonstration's F^E.
    """

    task: str = "left_fold"
    n_cloth: int = 16
    flag_window: int = 3
    flag_radius_px: int = 3
    move_threshold_m: float = 0.002
    refined: RefinedFlowConfig = field(default_factory=RefinedFlowConfig)
    edge_flags: bool = True

    def __post_init__(self):
        require_choice("GraphSourceConfig.task", self.task, TASKS)
        require_integer("GraphSourceConfig", 1, n_cloth=self.n_cloth, flag_window=self.flag_window)
        require_integer("GraphSourceConfig", 0, flag_radius_px=self.flag_radius_px)
        require_positive("GraphSourceConfig", move_threshold_m=self.move_threshold_m)
        if not isinstance(self.refined, RefinedFlowConfig):
            raise ValueError(
                f"GraphSourceConfig.refined must be a RefinedFlowConfig, got {type(self.refined).__name__}"
            )


def _check_source_args(owner: str, config, fps) -> None:
    """``ValueError`` unless ``config`` is a `GraphSourceConfig` (or None) and ``fps`` finite and > 0."""
    if config is not None and not isinstance(config, GraphSourceConfig):
        raise ValueError(f"{owner} config must be a GraphSourceConfig, got {type(config).__name__}")
    require_positive(owner, fps=fps)


class _Flags:
    """The flag rule shared by both sources: moving within the window, else the anchor edge before any
    motion."""

    def __init__(self, config: GraphSourceConfig):
        self.anchors = anchor_mask(config.task)
        self.recent: deque[np.ndarray] = deque(maxlen=config.flag_window)
        self.moved = False

    def update(self, moving: np.ndarray) -> np.ndarray:
        self.recent.append(np.asarray(moving, bool))
        self.moved |= bool(moving.any())
        flags = np.any(self.recent, axis=0)
        return (flags if self.moved else self.anchors.copy())[None, :]


class _Ages:
    """Frames since each vertex was last measured."""

    def __init__(self, n: int):
        self.age = np.zeros(n, np.int64)

    def update(self, observed: np.ndarray) -> np.ndarray:
        self.age = np.where(observed, 0, self.age + 1)
        return self.age.copy()


class PerceptionGraphSource:
    """The graph of one camera's RGB-D video, from pixels and calibration only.

    ``update(rgb, depth)`` returns the graph frames completed by this video frame: this one, or none
    while the tool's marker has not been seen yet (no plate vertex to give); the frames held back
    then come out with the first sighting, their plate back-filled from it and its age counting the
    frames to it. The first frame must show the board flat (its corners are initialised there).
    """

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        T_world_cam: Pose,
        config: GraphSourceConfig | None = None,
        fps: float = 10.0,
        board_pose: Pose | None = None,
    ):
        _check_source_args("PerceptionGraphSource", config, fps)
        if not isinstance(intrinsics, CameraIntrinsics) or not isinstance(T_world_cam, Pose):
            raise ValueError(
                "PerceptionGraphSource needs the camera's CameraIntrinsics and its Pose T_world_cam, got "
                f"{type(intrinsics).__name__} and {type(T_world_cam).__name__}"
            )
        self.config = config or GraphSourceConfig()
        self.K, self.T_world_cam, self.dt = intrinsics, T_world_cam, 1.0 / fps
        self.board = BoardVertexTracker(intrinsics, T_world_cam)
        self.tool = ToolPoseTracker(intrinsics, T_world_cam)
        self._coarse_board = board_pose
        self._flags, self._ages = _Flags(self.config), _Ages(len(BOARD_IDS))
        self._prev_rgb: np.ndarray | None = None
        self._held: list[tuple] = []
        self._cloth: np.ndarray | None = None
        self._normal: np.ndarray | None = None
        self._k = 0

    def update(self, rgb: np.ndarray, depth: np.ndarray, plate_world: Pose | None = None) -> list[GraphFrame]:
        """The frames this video frame completes. ``plate_world``: the plate's pose in the calibration
        frame (the robot's base) from the arm's own kinematics, when the camera is a robot's (it replaces
        the marker, never missing); None: the plate from the ArUco cube (a demonstrator's tool has no
        joints)."""
        require_depth_in_metres(depth)
        if plate_world is not None and not isinstance(plate_world, Pose):
            raise ValueError(f"plate_world must be a Pose or None, got {type(plate_world).__name__}")
        t, self._k = self._k * self.dt, self._k + 1
        if self.board.state is None:
            state = self.board.initialize(rgb, depth, coarse_pose=self._coarse_board)
        else:
            state = self.board.update(rgb, depth, garment_normal=self._normal)
        board_pose = state.board_pose
        to_board = board_pose.inverse()
        corners_world = state.all_corners()
        observed = np.repeat([state.observed[p] for p in PANELS], 4)
        mask = garment_mask(rgb, depth=depth, board=self.board.board_space())
        garment = garment_geometry(mask, depth, self.K, self.T_world_cam)
        if garment.detected:
            self._normal = garment.normal_world
            outline = garment.vertices_world[np.all(np.isfinite(garment.vertices_world), axis=1)]
            if len(outline) >= 3:
                self._cloth = to_board.transform(resample_polyline(outline, self.config.n_cloth))
        if self._cloth is None:  # not seen yet: the middle panel's centre, until it is
            self._cloth = np.repeat(
                to_board.transform(state.corners["middle"]).mean(0, keepdims=True),
                self.config.n_cloth,
                axis=0,
            )
        moving = np.zeros(len(BOARD_IDS), bool)
        if self.config.edge_flags:
            if self._prev_rgb is not None:
                flow = refined_flow(self._prev_rgb, rgb, self.config.refined)
                uv = project(corners_world, self.K, self.T_world_cam)
                moving = points_on_mask(flow.mask, uv, self.config.flag_radius_px)
            self._prev_rgb = np.asarray(rgb).copy()
        flags = self._flags.update(moving)
        board_age = self._ages.update(observed)
        rest = (to_board.transform(corners_world), BOARD_IDS, self._cloth.copy())
        if plate_world is not None:
            plate = to_board @ plate_world
            return [
                GraphFrame(
                    t,
                    plate.position[None],
                    plate.quat[None],
                    *rest,
                    flags=flags,
                    ee_age=np.zeros(1, np.int64),
                    board_age=board_age,
                )
            ]
        tool = self.tool.update(rgb, depth)
        if tool.pose_world is None:
            self._held.append((t, rest, flags, board_age))
            return []
        plate = to_board @ tool.pose_world
        held, self._held = self._held, []
        frames = [
            GraphFrame(
                t_k,
                plate.position[None],
                plate.quat[None],
                *rest_k,
                flags=flags_k,
                ee_age=np.array([len(held) - k]),
                board_age=age_k,
            )
            for k, (t_k, rest_k, flags_k, age_k) in enumerate(held)
        ]
        frames.append(
            GraphFrame(
                t,
                plate.position[None],
                plate.quat[None],
                *rest,
                flags=flags,
                ee_age=np.array([tool.age_frames]),
                board_age=board_age,
            )
        )
        return frames

    def close(self) -> None:
        """End of the video: ``ValueError`` when frames are still held (the marker was never seen after
        them)."""
        if self._held:
            raise ValueError(
                f"the tool's marker was not seen in the last {len(self._held)} frames of the video: "
                "they have no end-effector vertex (is the ArUco cube in view?)"
            )


class OracleGraphSource:
    """The graph from simulator state (the ablation): ``update(world)`` reads ``board_pose``,
    ``plate_pose()``, ``panel_angle(panel)``, ``board`` (`BoardGeometry`) and ``garment_vertices_board()``
    of a world object; nothing is ever lost (ages 0)."""

    def __init__(self, config: GraphSourceConfig | None = None, fps: float = 10.0):
        _check_source_args("OracleGraphSource", config, fps)
        self.config = config or GraphSourceConfig()
        self.dt = 1.0 / fps
        self._flags = _Flags(self.config)
        self._previous: np.ndarray | None = None
        self._cloth_index: np.ndarray | None = None
        self._k = 0

    def update(self, world) -> list[GraphFrame]:
        t, self._k = self._k * self.dt, self._k + 1
        plate = world.board_pose.inverse() @ world.plate_pose()
        corners = board_corners(world.board, {p: world.panel_angle(p) for p in HINGED})
        moved = (
            np.zeros(len(corners), bool)
            if self._previous is None
            else np.linalg.norm(corners - self._previous, axis=1) > self.config.move_threshold_m
        )
        self._previous = corners
        garment = world.garment_vertices_board()
        if self._cloth_index is None:  # the same flex vertices in every frame, spread along the mesh
            self._cloth_index = np.linspace(0, len(garment) - 1, self.config.n_cloth).round().astype(int)
        return [
            GraphFrame(
                t,
                plate.position[None],
                plate.quat[None],
                corners,
                BOARD_IDS,
                garment[self._cloth_index],
                flags=self._flags.update(moved),
            )
        ]

    def close(self) -> None:
        """End of the video (nothing is ever held back)."""
