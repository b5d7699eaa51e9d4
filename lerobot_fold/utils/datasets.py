"""Opening a local LeRobot v3 dataset for the project's commands: its files checked first, by name.

`LeRobotDataset` creates a root it is asked to read and, when a file is missing, tries the Hugging
Face Hub (``OfflineModeIsEnabled`` naming no file). `check_local_dataset` reads the metadata and
lists the files the episodes point at before anything is opened: a missing root, info file, data
parquet or video file is a `FileNotFoundError` naming it, a damaged one a `ValueError` naming it.
Nothing is created and the Hub is never asked. With ``finite=True`` the frames' numbers are read
too: a NaN or inf is a `ValueError` naming its column, episode and frame.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ARG = "--dataset.root"
# Every v3 frame's position: its episode and its index in it.
FRAME_KEYS = ("episode_index", "frame_index")
META_INFO = Path("meta/info.json")
META_TASKS = Path("meta/tasks.parquet")
META_EPISODES = Path("meta/episodes")


def _parquet(path: Path, what: str, read: bool = True, numbers: bool = False):
    """The table at ``path`` (``read=False``: only its footer, which a truncated file lacks;
    ``numbers``: only its float columns, with ``episode_index`` and ``frame_index``)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not path.is_file():
        raise FileNotFoundError(
            f"{what}: {path} is missing; the dataset is incomplete: re-record it or copy it again"
        )
    try:
        if not read:
            return pq.read_metadata(path)
        if numbers:
            schema = pq.read_schema(path)
            keep = [f.name for f in schema if f.name in FRAME_KEYS or _is_float(f.type)]
            return pq.read_table(path, columns=keep)
        return pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise ValueError(
            f"{what}: {path} is not a readable parquet file ({' '.join(str(exc).split())[:120]}); "
            "the dataset is damaged: re-record it or copy it again"
        ) from None


def _is_float(dtype) -> bool:
    """Whether an arrow type is a float or a list of floats."""
    import pyarrow as pa

    while pa.types.is_list(dtype) or pa.types.is_fixed_size_list(dtype):
        dtype = dtype.value_type
    return pa.types.is_floating(dtype)


def check_local_dataset(
    root: str | Path | None,
    episodes: list[int] | None = None,
    videos: bool = True,
    arg: str = ARG,
    finite: bool = False,
) -> dict:
    """Check that ``root`` holds a whole LeRobot v3 dataset (the ``episodes`` asked, default all) and
    return its ``meta/info.json``; ``videos``: the video files are needed too; ``finite``: every float
    of those episodes' frames is finite (`require_finite_frames`). ``arg`` names the flag the root came
    from in the errors."""
    if root is None:
        raise ValueError(f"{arg} is required: the dataset is read from a local folder (no Hub access)")
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(
            f"{arg}={root} does not exist; record a dataset there first "
            "(lerobot-record or lerobot-fold-record-expert) or give its folder"
        )
    info_path = root / META_INFO
    if not info_path.is_file():
        raise FileNotFoundError(f"{arg}={root} holds no LeRobot dataset: {info_path} is missing")
    try:
        info = json.loads(info_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(
            f"{info_path} is not valid JSON ({exc}); the dataset is damaged: re-record it"
        ) from None
    missing = [
        k for k in ("codebase_version", "fps", "features", "total_episodes", "data_path") if k not in info
    ]
    if missing:
        raise ValueError(f"{info_path} lacks {missing}; it is not a LeRobot v3 dataset's info file")
    if not str(info["codebase_version"]).startswith("v3"):
        raise ValueError(
            f"{info_path} is a LeRobot {info['codebase_version']} dataset; convert it to v3.0 "
            "(lerobot's convert_dataset_v21_to_v30)"
        )
    _parquet(root / META_TASKS, "the task list")
    episode_files = sorted((root / META_EPISODES).glob("chunk-*/file-*.parquet"))
    if not episode_files:
        raise FileNotFoundError(f"{root / META_EPISODES} holds no episode metadata (chunk-*/file-*.parquet)")
    rows = [r for f in episode_files for r in _parquet(f, "the episode metadata").to_pylist()]
    by_index = {int(r["episode_index"]): r for r in rows}
    total = int(info["total_episodes"])
    if sorted(by_index) != list(range(total)):
        raise ValueError(
            f"{root / META_EPISODES} lists episodes {sorted(by_index)[:10]}..., {info_path} says "
            f"{total}; the dataset is damaged: re-record it"
        )
    wanted = range(total) if episodes is None else episodes
    bad = [e for e in wanted if e not in by_index]
    if bad:
        raise ValueError(f"episodes {bad} are not in {root} (it has 0..{total - 1})")
    video_keys = [k for k, f in info["features"].items() if f.get("dtype") == "video"] if videos else []
    needed: dict[Path, str] = {}
    for e in wanted:
        r = by_index[e]
        needed.setdefault(
            root
            / info["data_path"].format(chunk_index=r["data/chunk_index"], file_index=r["data/file_index"]),
            f"episode {e}'s frames",
        )
        for key in video_keys:
            path = info["video_path"].format(
                video_key=key,
                chunk_index=r[f"videos/{key}/chunk_index"],
                file_index=r[f"videos/{key}/file_index"],
            )
            needed.setdefault(root / path, f"episode {e}'s {key} video")
    for path, what in needed.items():
        if path.suffix == ".parquet":
            _parquet(path, what, read=False)
        elif not path.is_file() or path.stat().st_size == 0:
            raise FileNotFoundError(
                f"{what}: {path} is missing or empty; re-record the dataset or copy the file back"
            )
    if finite:
        files = [p for p in needed if p.suffix == ".parquet"]
        table = _frame_table([_parquet(f, needed[f], numbers=True) for f in files], episodes)
        columns = {name: _numpy_column(table[name]) for name in table.column_names}
        require_finite_frames(columns, info["features"], root, arg)
    return info


def require_finite_frames(columns: dict[str, np.ndarray], features: dict, root, arg: str = ARG) -> None:
    """ValueError naming the first NaN or inf of a dataset's frames (``columns``, one row per frame, with
    ``episode_index`` and ``frame_index``, in frame order): its column and entry, episode and frame."""
    first = None  # (row, column, entry) of the earliest bad value
    count = 0
    for name, values in columns.items():
        if values.dtype.kind != "f" or name in FRAME_KEYS:
            continue
        bad = ~np.isfinite(values.reshape(len(values), -1))
        if bad.any():
            count += int(bad.sum())
            row, entry = np.argwhere(bad)[0]
            if first is None or row < first[0]:
                first = (int(row), name, int(entry))
    if first is None:
        return
    row, name, entry = first
    value = columns[name].reshape(len(columns[name]), -1)[row, entry]
    names = (features.get(name) or {}).get("names")
    where = name
    if columns[name].ndim > 1:  # a vector: which entry
        named = isinstance(names, list) and entry < len(names)
        where = f"{name} entry {entry}" + (f" ({names[entry]})" if named else "")
    raise ValueError(
        f"{arg}={root}: {where} is {value} at episode {int(columns['episode_index'][row])}, frame "
        f"{int(columns['frame_index'][row])} (the first of {count} NaN or inf values in its frames): a "
        "sensor or an estimate failed while it was recorded; re-record that episode, or delete it "
        "(lerobot-edit-dataset --operation.type=delete_episodes) and use the others"
    )


@dataclass
class LocalFrames:
    """The frame table of a local dataset's episodes, without its videos: ``meta``
    (`LeRobotDatasetMetadata`) and ``columns``, each a numpy array with one row per frame."""

    meta: object
    columns: dict[str, np.ndarray]

    def task(self, row: int = 0) -> str:
        """The task text of frame ``row``."""
        tasks = self.meta.tasks  # indexed by the task's text
        return str(tasks.index[tasks["task_index"] == int(self.columns["task_index"][row])][0])


def read_local_frames(
    repo_id: str,
    root: str | Path | None,
    episodes: list[int] | None = None,
    arg: str = ARG,
    finite: bool = False,
) -> LocalFrames:
    """The frames (not the videos) of ``episodes`` (default all) of the local dataset at ``root``,
    after `check_local_dataset` without videos: for readers of actions or encoded columns, which a
    missing video must not stop. ``finite``: refuse a NaN or inf in them (`require_finite_frames`;
    off by default: a rollouts dataset keeps its crashed rollouts' NaN costs)."""
    from lerobot.datasets import LeRobotDatasetMetadata

    info = check_local_dataset(root, episodes, videos=False, arg=arg)
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    files = sorted(
        {
            Path(root)
            / info["data_path"].format(
                chunk_index=meta.episodes["data/chunk_index"][e],
                file_index=meta.episodes["data/file_index"][e],
            )
            for e in (range(meta.total_episodes) if episodes is None else episodes)
        }
    )
    table = _frame_table([_parquet(f, "the frames") for f in files], episodes)
    columns = {name: _numpy_column(table[name]) for name in table.column_names}
    if finite:
        require_finite_frames(columns, info["features"], root, arg)
    return LocalFrames(meta, columns)


def _frame_table(tables: list, episodes: list[int] | None):
    """The frames of ``episodes`` (None: all) of the data files' ``tables``, by episode and frame."""
    import pyarrow as pa
    import pyarrow.compute as pc

    table = pa.concat_tables(tables)
    if episodes is not None:
        table = table.filter(pc.is_in(table["episode_index"], pa.array(episodes, pa.int64())))
    return table.sort_by([(k, "ascending") for k in FRAME_KEYS])


def _numpy_column(column) -> np.ndarray:
    """A parquet column as numpy without a round trip through Python lists: scalars [N], vectors [N, k]."""
    import pyarrow as pa

    column = column.combine_chunks()
    if pa.types.is_list(column.type) or pa.types.is_fixed_size_list(column.type):
        return column.flatten().to_numpy(zero_copy_only=False).reshape(len(column), -1)
    return column.to_numpy(zero_copy_only=False)


def open_local_dataset(
    repo_id: str,
    root: str | Path | None,
    episodes: list[int] | None = None,
    videos: bool = True,
    arg: str = ARG,
    finite: bool = False,
    **kwargs,
):
    """`LeRobotDataset` of the local dataset at ``root``, after `check_local_dataset` (``finite`` too;
    pyAV decoding)."""
    from lerobot.datasets import LeRobotDataset

    check_local_dataset(root, episodes, videos, arg, finite)
    kwargs.setdefault("video_backend", "pyav")
    return LeRobotDataset(repo_id, root=root, episodes=episodes, download_videos=videos, **kwargs)
