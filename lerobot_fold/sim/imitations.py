"""Wrong imitations of a fold: the scripted expert's plan with one mistake, for the cost's
discrimination test (correct vs wrong executions, the paper's Fig. 4(e)).

Every mistaken plan lasts as long as the correct one, so the two are compared step by step:

- ``other_side``: the other panel's fold (left <-> right; the mid fold gets the left one);
- ``stall``: the panel lifted and turned to the push's start, then held there (no push);
- ``short_flip``: the push stops at 70 degrees, short of the flip: the panel falls back;
- ``wrong_push``: from the push's start the plate moves away from the hinge instead of over it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lerobot_fold.geometry.board import BoardGeometry, hinges
from lerobot_fold.geometry.tasks import FOLDS, TASK_PANEL
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.sim.expert import ExpertParams, FoldPlan, Waypoint, plan_fold
from lerobot_fold.utils.validation import require_choice

MISTAKES = ("other_side", "stall", "short_flip", "wrong_push")


def mistaken_plan(
    mistake: str,
    task: str,
    start: Pose,
    board: BoardGeometry,
    tool: ToolGeometry,
    params: ExpertParams | None = None,
) -> FoldPlan:
    """``task``'s plan from ``start`` (board frame) with ``mistake`` (one of `MISTAKES`)."""
    require_choice("mistake", mistake, MISTAKES)
    p = params or ExpertParams()
    if mistake == "other_side":
        return plan_fold(FOLDS[task].wrong_fold, start, board, tool, p)
    if mistake == "short_flip":
        return plan_fold(task, start, board, tool, replace(p, push_angle=np.deg2rad(70.0)))
    plan = plan_fold(task, start, board, tool, p)
    # the push starts where the rotating phase ends: the plate aligned under the lifted panel
    push_start = max(i for i, w in enumerate(plan.waypoints) if w.phase == "rotating")
    kept = plan.waypoints[: push_start + 1]
    aligned = kept[-1].pose
    rest = plan.duration - float(plan.times[push_start + 1])
    if mistake == "stall":
        return FoldPlan([*kept, Waypoint(aligned, rest, "rotating")], start)
    outward = hinges(board)[TASK_PANEL[task]].outward
    pulled = Pose(aligned.position + 0.12 * outward, aligned.quat)
    up = Pose(pulled.position + [0.0, 0.0, 0.10], aligned.quat)
    return FoldPlan(
        [
            *kept,
            Waypoint(pulled, p.t_push, "pushing"),
            Waypoint(up, p.t_retreat, "pushing"),
            Waypoint(up, rest - p.t_push - p.t_retreat, "pushing"),
        ],
        start,
    )
