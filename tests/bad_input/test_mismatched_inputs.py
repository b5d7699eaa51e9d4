"""Inputs made for something else (a recording of another fold, another frame rate, NaN or inf in the
frames) are refused before anything is computed on them, naming what does not fit and what to do
(docs/reliability.md); so is a demonstration that did not complete its fold
(`lerobot_fold.learn.demo_check`).

`CASES` is a table by class, (name, what the message must name, the call), as in test_bad_inputs.py.
The datasets are small synthetic ones laid out as our recorders write them (`tiny_dataset`, and
`bench_recording` of a rendered world), made once per process."""

import atexit
import functools
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

from lerobot_fold.geometry.action import ACTION_NAMES
from lerobot_fold.geometry.layout import AGENT_POS_NAMES, INTRINSICS_NAMES, POSE_NAMES
from lerobot_fold.geometry.tasks import PHASES, TASK_DESCRIPTIONS, task_description
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.utils.datasets import check_local_dataset, read_local_frames
from lerobot_fold.utils.scheduling import kept_scheduling

REPO = "local/tiny"
FRAMES, EPISODES, N_CLOTH, CAMERA = 6, 2, 4, "demonstrator"
nan, inf = float("nan"), float("inf")
_BASE = Path(tempfile.mkdtemp(prefix="mismatched_"))
atexit.register(shutil.rmtree, _BASE, True)


def _encoded(k: int, fold: str) -> dict:
    """The ``observation.stg.*`` entries of frame ``k``: the plate moving over the flat board, seen."""
    from lerobot_fold.geometry.board import HINGED, BoardGeometry, board_corners
    from lerobot_fold.stg.encoder import encode_frame
    from lerobot_fold.stg.graph import GraphFrame
    from lerobot_fold.stg.sources import BOARD_IDS

    board = board_corners(BoardGeometry(), dict.fromkeys(HINGED, 0.0))
    frame = GraphFrame(
        0.1 * k,
        np.array([[0.01 * k, 0.1, 0.3 - 0.01 * k]]),
        [[1.0, 0, 0, 0]],
        board,
        BOARD_IDS,
        np.zeros((N_CLOTH, 3)),
        flags=np.zeros((1, len(BOARD_IDS)), bool),
        ee_age=[0],
    )
    return encode_frame(frame, np.zeros(13), fold)


@functools.cache
def tiny_dataset(
    encoded: bool = True,
    fps: int = 10,
    fold: str = "right_fold",
    bad: tuple = (),
    solved: tuple | None = None,
    garment: str | None = None,
) -> Path:
    """A two-episode dataset of ``fold`` at ``fps`` as our recorders write it (13-D state, 7-D action,
    one RGB video and its camera's calibration; the task string naming ``garment``, if given), with
    the STG columns if ``encoded``; ``bad``:
    (column, episode, frame, entry, value) written into it; ``solved``: the sub-process flags
    (``next.phase.<name>``) recorded, these solved from the third frame on."""
    from lerobot.datasets import LeRobotDataset

    from lerobot_fold.stg.encoder import stg_features

    def vector(names):
        names = list(names)
        return {"dtype": "float32", "shape": (len(names),), "names": names}

    features = {
        "observation.state": vector(AGENT_POS_NAMES),
        "action": vector(ACTION_NAMES),
        f"observation.images.{CAMERA}": {
            "dtype": "video",
            "shape": (24, 32, 3),
            "names": ["height", "width", "channels"],
        },
        f"observation.intrinsics.{CAMERA}": vector(f"{CAMERA}.{n}" for n in INTRINSICS_NAMES),
        f"observation.extrinsics.{CAMERA}": vector(f"{CAMERA}.{n}" for n in POSE_NAMES),
    }
    if encoded:
        features |= stg_features(N_CLOTH)
    if solved is not None:
        features |= {f"next.phase.{p}": {"dtype": "bool", "shape": (1,), "names": [p]} for p in PHASES}
    root = Path(tempfile.mkdtemp(dir=_BASE)) / "dataset"
    ds = LeRobotDataset.create(REPO, fps, root=root, features=features, use_videos=True)
    rng = np.random.default_rng(0)
    for ep in range(EPISODES):
        for k in range(FRAMES):
            frame = {
                "observation.state": np.r_[np.zeros(6), 0.3, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0].astype(np.float32),
                "action": np.zeros(7, np.float32),
                "task": task_description(fold, garment),
                f"observation.images.{CAMERA}": rng.integers(0, 255, (24, 32, 3), dtype=np.uint8),
                f"observation.intrinsics.{CAMERA}": np.array([30.0, 30.0, 16.0, 12.0], np.float32),
                f"observation.extrinsics.{CAMERA}": np.array([0, 0, 1, 1, 0, 0, 0], np.float32),
            }
            if encoded:
                frame |= _encoded(k, fold)
            if solved is not None:
                frame |= {f"next.phase.{p}": np.array([p in solved and k >= 2]) for p in PHASES}
            if bad and bad[1:3] == (ep, k):
                frame[bad[0]] = frame[bad[0]].copy()
                frame[bad[0]][bad[3]] = bad[4]
            ds.add_frame(frame)
        with kept_scheduling(), warnings.catch_warnings():  # SVT-AV1; the statistics of a NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            ds.save_episode()
    ds.finalize()
    return root


@functools.cache
def _bench_frames() -> dict:
    """What the demonstrator's camera records of world 0 before a fold: the frame's features, as
    `lerobot-fold-record-expert` writes them (RGB, depth in millimetres, calibration)."""
    from lerobot_fold.recording import DEPTH_MAX_M
    from lerobot_fold.sim.world import FoldWorld, WorldConfig

    world = FoldWorld(WorldConfig(seed=0, embodiment="human"))
    try:
        world.step(100)  # the cloth settles on the board
        rgb, depth = world.render(CAMERA, depth=True)
        K, T = world.intrinsics(), world.camera_in_base(CAMERA)
        T_base_board = world.in_base(world.board_pose)
    finally:
        world.close()
    return {
        "rgb": rgb,
        "depth_mm": np.clip(depth * 1000.0, 0, DEPTH_MAX_M * 1000.0).astype(np.uint16)[..., None],
        "intrinsics": np.array([K.fx, K.fy, K.cx, K.cy], np.float32),
        "extrinsics": np.concatenate([T.position, T.quat]).astype(np.float32),
        "K": K,
        "T_base_cam": T,
        "T_base_board": T_base_board,
    }


@functools.cache
def bench_recording(last: str = "unfolded", fold: str = "right_fold") -> Path:
    """A two-frame demonstration of ``fold`` of world 0: the garment before the fold, then (``last``)
    the garment as it was (``unfolded``: the fold never done), or the same with the right panel's
    place showing the table 5 cm below it (``right_panel_over``: the panel still turned over)."""
    import cv2
    from lerobot.datasets import LeRobotDataset

    from lerobot_fold.geometry.board import BoardGeometry, panel_corners
    from lerobot_fold.geometry.camera import project
    from lerobot_fold.recording import dataset_features

    shot = _bench_frames()
    depth = shot["depth_mm"].copy()
    if last == "right_panel_over":
        corners = shot["T_base_board"].transform(panel_corners(BoardGeometry(), "right", 0.0))
        quad = np.zeros(depth.shape[:2], np.uint8)
        cv2.fillConvexPoly(
            quad, np.round(project(corners, shot["K"], shot["T_base_cam"])).astype(np.int32), 1
        )
        depth[quad.astype(bool)] += 50
    root = Path(tempfile.mkdtemp(dir=_BASE)) / "dataset"
    features = dataset_features((CAMERA,), shot["rgb"].shape[1], shot["rgb"].shape[0], depth=True)
    ds = LeRobotDataset.create(
        REPO, 10, root=root, features=features, robot_type="fold_demonstrator", use_videos=True
    )
    for d in (shot["depth_mm"], depth):
        ds.add_frame(
            {
                "observation.state": np.zeros(13, np.float32),
                "action": np.zeros(7, np.float32),
                "task": TASK_DESCRIPTIONS[fold],
                f"observation.images.{CAMERA}": shot["rgb"],
                f"observation.depth.{CAMERA}": d,
                f"observation.intrinsics.{CAMERA}": shot["intrinsics"],
                f"observation.extrinsics.{CAMERA}": shot["extrinsics"],
            }
        )
    with kept_scheduling():
        ds.save_episode()
    ds.finalize()
    return root


def _check(root: Path, **kwargs):
    from lerobot_fold.learn.demo_check import require_completed_demonstration

    return require_completed_demonstration(REPO, root, **kwargs)


def _encode(root: Path, task: str | None = None):
    """`encode_dataset` of ``root`` into a new folder."""
    from lerobot_fold.stg.dataset_transform import EncodeOptions, encode_dataset

    out = Path(tempfile.mkdtemp(dir=_BASE)) / "encoded"
    return encode_dataset(REPO, root, out, options=EncodeOptions(task=task), progress=False)


CASES = {
    "mismatched": [
        (
            "train --task=left_fold on a right-fold demonstration",
            ("--task=left_fold", "right_fold", "episode 0"),
            lambda: DemoGraph.from_dataset(REPO, tiny_dataset(), 0, task="left_fold"),
        ),
        (
            "encode --task=mid_fold of a right-fold recording",
            ("--task=mid_fold", "right_fold", "episode 0"),
            lambda: _encode(tiny_dataset(encoded=False), task="mid_fold"),
        ),
        (
            "train --garment=shorts on a T-shirt demonstration",
            ("--garment=shorts", "records the tshirt", "episode 0", "--garment=tshirt"),
            lambda: DemoGraph.from_dataset(REPO, tiny_dataset(garment="tshirt"), 0, garment="shorts"),
        ),
        (
            "train on a demonstration at 30 fps",
            ("30 fps", "10 Hz", "--demo.root="),
            lambda: DemoGraph.from_dataset(REPO, tiny_dataset(fps=30), 0),
        ),
        (
            "encode a recording at 30 fps",
            ("30 fps", "10 Hz", "--dataset.fps=10"),
            lambda: _encode(tiny_dataset(encoded=False, fps=30)),
        ),
        (
            "train on NaN in observation.state",
            ("observation.state entry 7 (plate_y.pos)", "episode 1, frame 3", "nan"),
            lambda: DemoGraph.from_dataset(
                REPO, tiny_dataset(bad=("observation.state", 1, 3, 7, nan)), 1, task="right_fold"
            ),
        ),
        (
            "train on NaN in observation.stg.ee",
            ("observation.stg.ee entry 2 (plate_z.pos)", "episode 0, frame 4"),
            lambda: DemoGraph.from_dataset(REPO, tiny_dataset(bad=("observation.stg.ee", 0, 4, 2, nan)), 0),
        ),
        (
            "encode inf in action",
            ("action entry 1 (delta_y.vel)", "episode 1, frame 2", "inf"),
            lambda: _encode(tiny_dataset(encoded=False, bad=("action", 1, 2, 1, inf))),
        ),
        (
            "read_local_frames(finite=True) NaN intrinsics",
            (f"observation.intrinsics.{CAMERA} entry 0 ({CAMERA}.fx)", "episode 0, frame 0"),
            lambda: read_local_frames(
                REPO,
                tiny_dataset(encoded=False, bad=(f"observation.intrinsics.{CAMERA}", 0, 0, 0, nan)),
                finite=True,
            ),
        ),
        (
            "check_local_dataset(finite=True) -inf extrinsics",
            (f"observation.extrinsics.{CAMERA} entry 3 ({CAMERA}.qw)", "episode 1, frame 5", "-inf"),
            lambda: check_local_dataset(
                tiny_dataset(encoded=False, bad=(f"observation.extrinsics.{CAMERA}", 1, 5, 3, -inf)),
                finite=True,
            ),
        ),
    ],
    "failed demonstrations": [
        (
            "a demonstration whose fold was never done",
            ("did not complete the right_fold", "classifier", "wrong state", "--demo.check=false"),
            lambda: _check(bench_recording("unfolded")),
        ),
        (
            "a demonstration ending with its panel turned over",
            ("cannot be judged", "['right']", "laid open", "--demo.check=false"),
            lambda: _check(bench_recording("right_panel_over")),
        ),
        (
            "recorded sub-process flags: pushing unsolved",
            ("did not complete the right_fold", "['pushing']", "last frame (5)"),
            lambda: _check(tiny_dataset(encoded=False, solved=("approaching", "lifting", "rotating"))),
        ),
        (
            "a recording without depth",
            ("cannot be checked by the clothing-state classifier", "no camera with depth"),
            lambda: _check(tiny_dataset(encoded=False, solved=PHASES)),
        ),
        (
            "a demonstration of another fold",
            ("--task=left_fold", "right_fold"),
            lambda: _check(bench_recording("unfolded"), task="left_fold"),
        ),
    ],
}


ROWS = [(cls, name, culprit, call) for cls, cases in CASES.items() for name, culprit, call in cases]


@pytest.mark.parametrize(("cls", "name", "culprit", "call"), ROWS, ids=[f"{r[0]}: {r[1]}" for r in ROWS])
def test_an_input_made_for_something_else_is_refused_naming_it(cls, name, culprit, call):
    with pytest.raises(ValueError) as raised:
        call()
    for part in culprit:
        assert part in str(raised.value), str(raised.value)


def test_the_inputs_that_fit_are_taken():
    demo = DemoGraph.from_dataset(REPO, tiny_dataset(), 1)
    assert demo.task == "right_fold" and len(demo) == FRAMES and np.all(np.isfinite(demo.ee))
    assert DemoGraph.from_dataset(REPO, tiny_dataset(), 0, task="right_fold").task == "right_fold"
    # a task string naming no garment is not checked; one naming the garment asked for is taken
    assert DemoGraph.from_dataset(REPO, tiny_dataset(), 0, garment="shorts").task == "right_fold"
    assert len(DemoGraph.from_dataset(REPO, tiny_dataset(garment="shorts"), 0, garment="shorts")) == FRAMES
    assert check_local_dataset(tiny_dataset(), finite=True)["fps"] == 10
    assert read_local_frames(REPO, tiny_dataset(), finite=True).columns["action"].shape == (
        EPISODES * FRAMES,
        7,
    )


def test_nan_frames_are_read_where_finite_is_not_asked():
    """A rollouts dataset keeps its crashed rollouts' NaN costs: a plain read gives them back."""
    root = tiny_dataset(bad=("observation.state", 1, 3, 7, nan))
    state = read_local_frames(REPO, root).columns["observation.state"]
    assert np.isnan(state[FRAMES + 3, 7]) and np.isnan(state).sum() == 1


def test_a_refused_encoding_writes_nothing_and_leaves_the_input_untouched(tmp_path):
    from lerobot_fold.stg.dataset_transform import EncodeOptions, encode_dataset

    for root, options in (
        (tiny_dataset(encoded=False, fps=30), EncodeOptions()),
        (tiny_dataset(encoded=False), EncodeOptions(task="left_fold")),
        (tiny_dataset(encoded=False, bad=("action", 1, 2, 1, inf)), EncodeOptions()),
    ):
        before = sorted((p.relative_to(root), p.stat().st_mtime_ns) for p in root.rglob("*"))
        with pytest.raises(ValueError):
            encode_dataset(REPO, root, tmp_path / "encoded", options=options, progress=False)
        assert not (tmp_path / "encoded").exists() and list(tmp_path.iterdir()) == []
        assert sorted((p.relative_to(root), p.stat().st_mtime_ns) for p in root.rglob("*")) == before


def test_a_policy_of_another_fold_is_refused_by_its_encoder_step():
    import torch
    from lerobot.processor import TransitionKey

    from lerobot_policy_stg_pilqr.processor_stg_pilqr import StgEncoderProcessorStep

    step = StgEncoderProcessorStep(task="left_fold")
    obs = {"observation.stg.state": torch.zeros(1, 21)}

    def run(task):
        return step({TransitionKey.OBSERVATION: obs, TransitionKey.COMPLEMENTARY_DATA: {"task": [task]}})

    assert "observation.pilqr_state" in run(TASK_DESCRIPTIONS["left_fold"])[TransitionKey.OBSERVATION]
    assert "observation.pilqr_state" in run("fold the shirt")[TransitionKey.OBSERVATION]  # names no fold
    with pytest.raises(ValueError, match="learned the left_fold.*asks for the right_fold"):
        run(TASK_DESCRIPTIONS["right_fold"])


def test_a_policy_on_another_garment_or_frame_size_is_named_once(caplog):
    """Table I scores the T-shirt's policies on the shorts on purpose: named in a warning, not refused;
    so are frames of another size than the policy learned from (the graph rescales, the thresholds do
    not)."""
    import torch
    from lerobot.processor import TransitionKey

    from lerobot_policy_stg_pilqr.processor_stg_pilqr import StgEncoderProcessorStep

    step = StgEncoderProcessorStep(task="mid_fold", garment="tshirt", image_size=(240, 320))
    obs = {"observation.stg.state": torch.zeros(1, 21)}

    def run(task):
        return step({TransitionKey.OBSERVATION: obs, TransitionKey.COMPLEMENTARY_DATA: {"task": [task]}})

    with caplog.at_level("WARNING"):
        run(task_description("mid_fold", "tshirt"))
        run("mid fold")  # names no garment
        assert not caplog.records
        for _ in range(3):
            run(task_description("mid_fold", "shorts"))
        step._check_image_size((240, 320))
        assert len(caplog.records) == 1 and "of the tshirt; the episode folds the shorts" in caplog.text
        step._check_image_size((480, 640))
        step._check_image_size((480, 640))
    assert len(caplog.records) == 2 and "learned from 240 x 320" in caplog.records[1].getMessage()
    assert "gets 480 x 640" in caplog.records[1].getMessage()
    assert StgEncoderProcessorStep(garment="shorts").get_config()["garment"] == "shorts"


def test_the_simulated_recorders_name_the_garment_and_the_folds_still_read():
    from lerobot_fold.sim.env import FoldEnv
    from lerobot_fold.stg.dataset_transform import fold_named, garment_named

    text = FoldEnv(task="mid_fold", garment="shorts").task_description
    assert text == "Fold the bottom of the shorts up over the middle with the folding board."
    for fold in TASK_DESCRIPTIONS:
        for garment, said in (("tshirt", "tshirt"), ("shorts", "shorts"), (None, None)):
            assert (
                fold_named(task_description(fold, garment)),
                garment_named(task_description(fold, garment)),
            ) == (
                fold,
                said,
            )
    assert (fold_named("left fold of the T-shirt"), garment_named("left fold of the T-shirt")) == (
        "left_fold",
        "tshirt",
    )
    assert garment_named("the shorts, then the T-shirt") is None  # two garments: neither is checked


def test_lerobot_eval_of_a_policy_in_another_folds_env_stops_naming_both(tmp_path):
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    cmd = [
        str(Path(sys.executable).parent / "lerobot-eval"),
        f"--policy.path={root / 'policies/pretrained/refined_stg/left_fold'}",
        "--env.type=fold",
        "--env.task=right_fold",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        "--policy.device=cpu",
        f"--output_dir={tmp_path / 'eval'}",
    ]
    res = subprocess.run(
        cmd, capture_output=True, text=True, timeout=300, env={**os.environ, "HF_HUB_OFFLINE": "1"}
    )
    assert (
        res.returncode != 0
        and "learned the left_fold" in res.stderr
        and "asks for the right_fold" in res.stderr
    )


def _train_config(root: Path, out: Path, **demo):
    from lerobot_policy_stg_pilqr.train_config import DemoArgs, FoldTrainConfig

    return FoldTrainConfig(task="right_fold", demo=DemoArgs(repo_id=REPO, root=root, **demo), output_dir=out)


def test_lerobot_fold_train_refuses_a_recorded_demonstration_that_did_not_fold(tmp_path):
    from lerobot_policy_stg_pilqr.train import encoded_demonstration

    failed = tiny_dataset(encoded=False, solved=("approaching", "lifting", "rotating"))
    with pytest.raises(
        ValueError, match=r"did not complete the right_fold.*\['pushing'\].*--demo.check=false"
    ):
        encoded_demonstration(_train_config(failed, tmp_path / "out"))
    assert not (tmp_path / "out").exists()  # refused before anything is encoded
    # --demo.check=false: on to the encoding, which refuses this recording for having no depth
    with pytest.raises(ValueError, match="no camera with depth.*the graph needs RGB-D"):
        encoded_demonstration(_train_config(failed, tmp_path / "out", check=False))


def test_a_recorded_demonstration_that_cannot_be_judged_is_named_and_learned_from(tmp_path, caplog):
    from lerobot_policy_stg_pilqr.train import check_recorded_demonstration

    with caplog.at_level("WARNING"):
        check_recorded_demonstration(_train_config(tiny_dataset(encoded=False, solved=PHASES), tmp_path))
    assert "not judged before learning" in caplog.text and "no camera with depth" in caplog.text
