"""The spatio-temporal graph of Sec. II: a frame's vertices and edge flags, and a sequence of frames.

Vertices are in the board's own frame (metres), so a demonstration and a robot execution filmed in
different workspaces, from different viewpoints, compare directly. Three kinds (Sec. II):
end-effector vertices Ve (the plate centre, with its orientation alongside), board vertices Vb (panel
corners with stable ids), cloth vertices Vc (contour and upper vertices, a fixed count per graph).
The edges are Ve x Vb; ``flags`` F says which of them the refined flow preserves at this step.
A vertex that perception lost carries its last estimate and its age in frames (0: seen in this
frame), never a zero or a NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral

import numpy as np

from lerobot_fold.geometry.transforms import slerp
from lerobot_fold.stg.cost import graph_cost


def _points(name: str, value, width: int = 3, least: int = 0) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != width or len(array) < least:
        at_least = f" with n >= {least}" if least else ""
        raise ValueError(f"GraphFrame.{name} must be [n, {width}]{at_least}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(
            f"GraphFrame.{name} contains NaN or inf: a lost vertex keeps its last estimate and age"
        )
    return array


@dataclass(frozen=True, eq=False)
class GraphFrame:
    """One time step of a graph. Args:
    t: seconds since the start of the video.
    ee: end-effector vertices [n_e, 3]; ee_quat: their orientations [n_e, 4] (w, x, y, z), board frame.
    board: board vertices [n_b, 3]; board_ids: their stable names (n_b strings, e.g. ``left.2``).
    cloth: cloth vertices [n_c, 3].
    flags: F, bool [n_e, n_b] (default all True).
    ee_age, board_age: frames since each vertex was last measured, int [n_e] / [n_b] (default 0).
    """

    t: float
    ee: np.ndarray
    ee_quat: np.ndarray
    board: np.ndarray
    board_ids: tuple[str, ...]
    cloth: np.ndarray
    flags: np.ndarray | None = None
    ee_age: np.ndarray | None = None
    board_age: np.ndarray | None = None

    def __post_init__(self):
        put = object.__setattr__
        if not np.isfinite(self.t):
            raise ValueError(f"GraphFrame.t={self.t} must be finite (seconds)")
        put(self, "ee", _points("ee", self.ee, least=1))
        put(self, "ee_quat", _points("ee_quat", self.ee_quat, 4))
        put(self, "board", _points("board", self.board, least=1))
        put(self, "cloth", _points("cloth", self.cloth))
        put(self, "board_ids", tuple(self.board_ids))
        n_e, n_b = len(self.ee), len(self.board)
        if len(self.ee_quat) != n_e or len(self.board_ids) != n_b or len(set(self.board_ids)) != n_b:
            raise ValueError(
                f"GraphFrame: {len(self.ee_quat)} orientations for {n_e} end-effector vertices, "
                f"{len(self.board_ids)} ids (unique: {len(set(self.board_ids))}) for {n_b} "
                "board vertices"
            )
        if np.any(np.linalg.norm(self.ee_quat, axis=1) < 1e-9):
            raise ValueError(
                f"GraphFrame.ee_quat holds a zero quaternion: {self.ee_quat.tolist()}; an orientation is a "
                "unit (w, x, y, z)"
            )
        flags = np.ones((n_e, n_b), bool) if self.flags is None else np.asarray(self.flags)
        if flags.shape != (n_e, n_b) or flags.dtype != np.bool_:
            raise ValueError(f"GraphFrame.flags must be bool [{n_e}, {n_b}], got {flags.dtype} {flags.shape}")
        put(self, "flags", flags)
        for name, n in (("ee_age", n_e), ("board_age", n_b)):
            age = np.zeros(n, np.int64) if getattr(self, name) is None else np.asarray(getattr(self, name))
            whole = age.dtype.kind in "iu" or (
                age.dtype.kind == "f" and np.all(np.isfinite(age)) and np.all(age == np.round(age))
            )
            if age.shape != (n,) or not whole or not np.all(age >= 0):
                raise ValueError(f"GraphFrame.{name} must be {n} non-negative frame counts, got {age}")
            put(self, name, age.astype(np.int64))

    @property
    def structure(self) -> tuple[int, tuple[str, ...], int]:
        """(n_e, board ids, n_c): two frames with the same structure have the same vertex pairs."""
        return len(self.ee), self.board_ids, len(self.cloth)


def resample_index(n: int, steps: int) -> np.ndarray:
    """The frame of ``n`` that each of ``steps`` evenly spread instants takes: the nearest index to
    k (n − 1) / (steps − 1), first and last kept (the uniform time warp of `SpatioTemporalGraph.resample`)."""
    if not all(isinstance(v, Integral) and not isinstance(v, bool) and v >= 1 for v in (steps, n)):
        raise ValueError(f"steps={steps} and n={n} must be integers >= 1")
    if steps == 1:
        return np.zeros(1, int)
    return np.rint(np.arange(steps) * (n - 1) / (steps - 1)).astype(int)


@dataclass(frozen=True, eq=False)
class SpatioTemporalGraph:
    """A sequence of `GraphFrame` of one structure, in time order (Sec. II's G_t, t = 1..N)."""

    frames: tuple[GraphFrame, ...]

    def __post_init__(self):
        frames = tuple(self.frames)
        if not frames:
            raise ValueError("SpatioTemporalGraph needs at least one frame")
        others = sorted({type(f).__name__ for f in frames if not isinstance(f, GraphFrame)})
        if others:
            raise ValueError(f"SpatioTemporalGraph frames must be GraphFrame, got {', '.join(others)}")
        first = frames[0].structure
        for k, f in enumerate(frames):
            if f.structure != first:
                raise ValueError(
                    f"frame {k} has structure {f.structure}, frame 0 {first}: "
                    "one graph sequence keeps its vertex sets "
                    "(resample the cloth contour to a fixed count)"
                )
        times = np.array([f.t for f in frames])
        if np.any(np.diff(times) < 0):
            raise ValueError("SpatioTemporalGraph frames must be in time order")
        object.__setattr__(self, "frames", frames)

    def __len__(self) -> int:
        return len(self.frames)

    def stack(self, name: str) -> np.ndarray:
        """One field of every frame, stacked on a leading time axis (e.g. ``ee`` -> [N, n_e, 3])."""
        return np.stack([getattr(f, name) for f in self.frames])

    @property
    def times(self) -> np.ndarray:
        return np.array([f.t for f in self.frames])

    def resample(self, steps: int) -> SpatioTemporalGraph:
        """The graph at ``steps`` instants spread evenly over its duration: step k takes the frame whose
        index is nearest to k (N − 1) / (steps − 1), so the first and last frames are kept (uniform time
        warping of the demonstration to the controller's horizon)."""
        return SpatioTemporalGraph(tuple(self.frames[i] for i in resample_index(len(self.frames), steps)))

    def interpolate_lost_ee(self) -> SpatioTemporalGraph:
        """A recorded video's graph with each held end-effector vertex (age > 0) replaced by the
        interpolation, in time, between the sightings before and after it: linear in position, slerp in
        orientation; the ages are kept, so the frames still say they were not measured. Only for a
        whole recorded sequence (it needs the next sighting); held frames after the last sighting keep
        the last estimate, as live."""
        ee, quat, age = self.stack("ee").copy(), self.stack("ee_quat").copy(), self.stack("ee_age")
        t = self.times
        for i in range(ee.shape[1]):
            seen = np.flatnonzero(age[:, i] == 0)
            for a, b in zip(seen[:-1], seen[1:], strict=True):
                for k in range(a + 1, b):
                    s = (t[k] - t[a]) / (t[b] - t[a]) if t[b] > t[a] else (k - a) / (b - a)
                    ee[k, i] = ee[a, i] + s * (ee[b, i] - ee[a, i])
                    quat[k, i] = slerp(quat[a, i], quat[b, i], s)
        return SpatioTemporalGraph(
            tuple(
                GraphFrame(f.t, ee[k], quat[k], f.board, f.board_ids, f.cloth, f.flags, f.ee_age, f.board_age)
                for k, f in enumerate(self.frames)
            )
        )

    def cost_against(self, robot: SpatioTemporalGraph, weights=None, use_flags: bool = True) -> np.ndarray:
        """Eq. (1) per step between this (the demonstration's) graph and ``robot``'s, [N]; the flags are
        the demonstration's (``use_flags=False``: pure STG, every edge kept)."""
        if not isinstance(robot, SpatioTemporalGraph):
            raise ValueError(f"robot must be a SpatioTemporalGraph, got {type(robot).__name__}")
        if len(robot) != len(self) or robot.frames[0].structure != self.frames[0].structure:
            raise ValueError(
                f"the robot graph ({len(robot)} frames, {robot.frames[0].structure}) must match "
                f"the demonstration's ({len(self)} frames, {self.frames[0].structure}): "
                "resample it first"
            )
        flags = self.stack("flags") if use_flags else None
        return graph_cost(
            self.stack("ee"),
            self.stack("board"),
            robot.stack("ee"),
            robot.stack("board"),
            weights=weights,
            flags=flags,
        )
