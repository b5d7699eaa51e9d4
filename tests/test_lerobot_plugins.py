"""The LeRobot plugins: discovered by the real CLIs, recording to a v3 dataset, replay, lerobot-eval."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PY = sys.executable
BIN = Path(sys.executable).parent


def _run(code: str, timeout: int = 300) -> str:
    out = subprocess.run([PY, "-c", code], capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def test_plugins_are_discovered_by_lerobot():
    out = _run(
        "from lerobot.utils.import_utils import register_third_party_plugins\n"
        "register_third_party_plugins()\n"
        "from lerobot.envs.configs import EnvConfig\n"
        "from lerobot.configs.policies import PreTrainedConfig\n"
        "print(sorted(EnvConfig.get_known_choices()), sorted(PreTrainedConfig.get_known_choices()))\n"
    )
    assert "'fold'" in out and "'fold_replay'" in out


def test_wrong_env_values_name_the_field():
    from lerobot_env_fold import FoldEnvConfig

    for kwargs, field in ((dict(task="diagonal_fold"), "--env.task"), (dict(garment="sock"), "--env.garment"),
                          (dict(camera="ceiling"), "--env.camera"), (dict(fps=30), "--env.fps")):
        with pytest.raises(ValueError, match=field):
            FoldEnvConfig(**kwargs)


def test_lerobot_eval_rejects_an_unknown_task_by_name(tmp_path):
    out = subprocess.run([str(BIN / "lerobot-eval"), "--env.type=fold", "--env.task=diagonal_fold",
                          "--policy.type=fold_replay", f"--output_dir={tmp_path / 'x'}"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode != 0
    assert "--env.task='diagonal_fold' is not one of left_fold, right_fold, mid_fold" in out.stderr + out.stdout


def test_mean_action_per_step_averages_over_episodes_reaching_it():
    from lerobot_policy_fold_replay.make_replay import mean_actions_per_step

    ep = np.array([0, 0, 0, 1, 1])
    fr = np.array([0, 1, 2, 0, 1])
    a = np.array([[1.0] * 7, [2.0] * 7, [3.0] * 7, [3.0] * 7, [4.0] * 7])
    mean, counts = mean_actions_per_step(ep, fr, a)
    assert np.allclose(mean[:, 0], [2.0, 3.0, 3.0]) and np.array_equal(counts, [2, 2, 1])
    with pytest.raises(ValueError, match="NaN"):
        mean_actions_per_step(ep, fr, np.where(a > 3.5, np.nan, a))


def test_replay_policy_sends_its_actions_then_holds():
    import torch
    from lerobot_policy_fold_replay import FoldReplayConfig, FoldReplayPolicy

    actions = torch.arange(3 * 7, dtype=torch.float32).view(3, 7)
    policy = FoldReplayPolicy.from_actions(FoldReplayConfig(horizon=3), actions, torch.ones(3))
    batch = {"observation.state": torch.zeros(2, 13)}
    sent = [policy.select_action(batch) for _ in range(4)]
    assert sent[0].shape == (2, 7) and torch.equal(sent[1][1], actions[1])
    assert torch.count_nonzero(sent[3]) == 0
    policy.reset()
    assert torch.equal(policy.select_action(batch)[0], actions[0])


@pytest.mark.slow
def test_record_replay_and_lerobot_eval_end_to_end(tmp_path):
    from lerobot_fold.recording import RecordingSpec, record_expert_dataset

    root = tmp_path / "fold_exec"
    record_expert_dataset(RecordingSpec(repo_id="local/fold_exec", root=root, task="left_fold", episodes=2))
    # A fresh process loads it: 7-D actions, decodable RGB, depth, intrinsics, two episodes.
    out = _run(
        "from lerobot.datasets import LeRobotDataset\n"
        f"ds = LeRobotDataset('local/fold_exec', root={str(root)!r}, video_backend='pyav')\n"
        "f = ds[5]\n"
        "print(ds.num_episodes, tuple(f['action'].shape), tuple(f['observation.images.workspace'].shape),"
        " tuple(f['observation.depth.workspace'].shape), round(float(f['observation.intrinsics.workspace'][0]), 1),"
        " float(f['observation.images.workspace'].std()) > 0.05)\n"
    )
    assert out.split() == ["2", "(7,)", "(3,", "240,", "320)", "(1,", "240,", "320)", "230.5", "True"]
    policy_dir = tmp_path / "replay"
    subprocess.run([str(BIN / "lerobot-fold-replay"), "--dataset.repo_id=local/fold_exec",
                    f"--dataset.root={root}", f"--output_dir={policy_dir}"], check=True, timeout=300)
    assert (policy_dir / "config.json").exists() and (policy_dir / "model.safetensors").exists()
    eval_dir = tmp_path / "eval"
    res = subprocess.run([str(BIN / "lerobot-eval"), f"--policy.path={policy_dir}", "--env.type=fold",
                          "--env.task=left_fold", "--eval.n_episodes=2", "--eval.batch_size=2", "--seed=0",
                          "--policy.device=cpu", f"--output_dir={eval_dir}"],
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    info = json.loads((eval_dir / "eval_info.json").read_text())
    assert info["overall"]["pc_success"] >= 50.0
    assert list((eval_dir / "videos").rglob("*.mp4"))
