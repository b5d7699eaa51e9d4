"""The TCN baseline's PILQR task (`lerobot_fold.learn.tcn_task`): its per-step loss, the LQR step's
fitted model, the video frame each step imitates, and a real `lerobot-fold-train --cost=tcn` run."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lerobot_fold.baselines.tcn import ALPHA, BETA, GAMMA
from lerobot_fold.learn.imitation import imitated_frames
from lerobot_fold.learn.tcn_task import PLATE_ENTRIES, TcnCost, TcnCostWeights

BIN = Path(sys.executable).parent


def test_the_step_cost_is_the_papers_reward_negated_and_weighted_plus_the_action_term():
    z_demo = np.zeros((3, 32))
    z = np.zeros(32)
    z[0] = 0.1
    u = np.full(7, 0.02)
    cost = TcnCost(z_demo, "left_fold", TcnCostWeights(tcn=10.0, action=2.0))
    want = 10.0 * (ALPHA * 0.01 + BETA * np.sqrt(GAMMA + 0.01)) + 0.5 * 2.0 * 7 * 0.02**2
    assert cost.embedding_loss(1, z, u) == pytest.approx(want, rel=1e-12)
    assert cost.step_cost(1, {"tcn_embedding": z_demo[1]}, np.zeros(7)) == pytest.approx(
        10.0 * BETA * np.sqrt(GAMMA), rel=1e-12
    )
    assert cost.horizon == 3 and cost.task == "left_fold"


def test_the_lqr_model_recovers_a_quadratic_in_the_plate_pose_and_keeps_the_known_action_term():
    rng = np.random.default_rng(0)
    N, T = 10, 6
    X, U = rng.normal(size=(N, T, 21)), 0.1 * rng.normal(size=(N, T, 7))
    x_plate, q_w = PLATE_ENTRIES[0].start, PLATE_ENTRIES[1].start
    costs = 1.5 * (X[..., x_plate] - 0.2) ** 2 + 0.5 * X[..., q_w] ** 2 + 0.5 * 3.0 * np.sum(U**2, axis=-1)
    model = TcnCost(np.zeros((T, 32)), "left_fold", TcnCostWeights(tcn=1.0, action=3.0), ridge=1e-9).model(
        X, U, costs
    )
    np.testing.assert_allclose(model.evaluate(X, U), costs, atol=1e-5)
    np.testing.assert_allclose(model.C[:, 21:, 21:], np.broadcast_to(3.0 * np.eye(7), (T, 7, 7)))
    assert model.C[0, x_plate, x_plate] == pytest.approx(3.0, rel=1e-4)
    joint = 3  # the joint angles are not in the model: no curvature, no slope
    assert model.C[0, joint, joint] == 0.0 and model.c[0, joint] == 0.0
    # a cost the pose does not explain (a constant) leaves the pose model flat: nothing spurious to follow
    flat = TcnCost(np.zeros((T, 32)), "left_fold", TcnCostWeights(tcn=1.0, action=0.0)).model(
        X, U, np.full((N, T), 2.0)
    )
    np.testing.assert_allclose(flat.evaluate(X, U), 2.0, atol=1e-4)
    np.testing.assert_allclose(flat.C[:, x_plate, x_plate], 0.0, atol=1e-5)  # the PSD floor only


def test_each_step_imitates_the_video_frame_of_its_time_and_the_lead_out_spreads_the_rest():
    measured = np.array([0, 1, 1, 1, 1, 1, 0, 0, 0, 0], bool)  # last sighting: frame 5 of 10
    np.testing.assert_array_equal(imitated_frames(measured, 10), np.arange(10))
    frames = imitated_frames(measured, 8)  # 2 lead-out steps for the video's 4 frames after the sighting
    np.testing.assert_array_equal(frames, [0, 1, 2, 3, 4, 5, 7, 9])
    long = imitated_frames(measured, 14)
    assert long[-1] == 9 and np.all(np.diff(long) >= 0) and len(long) == 14
    with pytest.raises(ValueError, match="last sighting"):
        imitated_frames(measured, 5)


def test_the_tcn_transform_costs_the_frame_before_the_action():
    import torch
    from tensordict import TensorDict

    from lerobot_fold.baselines.tcn import TCN, TCNConfig
    from lerobot_fold.learn.robot_graph import StepCostReward
    from lerobot_fold.learn.tcn_task import TcnEmbedding

    rng = np.random.default_rng(1)
    cost = TcnCost(rng.normal(size=(5, 8)), "left_fold", TcnCostWeights())
    embedding, reward = TcnEmbedding(TCN(TCNConfig(embedding_dim=8))), StepCostReward(cost)
    embedding._embed = lambda td: td.set("tcn_embedding", torch.zeros(8))  # no camera here
    z, u = rng.normal(size=8), 0.01 * rng.normal(size=7)
    before = TensorDict(
        {"tcn_embedding": torch.tensor(z), "frame_index": torch.tensor([2]), "action": torch.tensor(u)},
        batch_size=[],
    )
    after = reward._step(
        before, embedding._step(before, TensorDict({"reward": torch.zeros(1)}, batch_size=[]))
    )
    assert float(after["reward"]) == pytest.approx(-cost.embedding_loss(2, z, u), rel=1e-6)
    assert float(after["tcn_embedding"].abs().sum()) == 0  # the next frame was embedded
    crashed = embedding._step(before, TensorDict({"reward": torch.tensor([float("nan")])}, batch_size=[]))
    assert torch.equal(crashed["tcn_embedding"], before["tcn_embedding"])  # the last frame's, repeated


def test_the_video_is_embedded_frame_by_frame_from_its_rgb_camera_and_its_depth_stream_is_left_out(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from lerobot_fold.baselines.tcn import TCN, TCNConfig, embed
    from lerobot_fold.baselines.tcn_data import tcn_frame
    from lerobot_fold.learn.tcn_task import demonstration_embeddings

    shape = (24, 32)
    features = {
        "action": {"dtype": "float32", "shape": (7,), "names": None},
        "observation.images.demo": {
            "dtype": "image",
            "shape": (*shape, 3),
            "names": ["height", "width", "channels"],
        },
        "observation.images.demo_depth": {
            "dtype": "image",
            "shape": (*shape, 1),
            "names": ["height", "width", "channels"],
        },
    }
    ds = LeRobotDataset.create(
        "local/tcn_video", 10, root=tmp_path / "video", features=features, use_videos=False
    )
    rng = np.random.default_rng(0)
    videos = [rng.integers(0, 255, (n, *shape, 3), dtype=np.uint8) for n in (4, 3)]
    for video in videos:
        for rgb in video:
            ds.add_frame(
                {
                    "action": np.zeros(7, np.float32),
                    "task": "fold",
                    "observation.images.demo": rgb,
                    "observation.images.demo_depth": rng.integers(0, 9000, (*shape, 1), dtype=np.uint16),
                }
            )
        ds.save_episode()
    ds.finalize()
    model = TCN(TCNConfig(image_height=16, image_width=24)).eval()
    z = demonstration_embeddings(model, "local/tcn_video", tmp_path / "video", episode=1)
    want = embed(model, np.stack([tcn_frame(rgb, 16, 24) for rgb in videos[1]]))
    assert z.shape == (3, model.config.embedding_dim)
    np.testing.assert_allclose(z, want, atol=1e-5)  # episode 1's frames, in order, from the RGB camera
    with pytest.raises(ValueError, match="2 episode"):
        demonstration_embeddings(model, "local/tcn_video", tmp_path / "video", episode=2)


def test_cost_tcn_without_shipped_weights_names_how_to_make_them(tmp_path, monkeypatch):
    from lerobot_fold.baselines import tcn
    from lerobot_fold.baselines.tcn import shipped_tcn

    assert shipped_tcn("mid_fold") == tcn.SHIPPED_WEIGHTS / "mid_fold"  # every fold's ships
    (tmp_path / "weights" / "left_fold").mkdir(parents=True)  # only the left fold's weights ship here
    (tmp_path / "weights" / "left_fold" / "model.safetensors").write_bytes(b"")
    monkeypatch.setattr(tcn, "SHIPPED_WEIGHTS", tmp_path / "weights")
    with pytest.raises(FileNotFoundError, match="lerobot-fold-tcn record --task=mid_fold") as error:
        shipped_tcn("mid_fold")
    assert "shipped: ['left_fold']" in str(error.value)
    assert "--tcn_model=<folder>" in str(error.value)  # the flag lerobot-fold-train takes
    res = subprocess.run(
        [str(BIN / "lerobot-fold-train"), "--cost=graph", f"--tcn_model={tmp_path}"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode != 0 and "--tcn_model belongs to --cost=tcn" in res.stderr


@pytest.mark.slow
def test_lerobot_fold_train_tcn_cost_learns_a_policy_that_reads_pixels(tmp_path):
    """--cost=tcn end to end: the scripted demonstrator's video embedded by a TCN, one iteration of three
    rollouts costed on the robot camera's frames, an stg_pilqr policy folder."""
    import torch

    from lerobot_fold.baselines.tcn import TCN, save_tcn

    torch.manual_seed(0)
    weights = save_tcn(TCN(), tmp_path / "tcn")
    out = tmp_path / "train"
    res = subprocess.run(
        [
            str(BIN / "lerobot-fold-train"),
            "--task=left_fold",
            "--cost=tcn",
            f"--tcn_model={weights}",
            "--horizon=6",
            "--iterations=1",
            "--rollouts_per_iteration=3",
            "--num_envs=1",
            "--parallel=false",
            "--rollouts.video=false",
            f"--output_dir={out}",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((out / "train_summary.json").read_text())
    assert summary["cost"] == "tcn" and summary["rollouts_used"] == 3 and summary["horizon"] == 6
    assert summary["tcn_model"] == str(weights)
    cost = summary["mean_cost_per_iteration"][0]
    assert np.isfinite(cost) and cost > 0
    config = json.loads((out / "pretrained_model" / "config.json").read_text())
    assert (config["graph_source"], config["cost"], config["horizon"]) == ("perception", "tcn", 6)
