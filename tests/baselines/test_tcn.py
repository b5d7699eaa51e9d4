"""The TCN baseline: spatial softmax, the paper's reward, time-contrastive triplets, and a network that
learns to align two viewpoints of a motion in time."""

import numpy as np
import pytest
import torch

from lerobot_fold.baselines.tcn import (
    TCN,
    TCNConfig,
    TCNTrainConfig,
    alignment_error,
    embed,
    phase_error,
    sample_triplets,
    spatial_softmax,
    tcn_reward,
    train_tcn,
)


def test_spatial_softmax_finds_each_channels_peak():
    f = torch.zeros(1, 2, 5, 9)
    f[0, 0, 1, 6] = 60.0  # row 1 of 5 -> y = -0.5; column 6 of 9 -> x = 0.5
    f[0, 1, 4, 0] = 60.0  # the bottom-left corner
    np.testing.assert_allclose(spatial_softmax(f).numpy()[0], [0.5, -0.5, -1.0, 1.0], atol=1e-6)
    assert spatial_softmax(torch.zeros(1, 1, 4, 4)).abs().max() < 1e-6  # flat: the centre


def test_the_reward_is_the_papers():
    z_e, z_r = np.zeros((2, 32)), np.zeros((2, 32))
    z_r[0, 0] = 1.0  # ||d||^2 = 1
    expected = [-0.8 - 0.001 * np.sqrt(1 + 1e-5), -0.001 * np.sqrt(1e-5)]
    np.testing.assert_allclose(tcn_reward(z_e, z_r), expected, rtol=1e-12)
    np.testing.assert_allclose(
        tcn_reward(torch.as_tensor(z_e), torch.as_tensor(z_r)).numpy(), expected, rtol=1e-12
    )


def test_triplets_pair_two_views_of_an_instant_against_another_time():
    t, v = np.meshgrid(np.arange(40), np.arange(2), indexing="ij")
    video = np.broadcast_to((2 * t + v).astype(np.uint8)[:, :, None, None, None], (40, 2, 3, 4, 4)).copy()
    a, p, n = sample_triplets([video], 200, 5, np.random.default_rng(0))
    ta, va = a[:, 0, 0, 0] // 2, a[:, 0, 0, 0] % 2
    tp, vp = p[:, 0, 0, 0] // 2, p[:, 0, 0, 0] % 2
    tn, vn = n[:, 0, 0, 0] // 2, n[:, 0, 0, 0] % 2
    assert (ta == tp).all() and (va != vp).all()
    assert (np.abs(ta.astype(int) - tn) >= 5).all() and (vn == va).all()
    with pytest.raises(ValueError, match="two views"):
        sample_triplets([video[:, :1]], 4, 5, np.random.default_rng(0))


def _two_views_of_a_moving_blob(n: int, seed: int) -> np.ndarray:
    """[n, 2, 3, 24, 32]: a square crossing the image; view 1 mirrored, recoloured, on another background."""
    rng = np.random.default_rng(seed)
    out = np.zeros((n, 2, 3, 24, 32), np.uint8)
    out[:, 1] = 60
    for i in range(n):
        x = int(round(2 + 24 * i / (n - 1))) + int(rng.integers(-1, 2))
        y = 8 + int(rng.integers(-1, 2))
        out[i, 0, 0, y : y + 8, x : x + 6] = 255
        out[i, 1, 2, y : y + 8, 32 - x - 6 : 32 - x] = 255
    return out


@pytest.fixture
def one_thread():
    """One intra-op thread: this small network's steps cost 50x more when two test workers' thread pools
    share two cores (measured 2026-12-18: 262 s against 5.7 s)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_the_phase_error_is_zero_when_aligned_two_thirds_for_a_reversed_clock_and_names_a_short_side():
    demo, execution = np.linspace(0, 1, 5), np.linspace(0, 1, 3)
    assert phase_error(np.abs(demo[:, None] - execution[None])) == 0.0  # every frame finds its own time
    assert phase_error(np.abs(demo[::-1, None] - execution[None])) == pytest.approx(
        2 / 3
    )  # |1 - 2s|, s = 0, 1/2, 1
    z_demo, z_exec = demo[:, None] * np.ones(4), execution[:, None] * np.ones(4)
    assert alignment_error(z_demo, z_exec) == 0.0 and alignment_error(z_demo[::-1], z_exec) == pytest.approx(
        2 / 3
    )
    with pytest.raises(ValueError, match="demonstration 1, execution 3"):
        phase_error(np.zeros((1, 3)))


def test_a_trained_tcn_aligns_another_view_in_time(one_thread):
    videos = [_two_views_of_a_moving_blob(30, s) for s in range(4)]
    config = TCNConfig(trunk_channels=(8, 16), head_channels=(16, 8), image_height=24, image_width=32)
    torch.manual_seed(0)
    untrained = TCN(config)
    demo, execution = videos[0][:, 0], videos[1][:, 1]  # one viewpoint against the other, other episodes
    before = alignment_error(embed(untrained, demo), embed(untrained, execution))
    model, losses = train_tcn(
        videos, TCNTrainConfig(steps=150, batch=16, min_gap=4, lr=3e-3), TCN(config), progress=False
    )
    after = alignment_error(embed(model, demo), embed(model, execution))
    assert np.mean(losses[-20:]) < 0.5 * np.mean(losses[:20]), (losses[:5], losses[-5:])
    assert after < 0.08 and after < 0.5 * before, (before, after)


@pytest.mark.slow
def test_lerobot_fold_tcn_records_trains_and_evaluates(tmp_path):
    """Two-view episodes recorded as LeRobot datasets, the network trained on them and its alignment of
    the robot's executions with the demonstration reported beside the untrained network's."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    tcn = Path(sys.executable).parent / "lerobot-fold-tcn"
    root, out = tmp_path / "tcn", tmp_path / "weights"
    for cmd in (
        ["record", f"--root={root}", "--episodes=2", "--image_width=64", "--image_height=48"],
        [
            "train",
            f"--root={root}",
            f"--output_dir={out}",
            "--steps=30",
            "--batch=8",
            "--image_height=48",
            "--image_width=64",
        ],
        ["eval", f"--root={root}", f"--weights={out}"],
    ):
        res = subprocess.run([str(tcn), *cmd], capture_output=True, text=True, timeout=1200)
        assert res.returncode == 0, res.stderr[-3000:]
    assert json.loads((root / "recorded.json").read_text()) == {
        "demonstrations": str(root / "demonstrations"),
        "executions": str(root / "executions"),
    }
    train = json.loads((out / "train.json").read_text())
    assert (
        train["episodes"] == {"demonstrations": 2, "executions": 2} and (out / "model.safetensors").exists()
    )
    report = json.loads((out / "eval.json").read_text())
    assert report["executions"] == 2 and 0.0 <= report["alignment_error_trained"] <= 1.0
    assert len(report["per_execution"]["untrained"]) == 2
    assert 0.0 <= report["alignment_error_other_embodiment_same_camera"] <= 1.0
    assert 0.0 <= report["alignment_error_same_embodiment_other_camera"] <= 1.0
    losses = report["episode_loss_mean"]
    assert losses["execution"] > 0 and losses["hold_first_frame"] > 0
    missing = subprocess.run(
        [str(tcn), "eval", f"--root={root}", f"--weights={tmp_path / 'none'}"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert missing.returncode != 0 and "holds no TCN" in missing.stderr
