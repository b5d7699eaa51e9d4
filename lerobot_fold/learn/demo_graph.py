"""The demonstration's graph as PILQR imitates it: per frame, board frame, from an STG-encoded video.

`DemoGraph` holds the plate vertex, its quaternion, the board vertices, the refined-flow flags F and
which frames are costed; its methods give the graph on the controller's timeline: the lead-in from the
robot's start, the lead-out back to it, the approach anchors, and the resampling to the horizon.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_fold.geometry.transforms import Pose, slerp
from lerobot_fold.stg.encoder import STG_PREFIX, decode_frame, in_hemisphere, quat_reference_of
from lerobot_fold.stg.graph import SpatioTemporalGraph, resample_index
from lerobot_fold.stg.sources import BOARD_IDS, anchor_mask
from lerobot_fold.utils.validation import require_positive

N_BOARD = len(BOARD_IDS)
# The lead-out's plate step per frame (the action limit is 5 cm).
LEAD_OUT_STEP_M = 0.04
# The folded panel "moves" once its perceived free edge is this far from where the video first saw it.
PANEL_MOVE_M = 0.005


@dataclass
class DemoGraph:
    """The demonstration's graph per frame, board frame: plate [N, 3] and quaternion [N, 4], board
    vertices [N, 16, 3], flags F [N, 16], and ``measured`` [N]: whether the plate vertex of that
    frame is costed: it comes from a sighting of the marker (or from interpolating between two
    sightings), or from the lead-out (`with_lead_out`)."""

    task: str
    ee: np.ndarray
    quat: np.ndarray
    board: np.ndarray
    flags: np.ndarray
    measured: np.ndarray

    def __len__(self) -> int:
        return len(self.ee)

    @classmethod
    def from_graph(cls, graph: SpatioTemporalGraph, task: str) -> DemoGraph:
        """A recorded graph, its lost plate vertices between sightings interpolated
        (`SpatioTemporalGraph.interpolate_lost_ee`), except across a gap from above the board's top to
        under it, which descends first and then slides in (`_descend_then_slide`); those before the
        first sighting and after the last stay unmeasured."""
        age = graph.stack("ee_age")[:, 0]
        seen = np.flatnonzero(age == 0)
        if not len(seen):
            raise ValueError("the demonstration's marker is never seen: its graph has no end-effector vertex")
        measured = np.zeros(len(graph), bool)
        measured[seen[0] : seen[-1] + 1] = True
        filled = graph.interpolate_lost_ee()
        ee = filled.stack("ee")[:, 0]
        for a, b in zip(seen[:-1], seen[1:], strict=True):
            if b - a > 1 and ee[a, 2] > 0.0 >= ee[b, 2]:
                ee[a + 1 : b] = _descend_then_slide(ee[a], ee[b], np.arange(1, b - a) / (b - a))
        return cls(
            task,
            ee,
            filled.stack("ee_quat")[:, 0],
            filled.stack("board"),
            filled.stack("flags")[:, 0],
            measured,
        )

    @classmethod
    def from_dataset(
        cls,
        repo_id: str,
        root: str | Path,
        episode: int = 0,
        task: str | None = None,
        garment: str | None = None,
    ) -> DemoGraph:
        """Episode ``episode`` of an STG-encoded dataset (``observation.stg.*``, `lerobot-fold-encode`).

        Refused (ValueError) before anything is decoded: a NaN or inf in its frames, another rate than
        the controller's (`require_control_rate`), a task string naming another fold than ``task`` or
        another garment than ``garment`` (`require_garment`)."""
        from lerobot_fold.stg.dataset_transform import require_control_rate, require_garment, task_of
        from lerobot_fold.utils.datasets import read_local_frames

        # the graph is in the encoded columns: the videos are not read
        arg = "--demo.root"
        ds = read_local_frames(repo_id, root, episodes=[episode], arg=arg, finite=True)
        keys = [f"{STG_PREFIX}.{k}" for k in ("ee", "board", "cloth", "flags", "age")]
        missing = [k for k in keys if k not in ds.meta.features]
        if missing:
            raise ValueError(
                f"the demonstration at {root} has no {missing}: encode it first with "
                f"lerobot-fold-encode --dataset.root={root} --output_root=<new folder>"
            )
        require_control_rate(ds.meta.fps, root, arg)
        where = f"episode {episode} of {arg}={root}"
        task = task_of(ds.task(), task, where=where)
        if garment is not None:
            require_garment(ds.task(), garment, where)
        stg = {k: ds.columns[k] for k in keys}
        times = ds.columns["timestamp"].astype(np.float64)
        frames = tuple(decode_frame(t, {k: v[i] for k, v in stg.items()}) for i, t in enumerate(times))
        return cls.from_graph(SpatioTemporalGraph(frames), task)

    def quat_reference(self) -> tuple[float, float, float, float]:
        """The hemisphere reference of the plate quaternion for this fold: inside the orientations the
        marker measured (`quat_reference_of`), so that neither the video's nor the robot's quaternion
        changes sign during the fold."""
        return quat_reference_of(self.quat[self.measured])

    def in_hemisphere(self, reference) -> DemoGraph:
        """The same graph with every plate quaternion in ``reference``'s hemisphere."""
        return DemoGraph(
            self.task, self.ee, in_hemisphere(self.quat, reference), self.board, self.flags, self.measured
        )

    def resample(self, steps: int) -> DemoGraph:
        """The graph at the controller's ``steps`` (`resample_index`: nearest frame, ends kept)."""
        i = resample_index(len(self), steps)
        return DemoGraph(self.task, self.ee[i], self.quat[i], self.board[i], self.flags[i], self.measured[i])

    def with_lead_in(self, start: Pose) -> DemoGraph:
        """The frames before the marker's first sighting (held at it: no measurement) replaced by the
        straight path from ``start`` (the robot's own plate, board frame) to that sighting, so that the
        initial controller gets there in the demonstrator's time; they stay unmeasured (no cost)."""
        first = int(np.argmax(self.measured))
        ee, quat = self.ee.copy(), self.quat.copy()
        for k in range(first):
            s = k / first
            ee[k] = (1 - s) * start.position + s * self.ee[first]
            quat[k] = slerp(start.quat, self.quat[first], s)
        return DemoGraph(self.task, ee, quat, self.board, self.flags, self.measured)

    def panel_motion_start(self, move_m: float = PANEL_MOVE_M) -> int:
        """The first frame at which the folded panel's perceived free edge (the anchor vertices) lies
        more than ``move_m`` from where the first frame saw it; the frame count if it never does."""
        require_positive("panel_motion_start", move_m=move_m)
        a = anchor_mask(self.task)
        moved = np.linalg.norm(self.board[:, a] - self.board[:1, a], axis=2).max(axis=1) > move_m
        return int(np.argmax(moved)) if moved.any() else len(self)

    def with_approach_anchors(self, move_m: float = PANEL_MOVE_M) -> DemoGraph:
        """The anchor edges (plate to the folded panel's free edge) kept on every frame before that
        panel first moves (`panel_motion_start`), besides the refined flow's flags. This reads Sec.
        III-A's rule ("in case no motions of the folding board occur when the end-effector is
        approaching the first contact point, we define the edge that will move in the nearest future
        as an anchor edge") with hindsight over the whole video: the online rule drops the anchors
        at the first flagged vertex, and the demonstrator's hand and the tool passing over corners
        flag some from the first frames on, so the approach and the insertion went uncosted."""
        start = self.panel_motion_start(move_m)
        flags = self.flags.copy()
        flags[:start] |= anchor_mask(self.task)
        return DemoGraph(self.task, self.ee, self.quat, self.board, flags, self.measured)

    def with_lead_out(self, home: Pose, step_m: float = LEAD_OUT_STEP_M) -> DemoGraph:
        """The frames after the marker's last sighting (held at it: no measurement) replaced by the
        straight path from that sighting back to ``home`` (the robot's start, board frame), one frame
        per ``step_m`` metres. The demonstrator walks out of view there; a robot returns to where it
        started, and its camera sees the folded garment only once the arm is clear of it. These frames
        are costed with every plate-board edge kept (F = 1) against the board as last seen: the
        retreat is the robot's own protocol, not something the video measured."""
        require_positive("with_lead_out", step_m=step_m)
        last = len(self) - 1 - int(np.argmax(self.measured[::-1]))
        steps = max(1, int(np.ceil(np.linalg.norm(home.position - self.ee[last]) / step_m)))
        s = np.arange(1, steps + 1) / steps
        ee = (1 - s[:, None]) * self.ee[last] + s[:, None] * home.position
        quat = np.stack([slerp(self.quat[last], home.quat, k) for k in s])
        keep = slice(0, last + 1)
        return DemoGraph(
            self.task,
            np.concatenate([self.ee[keep], ee]),
            np.concatenate([self.quat[keep], quat]),
            np.concatenate([self.board[keep], np.repeat(self.board[last : last + 1], steps, 0)]),
            np.concatenate([self.flags[keep], np.ones((steps, N_BOARD), bool)]),
            np.concatenate([self.measured[keep], np.ones(steps, bool)]),
        )


def _descend_then_slide(start: np.ndarray, end: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at fractions ``s`` of the path length from ``start`` (above the board's top, z > 0) down to
    ``end``'s height, then across to ``end`` (under it): how a plate last seen above the board and seen
    again under a panel got there. The straight line between the two sightings cuts through the
    panel's free edge, which the plate cannot pass."""
    corner = np.array([start[0], start[1], end[2]])
    down, across = start[2] - end[2], np.linalg.norm(end[:2] - start[:2])
    at = s[:, None] * (down + across)
    first = start + np.minimum(at, down) / max(down, 1e-12) * (corner - start)
    return first + np.clip(at - down, 0.0, None) / max(across, 1e-12) * (end - corner)
