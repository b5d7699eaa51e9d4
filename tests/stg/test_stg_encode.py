"""The STG dataset transform (`lerobot-fold-encode`): refusals by name, a fresh-process load, atomic
writes."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from lerobot_fold.geometry.board import PANELS, BoardGeometry, panel_corners
from lerobot_fold.geometry.layout import AGENT_POS_NAMES, CALIBRATION_NAMES
from lerobot_fold.stg.dataset_transform import EncodeOptions, encode_dataset, find_stream, task_of
from lerobot_fold.stg.encoder import stg_features
from lerobot_fold.stg.sources import GraphSourceConfig

BIN = Path(sys.executable).parent
VIDEO = {"dtype": "video", "shape": (240, 320, 3), "names": ["height", "width", "channels"]}
DEPTH = {
    "dtype": "video",
    "shape": (240, 320, 1),
    "names": ["height", "width", "channels"],
    "info": {"is_depth_map": True},
}


def _state(*extra):
    names = list(AGENT_POS_NAMES) + list(extra)
    return {"dtype": "float32", "shape": (len(names),), "names": names}


def test_find_stream_reads_both_recorder_layouts():
    record = {
        "observation.state": _state(*(f"workspace.{n}" for n in CALIBRATION_NAMES)),
        "observation.images.workspace": VIDEO,
        "observation.images.workspace_depth": DEPTH,
    }
    s = find_stream(record)
    assert (s.camera, s.depth_key, s.intrinsics_key) == (
        "workspace",
        "observation.images.workspace_depth",
        None,
    )
    state = np.arange(13 + 11, dtype=np.float64)
    np.testing.assert_array_equal(s.agent_pos(state), np.arange(13))
    expert = {
        "observation.state": _state(),
        "observation.images.demonstrator": VIDEO,
        "observation.depth.demonstrator": DEPTH,
        "observation.intrinsics.demonstrator": {"dtype": "float32", "shape": (4,)},
        "observation.extrinsics.demonstrator": {"dtype": "float32", "shape": (7,)},
    }
    s = find_stream(expert)
    assert (s.camera, s.intrinsics_key) == ("demonstrator", "observation.intrinsics.demonstrator")


def test_find_stream_refuses_by_name():
    no_depth = {"observation.state": _state(), "observation.images.workspace": VIDEO}
    with pytest.raises(ValueError, match="no camera with depth"):
        find_stream(no_depth)
    no_calibration = {
        "observation.state": _state(),
        "observation.images.workspace": VIDEO,
        "observation.images.workspace_depth": DEPTH,
    }
    with pytest.raises(ValueError, match=r"no calibration.*workspace\.fx"):
        find_stream(no_calibration)
    with pytest.raises(ValueError, match="no RGB camera 'wrist'"):
        find_stream(no_calibration, camera="wrist")
    two = {**no_calibration, "observation.images.top": VIDEO, "observation.depth.top": DEPTH}
    with pytest.raises(ValueError, match="several RGB-D cameras.*--camera"):
        find_stream(two)
    foreign = {
        "observation.state": {"dtype": "float32", "shape": (2,), "names": ["a", "b"]},
        "observation.images.workspace": VIDEO,
        "observation.depth.workspace": DEPTH,
    }
    with pytest.raises(ValueError, match="lacks.*shoulder_pan"):
        find_stream(foreign)


def test_task_of_reads_names_and_descriptions():
    from lerobot_fold.geometry.tasks import TASK_DESCRIPTIONS

    assert task_of("left fold") == "left_fold"
    assert task_of(TASK_DESCRIPTIONS["mid_fold"]) == "mid_fold"
    assert task_of("anything", task="right_fold") == "right_fold"
    with pytest.raises(ValueError, match="pass --task"):
        task_of("fold the towel")


def test_stg_features_have_one_name_per_entry():
    features = stg_features(8)
    assert {k: f["shape"] for k, f in features.items()} == {
        "observation.stg.ee": (7,),
        "observation.stg.board": (48,),
        "observation.stg.cloth": (24,),
        "observation.stg.flags": (16,),
        "observation.stg.age": (17,),
        "observation.stg.state": (21,),
    }
    assert all(len(f["names"]) == f["shape"][0] == len(set(f["names"])) for f in features.values())


def _rgb_only_dataset(root):
    from lerobot.datasets import LeRobotDataset

    features = {
        "observation.state": _state(),
        "action": {"dtype": "float32", "shape": (7,), "names": None},
        "observation.images.workspace": {**VIDEO, "dtype": "image", "shape": (24, 32, 3)},
    }
    ds = LeRobotDataset.create("local/rgb_only", fps=10, features=features, root=root, use_videos=False)
    for _ in range(2):
        ds.add_frame(
            {
                "observation.state": np.zeros(13, np.float32),
                "action": np.zeros(7, np.float32),
                "observation.images.workspace": np.zeros((24, 32, 3), np.uint8),
                "task": "left fold",
            }
        )
    ds.save_episode()
    ds.finalize()


def test_encode_refuses_a_dataset_without_depth_and_writes_nothing(tmp_path):
    _rgb_only_dataset(tmp_path / "rgb")
    out = tmp_path / "out"
    with pytest.raises(ValueError, match="no camera with depth"):
        encode_dataset("local/rgb_only", tmp_path / "rgb", out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rgb"]
    with pytest.raises(FileNotFoundError, match="missing does not exist"):
        encode_dataset("local/x", tmp_path / "missing", out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rgb"]  # the missing root is not created


def _check_v3_layout(root: Path, new_features: dict) -> None:
    """The v3 layout checked with pandas and json alone (not LeRobot's reader)."""
    info = json.loads((root / "meta" / "info.json").read_text())
    stats = json.loads((root / "meta" / "stats.json").read_text())
    assert info["codebase_version"] == "v3.0"
    data = pd.concat([pd.read_parquet(p) for p in sorted((root / "data").glob("*/*.parquet"))])
    assert len(data) == info["total_frames"]
    assert np.array_equal(data["index"].to_numpy(), np.arange(len(data)))
    for key, feature in info["features"].items():
        if feature["dtype"] == "video":
            assert list((root / "videos" / key).glob("*/*.mp4")), key
            continue
        assert key in data.columns, key
    for key, feature in new_features.items():
        values = np.stack(data[key].to_numpy())
        assert values.shape == (len(data), feature["shape"][0]) and np.all(np.isfinite(values)), key
        for stat in ("mean", "std", "min", "max"):
            assert len(stats[key][stat]) == feature["shape"][0], (key, stat)
        np.testing.assert_allclose(stats[key]["mean"], values.mean(0), rtol=1e-4, atol=1e-6)
    episodes = pd.concat(
        [pd.read_parquet(p) for p in sorted((root / "meta" / "episodes").glob("*/*.parquet"))]
    )
    assert int(episodes["length"].sum()) == info["total_frames"]


@pytest.fixture(scope="session")
def demonstration(build_once):
    """One demonstration of the left fold recorded with lerobot-record (fold_demonstrator + fold_expert),
    once per test run."""

    def record(root):
        cmd = [
            str(BIN / "lerobot-record"),
            "--robot.type=fold_demonstrator",
            "--robot.task=left_fold",
            "--robot.seed=61",
            "--teleop.type=fold_expert",
            "--dataset.repo_id=local/fold_demo",
            f"--dataset.root={root}",
            "--dataset.single_task=left fold",
            "--dataset.num_episodes=1",
            "--dataset.episode_time_s=30",
            "--dataset.reset_time_s=0",
            "--dataset.push_to_hub=false",
            "--dataset.fps=10",
            "--display_data=false",
            "--play_sounds=false",
        ]
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        assert out.returncode == 0, out.stderr[-3000:]

    return build_once("left_fold_demonstration", record)


@pytest.mark.slow
def test_lerobot_fold_encode_on_a_recorded_demonstration(demonstration, tmp_path):
    out = tmp_path / "fold_demo_stg"
    res = subprocess.run(
        [
            str(BIN / "lerobot-fold-encode"),
            "--dataset.repo_id=local/fold_demo",
            f"--dataset.root={demonstration}",
            f"--output_root={out}",
            "--progress=false",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    code = (
        "from lerobot.datasets import LeRobotDataset\n"
        f"ds = LeRobotDataset('local/fold_demo_stg', root={str(out)!r}, video_backend='pyav')\n"
        "import numpy as np, json\n"
        "f = ds[0]\n"
        "keys = sorted(k for k in ds.features if k.startswith('observation.stg.'))\n"
        "print(json.dumps({'keys': keys, 'board': f['observation.stg.board'].tolist(),"
        " 'images': 'observation.images.demonstrator' in f, 'n': ds.num_frames,"
        " 'stats': sorted(ds.meta.stats)}))\n"
    )
    loaded = json.loads(
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
        .stdout.strip()
        .splitlines()[-1]
    )
    assert loaded["keys"] == sorted(stg_features(16)) and loaded["images"]
    assert set(loaded["keys"]) <= set(loaded["stats"])
    # The flat board at the first frame: its corners where the board's geometry puts them (board frame).
    board = np.array(loaded["board"]).reshape(16, 3)
    expected = np.concatenate([panel_corners(BoardGeometry(), p, 0.0) for p in PANELS])
    assert np.median(np.linalg.norm(board - expected, axis=1)) < 0.01
    _check_v3_layout(out, stg_features(16))


@pytest.mark.slow
def test_an_interrupted_encode_leaves_no_dataset(demonstration, tmp_path, monkeypatch):
    import lerobot.datasets.dataset_tools as tools

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(tools, "recompute_stats", interrupted)
    with pytest.raises(KeyboardInterrupt):
        encode_dataset(
            "local/fold_demo",
            demonstration,
            tmp_path / "out",
            options=EncodeOptions(graph=GraphSourceConfig(n_cloth=4)),
            progress=False,
        )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_lerobot_fold_train_encodes_a_raw_recording_once(demonstration, tmp_path):
    """`lerobot-fold-train --demo.root=<a lerobot-record recording>` learns from its encoding, made once in
    output_dir/demo_stg and found again by a resumed run (training on it and lerobot-eval of the policy:
    the main job's test)."""
    from lerobot_policy_stg_pilqr.train import encoded_demonstration
    from lerobot_policy_stg_pilqr.train_config import DemoArgs, FoldTrainConfig

    cfg = FoldTrainConfig(
        task="left_fold", demo=DemoArgs(repo_id="local/fold_demo", root=demonstration), output_dir=tmp_path
    )
    repo_id, root = encoded_demonstration(cfg)
    assert (repo_id, root) == ("local/fold_demo_stg", tmp_path / "demo_stg")
    info = json.loads((root / "meta" / "info.json").read_text())
    assert set(stg_features(16)) <= set(info["features"])
    made = (root / "meta" / "info.json").stat().st_mtime_ns
    assert encoded_demonstration(cfg) == (repo_id, root)
    assert (root / "meta" / "info.json").stat().st_mtime_ns == made  # found, not encoded again


def test_decode_frame_inverts_encode_frame(synthetic_graph):
    from lerobot_fold.stg.encoder import decode_frame, encode_frame

    frame = synthetic_graph([0, 2]).frames[1]
    back = decode_frame(frame.t, encode_frame(frame, np.zeros(13), "left_fold"))
    for name in ("ee", "ee_quat", "board", "cloth"):
        np.testing.assert_allclose(getattr(back, name), getattr(frame, name), atol=1e-6)
    np.testing.assert_array_equal(back.flags, frame.flags)
    assert back.ee_age.tolist() == [2] and back.board_ids == frame.board_ids
