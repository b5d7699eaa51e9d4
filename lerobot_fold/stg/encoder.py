"""STG-encoded observations: one camera's RGB-D stream -> the graph's vertices, flags and PILQR state
per frame.

The one code path of the offline dataset transform (`lerobot-fold-encode`) and the online processor
step (``stg_encoder`` in the stg_pilqr policy's preprocessor). Each encoded frame holds, flat, in the
board's frame (metres):

- ``observation.stg.ee`` (7): the plate centre and its quaternion (w, x, y, z; in
  `StgEncoderConfig.quat_reference`'s hemisphere, w >= 0 by default);
- ``observation.stg.board`` (48): the 16 board vertices in `BOARD_IDS` order, x-y-z each;
- ``observation.stg.cloth`` (3 n_cloth): the garment's outline vertices;
- ``observation.stg.flags`` (16): F of the edges (plate, board vertex j), 1.0 kept, 0.0 dropped;
- ``observation.stg.age`` (17): frames since the plate, then each board vertex, was last measured;
- ``observation.stg.state`` (21): the PILQR state of Sec. III-C (`lerobot_fold.stg.state`).

The plate comes from the ArUco cube (``ee_source="marker"``, a demonstrator's video) or from the arm's
own kinematics in ``observation.state`` (``"kinematics"``, a robot's: it knows where its tool is).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.layout import AGENT_POS, AGENT_POS_DIM, N_ANCHORS, PLATE_POSE_NAMES
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.stg.graph import GraphFrame
from lerobot_fold.stg.sources import BOARD_IDS, GraphSourceConfig, PerceptionGraphSource, anchor_mask
from lerobot_fold.stg.state import STATE_KEYS, STATE_SIZES, state_parts
from lerobot_fold.utils.validation import require_choice, require_integer

EE_SOURCES = ("marker", "kinematics")
STG_PREFIX = "observation.stg"
_XYZ = ("x", "y", "z")


def stg_feature_names(n_cloth: int) -> dict[str, tuple[str, ...]]:
    """The names of each ``observation.stg.*`` entry, in order (their count is the feature's shape)."""
    require_integer("stg_feature_names", 1, n_cloth=n_cloth)
    return {
        f"{STG_PREFIX}.ee": PLATE_POSE_NAMES,
        f"{STG_PREFIX}.board": tuple(f"{b}.{a}" for b in BOARD_IDS for a in _XYZ),
        f"{STG_PREFIX}.cloth": tuple(f"cloth.{k}.{a}" for k in range(n_cloth) for a in _XYZ),
        f"{STG_PREFIX}.flags": tuple(f"plate-{b}" for b in BOARD_IDS),
        f"{STG_PREFIX}.age": ("plate",) + BOARD_IDS,
        f"{STG_PREFIX}.state": tuple(f"{k}.{i}" for k in STATE_KEYS for i in range(STATE_SIZES[k])),
    }


def stg_features(n_cloth: int) -> dict[str, dict]:
    """LeRobot dataset feature descriptions of the encoded entries (float32 vectors with names)."""
    return {
        key: {"dtype": "float32", "shape": (len(names),), "names": list(names)}
        for key, names in stg_feature_names(n_cloth).items()
    }


@dataclass(frozen=True)
class StgEncoderConfig:
    """Args:
    graph: the graph source's settings (task, cloth vertex count, flag rule, refined flow).
    ee_source: marker (the ArUco cube; a demonstrator's video) or kinematics (the arm's own plate
        pose from ``observation.state``; a robot's camera).
    quat_reference: the hemisphere the plate quaternion is written in (q and −q are one rotation):
        the sign with q · r >= 0. The default (1, 0, 0, 0) is w >= 0; a fold whose plate turns half
        way round (the right fold, about 180° of yaw) needs a reference inside its range of
        orientations, or its quaternion flips sign mid-fold (`quat_reference_of`).
    """

    graph: GraphSourceConfig = field(default_factory=GraphSourceConfig)
    ee_source: str = "marker"
    quat_reference: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        require_choice("StgEncoderConfig.ee_source", self.ee_source, EE_SOURCES)
        if not isinstance(self.graph, GraphSourceConfig):
            raise ValueError(
                f"StgEncoderConfig.graph must be a GraphSourceConfig, got {type(self.graph).__name__}"
            )
        object.__setattr__(self, "quat_reference", require_quat_reference(self.quat_reference))


def require_quat_reference(reference) -> tuple[float, float, float, float]:
    """A quaternion hemisphere reference as a unit 4-tuple; ``ValueError`` for NaN, zero or a wrong size."""
    r = np.asarray(reference, np.float64).reshape(-1)
    norm = np.linalg.norm(r) if r.size == 4 else 0.0
    if r.size != 4 or not np.isfinite(norm) or norm < 1e-6:
        raise ValueError(
            f"quat_reference={tuple(np.asarray(reference).ravel())} must be a finite, non-zero "
            "quaternion (w, x, y, z)"
        )
    return tuple(float(v) for v in r / norm)


def in_hemisphere(quats: np.ndarray, reference) -> np.ndarray:
    """Each quaternion [..., 4] with the sign that puts it in ``reference``'s hemisphere (q · r >= 0)."""
    q = np.asarray(quats, np.float64)
    return np.where((q @ np.asarray(reference, np.float64))[..., None] >= 0, q, -q)


def quat_reference_of(quats: np.ndarray) -> tuple[float, float, float, float]:
    """A hemisphere reference inside a path of orientations [N, 4]: their mean after making the path
    continuous (each quaternion in its predecessor's hemisphere). Every orientation within a quarter
    turn of it (in quaternion angle: a half turn of rotation) then keeps its sign."""
    q = np.asarray(quats, np.float64).copy()
    if q.ndim != 2 or q.shape[1] != 4 or len(q) == 0 or not np.all(np.isfinite(q)):
        raise ValueError(
            f"quat_reference_of needs finite orientations quats [N >= 1, 4] (w, x, y, z), got shape {q.shape}"
        )
    for t in range(1, len(q)):
        if q[t] @ q[t - 1] < 0:
            q[t] = -q[t]
    return require_quat_reference(q.mean(axis=0))


def graph_state(frame: GraphFrame, task: str, quat_reference=(1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """The 13-D graph state of one frame: plate position, quaternion (in ``quat_reference``'s
    hemisphere; the default is w >= 0) and the task's two anchor vertices (the free edge of the
    panel it folds), board frame, as `GRAPH_STATE` lays it out."""
    q = in_hemisphere(frame.ee_quat[0], quat_reference)
    anchors = frame.board[anchor_mask(task)]
    return np.concatenate([frame.ee[0], q, anchors[:N_ANCHORS].ravel()])


def encode_frame(
    frame: GraphFrame, agent_pos: np.ndarray, task: str, quat_reference=(1.0, 0.0, 0.0, 0.0)
) -> dict[str, np.ndarray]:
    """One graph frame (and the arm's ``observation.state`` then) as the ``observation.stg.*`` entries."""
    g = graph_state(frame, task, quat_reference)
    parts = state_parts(agent_pos, g)
    return {
        f"{STG_PREFIX}.ee": g[:7].astype(np.float32),
        f"{STG_PREFIX}.board": frame.board.ravel().astype(np.float32),
        f"{STG_PREFIX}.cloth": frame.cloth.ravel().astype(np.float32),
        f"{STG_PREFIX}.flags": frame.flags[0].astype(np.float32),
        f"{STG_PREFIX}.age": np.concatenate([frame.ee_age, frame.board_age]).astype(np.float32),
        f"{STG_PREFIX}.state": np.concatenate([parts[k] for k in STATE_KEYS]).astype(np.float32),
    }


def decode_frame(t: float, encoded: dict) -> GraphFrame:
    """The graph frame at ``t`` seconds back from its ``observation.stg.*`` entries (`encode_frame`'s
    inverse, but for the state)."""
    sizes = {"ee": 7, "board": 3 * len(BOARD_IDS), "flags": len(BOARD_IDS), "age": 1 + len(BOARD_IDS)}
    for name in (*sizes, "cloth"):
        if f"{STG_PREFIX}.{name}" not in encoded:
            raise ValueError(f"encoded frame lacks {STG_PREFIX}.{name}: encode it with `encode_frame`")
    for name, size in sizes.items():
        n = np.size(encoded[f"{STG_PREFIX}.{name}"])
        if n != size:
            raise ValueError(f"encoded {STG_PREFIX}.{name} has {n} entries, needs {size}")
    n_cloth = np.size(encoded[f"{STG_PREFIX}.cloth"])
    if n_cloth == 0 or n_cloth % 3:
        raise ValueError(f"encoded {STG_PREFIX}.cloth has {n_cloth} entries, needs 3 n_cloth (n_cloth >= 1)")
    ee = np.asarray(encoded[f"{STG_PREFIX}.ee"], np.float64)
    age = np.asarray(encoded[f"{STG_PREFIX}.age"]).astype(np.int64)
    return GraphFrame(
        t,
        ee[None, :3],
        ee[None, 3:],
        np.asarray(encoded[f"{STG_PREFIX}.board"], np.float64).reshape(len(BOARD_IDS), 3),
        BOARD_IDS,
        np.asarray(encoded[f"{STG_PREFIX}.cloth"], np.float64).reshape(-1, 3),
        flags=np.asarray(encoded[f"{STG_PREFIX}.flags"])[None] > 0.5,
        ee_age=age[:1],
        board_age=age[1:],
    )


class StgEncoder:
    """The STG of one camera's stream, frame by frame: ``update(rgb, depth, agent_pos)`` returns the
    encoded frames completed by this one (with ``ee_source="marker"`` the frames before the marker's
    first sighting come out with it, back-filled; with ``"kinematics"`` always exactly this frame).
    ``close()`` at the end of the video raises if frames are still held."""

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        T_world_cam: Pose,
        config: StgEncoderConfig | None = None,
        fps: float = 10.0,
    ):
        self.config = config or StgEncoderConfig()
        self.source = PerceptionGraphSource(intrinsics, T_world_cam, self.config.graph, fps=fps)
        self._agent_pos: list[np.ndarray] = []

    @classmethod
    def from_calibration(
        cls,
        intrinsics: np.ndarray,
        extrinsics: np.ndarray,
        width: int,
        height: int,
        config: StgEncoderConfig | None = None,
        fps: float = 10.0,
    ) -> StgEncoder:
        """From the recorded calibration vectors: (fx, fy, cx, cy) and the camera's pose in the
        calibration frame (T_base_cam in the env and our datasets) as position + quaternion (w, x, y,
        z), OpenCV camera frame."""
        k, e = np.asarray(intrinsics, np.float64).reshape(-1), np.asarray(extrinsics, np.float64).reshape(-1)
        if k.shape != (4,) or e.shape != (7,):
            raise ValueError(
                f"StgEncoder.from_calibration needs intrinsics (fx, fy, cx, cy) and extrinsics (x, y, z, qw, "
                f"qx, qy, qz), got {k.size} and {e.size} values"
            )
        if not all(
            isinstance(v, Real) and np.isfinite(v) and v >= 1 and v == int(v) for v in (width, height)
        ):
            raise ValueError(
                f"StgEncoder.from_calibration width={width!r} and height={height!r} must be image sizes in "
                "whole pixels >= 1"
            )
        return cls(CameraIntrinsics(int(width), int(height), *k), Pose(e[:3], e[3:]), config, fps)

    @property
    def board_pose(self) -> Pose:
        """The board's pose in the calibration frame as the camera perceives it (after the first frame)."""
        return self.source.board.state.board_pose

    def update(
        self, rgb: np.ndarray, depth: np.ndarray, agent_pos: np.ndarray
    ) -> list[dict[str, np.ndarray]]:
        """The encoded frames this video frame completes: ``rgb`` H x W x 3 uint8, ``depth`` H x W metres,
        ``agent_pos`` the arm's ``observation.state`` [13]."""
        agent_pos = np.asarray(agent_pos, np.float64).reshape(-1)
        if agent_pos.shape != (AGENT_POS_DIM,):
            raise ValueError(
                f"agent_pos has {agent_pos.size} entries, the arm's observation.state has {AGENT_POS_DIM}"
            )
        if self.config.ee_source == "kinematics" and not np.all(np.isfinite(agent_pos)):
            raise ValueError("agent_pos contains NaN or inf: the kinematics plate pose needs a finite state")
        plate = None
        if self.config.ee_source == "kinematics":
            plate = Pose(agent_pos[AGENT_POS["plate_position"]], agent_pos[AGENT_POS["plate_quat"]])
        self._agent_pos.append(agent_pos)
        frames = self.source.update(rgb, depth, plate_world=plate)
        done, self._agent_pos = self._agent_pos[: len(frames)], self._agent_pos[len(frames) :]
        return [
            encode_frame(f, a, self.config.graph.task, self.config.quat_reference)
            for f, a in zip(frames, done, strict=True)
        ]

    def close(self) -> None:
        self.source.close()
