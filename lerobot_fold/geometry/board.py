"""The folding board: a fixed middle panel with hinged left, right and bottom panels.

Modelled on a commercial shirt-folding board (FlipFold-style, scaled to the UR5's workspace).
Board frame: origin on the top surface of the fixed middle panel at the middle of its front edge;
x to the right, y to the back (towards the collar), z up. All lengths in metres.

    y ^      +--------+--------+--------+
      |      |  left  | middle | right  |   middle: fixed; left/right hinged on its side edges
      |      |        | (fixed)|        |
      |  0 --+--------+--------+--------+
      |      |            bottom        |   bottom: hinged on the middle's front edge
      |      +--------------------------+
      +------------------------------------> x

``left_fold``, ``right_fold`` and ``mid_fold`` flip the left, right and bottom panel over the middle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.geometry.transforms import axis_angle_matrix


@dataclass(frozen=True)
class BoardGeometry:
    """Dimensions of the folding board in metres."""

    middle_width: float = 0.24
    middle_depth: float = 0.32
    side_width: float = 0.18
    bottom_depth: float = 0.18
    panel_thickness: float = 0.008
    hinge_gap: float = 0.002
    # The middle panel stands on a base block, so hinged panels hang this high above the table:
    # the plate slides under a free edge through that gap.
    base_height: float = 0.03

    @property
    def total_width(self) -> float:
        return self.middle_width + 2 * (self.side_width + self.hinge_gap)


@dataclass(frozen=True)
class Hinge:
    """A hinged panel's axis and extent, in the board frame."""

    panel: str
    point: np.ndarray  # a point on the hinge axis (top surface), metres
    axis: np.ndarray  # unit axis; a positive angle lifts the free edge and turns it over the middle
    outward: np.ndarray  # unit vector in the flat panel plane from the hinge to the free edge
    width: float  # hinge to free edge, metres
    length: float  # extent along the axis, metres

    def rotation(self, angle: float) -> np.ndarray:
        """3x3 rotation of the panel about its hinge by ``angle`` radians."""
        return axis_angle_matrix(self.axis, angle)

    def mirror(self, points: np.ndarray) -> np.ndarray:
        """Mirror board-frame points across the hinge line (the ideal fold), keeping their height."""
        rel = points - self.point
        along = rel @ self.outward
        return points - 2.0 * along[..., None] * self.outward[None, :]


def hinges(geom: BoardGeometry) -> dict[str, Hinge]:
    """The three hinges of the board, keyed by panel name."""
    half = geom.middle_width / 2 + geom.hinge_gap / 2
    mid_y = geom.middle_depth / 2
    return {
        "left": Hinge(
            "left",
            np.array([-half, mid_y, 0.0]),
            np.array([0.0, 1.0, 0.0]),
            np.array([-1.0, 0.0, 0.0]),
            geom.side_width,
            geom.middle_depth,
        ),
        "right": Hinge(
            "right",
            np.array([half, mid_y, 0.0]),
            np.array([0.0, -1.0, 0.0]),
            np.array([1.0, 0.0, 0.0]),
            geom.side_width,
            geom.middle_depth,
        ),
        "bottom": Hinge(
            "bottom",
            np.array([0.0, -geom.hinge_gap / 2, 0.0]),
            np.array([-1.0, 0.0, 0.0]),
            np.array([0.0, -1.0, 0.0]),
            geom.bottom_depth,
            geom.total_width,
        ),
    }


def panel_corners(geom: BoardGeometry, panel: str, angle: float = 0.0) -> np.ndarray:
    """The four top-surface corners of a panel (4x3, board frame) at hinge ``angle`` (radians).

    Order: the two hinge-side corners, then the two free-edge corners.
    """
    if panel == "middle":
        w, d = geom.middle_width / 2, geom.middle_depth
        return np.array([[-w, 0, 0], [w, 0, 0], [w, d, 0], [-w, d, 0]], dtype=float)
    h = hinges(geom)[panel]
    along = h.axis * h.length / 2
    local = np.array([-along, along, along + h.outward * h.width, -along + h.outward * h.width])
    return h.point + local @ h.rotation(angle).T


# The board's panels in the order their corners are listed, and the ones that turn.
PANELS = ("middle", "left", "right", "bottom")
HINGED = ("left", "right", "bottom")
# One name per board vertex: ``<panel>.<k>``, k in `panel_corners` order.
BOARD_VERTEX_IDS = tuple(f"{panel}.{k}" for panel in PANELS for k in range(4))


def board_corners(geom: BoardGeometry, angles: dict[str, float]) -> np.ndarray:
    """All 16 panel corners (16 x 3, board frame) in `PANELS` order for hinge ``angles`` (radians)."""
    return np.concatenate([panel_corners(geom, p, angles.get(p, 0.0)) for p in PANELS])
