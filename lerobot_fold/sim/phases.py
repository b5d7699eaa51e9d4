"""Ground-truth checks of the four sub-processes of a fold (for metrics and tests, never for learning).

For the panel that a task flips (board frame, `lerobot_fold.geometry.board.hinges`):
- approaching: the plate is under the panel's free edge (its centre inside the edge, its top below
  the panel's underside) while the panel still lies flat;
- lifting: the panel is raised past ``lift_threshold``;
- rotating: the plate's normal is aligned with the panel's normal (within ``align_tolerance``);
- pushing: the panel is flipped past ``flip_threshold`` and the garment part that lay on the panel
  now lies folded over the middle: at least ``fold_fraction_min`` of those flex vertices (beyond a
  ``hinge_band`` round the hinge, where cloth bends rather than folds) are across the hinge line, and
  their mean distance to their mirror images (the ideal fold, ``fold_error_m``) is at most
  ``relative_fold_error_max`` of what it is for the garment left unfolded.
Phases latch in order: a phase counts only once the ones before it have been reached.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_fold.geometry.board import BoardGeometry, hinges
from lerobot_fold.geometry.tasks import PHASES, TASK_PANEL
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.utils.validation import require_choice


@dataclass(frozen=True)
class PhaseThresholds:
    """When each sub-process counts as reached (radians, metres).

    The approach counts once the plate's centre lies between ``approach_reach`` and ``edge_inset``
    inside the free edge (radially, plate radius included), within the panel's length, its top less
    than ``underside_margin`` above the panel's underside, while the panel is still below
    ``flat_angle``.
    """

    flat_angle: float = np.deg2rad(5.0)
    approach_reach: float = 0.01  # beyond the plate's radius, inside the free edge
    edge_inset: float = 0.003
    underside_margin: float = 0.004
    lift_threshold: float = np.deg2rad(10.0)
    align_tolerance: float = np.deg2rad(12.0)
    # A flipped panel rests on the folded garment: 160-168 degrees on one layer, 145-150 on the
    # stack the mid fold lays over the two side folds.
    flip_threshold: float = np.deg2rad(135.0)
    fold_fraction_min: float = 0.8
    # Mean mirror distance over that of the garment left unfolded; 0.5 is what cloth standing
    # upright at the hinge scores, so a pass means "more folded than standing up".
    relative_fold_error_max: float = 0.5
    # Vertices within this distance of the hinge line bend round it rather than fold over.
    hinge_band: float = 0.015  # metres

    def __post_init__(self):
        values = dict(self.__dict__.items())
        bad = [k for k, v in values.items() if not np.isfinite(v) or v < 0]
        if bad:
            raise ValueError(
                f"PhaseThresholds: {bad} must be finite and >= 0, got {[values[k] for k in bad]}"
            )
        if not 0 < self.fold_fraction_min <= 1:
            raise ValueError(f"PhaseThresholds.fold_fraction_min={self.fold_fraction_min} must be in (0, 1]")
        if not self.lift_threshold < self.flip_threshold <= np.pi:
            raise ValueError(
                f"PhaseThresholds: lift_threshold ({self.lift_threshold}) < flip_threshold "
                f"({self.flip_threshold}) <= pi is required"
            )


@dataclass
class FoldMetrics:
    """Fold quality of the garment part that lay on the task's panel."""

    fraction_folded: float
    fold_error_m: float
    # fold error over the error of the garment left unfolded (0: ideal fold, 1: not folded)
    relative_error: float = 1.0


def fold_metrics(
    initial_board: np.ndarray,
    current_board: np.ndarray,
    board: BoardGeometry,
    panel: str,
    on_panel: np.ndarray,
    hinge_band: float = 0.015,
) -> FoldMetrics:
    """Fraction of ``on_panel`` vertices now across the hinge, and their mirror-distance error (m).

    ``initial_board`` / ``current_board``: garment vertices (V x 3) in the board frame at the
    episode's start and now.
    """
    h = hinges(board)[panel]
    if not on_panel.any():
        return FoldMetrics(0.0, float("inf"))
    now = current_board[on_panel]
    across = (now - h.point) @ h.outward < hinge_band / 3
    target = h.mirror(initial_board[on_panel])
    err = np.linalg.norm((now - target)[:, :2], axis=1).mean()
    unfolded = np.linalg.norm((initial_board[on_panel] - target)[:, :2], axis=1).mean()
    return FoldMetrics(float(across.mean()), float(err), float(err / unfolded))


def garment_folded(
    initial_board: np.ndarray,
    current_board: np.ndarray,
    board: BoardGeometry,
    panel: str,
    thresholds: PhaseThresholds = PhaseThresholds(),
    on_panel: np.ndarray | None = None,
) -> tuple[bool, FoldMetrics]:
    """The fold-success rule on the garment: is the part that lay on ``panel`` folded over the middle?

    True when at least ``fold_fraction_min`` of it lies across the hinge and its mirror error is at
    most ``relative_fold_error_max`` of the unfolded garment's. ``on_panel``: `vertices_on_panel`
    of ``initial_board`` (computed when not given).
    """
    if on_panel is None:
        on_panel = vertices_on_panel(initial_board, board, panel, thresholds.hinge_band)
    m = fold_metrics(initial_board, current_board, board, panel, on_panel, thresholds.hinge_band)
    return (
        m.fraction_folded >= thresholds.fold_fraction_min
        and m.relative_error <= thresholds.relative_fold_error_max
    ), m


def vertices_on_panel(
    initial_board: np.ndarray, board: BoardGeometry, panel: str, hinge_band: float = 0.015
) -> np.ndarray:
    """Mask of garment vertices (board frame) lying on ``panel``, beyond the band round its hinge."""
    h = hinges(board)[panel]
    return (initial_board - h.point) @ h.outward > hinge_band


@dataclass
class PhaseTracker:
    """Latches the four phases of one fold as an episode runs."""

    task: str
    board: BoardGeometry
    tool: ToolGeometry
    initial_garment_board: np.ndarray
    thresholds: PhaseThresholds = field(default_factory=PhaseThresholds)

    def __post_init__(self):
        require_choice("task", self.task, TASK_PANEL)
        self.panel = TASK_PANEL[self.task]
        self.on_panel = vertices_on_panel(
            self.initial_garment_board, self.board, self.panel, self.thresholds.hinge_band
        )
        self.reached = dict.fromkeys(PHASES, False)
        self.max_angle = 0.0
        self.metrics = FoldMetrics(0.0, float("inf"))

    def update(self, plate_board: Pose, panel_angle: float, garment_board: np.ndarray) -> dict[str, bool]:
        """Advance with the plate pose (board frame), panel angle (rad) and garment (board frame)."""
        h = hinges(self.board)[self.panel]
        th = self.thresholds
        self.max_angle = max(self.max_angle, panel_angle)
        rel = plate_board.position - h.point
        r, along = rel @ h.outward, rel @ h.axis
        top = plate_board.position[2] + self.tool.plate_thickness / 2
        under_edge = (
            h.width - self.tool.plate_radius - th.approach_reach < r < h.width - th.edge_inset
            and abs(along) < h.length / 2
            and top < -self.board.panel_thickness + th.underside_margin
        )
        reached = self.reached
        if not reached["approaching"] and under_edge and panel_angle < th.flat_angle:
            reached["approaching"] = True
        if reached["approaching"] and not reached["lifting"] and panel_angle > th.lift_threshold:
            reached["lifting"] = True
        if reached["lifting"] and not reached["rotating"]:
            panel_normal = h.rotation(panel_angle) @ np.array([0.0, 0.0, 1.0])
            cos = float(np.clip(plate_board.rotation[:, 2] @ panel_normal, -1.0, 1.0))
            if panel_angle > th.lift_threshold and np.arccos(cos) < th.align_tolerance:
                reached["rotating"] = True
        folded, self.metrics = garment_folded(
            self.initial_garment_board, garment_board, self.board, self.panel, th, self.on_panel
        )
        if reached["rotating"]:
            reached["pushing"] = self.max_angle > th.flip_threshold and folded
        return dict(reached)

    @property
    def success(self) -> bool:
        return all(self.reached.values())
