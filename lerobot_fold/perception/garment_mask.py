"""The garment's pixels: not-board colours where the garment can lie.

The garment is what is saturated or dark (the board is near-white). Where it can lie:
- colour only: inside the filled convex hull of the largest bright, unsaturated region of the frame
  (the board). Right while nothing stands over the board; the arm over it, or the plate pushing
  a panel, can be taken for board or garment.
- colour and depth (the tracked board, `BoardSpace`): where the pixel's depth puts it on a panel,
  above its top surface and below the arm. Right through the folds.
HSV thresholds are config fields; OpenCV HSV ranges (S, V in 0..255).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from lerobot_fold.geometry.camera import require_depth
from lerobot_fold.perception.board_space import BoardSpace
from lerobot_fold.perception.images import require_rgb, require_size
from lerobot_fold.utils.validation import require_in_range, require_instance, require_integer


@dataclass(frozen=True)
class GarmentMaskConfig:
    """Args:
    board_max_saturation, board_min_value: HSV of board pixels.
    garment_min_saturation, garment_max_value: a pixel inside the board is garment if its saturation
        is at least the first or its value at most the second.
    open_px: opening radius that removes speckles from the garment mask.
    min_area_fraction: the board region must cover at least this share of the frame.
    """

    board_max_saturation: int = 40
    board_min_value: int = 120
    garment_min_saturation: int = 70
    garment_max_value: int = 110
    open_px: int = 2
    min_area_fraction: float = 0.02

    def __post_init__(self):
        for name in (
            "board_max_saturation",
            "board_min_value",
            "garment_min_saturation",
            "garment_max_value",
        ):
            require_in_range("GarmentMaskConfig", name, getattr(self, name), 0, 255)
        require_integer("GarmentMaskConfig", 0, open_px=self.open_px)
        require_in_range("GarmentMaskConfig", "min_area_fraction", self.min_area_fraction, 0.0, 1.0)


def board_region(rgb: np.ndarray, config: GarmentMaskConfig = GarmentMaskConfig()) -> np.ndarray:
    """H x W bool: the filled convex hull of the largest board-coloured region; ``ValueError`` if none."""
    require_instance("board_region config", config, GarmentMaskConfig)
    return _board_region(cv2.cvtColor(require_rgb(rgb, "rgb"), cv2.COLOR_RGB2HSV), config).astype(bool)


def _board_region(hsv: np.ndarray, config: GarmentMaskConfig) -> np.ndarray:
    """`board_region` of an HSV frame, as a 0/1 uint8 image."""
    board = cv2.inRange(hsv, (0, 0, config.board_min_value), (180, config.board_max_saturation, 255))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(board, connectivity=8)
    if n < 2:
        raise ValueError("no board-coloured region in the frame (black, empty or overexposed image?)")
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[biggest, cv2.CC_STAT_AREA] < config.min_area_fraction * board.size:
        raise ValueError(
            f"the largest board-coloured region covers {stats[biggest, cv2.CC_STAT_AREA] / board.size:.1%}"
            f" of the frame (< {config.min_area_fraction:.0%}): the board is not in view"
        )
    box = tuple(int(v) for v in stats[biggest, :4])  # left, top, width, height
    # The region's outer outline holds its extreme points and shares its bounding box.
    outlines, _ = cv2.findContours(board, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    same_box = [c for c in outlines if cv2.boundingRect(c) == box]
    if len(same_box) == 1:
        pts = same_box[0]
    else:  # two regions with one bounding box: take the region's pixels themselves
        x, y, w, h = box
        pts = cv2.findNonZero((labels[y : y + h, x : x + w] == biggest).astype(np.uint8)) + np.array(
            [x, y], np.int32
        )
    hull = np.zeros(board.shape, np.uint8)
    cv2.fillConvexPoly(hull, cv2.convexHull(pts), 1)
    return hull


def garment_mask(
    rgb: np.ndarray,
    config: GarmentMaskConfig = GarmentMaskConfig(),
    depth: np.ndarray | None = None,
    board: BoardSpace | None = None,
) -> np.ndarray:
    """H x W bool: the garment's pixels, saturated or dark, inside the board's image region (colour
    only) or, given the frame's ``depth`` (metres) and the tracked ``board``, standing on a panel."""
    require_instance("garment_mask config", config, GarmentMaskConfig)
    rgb = require_rgb(rgb, "rgb")
    if board is not None:  # the tracked board's camera took this frame and its depth
        require_instance("garment_mask board", board, BoardSpace)
        require_size(rgb, board.intrinsics.width, board.intrinsics.height, "rgb")
        depth = require_depth(depth, board.intrinsics)
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    saturated = cv2.inRange(hsv, (0, config.garment_min_saturation, 0), (180, 255, 255))
    dark = cv2.inRange(hsv, (0, 0, 0), (180, 255, config.garment_max_value))
    coloured = cv2.bitwise_or(saturated, dark)
    if board is None:
        if depth is not None:
            raise ValueError(
                "depth without the tracked board: pass board=BoardVertexTracker.board_space() as well"
            )
        m = cv2.bitwise_and(coloured, _board_region(hsv, config))
    else:
        v, u = np.nonzero(cv2.bitwise_and(coloured, board.footprint()).view(bool))
        on = board.pixels_on_board(np.stack([u, v], -1), depth)
        m = np.zeros(coloured.shape, np.uint8)
        m[v[on], u[on]] = 1
    if config.open_px > 0:
        m = cv2.morphologyEx(
            m, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * config.open_px + 1,) * 2)
        )
    if board is not None:  # every part: the arm or a folded panel may split the visible garment
        return m.view(bool)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n < 2:
        return np.zeros(m.shape, bool)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))  # colour alone: the largest part
