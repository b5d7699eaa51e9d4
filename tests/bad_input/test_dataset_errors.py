"""A damaged or missing dataset is named in the error, before anything is opened, and nothing is
touched or created (`lerobot_fold.utils.datasets`)."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from lerobot_fold.utils.datasets import check_local_dataset, open_local_dataset, read_local_frames

FPS, FRAMES, EPISODES = 10, 4, 2


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    return make_pristine(tmp_path_factory.mktemp("datasets") / "pristine")


def make_pristine(root: Path) -> Path:
    """A real two-episode LeRobot v3 dataset at ``root``: a 7-D action and one 32 x 24 video stream."""
    from lerobot.datasets import LeRobotDataset

    features = {
        "action": {"dtype": "float32", "shape": (7,), "names": None},
        "observation.images.cam": {
            "dtype": "video",
            "shape": (24, 32, 3),
            "names": ["height", "width", "channels"],
        },
    }
    ds = LeRobotDataset.create("local/damage", FPS, root=root, features=features, use_videos=True)
    rng = np.random.default_rng(0)
    for _ in range(EPISODES):
        for _ in range(FRAMES):
            ds.add_frame(
                {
                    "action": rng.normal(size=7).astype(np.float32),
                    "task": "fold",
                    "observation.images.cam": rng.integers(0, 255, (24, 32, 3), dtype=np.uint8),
                }
            )
        ds.save_episode()
    ds.finalize()
    return root


def _tree(root: Path) -> dict:
    return {
        str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def _first(root: Path, pattern: str) -> Path:
    return sorted(root.glob(pattern))[0]


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 3])


# (what is damaged, how, the error's type, the file it must name (relative to the root) or None: the root)
DAMAGE = [
    ("info deleted", lambda r: (r / "meta/info.json").unlink(), FileNotFoundError, "meta/info.json"),
    ("info truncated", lambda r: _truncate(r / "meta/info.json"), ValueError, "meta/info.json"),
    (
        "info of v2.1",
        lambda r: (r / "meta/info.json").write_text(
            (r / "meta/info.json").read_text().replace('"v3.0"', '"v2.1"')
        ),
        ValueError,
        "meta/info.json",
    ),
    ("tasks deleted", lambda r: (r / "meta/tasks.parquet").unlink(), FileNotFoundError, "meta/tasks.parquet"),
    ("episodes deleted", lambda r: shutil.rmtree(r / "meta/episodes"), FileNotFoundError, "meta/episodes"),
    (
        "episodes truncated",
        lambda r: _truncate(_first(r, "meta/episodes/*/*.parquet")),
        ValueError,
        "meta/episodes/chunk-000/file-000.parquet",
    ),
    (
        "data deleted",
        lambda r: _first(r, "data/*/*.parquet").unlink(),
        FileNotFoundError,
        "data/chunk-000/file-000.parquet",
    ),
    (
        "data truncated",
        lambda r: _truncate(_first(r, "data/*/*.parquet")),
        ValueError,
        "data/chunk-000/file-000.parquet",
    ),
    (
        "data garbage",
        lambda r: _first(r, "data/*/*.parquet").write_bytes(b"\0" * 999),
        ValueError,
        "data/chunk-000/file-000.parquet",
    ),
    (
        "video deleted",
        lambda r: _first(r, "videos/*/*/*.mp4").unlink(),
        FileNotFoundError,
        "videos/observation.images.cam/chunk-000/file-000.mp4",
    ),
    (
        "video emptied",
        lambda r: _first(r, "videos/*/*/*.mp4").write_bytes(b""),
        FileNotFoundError,
        "videos/observation.images.cam/chunk-000/file-000.mp4",
    ),
    ("root missing", lambda r: shutil.rmtree(r), FileNotFoundError, None),
]


@pytest.mark.parametrize(("damage", "error", "culprit"), [d[1:] for d in DAMAGE], ids=[d[0] for d in DAMAGE])
def test_damage_is_named_and_nothing_is_touched(pristine, tmp_path, damage, error, culprit):
    root = tmp_path / "dataset"
    shutil.copytree(pristine, root)
    damage(root)
    before = _tree(root) if root.exists() else None
    with pytest.raises(error) as raised:
        open_local_dataset("local/damage", root)
    named = str(root if culprit is None else root / culprit)
    assert named in str(raised.value), raised.value
    assert (_tree(root) if root.exists() else None) == before  # nothing changed, nothing created
    assert sorted(p.name for p in tmp_path.iterdir()) == ([] if before is None else ["dataset"])


def test_a_missing_video_is_fine_where_only_the_frames_are_read(pristine, tmp_path):
    root = tmp_path / "dataset"
    shutil.copytree(pristine, root)
    _first(root, "videos/*/*/*.mp4").unlink()
    with pytest.raises(FileNotFoundError, match="file-000.mp4"):
        open_local_dataset("local/damage", root)
    frames = read_local_frames("local/damage", root, episodes=[1])
    assert frames.columns["action"].shape == (FRAMES, 7) and (frames.columns["episode_index"] == 1).all()
    np.testing.assert_array_equal(frames.columns["frame_index"], np.arange(FRAMES))
    assert frames.task() == "fold"


def test_wrong_episodes_and_no_root_are_refused(pristine):
    with pytest.raises(ValueError, match=r"episodes \[5\]"):
        check_local_dataset(pristine, episodes=[5])
    with pytest.raises(ValueError, match="--demo.root is required"):
        check_local_dataset(None, arg="--demo.root")
    info = check_local_dataset(pristine, episodes=[1])
    assert info["total_episodes"] == EPISODES


def test_encode_refuses_a_damaged_input_before_writing(pristine, tmp_path):
    from lerobot_fold.stg.dataset_transform import encode_dataset

    root = tmp_path / "dataset"
    shutil.copytree(pristine, root)
    _first(root, "data/*/*.parquet").unlink()
    with pytest.raises(FileNotFoundError, match="file-000.parquet"):
        encode_dataset("local/damage", root, tmp_path / "encoded")
    assert not (tmp_path / "encoded").exists()
