"""Every training rollout as an episode of a LeRobot v3 dataset, ``<output_dir>/rollouts``.

Frame t of episode n holds what PILQR used, exactly (the arrays' own dtypes): the TVLG state x_t
(``observation.tvlg_state``), the action u_t, its exploration noise ε_t (``pilqr.noise``), the
per-step cost l(x_t, u_t) (``pilqr.cost``), ``next.success`` and ``next.done``, the PILQR iteration
and the rollout's index in it, and what the task lists in its `RolloutRecord` (the robot's
proprioception, the STG features, the sub-process flags, its camera's frames as video).

An iteration's rollouts are written, and the dataset finalized, before its checkpoint (the trainer
writes them beside the next iteration's sampling); a resumed run first cuts the dataset back to the
checkpoint's rollout count (LeRobot's `delete_episodes`), so the episodes are exactly the rollouts
the checkpoints used, none twice.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_fold.utils.datasets import check_local_dataset
from lerobot_fold.utils.scheduling import kept_scheduling

log = logging.getLogger(__name__)

STATE_FEATURE = "observation.tvlg_state"
ACTION_FEATURE = "action"
NOISE_FEATURE = "pilqr.noise"
COST_FEATURE = "pilqr.cost"
ITERATION_FEATURE = "pilqr.iteration"
ROLLOUT_FEATURE = "pilqr.rollout"
SUCCESS_FEATURE = "next.success"
DONE_FEATURE = "next.done"


@dataclass
class RolloutsConfig:
    """Args:
    enabled: write every training rollout to ``<output_dir>/rollouts`` (a LeRobot v3 dataset).
    video: with the camera frames the policy saw, as video at the control rate (the task's record
        says which); false: the numbers only.
    repo_id: the dataset's repo id.
    vcodec, preset, g: the videos' encoder (LeRobot's `RGBEncoderConfig`): H.264 at x264's veryfast
        preset with a keyframe every 10 frames by default, which costs half the CPU of LeRobot's
        default (SVT-AV1 preset 12, a keyframe every 2 frames: ``--rollouts.vcodec=libsvtav1
        --rollouts.preset=12 --rollouts.g=2``) and writes a third of the bytes; the videos are written
        on the sampling path, and the frames are read back sequentially (measured 2026-12-24,
        docs/experiments/iteration_speed.md).
    """

    enabled: bool = True
    video: bool = True
    repo_id: str = "local/rollouts"
    vcodec: str = "h264"
    preset: str | None = "veryfast"
    g: int = 10

    def __post_init__(self):
        if self.g < 1:
            raise ValueError(f"--rollouts.g={self.g}: the keyframe interval must be >= 1 frame")

    def encoder(self):
        """LeRobot's encoder configuration of these settings (``ValueError`` naming an unknown codec)."""
        from lerobot.configs.video import RGBEncoderConfig

        preset = int(self.preset) if self.preset is not None and self.preset.isdigit() else self.preset
        try:
            return RGBEncoderConfig(vcodec=self.vcodec, preset=preset, g=self.g)
        except ValueError as exc:
            raise ValueError(
                f"--rollouts.vcodec={self.vcodec} --rollouts.preset={self.preset}: {exc}"
            ) from exc


@dataclass(frozen=True)
class RolloutRecord:
    """What a task's rollouts store besides x, u, ε and the cost.

    Args:
        fps: the control rate (frames per second of the episodes).
        task: the language task of every episode.
        robot_type: the dataset's robot type.
        observations: feature name -> (rollout key, entry names), read at step t.
        outcomes: feature name -> (``info`` key under ``next``, entry names), the step's result.
        videos: feature name -> rollout key of a camera's RGB frames [H, W, 3] at step t.
    """

    fps: float = 10.0
    task: str = "pilqr rollout"
    robot_type: str | None = None
    observations: Mapping[str, tuple] = field(default_factory=dict)
    outcomes: Mapping[str, tuple] = field(default_factory=dict)
    videos: Mapping[str, object] = field(default_factory=dict)


def _vector(name: str, array: np.ndarray, names: list[str] | None) -> dict:
    shape = tuple(array.shape[2:]) or (1,)
    names = list(names) if names is not None and len(names) == int(np.prod(shape)) else None
    return {"dtype": str(array.dtype), "shape": shape, "names": names}


def rollout_features(
    record: RolloutRecord, columns: dict[str, np.ndarray], state_names, action_names
) -> dict:
    """The dataset's features for the per-step ``columns`` [N, T, ...] of one iteration."""
    names = {
        STATE_FEATURE: state_names,
        ACTION_FEATURE: action_names,
        NOISE_FEATURE: action_names,
        **{k: v[1] for k, v in {**record.observations, **record.outcomes}.items()},
    }
    features = {}
    for key, array in columns.items():
        if key in record.videos:
            h, w, c = array.shape[2:]
            features[key] = {"dtype": "video", "shape": (h, w, c), "names": ["height", "width", "channels"]}
        else:
            features[key] = _vector(key, array, names.get(key))
    return features


class RolloutDatasetWriter:
    """Appends each iteration's rollouts to the dataset at ``root`` (created with the first batch)."""

    def __init__(
        self,
        root: Path,
        record: RolloutRecord,
        config: RolloutsConfig,
        state_names=None,
        action_names=None,
        episodes_expected: int = 0,
    ):
        self.root, self.record, self.config = Path(root), record, config
        self.state_names, self.action_names = state_names, action_names
        self.episodes = self._reconcile(episodes_expected)

    def _reconcile(self, expected: int) -> int:
        """The episode count after cutting the dataset back to the ``expected`` rollouts of a resumed run."""
        if not self.root.exists():
            if expected:
                raise ValueError(
                    f"the rollouts dataset {self.root} is missing, but the checkpoint has used "
                    f"{expected} rollouts: restore it, or resume with --rollouts.enabled=false"
                )
            return 0
        info = check_local_dataset(self.root, arg="the rollouts dataset")
        found = int(info["total_episodes"])
        if found < expected:
            raise ValueError(
                f"the rollouts dataset {self.root} holds {found} episodes, the checkpoint used "
                f"{expected} rollouts: some are missing; restore the dataset, or resume with "
                "--rollouts.enabled=false"
            )
        if found > expected:
            self._cut(found, expected)
        return expected

    def _cut(self, found: int, keep: int) -> None:
        """Drop the episodes of an iteration that wrote its rollouts but never reached its checkpoint."""
        from lerobot.datasets import LeRobotDataset
        from lerobot.datasets.dataset_tools import delete_episodes

        log.info(
            "rollouts: %d episodes in %s, the checkpoint used %d: dropping the rest", found, self.root, keep
        )
        if keep == 0:
            shutil.rmtree(self.root)
            return
        cut = self.root.with_name(self.root.name + ".cut")
        shutil.rmtree(cut, ignore_errors=True)
        delete_episodes(
            LeRobotDataset(self.config.repo_id, root=self.root),
            list(range(keep, found)),
            output_dir=cut,
            repo_id=self.config.repo_id,
        )
        shutil.rmtree(self.root)
        cut.rename(self.root)

    def _open(self, columns: dict[str, np.ndarray]):
        """The dataset, created with the first batch; its camera frames are encoded as they are added
        (LeRobot's streaming encoder: no PNG round trip), with room for a whole episode's frames so
        that none is dropped."""
        from lerobot.datasets import LeRobotDataset

        streaming = {
            "streaming_encoding": True,
            "encoder_queue_maxsize": columns[ACTION_FEATURE].shape[1] + 1,
            "rgb_encoder": self.config.encoder(),
        }
        if self.root.exists():
            return LeRobotDataset.resume(self.config.repo_id, root=self.root, **streaming)
        features = rollout_features(self.record, columns, self.state_names, self.action_names)
        return LeRobotDataset.create(
            self.config.repo_id,
            fps=int(round(self.record.fps)),
            features=features,
            root=self.root,
            robot_type=self.record.robot_type,
            use_videos=bool(self.record.videos),
            **streaming,
        )

    def write(self, iteration: int, columns: dict[str, np.ndarray], first_rollout: int = 0) -> None:
        """Append one iteration's rollouts: ``columns`` feature name -> [N, T, ...] (`rollout_columns`),
        its rollouts ``first_rollout``, ``first_rollout`` + 1, ... (a bench writes them one at a time)."""
        n, T = columns[ACTION_FEATURE].shape[:2]
        index = first_rollout + np.arange(n, dtype=np.int64)
        columns = {
            **columns,
            ITERATION_FEATURE: np.full((n, T, 1), iteration, np.int64),
            ROLLOUT_FEATURE: np.repeat(index[:, None, None], T, axis=1),
            DONE_FEATURE: np.broadcast_to(np.arange(T) == T - 1, (n, T))[..., None].copy(),
        }
        import datasets

        bars = datasets.is_progress_bar_enabled()
        datasets.disable_progress_bars()  # one "Map" bar per episode otherwise
        ds = self._open(columns)
        try:
            for i in range(n):
                for t in range(T):
                    frame = {k: _entry(v[i, t]) for k, v in columns.items()}
                    ds.add_frame({**frame, "task": self.record.task})
                with kept_scheduling():  # SVT-AV1 leaves root on SCHED_FIFO
                    ds.save_episode()
        finally:
            ds.finalize()
            if bars:
                datasets.enable_progress_bars()
        self.episodes += n


def _entry(value: np.ndarray) -> np.ndarray:
    value = np.asarray(value)
    return value.reshape(1) if value.ndim == 0 else value


def rollout_columns(
    X: np.ndarray,
    U: np.ndarray,
    noise: np.ndarray,
    costs: np.ndarray,
    success: np.ndarray | None,
    extras: dict[str, np.ndarray],
) -> dict[str, np.ndarray]:
    """The per-step columns [N, T, ...] of one iteration's rollouts (``success``: per step, [N, T])."""
    out = {STATE_FEATURE: X, ACTION_FEATURE: U, NOISE_FEATURE: noise, COST_FEATURE: costs[..., None]}
    if success is not None:
        out[SUCCESS_FEATURE] = success[..., None]
    return {**out, **extras}


@dataclass
class Rollouts:
    """Arrays [N, T, ·] of one iteration: states, actions, noise, per-step costs."""

    X: np.ndarray
    U: np.ndarray
    noise: np.ndarray
    costs: np.ndarray
    success: np.ndarray | None = None  # [N] bool, if the task reports it
    columns: dict[str, np.ndarray] = field(default_factory=dict)  # the rollouts dataset's, [N, T, ...]

    def __len__(self) -> int:
        return len(self.X)

    def finite(self) -> tuple["Rollouts", int]:
        """The rollouts whose states, actions and costs are all finite, and how many were dropped."""
        ok = (
            np.all(np.isfinite(self.costs), axis=1)
            & np.all(np.isfinite(self.X), axis=(1, 2))
            & np.all(np.isfinite(self.U), axis=(1, 2))
        )
        success = None if self.success is None else self.success[ok]
        return Rollouts(self.X[ok], self.U[ok], self.noise[ok], self.costs[ok], success), int((~ok).sum())


def read_rollouts(root: str | Path, iteration: int, repo_id: str = "local/rollouts") -> Rollouts:
    """The rollouts PILQR collected in ``iteration`` (0 = with the initial controller), in their order,
    as the trainer handed them to PILQR (float64)."""
    from lerobot_fold.utils.datasets import read_local_frames

    frames = read_local_frames(repo_id, root, arg="the rollouts dataset")
    c = frames.columns
    rows = np.flatnonzero(c[ITERATION_FEATURE].reshape(-1) == iteration)
    if not len(rows):
        raise ValueError(
            f"the rollouts dataset {root} holds no rollout of iteration {iteration} "
            f"(iterations {sorted(set(c[ITERATION_FEATURE].reshape(-1).tolist()))})"
        )
    order = np.lexsort((c["frame_index"][rows], c[ROLLOUT_FEATURE].reshape(-1)[rows]))
    rows = rows[order]
    n = len(set(c[ROLLOUT_FEATURE].reshape(-1)[rows].tolist()))
    T = len(rows) // n

    def take(key):  # float64, as the trainer hands them to PILQR
        return c[key][rows].reshape(n, T, -1).astype(np.float64)

    success = (
        c[SUCCESS_FEATURE][rows].reshape(n, T).astype(bool).any(axis=1) if SUCCESS_FEATURE in c else None
    )
    return Rollouts(
        take(STATE_FEATURE), take(ACTION_FEATURE), take(NOISE_FEATURE), take(COST_FEATURE)[..., 0], success
    )
