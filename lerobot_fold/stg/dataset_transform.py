"""The STG dataset transform: a LeRobot dataset of RGB-D episodes -> a copy with ``observation.stg.*`` added.

Every original feature is kept as it is (videos copied, not re-encoded); the encoded entries
(`lerobot_fold.stg.encoder`) are added per frame by LeRobot's `dataset_tools.add_features` and their
statistics by `recompute_stats`. The copy is written into a sibling folder and renamed onto the
output only once complete, so an interrupted run never leaves a dataset that loads as finished.

It reads both layouts our recorders write:

- ``lerobot-record`` with ``--robot.type=fold_demonstrator`` / ``ur5_sim`` (or the real ``ur5``):
  ``observation.images.<cam>`` and ``observation.images.<cam>_depth``, the calibration as
  ``<cam>.fx.pos`` .. ``<cam>.qz.pos`` entries of ``observation.state`` (`robot_state_names`, as
  ``lerobot-rollout`` records them too), or as ``observation.intrinsics.<cam>`` /
  ``observation.extrinsics.<cam>`` (recordings of 2026-12-18 to 2026-12-23; the names without ``.pos``,
  of recordings before 2026-12-24, are read too);
- ``lerobot-fold-record-expert``: ``observation.images.<cam>``, ``observation.depth.<cam>``,
  ``observation.intrinsics.<cam>`` and ``observation.extrinsics.<cam>``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.layout import (
    AGENT_POS_NAMES,
    INTRINSICS_NAMES,
    POSE_NAMES,
    calibration_feature_names,
    state_index_of,
)
from lerobot_fold.geometry.tasks import GARMENT_PHRASES, TASK_DESCRIPTIONS, TASKS
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.stg.encoder import STG_PREFIX, StgEncoder, StgEncoderConfig, stg_features
from lerobot_fold.stg.sources import GraphSourceConfig
from lerobot_fold.utils.datasets import check_local_dataset, open_local_dataset
from lerobot_fold.utils.files import partial_folder
from lerobot_fold.utils.validation import require_choice

EE_SOURCE_CHOICES = ("auto", "marker", "kinematics")
# Recordings of an arm-less tool: the plate is only known from its marker.
MARKER_ROBOT_TYPES = ("fold_demonstrator",)


@dataclass(frozen=True)
class CameraStream:
    """Where one camera's frames and calibration sit in a dataset's features."""

    camera: str
    rgb_key: str
    depth_key: str
    intrinsics_key: str | None  # a per-frame feature, or None: the calibration is in observation.state
    extrinsics_key: str | None
    state_index: dict[str, int]  # name -> index in observation.state (agent pos, and calibration if there)

    def agent_pos(self, state: np.ndarray) -> np.ndarray:
        return state[[state_index_of(self.state_index, n) for n in AGENT_POS_NAMES]]

    def calibration(self, item: dict, width: int, height: int) -> tuple[CameraIntrinsics, Pose]:
        if self.intrinsics_key is not None:
            k = item[self.intrinsics_key].numpy().astype(np.float64)
            e = item[self.extrinsics_key].numpy().astype(np.float64)
        else:
            state = item["observation.state"].numpy().astype(np.float64)
            k = state[[state_index_of(self.state_index, f"{self.camera}.{n}.pos") for n in INTRINSICS_NAMES]]
            e = state[[state_index_of(self.state_index, f"{self.camera}.{n}.pos") for n in POSE_NAMES]]
        return CameraIntrinsics(width, height, *k), Pose(e[:3], e[3:])


def find_stream(features: dict, camera: str | None = None) -> CameraStream:
    """The RGB-D camera of a dataset's ``features`` (``camera``, or the only one that has depth).

    Raises ValueError naming what is missing: no RGB with depth, no calibration, no plate pose.
    """
    state_names = list((features.get("observation.state") or {}).get("names") or [])
    index = {n: i for i, n in enumerate(state_names)}
    rgb = {
        k.removeprefix("observation.images."): k
        for k, f in features.items()
        if k.startswith("observation.images.")
        and f.get("dtype") in ("video", "image")
        and tuple(f["shape"])[-1] == 3
    }
    depth = {}
    for cam in rgb:
        for key in (f"observation.depth.{cam}", f"observation.images.{cam}_depth"):
            if key in features:
                depth[cam] = key
    if camera is not None:
        if camera not in rgb:
            raise ValueError(
                f"the dataset has no RGB camera {camera!r} (observation.images.<camera>); "
                f"it has {sorted(rgb)}"
            )
        if camera not in depth:
            raise ValueError(
                f"camera {camera!r} has no depth (observation.depth.{camera} or "
                f"observation.images.{camera}_depth): the graph needs metric depth; record "
                "with depth on (--robot.depth=true)"
            )
    else:
        if not depth:
            raise ValueError(
                f"the dataset has no camera with depth (RGB cameras: {sorted(rgb)}; looked for "
                "observation.depth.<camera> and observation.images.<camera>_depth): the graph "
                "needs RGB-D, record with depth on"
            )
        if len(depth) > 1:
            raise ValueError(
                f"the dataset has several RGB-D cameras {sorted(depth)}: choose one with --camera"
            )
        camera = next(iter(depth))
    missing_state = [n for n in AGENT_POS_NAMES if state_index_of(index, n) is None]
    if missing_state:
        raise ValueError(
            f"observation.state lacks {missing_state} (its names: {state_names}): the dataset "
            "was not recorded by a fold robot (ur5, ur5_sim, fold_demonstrator)"
        )
    intr, extr = f"observation.intrinsics.{camera}", f"observation.extrinsics.{camera}"
    if intr in features and extr in features:
        return CameraStream(camera, rgb[camera], depth[camera], intr, extr, index)
    missing = [n for n in calibration_feature_names(camera) if state_index_of(index, n) is None]
    if missing:
        raise ValueError(
            f"camera {camera!r} has no calibration: neither {intr} + {extr} features nor "
            f"{missing} in observation.state; the graph back-projects depth with them"
        )
    return CameraStream(camera, rgb[camera], depth[camera], None, None, index)


def is_stg_encoded(features: dict) -> bool:
    """Whether a dataset's features hold the STG observations (`lerobot-fold-encode` wrote them)."""
    return any(k.startswith(f"{STG_PREFIX}.") for k in features)


def _normalised(description: str) -> str:
    return " ".join(description.replace("_", " ").lower().split())


def _word(phrase: str) -> str:
    return rf"\b{re.escape(phrase.lower())}\b"


def garment_named(description: str) -> str | None:
    """The garment a task string names (`GARMENT_PHRASES`: ``... the T-shirt ...``, ``left fold of the
    shorts``), or None (``the garment``, ``left fold``)."""
    said = _normalised(description)
    named = [g for g, phrase in GARMENT_PHRASES.items() if re.search(_word(phrase), said)]
    return named[0] if len(named) == 1 else None


def fold_named(description: str) -> str | None:
    """The fold a task string names (a fold's description, or its name: ``left_fold`` / ``left fold``;
    either may name the garment: `task_description`, ``left fold of the shorts``), or None."""
    said = _normalised(description)
    for phrase in GARMENT_PHRASES.values():
        said = re.sub(_word(phrase), "the garment", said)
    for name, text in TASK_DESCRIPTIONS.items():
        spoken = name.replace("_", " ")
        if said in (text.lower(), spoken, f"{spoken} of the garment"):
            return name
    return None


def require_garment(description: str, garment: str, where: str, arg: str = "--garment") -> None:
    """``ValueError`` if the task string ``description`` names another garment than ``garment`` (one
    that names none is not checked): a policy learns the garment its demonstration shows."""
    said = garment_named(description)
    if said is not None and said != garment:
        raise ValueError(
            f"{arg}={garment}, but {where} records the {said} (its task string: {description!r}): "
            f"give a demonstration of the {garment}, or pass {arg}={said} to learn the garment it shows"
        )


def task_of(description: str, task: str | None = None, where: str = "the episode") -> str:
    """The fold of an episode: the one its task string names, else ``task`` (``--task``). ``task``
    and a task string naming another fold are refused (``where`` names the episode in the error)."""
    said = fold_named(description)
    if task is not None:
        require_choice("task", task, TASKS)
        if said is not None and said != task:
            raise ValueError(
                f"--task={task}, but {where} records the {said} (its task string: {description!r}): "
                f"give a recording of the {task}, or pass --task={said} to use the fold it shows"
            )
        return task
    if said is None:
        raise ValueError(
            f"{where}'s task {description!r} is none of the folds' descriptions {TASK_DESCRIPTIONS}: "
            "pass --task to say which fold it films"
        )
    return said


def require_control_rate(fps: float, root, arg: str = "--dataset.root") -> None:
    """ValueError unless a dataset's ``fps`` is the controller's rate (`CONTROL_DT`, the env's default):
    its graph is built and imitated one frame per control step (the flag window and the refined
    flow's thresholds are per frame too)."""
    from lerobot_fold.geometry.action import CONTROL_DT

    dt = CONTROL_DT
    if abs(float(fps) * dt - 1.0) > 1e-6:
        raise ValueError(
            f"{arg}={root} was recorded at {fps:g} fps, but the controller acts at the env's control "
            f"rate, {1 / dt:g} Hz (control_dt={dt:g} s), one demonstration frame per "
            f"step: re-record it at {1 / dt:g} fps (lerobot-record --dataset.fps={1 / dt:g}); no "
            "resampler of recorded datasets is provided"
        )


@dataclass(frozen=True)
class EncodeOptions:
    """Args:
    camera: the RGB-D camera to encode (default: the dataset's only one).
    ee_source: auto (marker for ``fold_demonstrator`` recordings, kinematics for robots), marker or
        kinematics (`StgEncoderConfig`).
    task: the fold filmed (default: read from each episode's task string; one naming another fold is
        refused).
    graph: the graph source's settings; its ``task`` is replaced by each episode's.
    """

    camera: str | None = None
    ee_source: str = "auto"
    task: str | None = None
    graph: GraphSourceConfig = field(default_factory=GraphSourceConfig)

    def __post_init__(self):
        require_choice("ee_source", self.ee_source, EE_SOURCE_CHOICES)
        if self.task is not None:
            require_choice("task", self.task, TASKS)


def episode_tasks(meta, task: str | None, root) -> list[str]:
    """The fold of each episode of a dataset's metadata (`task_of` of its first task string)."""
    return [
        task_of(str(meta.episodes["tasks"][ep][0]), task, where=f"episode {ep} of --dataset.root={root}")
        for ep in range(meta.total_episodes)
    ]


def encode_episodes(dataset, options: EncodeOptions, progress: bool = True) -> dict[str, np.ndarray]:
    """The ``observation.stg.*`` arrays [total_frames, ·] of every frame of a loaded `LeRobotDataset`."""
    meta = dataset.meta
    stream = find_stream(meta.features, options.camera)
    height, width = meta.features[stream.rgb_key]["shape"][:2]
    ee_source = options.ee_source
    if ee_source == "auto":
        ee_source = "marker" if meta.robot_type in MARKER_ROBOT_TYPES else "kinematics"
    out = {
        key: np.zeros((meta.total_frames, f["shape"][0]), np.float32)
        for key, f in stg_features(options.graph.n_cloth).items()
    }
    tasks = episode_tasks(meta, options.task, dataset.root)
    bar = tqdm(total=meta.total_frames, desc="STG encoding", unit="frame", disable=not progress)
    for ep in range(meta.total_episodes):
        start = int(meta.episodes["dataset_from_index"][ep])
        stop = int(meta.episodes["dataset_to_index"][ep])
        first = dataset[start]
        task = tasks[ep]
        K, T_world_cam = stream.calibration(first, width, height)
        config = StgEncoderConfig(graph=replace(options.graph, task=task), ee_source=ee_source)
        encoder = StgEncoder(K, T_world_cam, config, fps=meta.fps)
        row = start
        for i in range(start, stop):
            item = first if i == start else dataset[i]
            rgb = item[stream.rgb_key].permute(1, 2, 0).numpy()
            if rgb.dtype != np.uint8:
                rgb = (rgb * 255).round().clip(0, 255).astype(np.uint8)
            depth = item[stream.depth_key].numpy().reshape(height, width).astype(np.float32)
            agent_pos = stream.agent_pos(item["observation.state"].numpy())
            for frame in encoder.update(rgb, depth, agent_pos):
                for key, value in frame.items():
                    out[key][row] = value
                row += 1
            bar.update(1)
        try:
            encoder.close()
        except ValueError as exc:
            raise ValueError(f"episode {ep}: {exc}") from exc
        if row != stop:
            raise RuntimeError(f"episode {ep}: {row - start} graph frames for {stop - start} video frames")
    bar.close()
    return out


def encode_dataset(
    repo_id: str,
    root: str | Path,
    output_root: str | Path,
    output_repo_id: str | None = None,
    options: EncodeOptions | None = None,
    progress: bool = True,
):
    """Write the STG-encoded copy of the dataset at ``root`` to ``output_root`` (which must not exist).

    Returns the new `LeRobotDataset`. Nothing is written when the input is refused (no RGB-D camera,
    no calibration, already encoded, a NaN or inf in its frames, another rate than the controller's,
    another fold than ``options.task``) or when encoding fails.
    """
    from lerobot.datasets import LeRobotDataset
    from lerobot.datasets.dataset_tools import add_features, recompute_stats

    options = options or EncodeOptions()
    root, output_root = Path(root), Path(output_root)
    if output_root.exists():
        raise ValueError(
            f"--output_root={output_root} exists: the encoded dataset is written to a new folder"
        )
    info = check_local_dataset(root, finite=True)
    if is_stg_encoded(info["features"]):
        raise ValueError(
            f"the dataset at {root} is already STG-encoded (observation.stg.*): encode the original"
        )
    require_control_rate(info["fps"], root)
    source = open_local_dataset(repo_id, root, return_uint8=True, depth_output_unit="m")
    episode_tasks(source.meta, options.task, root)  # every episode's fold, before any is encoded
    arrays = encode_episodes(source, options, progress)
    infos = stg_features(options.graph.n_cloth)
    with partial_folder(output_root) as partial:
        encoded = add_features(
            source,
            {k: (arrays[k], infos[k]) for k in infos},
            output_dir=partial,
            repo_id=output_repo_id or f"{repo_id}_stg",
        )
        recompute_stats(encoded)
    return LeRobotDataset(output_repo_id or f"{repo_id}_stg", root=output_root, video_backend="pyav")
