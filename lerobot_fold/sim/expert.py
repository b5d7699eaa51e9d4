"""The scripted expert: approaching, lifting, rotating and pushing a panel over, as a person does.

The fold is planned in the board frame from the hinge geometry (`lerobot_fold.geometry.board.hinges`)
and the tool
geometry, as a sequence of plate poses with durations; `FoldPlan.pose_at(t)` interpolates them
(minimum-jerk in position, slerp in orientation). The same plan drives the UR5 (through IK) or the
demonstrator's hand (the arm-less tool), and `FoldExpert` turns it into the paper's 7-D delta-pose
actions.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from lerobot_fold.geometry.board import BoardGeometry, Hinge, hinges
from lerobot_fold.geometry.tasks import TASK_PANEL, TASKS
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, minimum_jerk, quat_from_matrix, slerp
from lerobot_fold.utils.validation import (
    require_choice,
    require_finite,
    require_in_range,
    require_non_negative,
)


@dataclass(frozen=True)
class Waypoint:
    pose: Pose  # plate pose in the board frame
    duration: float  # seconds to reach it from the previous waypoint
    phase: str
    # "min_jerk": start and stop at rest; "ease_in": start at rest, arrive at full speed (the push
    # that flicks a panel over its hinge: the panel leaves the plate still turning)
    profile: str = "min_jerk"


@dataclass(frozen=True)
class ExpertParams:
    """Shape of the expert's motion (metres, radians, seconds)."""

    insert_depth: float = 0.025  # plate centre inside the free edge
    standoff: float = 0.07  # plate centre outside the free edge before inserting
    clearance_above: float = 0.10  # height of the descent waypoint
    underside_clearance: float = 0.004  # gap between plate top and panel underside
    lift_angle: float = np.deg2rad(20.0)
    push_angle: float = np.deg2rad(118.0)
    press: float = 0.003  # how far the plate presses into the panel while pushing
    # Contact point along the hinge, per panel (along each hinge's axis, `hinges`): the middle of a
    # side panel's free edge, as a person takes it (`ROBOT_EXPERT` for the UR5's); the bottom panel is
    # pushed right of centre so the tool stays clear of the UR5's base column in front of the board.
    along: tuple[tuple[str, float], ...] = (("left", 0.0), ("right", 0.0), ("bottom", -0.22))
    t_home_to_above: float = 2.6
    t_descend: float = 0.8
    t_insert: float = 0.8
    t_lift: float = 1.0
    t_rotate: float = 1.0
    t_push: float = 1.2
    t_retreat: float = 1.0
    t_settle: float = 1.0

    def __post_init__(self):
        owner = "ExpertParams"
        require_non_negative(
            owner,
            insert_depth=self.insert_depth,
            standoff=self.standoff,
            clearance_above=self.clearance_above,
            underside_clearance=self.underside_clearance,
            press=self.press,
            **{f.name: getattr(self, f.name) for f in fields(self) if f.name.startswith("t_")},
        )
        # The plate lifts the panel flat, then turns it past the lift angle and over (at most half a turn).
        require_in_range(owner, "lift_angle", self.lift_angle, 0.0, np.pi / 2)
        require_in_range(owner, "push_angle", self.push_angle, self.lift_angle, np.pi)
        along = dict(self.along)
        if not set(along) <= set(TASK_PANEL.values()):
            raise ValueError(
                f"{owner}.along={self.along!r} names panels other than {', '.join(TASK_PANEL.values())}"
            )
        require_finite(owner, **{f"along[{panel}]": offset for panel, offset in along.items()})


# The UR5's expert takes the side panels 8 cm in front of their middle, towards itself: its flange
# sits 16 cm behind the plate, and on a board moved 5 cm away and turned 10 degrees the middle of a
# side panel's edge is out of the arm's reach (docs/world.md). The demonstrator takes the middle.
ROBOT_EXPERT = ExpertParams(along=(("left", -0.08), ("right", 0.08), ("bottom", -0.22)))


def expert_params(embodiment: str) -> ExpertParams:
    """The scripted expert's motion for ``embodiment`` (robot: `ROBOT_EXPERT`; human: the defaults)."""
    return ROBOT_EXPERT if embodiment == "robot" else ExpertParams()


def plate_on_panel(
    h: Hinge, angle: float, tilt: float, radius: float, offset: float, along: float = 0.0
) -> Pose:
    """Plate pose (board frame) under panel ``h`` lifted to ``angle``, plate tilted by ``tilt``.

    ``radius``: distance of the plate centre from the hinge along the panel; ``offset``: distance
    of the plate centre below the panel's top surface, along the panel normal; ``along``: offset
    of the contact along the hinge axis from the panel's centre line.
    """
    up = np.array([0.0, 0.0, 1.0])
    R_panel = axis_angle_matrix(h.axis, angle)
    centre = h.point + along * h.axis + R_panel @ (radius * h.outward - offset * up)
    x = -h.outward
    R0 = np.column_stack([x, np.cross(up, x), up])
    return Pose(centre, quat_from_matrix(axis_angle_matrix(h.axis, tilt) @ R0))


class FoldPlan:
    """A timed sequence of plate waypoints for one fold, in the board frame."""

    def __init__(self, waypoints: list[Waypoint], start: Pose):
        self.start = start
        self.waypoints = waypoints
        self.times = np.cumsum([0.0] + [w.duration for w in waypoints])

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def phase_at(self, t: float) -> str:
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        return self.waypoints[min(max(i, 0), len(self.waypoints) - 1)].phase

    def pose_at(self, t: float) -> Pose:
        t = float(np.clip(t, 0.0, self.duration))
        i = min(int(np.searchsorted(self.times, t, side="right")) - 1, len(self.waypoints) - 1)
        a = self.start if i == 0 else self.waypoints[i - 1].pose
        b = self.waypoints[i].pose
        s = (t - self.times[i]) / max(self.waypoints[i].duration, 1e-9)
        s = s**2 if self.waypoints[i].profile == "ease_in" else minimum_jerk(s)
        return Pose(a.position + s * (b.position - a.position), slerp(a.quat, b.quat, s))


def plan_fold(
    task: str, start: Pose, board: BoardGeometry, tool: ToolGeometry, params: ExpertParams | None = None
) -> FoldPlan:
    """Plan ``task`` (``left_fold``, ``right_fold``, ``mid_fold``) from plate pose ``start`` (board frame)."""
    require_choice("task", task, TASKS)
    p = params or ExpertParams()
    h = hinges(board)[TASK_PANEL[task]]
    below = board.panel_thickness + tool.plate_thickness / 2 + p.underside_clearance
    if h.panel not in dict(p.along):
        raise ValueError(
            f"ExpertParams.along={p.along!r} gives no contact offset for the {h.panel} panel ({task})"
        )
    along = dict(p.along)[h.panel]
    r_in = h.width - p.insert_depth
    r_out = h.width + p.standoff
    outside = plate_on_panel(h, 0.0, 0.0, r_out, below, along)
    above = Pose(outside.position + [0, 0, p.clearance_above], outside.quat)
    inserted = plate_on_panel(h, 0.0, 0.0, r_in, below, along)
    # Lifting with the plate flat: the panel's free edge rides on the plate's top surface.
    lift_height = h.width * np.sin(p.lift_angle) + p.underside_clearance
    lifted = Pose(inserted.position + [0, 0, lift_height], inserted.quat)
    contact = board.panel_thickness + tool.plate_thickness / 2 - p.press
    aligned = plate_on_panel(h, p.lift_angle, p.lift_angle, r_in, contact, along)
    pushed = plate_on_panel(h, p.push_angle, p.push_angle, r_in, contact, along)
    # Back off along the plate's normal (clear of the falling panel), then up.
    n = pushed.rotation[:, 2]
    backed_off = Pose(pushed.position - 0.06 * n, pushed.quat)
    retreat = Pose(backed_off.position + [0, 0, 0.08], pushed.quat)
    waypoints = [
        Waypoint(above, p.t_home_to_above, "approaching"),
        Waypoint(outside, p.t_descend, "approaching"),
        Waypoint(inserted, p.t_insert, "approaching"),
        Waypoint(lifted, p.t_lift, "lifting"),
        Waypoint(aligned, p.t_rotate, "rotating"),
        Waypoint(pushed, p.t_push, "pushing", profile="ease_in"),
        Waypoint(backed_off, p.t_retreat / 2, "pushing"),
        Waypoint(retreat, p.t_retreat / 2, "pushing"),
        Waypoint(retreat, p.t_settle, "pushing"),
    ]
    return FoldPlan(waypoints, start)
