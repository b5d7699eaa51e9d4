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

REOPEN_TORQUE = 3.0  # N m, limit of the idle hinge motors
MIDDLE_BOX_BELOW_TABLE = 0.07  # m

# Which hinged panel each fold task flips.
TASK_PANEL = {"left_fold": "left", "right_fold": "right", "mid_fold": "bottom"}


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
        """3x3 rotation of the panel about its hinge by ``angle`` radians (Rodrigues)."""
        k = self.axis
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx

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
            "left", np.array([-half, mid_y, 0.0]), np.array([0.0, 1.0, 0.0]),
            np.array([-1.0, 0.0, 0.0]), geom.side_width, geom.middle_depth,
        ),
        "right": Hinge(
            "right", np.array([half, mid_y, 0.0]), np.array([0.0, -1.0, 0.0]),
            np.array([1.0, 0.0, 0.0]), geom.side_width, geom.middle_depth,
        ),
        "bottom": Hinge(
            "bottom", np.array([0.0, -geom.hinge_gap / 2, 0.0]), np.array([-1.0, 0.0, 0.0]),
            np.array([0.0, -1.0, 0.0]), geom.bottom_depth, geom.total_width,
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


def add_board(spec, geom: BoardGeometry, pos, yaw: float, rgba=(0.93, 0.93, 0.9, 1.0)) -> None:
    """Add the board (base block, fixed middle, three hinged panels) to ``spec``'s world.

    ``pos`` is the board-frame origin in the world (metres); ``yaw`` its rotation about z (radians).
    """
    import mujoco

    board = spec.worldbody.add_body(name="board", pos=list(pos), quat=_yaw_quat(yaw))
    w, d, t = geom.middle_width, geom.middle_depth, geom.panel_thickness
    # A deep collision box under the middle's top surface (it reaches down into the table, which
    # hides it): cloth pressed into a shallow box by a falling panel is pushed out of its bottom.
    depth = geom.base_height + MIDDLE_BOX_BELOW_TABLE
    board.add_geom(
        name="board_middle", type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[w / 2, d / 2, depth / 2], pos=[0, d / 2, -depth / 2],
        rgba=list(rgba), friction=[1.0, 0.005, 0.0001],
    )
    for name, h in hinges(geom).items():
        # The hinge barrel closes the gap at the fold line, so cloth cannot be drawn into it. It
        # belongs to the board body, whose contacts with the panels are excluded.
        end = h.axis * h.length / 2
        board.add_geom(
            name=f"hinge_barrel_{name}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=list(h.point - end - [0, 0, 0.002]) + list(h.point + end - [0, 0, 0.002]),
            size=[0.004, 0, 0], rgba=[0.7, 0.7, 0.7, 1.0], friction=[1.0, 0.005, 0.0001],
        )
        body = board.add_body(name=f"panel_{name}", pos=list(h.point))
        # The board body is welded to the world, so MuJoCo's parent filter does not apply.
        spec.add_exclude(bodyname1="board", bodyname2=f"panel_{name}")
        body.add_joint(
            name=f"hinge_{name}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(h.axis),
            range=[0.0, np.pi], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=[0.02, 0, 0], frictionloss=0.002, armature=0.001,
        )
        centre = h.outward * h.width / 2 + np.array([0, 0, -t / 2])
        half = np.abs(h.outward) * h.width / 2 + np.abs(h.axis) * h.length / 2
        body.add_geom(
            name=f"board_{name}", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[max(half[0], 1e-3), max(half[1], 1e-3), t / 2], pos=list(centre),
            rgba=[c * 0.92 for c in rgba[:3]] + [1.0], mass=0.25, friction=[1.0, 0.005, 0.0001],
        )
        # A hinge motor, idle (zero torque) during episodes: it lays a flipped panel open again
        # between folds, as a person's hand does (see `mid_fold_start.reopen_panels`).
        motor = spec.add_actuator(name=f"reopen_{name}", target=f"hinge_{name}",
                                  trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.ctrlrange = [-REOPEN_TORQUE, REOPEN_TORQUE]
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _yaw_quat(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]
