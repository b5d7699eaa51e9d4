"""`lerobot-fold-hand-eye`: the fixed camera's pose in the robot's base frame, from a recording on the robot.

    lerobot-fold-hand-eye --dataset.repo_id=<user>/hand_eye --dataset.root=data/hand_eye \\
        [--camera=workspace] [--intrinsics='[fx, fy, cx, cy]'] [--stride=1] \\
        [--output=calibration/hand_eye_workspace.json]

Record the tool at 10-20 poses over the board, each with a face of the ArUco cube towards the camera
and the tool at rest (docs/real_robot.md, "Camera to robot base"), with ``lerobot-record
--robot.type=ur5`` and the camera's depth on. Every ``--stride``-th frame of each episode is read:
``observation.images.<camera>`` (RGB), ``observation.images.<camera>_depth`` when recorded (uint16
millimetres; RGB-only marker poses are 5-30 mm off at 1 m), the plate pose in the base frame from
``observation.state`` (``plate_x.pos`` .. ``plate_qz.pos``, or the names without ``.pos``) and the
intrinsics (pixels) from ``--intrinsics``, else ``<camera>.fx.pos`` .. ``<camera>.cy.pos`` (or without
``.pos``) of ``observation.state``, else ``observation.intrinsics.<camera>``. The frames where the cube
is detected give ``T_cam_plate`` (`ToolPoseTracker` with identity extrinsics); `solve_camera_in_base`
turns the pairs into ``T_base_cam``, printed with its residuals and written by `save_hand_eye`.
"""

import logging
from dataclasses import dataclass, field, replace
from pathlib import Path

import draccus
import numpy as np

from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.hand_eye import (
    MAX_RESIDUAL_M,
    MIN_POSES,
    HandEyeResidualError,
    HandEyeResult,
    save_hand_eye,
    solve_camera_in_base,
)
from lerobot_fold.geometry.layout import INTRINSICS_NAMES, PLATE_POSE_NAMES
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.perception.tool_pose import ToolPoseTracker
from lerobot_fold.utils.cli import run_cli
from lerobot_fold.utils.datasets import open_local_dataset, read_local_frames
from lerobot_fold.utils.validation import require_integer, require_positive, require_vector

log = logging.getLogger(__name__)
IMAGES = "observation.images."
STATE = "observation.state"
# Entries of observation.state, each named ``<name>.pos`` (LeRobot's naming of a robot's floats) or, in
# older recordings, ``<name>``.
PLATE_NAMES = tuple(n.removesuffix(".pos") for n in PLATE_POSE_NAMES)
IDENTITY = Pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
WORST_SHOWN = 5  # poses listed with their residuals


@dataclass
class DatasetArgs:
    """Args: repo_id: the dataset's id; root: its local folder."""

    repo_id: str = "local/hand_eye"
    root: Path | None = None


@dataclass
class HandEyeConfig:
    """Args:
    dataset: the recording (read only).
    camera: the calibrated camera (default: the dataset's only RGB camera).
    intrinsics: [fx, fy, cx, cy] in pixels at the recorded image size (default: from the dataset).
    stride: read every stride-th frame of each episode (1: all).
    output: the calibration file (default ``calibration/hand_eye_<camera>.json``; replaced if it exists).
    max_residual_m: refuse a calibration leaving a pose's plate further off than this (metres).
    """

    dataset: DatasetArgs = field(default_factory=DatasetArgs)
    camera: str | None = None
    intrinsics: list[float] | None = None
    stride: int = 1
    output: Path | None = None
    max_residual_m: float = MAX_RESIDUAL_M

    def __post_init__(self):
        owner = type(self).__name__
        require_integer(owner, 1, stride=self.stride)
        require_positive(owner, max_residual_m=self.max_residual_m)
        if self.intrinsics is not None:
            require_vector(owner, "intrinsics", self.intrinsics, 4)
            require_positive(
                owner, **{"intrinsics[0]": self.intrinsics[0], "intrinsics[1]": self.intrinsics[1]}
            )


@dataclass(frozen=True)
class CameraFrames:
    """Where one camera's frames, the plate pose and the intrinsics sit in a dataset.

    plate_index / intrinsics_index: entries of ``observation.state``; intrinsics_key: a per-frame
    feature instead; neither: the intrinsics come from the command line.
    """

    camera: str
    rgb_key: str
    depth_key: str | None
    width: int
    height: int
    plate_index: tuple[int, ...]
    intrinsics_index: tuple[int, ...] | None = None
    intrinsics_key: str | None = None


@dataclass(frozen=True)
class PoseSample:
    """One frame's pose pair: the robot's plate pose and the camera's (T_cam_plate)."""

    episode: int
    frame: int
    T_base_plate: Pose
    T_cam_plate: Pose
    marker_ids: tuple[int, ...]


def _state_index(names: list[str], wanted: tuple[str, ...]) -> tuple[int, ...] | None:
    """Indices of ``wanted`` in ``names``, each as ``<name>.pos`` or ``<name>``; None if one is absent."""
    index = {n: i for i, n in enumerate(names)}
    found = [index.get(f"{n}.pos", index.get(n)) for n in wanted]
    return None if None in found else tuple(found)


def find_camera_frames(
    features: dict, camera: str | None = None, intrinsics_given: bool = False
) -> CameraFrames:
    """Where ``camera``'s frames (default: the only RGB camera), the plate pose and the intrinsics are in a
    dataset's ``features``; ValueError naming what is missing."""
    rgb = sorted(
        k.removeprefix(IMAGES)
        for k, f in features.items()
        if k.startswith(IMAGES) and f.get("dtype") in ("video", "image") and tuple(f["shape"])[-1] == 3
    )
    if camera is None:
        if len(rgb) != 1:
            raise ValueError(
                f"the dataset has {'no' if not rgb else 'several'} RGB cameras ({rgb}; looked for "
                f"{IMAGES}<camera>): "
                + ("record with the camera on" if not rgb else "choose the calibrated one with --camera")
            )
        camera = rgb[0]
    elif camera not in rgb:
        raise ValueError(f"--camera={camera}: the dataset has no RGB frames {IMAGES}{camera}; it has {rgb}")
    depth_key = f"{IMAGES}{camera}_depth"
    depth_key = depth_key if depth_key in features else None
    height, width = (int(v) for v in tuple(features[f"{IMAGES}{camera}"]["shape"])[:2])
    names = list((features.get(STATE) or {}).get("names") or [])
    plate = _state_index(names, PLATE_NAMES)
    if plate is None:
        raise ValueError(
            f"{STATE} lacks the plate pose {[f'{n}.pos' for n in PLATE_NAMES]} (its names: {names}): "
            "record the calibration with the robot (lerobot-record --robot.type=ur5)"
        )
    frames = CameraFrames(camera, f"{IMAGES}{camera}", depth_key, width, height, plate)
    if intrinsics_given:
        return frames
    intrinsics = _state_index(names, tuple(f"{camera}.{n}" for n in INTRINSICS_NAMES))
    if intrinsics is not None:
        return replace(frames, intrinsics_index=intrinsics)
    key = f"observation.intrinsics.{camera}"
    if key in features:
        return replace(frames, intrinsics_key=key)
    raise ValueError(
        f"the dataset holds no intrinsics of camera {camera!r} ({camera}.fx.pos .. {camera}.cy.pos in "
        f"{STATE}, or {key}): give them as --intrinsics='[fx, fy, cx, cy]' (pixels at "
        f"{width} x {height}, from the camera's factory calibration)"
    )


def _intrinsics(frames: CameraFrames, columns: dict, row: int, given: list[float] | None) -> CameraIntrinsics:
    if given is not None:
        values = given
    elif frames.intrinsics_index is not None:
        values = columns[STATE][row][list(frames.intrinsics_index)]
    else:
        values = columns[frames.intrinsics_key][row]
    return CameraIntrinsics(frames.width, frames.height, *(float(v) for v in values))


def _rgb(image) -> np.ndarray:
    """A dataset's C x H x W image tensor (uint8, or float in [0, 1]) as H x W x 3 uint8."""
    rgb = image.permute(1, 2, 0).numpy()
    return rgb if rgb.dtype == np.uint8 else (rgb * 255).round().clip(0, 255).astype(np.uint8)


def detect_pose_pairs(cfg: HandEyeConfig) -> tuple[CameraFrames, list[PoseSample], int]:
    """The camera's frames, the pose pairs of every read frame where the cube is detected, and how many
    frames were read."""
    local = read_local_frames(cfg.dataset.repo_id, cfg.dataset.root, finite=True)
    frames = find_camera_frames(local.meta.features, cfg.camera, cfg.intrinsics is not None)
    if frames.depth_key is None:
        log.warning(
            "%s has no depth (%s_depth): RGB-only marker poses are 5-30 mm off at 1 m, the residuals will "
            "likely exceed %.1f mm; record with the camera's depth on",
            cfg.dataset.root,
            frames.rgb_key,
            cfg.max_residual_m * 1000,
        )
    dataset = open_local_dataset(
        cfg.dataset.repo_id, cfg.dataset.root, return_uint8=True, depth_output_unit="m"
    )
    columns = local.columns
    rows = np.flatnonzero(columns["frame_index"] % cfg.stride == 0)
    samples, trackers, episode = [], {}, None
    for row in rows:
        if columns["episode_index"][row] != episode:  # each episode tracked from nothing
            episode, trackers = int(columns["episode_index"][row]), {}
        K = _intrinsics(frames, columns, row, cfg.intrinsics)
        if K not in trackers:  # identity extrinsics: its poses are T_cam_plate
            trackers[K] = ToolPoseTracker(K, IDENTITY)
        tracker = trackers[K]
        item = dataset[int(columns["index"][row])]
        depth = None
        if frames.depth_key is not None:
            depth = item[frames.depth_key].numpy().reshape(frames.height, frames.width).astype(np.float64)
        est = tracker.update(_rgb(item[frames.rgb_key]), depth)
        if est.detected:
            plate = columns[STATE][row][list(frames.plate_index)].astype(np.float64)
            samples.append(
                PoseSample(
                    episode,
                    int(columns["frame_index"][row]),
                    Pose(plate[:3], plate[3:]),
                    est.pose_world,
                    est.marker_ids,
                )
            )
    return frames, samples, len(rows)


def calibrate(cfg: HandEyeConfig) -> tuple[HandEyeResult, list[PoseSample], Path]:
    """Solve and write the calibration of ``cfg``; returns it, its pose pairs and the file written."""
    frames, samples, read = detect_pose_pairs(cfg)
    if len(samples) < MIN_POSES:
        raise ValueError(
            f"the cube was detected in {len(samples)} of the {read} frames read from {cfg.dataset.root} "
            f"(camera {frames.camera!r}, stride {cfg.stride}): the calibration needs {MIN_POSES} or more "
            "(10-20 advised); record tool poses with a cube face towards the camera, check the intrinsics"
        )
    refused = None
    try:
        result = solve_camera_in_base(
            [s.T_base_plate for s in samples], [s.T_cam_plate for s in samples], cfg.max_residual_m
        )
    except HandEyeResidualError as exc:
        refused = exc
    if refused is not None:  # raised outside the handler: the command prints this message, not its cause
        worst = refused.result.worst_pose
        raise ValueError(
            f"{refused} (that pose is episode {samples[worst].episode}, frame {samples[worst].frame} of "
            f"{cfg.dataset.root}; --max_residual_m sets the limit)"
        )
    output = cfg.output or Path("calibration") / f"hand_eye_{frames.camera}.json"
    save_hand_eye(output, result, frames.camera)
    return result, samples, Path(output)


def report(result: HandEyeResult, samples: list[PoseSample], output: Path) -> str:
    """What the command prints: the pose, the residuals (worst poses first) and the file."""
    s, T = result.stats(), result.T_base_cam
    lines = [
        f"T_base_cam from {result.n} poses: position {np.round(T.position, 4).tolist()} m, "
        f"quaternion (w, x, y, z) {np.round(T.quat, 5).tolist()}",
        f"residuals: position RMS {s['position_rms_m'] * 1000:.2f} mm, "
        f"max {s['position_max_m'] * 1000:.2f} mm; "
        f"rotation RMS {np.rad2deg(s['rotation_rms_rad']):.2f} deg, "
        f"max {np.rad2deg(s['rotation_max_rad']):.2f} deg",
    ]
    for i in np.argsort(-result.position_residuals_m)[:WORST_SHOWN]:
        sample = samples[i]
        lines.append(
            f"  episode {sample.episode} frame {sample.frame} (markers {list(sample.marker_ids)}): "
            f"{result.position_residuals_m[i] * 1000:.2f} mm, "
            f"{np.rad2deg(result.rotation_residuals_rad[i]):.2f} deg"
        )
    lines.append(f"written to {output}")
    return "\n".join(lines)


@draccus.wrap()
def _main(cfg: HandEyeConfig) -> None:
    print(report(*calibrate(cfg)))


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    run_cli(_main)


if __name__ == "__main__":
    main()
