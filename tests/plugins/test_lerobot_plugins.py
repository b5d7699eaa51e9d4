"""The LeRobot plugins: discovered by the real CLIs, recording to a v3 dataset, replay, lerobot-eval."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PY = sys.executable
BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]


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
        "from lerobot.robots import RobotConfig\n"
        "from lerobot.teleoperators.config import TeleoperatorConfig\n"
        "print(sorted(EnvConfig.get_known_choices()), sorted(PreTrainedConfig.get_known_choices()),"
        " sorted(RobotConfig.get_known_choices()), sorted(TeleoperatorConfig.get_known_choices()))\n"
    )
    for name in (
        "'fold'",
        "'fold_replay'",
        "'stg_pilqr'",
        "'ur5'",
        "'ur5_sim'",
        "'fold_demonstrator'",
        "'fold_expert'",
    ):
        assert name in out, name


def test_wrong_env_values_name_the_field():
    from lerobot_env_fold import FoldEnvConfig

    for kwargs, field in (
        (dict(task="diagonal_fold"), "--env.task"),
        (dict(garment="sock"), "--env.garment"),
        (dict(camera="ceiling"), "--env.camera"),
        (dict(fps=30), "--env.fps"),
        (dict(graph_state="pixels"), "--env.graph_state"),
    ):
        with pytest.raises(ValueError, match=field):
            FoldEnvConfig(**kwargs)


def test_lerobot_eval_rejects_an_unknown_task_by_name(tmp_path):
    out = subprocess.run(
        [
            str(BIN / "lerobot-eval"),
            "--env.type=fold",
            "--env.task=diagonal_fold",
            "--policy.type=fold_replay",
            f"--output_dir={tmp_path / 'x'}",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode != 0
    assert (
        "--env.task='diagonal_fold' is not one of left_fold, right_fold, mid_fold" in out.stderr + out.stdout
    )


def test_lerobot_record_rejects_an_unknown_task_by_name(tmp_path):
    out = subprocess.run(
        [
            str(BIN / "lerobot-record"),
            "--robot.type=ur5_sim",
            "--robot.task=diagonal_fold",
            "--teleop.type=fold_expert",
            "--dataset.repo_id=local/x",
            f"--dataset.root={tmp_path / 'x'}",
            "--dataset.single_task=x",
            "--dataset.push_to_hub=false",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode != 0
    assert (
        "--robot.task='diagonal_fold' is not one of left_fold, right_fold, mid_fold"
        in out.stderr + out.stdout
    )


def test_mean_action_per_step_averages_over_episodes_reaching_it():
    from lerobot_fold.utils.replay import mean_actions_per_step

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


RECORD = [
    "--dataset.push_to_hub=false",
    "--dataset.fps=10",
    "--dataset.episode_time_s=40",
    "--dataset.reset_time_s=0",
    "--play_sounds=false",
]


def _default_sigint() -> None:
    """In the child before exec: Ctrl-C does what it does in a terminal, whatever the test process
    inherited."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _lerobot_record(root, episodes, log=subprocess.PIPE, extra=()):
    cmd = [
        str(BIN / "lerobot-record"),
        "--robot.type=ur5_sim",
        "--teleop.type=fold_expert",
        "--dataset.repo_id=local/fold_exec",
        f"--dataset.root={root}",
        "--dataset.single_task=left fold",
        f"--dataset.num_episodes={episodes}",
        *RECORD,
        *extra,
    ]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=log, text=True, preexec_fn=_default_sigint)


@pytest.fixture(scope="session")
def recorded_executions(build_once):
    """4 left-fold executions recorded by lerobot-record (ur5_sim, unmoved world, depth on), once per test
    run."""

    def record(root):
        rec = _lerobot_record(root, 4, extra=("--robot.randomize=false",))
        _, err = rec.communicate(timeout=900)
        assert rec.returncode == 0, err[-3000:]

    return build_once("left_fold_executions", record)


@pytest.mark.slow
def test_lerobot_record_then_replay_then_lerobot_eval(recorded_executions, tmp_path):
    """Recorded in the unmoved world and replayed there, the executions fold again. (On the paper's
    protocol, the board put down anew per seed, open-loop replay folds 3/8 left, 0/8 right and 6/8 mid on
    seeds 1000-1007: benchmarks/protocol_baselines.py, docs/benchmarks.md.)"""
    root = recorded_executions
    # A fresh process loads it: 7-D actions, decodable RGB, depth, the episode count; the state is what
    # the env sends, the 13 proprioceptive entries then the camera's calibration (fx first, T_base_cam).
    out = _run(
        "from lerobot.datasets import LeRobotDataset\n"
        "from lerobot_fold.geometry.layout import robot_state_names\n"
        f"ds = LeRobotDataset('local/fold_exec', root={str(root)!r}, video_backend='pyav')\n"
        "f = ds[5]\n"
        "print(ds.num_episodes, tuple(f['action'].shape), tuple(f['observation.images.workspace'].shape),"
        " tuple(f['observation.images.workspace_depth'].shape),"
        " ds.features['observation.state']['names'] == list(robot_state_names(['workspace'])),"
        " tuple(f['observation.state'].shape),"
        " round(float(f['observation.state'][13]), 1),"
        " tuple(f['observation.state'][17:24].shape),"
        " float(f['observation.images.workspace'].std()) > 0.05)\n"
    )
    assert out.split() == [
        "4",
        "(7,)",
        "(3,",
        "240,",
        "320)",
        "(1,",
        "240,",
        "320)",
        "True",
        "(24,)",
        "230.5",
        "(7,)",
        "True",
    ]
    policy_dir = tmp_path / "replay"
    subprocess.run(
        [
            str(BIN / "lerobot-fold-replay"),
            "--dataset.repo_id=local/fold_exec",
            f"--dataset.root={root}",
            f"--output_dir={policy_dir}",
        ],
        check=True,
        timeout=300,
    )
    assert (policy_dir / "config.json").exists() and (policy_dir / "model.safetensors").exists()
    eval_dir = tmp_path / "eval"
    res = subprocess.run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={policy_dir}",
            "--env.type=fold",
            "--env.task=left_fold",
            "--env.randomize=false",
            "--eval.n_episodes=4",
            "--eval.batch_size=2",
            "--seed=0",
            "--policy.device=cpu",
            f"--output_dir={eval_dir}",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    info = json.loads((eval_dir / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 4 and info["overall"]["pc_success"] >= 75.0
    assert len(list((eval_dir / "videos").rglob("*.mp4"))) == 4


def _lerobot_train(config: str, root: Path, out: Path, steps: int) -> None:
    res = subprocess.run(
        [
            str(BIN / "lerobot-train"),
            f"--config_path={REPO / 'configs' / 'train' / config}",
            "--dataset.repo_id=local/fold_exec",
            f"--dataset.root={root}",
            f"--output_dir={out}",
            f"--steps={steps}",
            f"--save_freq={steps}",
            "--batch_size=2",
            "--num_workers=0",
            "--policy.device=cpu",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr[-3000:]


@pytest.mark.slow
def test_lerobot_train_act_and_diffusion_on_a_recording_with_depth_then_eval(recorded_executions, tmp_path):
    """LeRobot's own policies train on what lerobot-record wrote (depth on: the shipped configs leave the
    one-channel depth stream out of the inputs), and the ACT so trained runs in the fold env (the
    recording's 24-entry state, proprioception then calibration, is what the env sends)."""
    _lerobot_train("act_left_fold.json", recorded_executions, tmp_path / "act", 2)
    _lerobot_train("diffusion_left_fold.json", recorded_executions, tmp_path / "diffusion", 1)
    for name in ("act", "diffusion"):
        config = json.loads(
            (tmp_path / name / "checkpoints" / "last" / "pretrained_model" / "config.json").read_text()
        )
        assert sorted(config["input_features"]) == ["observation.images.workspace", "observation.state"]
        assert config["input_features"]["observation.state"]["shape"] == [24]
    eval_dir = tmp_path / "eval"
    res = subprocess.run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={tmp_path / 'act/checkpoints/last/pretrained_model'}",
            "--env.type=fold",
            "--env.task=left_fold",
            "--env.episode_length=5",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--seed=1000",
            "--policy.device=cpu",
            f"--output_dir={eval_dir}",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert json.loads((eval_dir / "eval_info.json").read_text())["overall"]["n_episodes"] == 1


@pytest.mark.slow
def test_interrupted_lerobot_record_keeps_saved_episodes(tmp_path):
    import signal
    import time

    root = tmp_path / "fold_exec"
    log_path = tmp_path / "record.log"
    with open(log_path, "w") as log:
        rec = _lerobot_record(root, 3, log=log)
        deadline = time.time() + 600
        # lerobot-record announces each episode as it starts: episode 1 means episode 0 is saved.
        while "Recording episode 1" not in log_path.read_text() and time.time() < deadline:
            assert rec.poll() is None, log_path.read_text()[-3000:]
            time.sleep(0.5)
        time.sleep(3.0)  # well into the second episode
        signalled_at = time.time()
        rec.send_signal(signal.SIGINT)
        try:
            rec.wait(timeout=300)
        except subprocess.TimeoutExpired:
            rec.kill()
            raise
    out = _run(
        "from lerobot.datasets import LeRobotDataset\n"
        f"ds = LeRobotDataset('local/fold_exec', root={str(root)!r}, video_backend='pyav')\n"
        "print(ds.num_episodes, ds.num_frames > 40, tuple(ds[0]['action'].shape))\n"
    )
    # On failure, say when the signal went out against what the recorder logged.
    assert out.split() == ["1", "True", "(7,)"], (
        out,
        f"SIGINT at {time.strftime('%H:%M:%S', time.localtime(signalled_at))}",
        log_path.read_text()[-2000:],
    )


@pytest.mark.slow
def test_expert_recorder_writes_depth_and_calibration_and_survives_a_crash(tmp_path, monkeypatch):
    from lerobot_fold.recording import RecordingSpec, record_expert_dataset
    from lerobot_fold.sim.env import FoldEnv

    steps = {"n": 0}
    real_step = FoldEnv.step

    def crashing_step(self, action):
        steps["n"] += 1
        if steps["n"] == 110:  # inside the second episode
            raise RuntimeError("simulated crash")
        return real_step(self, action)

    monkeypatch.setattr(FoldEnv, "step", crashing_step)
    root = tmp_path / "fold_exec"
    with pytest.raises(RuntimeError, match="simulated crash"):
        record_expert_dataset(
            RecordingSpec(repo_id="local/fold_exec", root=root, task="left_fold", episodes=3)
        )
    out = _run(
        "from lerobot.datasets import LeRobotDataset\n"
        f"ds = LeRobotDataset('local/fold_exec', root={str(root)!r}, video_backend='pyav')\n"
        "f = ds[5]\n"
        "print(ds.num_episodes, tuple(f['observation.depth.workspace'].shape),"
        " round(float(f['observation.intrinsics.workspace'][0]), 1),"
        " tuple(f['observation.extrinsics.workspace'].shape))\n"
    )
    assert out.split() == ["1", "(1,", "240,", "320)", "230.5", "(7,)"]


def test_oracle_graph_state_feature_reaches_the_policy_keys():
    from lerobot_env_fold import FoldEnvConfig

    cfg = FoldEnvConfig(graph_state="oracle")
    assert cfg.features["environment_state"].shape == (13,)
    assert cfg.features_map["environment_state"] == "observation.environment_state"
    assert cfg.gym_kwargs["oracle_state"] is True
    assert "environment_state" not in FoldEnvConfig().features


def test_fold_env_sends_depth_calibration_and_step_under_the_dataset_names():
    from lerobot.envs.utils import preprocess_observation

    from lerobot_env_fold import FoldEnvConfig
    from lerobot_fold.sim.env import FoldEnv

    cfg = FoldEnvConfig()
    assert cfg.gym_kwargs["flat_keys"] and cfg.gym_kwargs["depth"]
    assert {
        cfg.features_map[k]
        for k in ("depth.workspace", "intrinsics.workspace", "extrinsics.workspace", "frame_index")
    } == {
        "observation.depth.workspace",
        "observation.intrinsics.workspace",
        "observation.extrinsics.workspace",
        "observation.frame_index",
    }
    env = FoldEnv(
        **{k: v for k, v in cfg.gym_kwargs.items() if k != "max_episode_steps"}, max_episode_steps=5
    )
    try:
        obs, _ = env.reset(seed=2)
        assert "depth" not in obs and obs["frame_index"].tolist() == [0]
        K, T = env.world.intrinsics(), env.world.camera_in_base("workspace")
        np.testing.assert_allclose(obs["intrinsics.workspace"], [K.fx, K.fy, K.cx, K.cy], rtol=1e-6)
        np.testing.assert_allclose(obs["extrinsics.workspace"][:3], T.position, atol=1e-6)
        obs, *_ = env.step(np.zeros(7, np.float32))
        assert obs["frame_index"].tolist() == [1]
        batched = preprocess_observation(
            {
                k: ({c: v[None] for c, v in val.items()} if isinstance(val, dict) else val[None])
                for k, val in obs.items()
            }
        )
        assert tuple(batched["observation.depth.workspace"].shape) == (1, 240, 320, 1)
        assert 0.3 < float(batched["observation.depth.workspace"].median()) < 3.0  # metres
        assert tuple(batched["observation.intrinsics.workspace"].shape) == (1, 4)
    finally:
        env.close()


def test_lerobot_rollout_and_record_keep_the_calibration_in_the_state_after_the_proprioception():
    """What LeRobot 0.6.1's rollout context keeps of ur5_sim's features (cameras, `.pos`/`.vel` floats)
    is all of them: observation.state = the 13 proprioceptive entries then the camera's 11 calibration
    entries, filled by name; the delta-pose action survives its `.pos`/`.vel` filter too."""
    from lerobot.utils.feature_utils import build_dataset_frame, hw_to_dataset_features

    from lerobot_fold.geometry.action import ACTION_NAMES
    from lerobot_fold.geometry.layout import AGENT_POS_NAMES, robot_state_names
    from lerobot_robot_ur5.config_ur5_sim import UR5SimConfig
    from lerobot_robot_ur5.ur5_sim import UR5Sim

    robot = UR5Sim(UR5SimConfig(image_width=64, image_height=48))
    kept = {
        k: v
        for k, v in robot.observation_features.items()
        if isinstance(v, tuple) or (v is float and k.endswith((".pos", ".vel")))
    }
    assert kept == robot.observation_features  # nothing dropped
    assert [k for k in robot.action_features if k.endswith((".pos", ".vel"))] == list(ACTION_NAMES)
    features = hw_to_dataset_features(kept, "observation")
    names = features["observation.state"]["names"]
    assert names == list(robot_state_names(["workspace"])) and len(names) == 24
    assert names[:13] == list(AGENT_POS_NAMES)
    assert features["observation.images.workspace_depth"]["info"]["is_depth_map"]
    values = {n: float(i) for i, n in enumerate(reversed(names))}  # filled by name, not by order
    values |= {
        "workspace": np.zeros((48, 64, 3), np.uint8),
        "workspace_depth": np.zeros((48, 64, 1), np.uint16),
    }
    frame = build_dataset_frame(features, values, prefix="observation")
    np.testing.assert_array_equal(frame["observation.state"], np.arange(24)[::-1])
