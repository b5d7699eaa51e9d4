"""Generalisation conditions (the paper's Sec. IV-B): worlds unlike those a policy was trained in.

A variation changes a seed's randomisation (`sample_randomization`) in one respect and keeps the rest,
so the same seed gives the same board placement with and without it:

- ``viewpoint``: the robot's camera moved around the board, its eye turned `VIEWPOINT_TURN_DEG` about
  the vertical through the point it looks at and lowered by `VIEWPOINT_DROP_M`; the policy still reads
  the camera's extrinsics, as it would after a real camera was moved and calibrated again.
- ``colours``: the garment in a colour none of the training worlds has (`HELD_OUT_COLOURS`).
- ``placement``: the garment's offset and yaw on the board `PLACEMENT_SCALE` times as large (±4 cm,
  ±10° instead of ±2 cm, ±5°).
- ``table``: the work table, the board on it, stands up to `TABLE_HEIGHT_M` higher or lower relative to
  the robot's base, which has a pedestal of its own (another table, another mount): the board's height
  varies, never its clearance above the table. The robot's safety box (`ActionLimits`) reaches
  `TABLE_HEIGHT_M` lower, as an operator would set it for such a cell; the policy learns nothing of
  the height but what its camera sees.

The shorts are not a variation: they are the env's ``garment``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lerobot_fold.sim.cameras import ROBOT_CAMERA
from lerobot_fold.sim.garments import GARMENT_COLOURS
from lerobot_fold.utils.validation import require_choice

VARIATIONS = ("none", "viewpoint", "colours", "placement", "table")
VIEWPOINT_TURN_DEG = 25.0
VIEWPOINT_DROP_M = 0.10
PLACEMENT_SCALE = 2.0
TABLE_HEIGHT_M = 0.03  # half-width of the table's uniform height draw
# RGB in [0, 1], none of them among the training colours (GARMENT_COLOURS)
HELD_OUT_COLOURS = {
    "orange": (0.9, 0.45, 0.1),
    "pink": (0.9, 0.5, 0.65),
    "olive": (0.45, 0.45, 0.15),
    "sky": (0.4, 0.65, 0.9),
}


def garment_rgb(colour: str) -> tuple[float, float, float]:
    """The RGB of a training or held-out garment colour."""
    return {**GARMENT_COLOURS, **HELD_OUT_COLOURS}[colour]


def viewpoint_shift() -> np.ndarray:
    """The robot camera's eye offset (board frame, metres) of the ``viewpoint`` variation."""
    eye, target = np.asarray(ROBOT_CAMERA.eye, float), np.asarray(ROBOT_CAMERA.target, float)
    a = np.deg2rad(VIEWPOINT_TURN_DEG)
    turn = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return turn @ (eye - target) + target - eye - np.array([0.0, 0.0, VIEWPOINT_DROP_M])


def apply_variation(randomization, name: str, seed: int):
    """``randomization`` (a `lerobot_fold.sim.world.Randomization`) under variation ``name``."""
    require_choice("variation", name, VARIATIONS)
    r = randomization
    if name == "viewpoint":
        jitter = dict(r.camera_jitter)
        jitter[ROBOT_CAMERA.name] = tuple(
            np.asarray(jitter.get(ROBOT_CAMERA.name, (0, 0, 0))) + viewpoint_shift()
        )
        return dataclasses.replace(r, camera_jitter=jitter)
    if name == "colours":
        colours = list(HELD_OUT_COLOURS)
        return dataclasses.replace(r, colour=colours[np.random.default_rng(seed).integers(len(colours))])
    if name == "placement":
        return dataclasses.replace(
            r,
            garment_offset=tuple(PLACEMENT_SCALE * np.asarray(r.garment_offset)),
            garment_yaw=PLACEMENT_SCALE * r.garment_yaw,
        )
    if name == "table":
        return dataclasses.replace(
            r, table_height=float(np.random.default_rng(seed).uniform(-TABLE_HEIGHT_M, TABLE_HEIGHT_M))
        )
    return r


def variation_limits(limits, name: str):
    """The robot's safety limits (an `ActionLimits`) in the worlds of variation ``name``: under ``table`` the
    box's floor lies `TABLE_HEIGHT_M` lower, so the plate still reaches under a panel on the lowest table."""
    require_choice("variation", name, VARIATIONS)
    if name != "table":
        return limits
    low = np.asarray(limits.workspace_low, float) - [0.0, 0.0, TABLE_HEIGHT_M]
    return dataclasses.replace(limits, workspace_low=tuple(float(v) for v in low))
