"""The folding board in MuJoCo: base block, fixed middle panel, three hinged panels with idle motors.

The board's dimensions, hinges and frame are data in `lerobot_fold.geometry.board`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_fold.geometry.board import BoardGeometry, hinges

REOPEN_TORQUE = 3.0  # N m, limit of the idle hinge motors
MIDDLE_BOX_BELOW_TABLE = 0.07  # m


def add_board(spec, geom: BoardGeometry, pos, yaw: float, rgba=(0.93, 0.93, 0.9, 1.0)) -> None:
    """Add the board (base block, fixed middle, three hinged panels) to ``spec``'s world.

    ``pos`` is the board-frame origin in the world (metres); ``yaw`` its rotation about z (radians).
    """
    board = spec.worldbody.add_body(name="board", pos=list(pos), quat=_yaw_quat(yaw))
    w, d, t = geom.middle_width, geom.middle_depth, geom.panel_thickness
    # A deep collision box under the middle's top surface (it reaches down into the table, which
    # hides it): cloth pressed into a shallow box by a falling panel is pushed out of its bottom.
    depth = geom.base_height + MIDDLE_BOX_BELOW_TABLE
    board.add_geom(
        name="board_middle",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[w / 2, d / 2, depth / 2],
        pos=[0, d / 2, -depth / 2],
        rgba=list(rgba),
        friction=[1.0, 0.005, 0.0001],
    )
    for name, h in hinges(geom).items():
        # The hinge barrel closes the gap at the fold line, so cloth cannot be drawn into it. It
        # belongs to the board body, whose contacts with the panels are excluded.
        end = h.axis * h.length / 2
        board.add_geom(
            name=f"hinge_barrel_{name}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=list(h.point - end - [0, 0, 0.002]) + list(h.point + end - [0, 0, 0.002]),
            size=[0.004, 0, 0],
            rgba=[0.7, 0.7, 0.7, 1.0],
            friction=[1.0, 0.005, 0.0001],
        )
        body = board.add_body(name=f"panel_{name}", pos=list(h.point))
        # The board body is welded to the world, so MuJoCo's parent filter does not apply.
        spec.add_exclude(bodyname1="board", bodyname2=f"panel_{name}")
        body.add_joint(
            name=f"hinge_{name}",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=list(h.axis),
            range=[0.0, np.pi],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=[0.02, 0, 0],
            frictionloss=0.002,
            armature=0.001,
        )
        centre = h.outward * h.width / 2 + np.array([0, 0, -t / 2])
        half = np.abs(h.outward) * h.width / 2 + np.abs(h.axis) * h.length / 2
        body.add_geom(
            name=f"board_{name}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[max(half[0], 1e-3), max(half[1], 1e-3), t / 2],
            pos=list(centre),
            rgba=[c * 0.92 for c in rgba[:3]] + [1.0],
            mass=0.25,
            friction=[1.0, 0.005, 0.0001],
        )
        # A hinge motor, idle (zero torque) during episodes: it lays a flipped panel open again
        # between folds, as a person's hand does (see `mid_fold_start.reopen_panels`).
        motor = spec.add_actuator(
            name=f"reopen_{name}", target=f"hinge_{name}", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        motor.ctrlrange = [-REOPEN_TORQUE, REOPEN_TORQUE]
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _yaw_quat(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]
