"""Where on the tracked board a 3-D point lies: the depth half of the garment mask.

A point can be garment when it stands on a panel: inside the panel's outline (grown by a margin,
except on a hinged panel's hinge side) and between ``min_height_m`` and ``max_height_m`` above the
panel's top surface, measured along the panel's own normal (a lifted panel carries its cloth with
it). Points on a panel's bare surface, on its back or under it (the tool plate lifting it, the plate
pushing a folded panel's back), below the middle panel's top (the table) or high above the board
(the arm) are not; nor is cloth that drapes over a folded panel's free edge onto its back. Board
pose and hinge angles come from `BoardVertexTracker`; metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from lerobot_fold.geometry.board import BoardGeometry, hinges
from lerobot_fold.geometry.camera import (
    CameraIntrinsics,
    camera_depth,
    project,
    require_depth,
    require_extrinsics,
)
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.perception.images import require_pixels
from lerobot_fold.utils.validation import require_finite, require_instance, require_non_negative


@dataclass(frozen=True)
class BoardSpaceConfig:
    """Args:
    min_height_m: above a panel's top surface by less than this is the bare panel (the simulated
        cloth lies 3-9 mm high; a real sensor's depth noise needs a larger value).
    max_height_m: above a panel by more than this is not the garment (the arm, the tool above it); the
        cloth's arc over the mid fold's hinge rises about 10 cm.
    margin_m: the outline is grown by this much (a garment edge hanging over), hinge sides excepted.
    behind_m: this far behind a panel's top surface, inside its outline, is hidden by the panel or
        on its back.
    """

    min_height_m: float = 0.002
    max_height_m: float = 0.10
    margin_m: float = 0.02
    behind_m: float = 0.15

    def __post_init__(self):
        require_finite("BoardSpaceConfig", min_height_m=self.min_height_m, max_height_m=self.max_height_m)
        require_non_negative("BoardSpaceConfig", margin_m=self.margin_m, behind_m=self.behind_m)
        if not 0 <= self.min_height_m < self.max_height_m:
            raise ValueError(
                f"need 0 <= min_height_m < max_height_m, got {self.min_height_m}, {self.max_height_m}"
            )


@dataclass
class BoardSpace:
    """The tracked board seen from one camera.

    board_pose: T_world_board; angles: hinge angle per hinged panel (radians, 0 flat).
    """

    intrinsics: CameraIntrinsics
    T_world_cam: Pose
    board_pose: Pose
    angles: dict[str, float]
    geometry: BoardGeometry = field(default_factory=BoardGeometry)
    config: BoardSpaceConfig = field(default_factory=BoardSpaceConfig)

    def __post_init__(self):
        require_instance("BoardSpace.intrinsics", self.intrinsics, CameraIntrinsics)
        for name in ("T_world_cam", "board_pose"):
            require_instance(f"BoardSpace.{name}", getattr(self, name), Pose)
        require_instance("BoardSpace.geometry", self.geometry, BoardGeometry)
        require_instance("BoardSpace.config", self.config, BoardSpaceConfig)
        require_extrinsics(self.T_world_cam)
        self.hinges = hinges(self.geometry)
        missing = set(self.hinges) - set(self.angles)
        if missing:
            raise ValueError(f"angles lack the hinged panels {sorted(missing)}; pass BoardVertices.angles")
        require_finite("BoardSpace", **{f"angles[{p!r}]": self.angles[p] for p in self.hinges})
        self._T_board_cam = self.board_pose.inverse() @ self.T_world_cam
        self._frames = self._panel_frames()
        self._footprint: np.ndarray | None = None
        self._camera_map: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _panel_frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every panel's flat coordinates as one affine map of board-frame points, and their bounds.

        Returns A (12 x 3), b (12,) and lo, hi (4 x 2): rows 3k..3k+2 of A p + b give panel k's
        (along its outline, across it, up from its top surface), the middle first (the board frame's
        own coordinates); lo and hi bound the first two.
        """
        g, m = self.geometry, self.config.margin_m
        rows, offsets = [np.eye(3)], [np.zeros(3)]
        lo, hi = [[-g.middle_width / 2 - m, -m]], [[g.middle_width / 2 + m, g.middle_depth + m]]
        for name, h in self.hinges.items():
            A = np.stack([h.axis, h.outward, [0.0, 0.0, 1.0]]) @ h.rotation(self.angles[name]).T
            rows.append(A)
            offsets.append(-A @ h.point)
            lo.append([-h.length / 2 - m, 0.0])
            hi.append([h.length / 2 + m, h.width + m])
        return np.concatenate(rows), np.concatenate(offsets), np.array(lo), np.array(hi)

    def on_board_in_board_frame(self, p: np.ndarray) -> np.ndarray:
        """Which board-frame points (N x 3; NaN rows are never on it) stand on a panel (N bool)."""
        p = np.asarray(p, float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(
                f"BoardSpace.on_board_in_board_frame: p has shape {p.shape}, must be N x 3 (metres)"
            )
        A, b, _, _ = self._frames
        return self._on_board_local(A @ p.T + b[:, None])

    def _on_board_local(self, local: np.ndarray) -> np.ndarray:
        """`on_board_in_board_frame` of the points' panel coordinates (12 x N, `_panel_frames`' rows)."""
        c = self.config
        _, _, lo, hi = self._frames
        with np.errstate(invalid="ignore"):
            on = np.zeros(local.shape[1], bool)
            behind = (
                local[2] < -c.min_height_m
            )  # below the middle's top: the table, what hangs under the board
            for k in range(4):
                along, across, up = local[3 * k : 3 * k + 3]
                inside = (
                    (along >= lo[k, 0]) & (along <= hi[k, 0]) & (across >= lo[k, 1]) & (across <= hi[k, 1])
                )
                on |= inside & (up >= c.min_height_m) & (up <= c.max_height_m)
                if k:  # a hinged panel hides what is behind its top surface (or lies on its back)
                    behind |= inside & (up < c.min_height_m) & (up > -c.behind_m)
        return on & ~behind

    def panel_boxes(self) -> np.ndarray:
        """Each panel's space: 4 x 8 x 3 board-frame corners of the box `on_board_in_board_frame` accepts."""
        A, b, lo, hi = self._frames
        c = self.config
        pick = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])  # lo or hi per axis
        lo3 = np.column_stack([lo, np.full(4, c.min_height_m)])
        hi3 = np.column_stack([hi, np.full(4, c.max_height_m)])
        local = np.where(pick[None], hi3[:, None], lo3[:, None])  # 4 x 8 x 3 panel coordinates
        # Panel coordinates are A_k p + b_k with orthonormal A_k, so p = A_kᵀ (local - b_k).
        return np.einsum("kji,knj->kni", A.reshape(4, 3, 3), local - b.reshape(4, 1, 3))

    def footprint(self) -> np.ndarray:
        """H x W uint8 (255 or 0): the convex hull of the panels' spaces in the image, where a pixel can
        stand on a panel (all pixels if the board reaches behind the camera)."""
        if self._footprint is None:
            K = self.intrinsics
            world = self.board_pose.transform(self.panel_boxes().reshape(-1, 3))
            fp = np.full((K.height, K.width), 255, np.uint8)
            if np.all(camera_depth(world, self.T_world_cam) > 0):
                fp[:] = 0
                cv2.fillConvexPoly(
                    fp, cv2.convexHull(np.round(project(world, K, self.T_world_cam)).astype(np.int32)), 255
                )
            self._footprint = fp
        return self._footprint

    def on_board(self, points_world: np.ndarray) -> np.ndarray:
        """Which world points (..., 3) stand on a panel (... bool)."""
        p = np.asarray(points_world, float)
        if p.ndim == 0 or p.shape[-1] != 3:
            raise ValueError(
                f"BoardSpace.on_board: points_world has shape {p.shape}, must be ... x 3 (metres)"
            )
        return self.on_board_in_board_frame(self.board_pose.inverse().transform(p.reshape(-1, 3))).reshape(
            p.shape[:-1]
        )

    def pixels_on_board(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Which pixels (N x 2 int, u v) of a depth image (H x W, metres) show a point standing on a panel."""
        depth = require_depth(depth, self.intrinsics)
        K = self.intrinsics
        uv = require_pixels(uv, K.width, K.height, "BoardSpace.pixels_on_board uv", integer=True)
        z = depth[uv[:, 1], uv[:, 0]].astype(np.float32)
        z[~(np.isfinite(z) & (z > 0))] = np.nan
        if (
            self._camera_map is None
        ):  # panel coordinates of a camera ray r = ((u - cx)/fx, (v - cy)/fy, 1) at depth z:
            A, b, _, _ = self._frames  # z (M r) + c
            R, t = self._T_board_cam.rotation, self._T_board_cam.position
            M = A @ R @ np.diag([1 / K.fx, 1 / K.fy, 1.0])
            self._camera_map = tuple(
                np.asarray(x, np.float32)
                for x in (M[:, :2], (M @ [-K.cx, -K.cy, 1.0])[:, None], (A @ t + b)[:, None])
            )
        Muv, m0, c = self._camera_map
        return self._on_board_local(z * (Muv @ uv.T.astype(np.float32) + m0) + c)

    def region(self, depth: np.ndarray) -> np.ndarray:
        """H x W bool: the pixels of a depth image whose point stands on a panel."""
        depth = require_depth(depth, self.intrinsics)
        v, u = np.mgrid[0 : depth.shape[0], 0 : depth.shape[1]]
        return self.pixels_on_board(np.stack([u.ravel(), v.ravel()], -1), depth).reshape(depth.shape)
