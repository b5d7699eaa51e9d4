"""LeRobot's deployment command on the fold robots: `lerobot-rollout` with a shipped stg_pilqr policy on
`ur5_sim`, and on the real-arm `ur5` driven by the fake RTDE controller and a replayed camera (dry run):
no flag beyond the robot's own, a dataset lerobot-doctor passes, every command inside the safety limits,
and a protective stop that halts the arm and keeps the saved episodes."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lerobot_fold.geometry.layout import JOINT_FEATURE_NAMES, calibration_feature_names, robot_state_names

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]
POLICY = REPO / "policies/pretrained/refined_stg/left_fold"
ENV = {**os.environ, "HF_HUB_OFFLINE": "1"}
# The twin's workspace box (`ActionLimits`' default): the real arm's default box is a real bench's.
TWIN_BOX = ["--robot.workspace_low=[0.0,-0.65,0.008]", "--robot.workspace_high=[1.1,0.65,0.73]"]

pytestmark = pytest.mark.slow


def _dataset_args(root: Path, episodes: int, seconds: float) -> list[str]:
    return [
        "--dataset.repo_id=local/rollout_test",
        f"--dataset.root={root}",
        f"--dataset.num_episodes={episodes}",
        f"--dataset.episode_time_s={seconds}",
        "--dataset.reset_time_s=0",
        "--dataset.fps=10",
        "--dataset.single_task=left fold",
        "--dataset.push_to_hub=false",
    ]


def _rollout(args: list[str], log: Path, env: dict | None = None, wait: bool = True):
    cmd = [str(BIN / "lerobot-rollout"), f"--policy.path={POLICY}", "--device=cpu", "--fps=10"]
    cmd += ["--play_sounds=false", *args]
    with open(log, "w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env or ENV, cwd=REPO)
        if wait:
            proc.wait(timeout=900)
    return proc


def _frames(root: Path) -> tuple[dict, dict]:
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset("local/rollout_test", root=root, video_backend="pyav")
    table = ds.hf_dataset.with_format("numpy")
    return ds.meta.features, {
        "state": np.stack(table["observation.state"]),
        "episode": np.asarray(table["episode_index"]),
    }


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """Two short episodes of the shipped left-fold policy on ur5_sim (seeds 1000, 1001), episodic."""
    tmp = tmp_path_factory.mktemp("ur5_sim_rollout")
    root, verdicts = tmp / "data", tmp / "verdicts.jsonl"
    args = ["--strategy.type=episodic", "--robot.type=ur5_sim", "--robot.seed=1000"]
    args += [f"--robot.verdicts_file={verdicts}", *_dataset_args(root, 2, 3)]
    proc = _rollout(args, tmp / "rollout.log")
    assert proc.returncode == 0, (tmp / "rollout.log").read_text()[-3000:]
    return root, verdicts


@pytest.fixture(scope="module")
def still_recording(tmp_path_factory):
    """Two seconds of ur5_sim holding still at home (`fold_hold`, lerobot-record): the board in full
    view in every frame, as the fake arm of a dry run, which never moves, would see it."""
    root = tmp_path_factory.mktemp("ur5_sim_still") / "data"
    cmd = [
        str(BIN / "lerobot-record"),
        "--robot.type=ur5_sim",
        "--robot.seed=1000",
        "--teleop.type=fold_hold",
    ]
    cmd += [*_dataset_args(root, 1, 2), "--display_data=false", "--play_sounds=false"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=ENV, cwd=REPO)
    assert out.returncode == 0, out.stderr[-3000:]
    return root


def test_lerobot_rollout_episodic_on_ur5_sim_records_what_a_policy_and_lerobot_doctor_need(recording):
    from lerobot_fold.evaluation.sim_verdicts import read_verdicts
    from lerobot_fold.geometry.action import ACTION_NAMES

    root, verdicts = recording
    features, frames = _frames(root)
    assert features["observation.state"]["names"] == list(robot_state_names(["workspace"]))
    assert features["action"]["names"] == list(ACTION_NAMES)
    assert features["observation.images.workspace_depth"]["info"]["is_depth_map"]
    state, episode = frames["state"], frames["episode"]
    first = [state[np.flatnonzero(episode == e)[0]] for e in (0, 1)]
    # both episodes start at home, in two worlds (the camera moves with the seed)
    np.testing.assert_allclose(
        first[1][: len(JOINT_FEATURE_NAMES)], first[0][: len(JOINT_FEATURE_NAMES)], atol=1e-6
    )
    extrinsics = slice(13 + 4, 13 + 11)
    assert np.abs(first[1][extrinsics] - first[0][extrinsics]).max() > 1e-3
    logged = read_verdicts(verdicts)
    assert [v.seed for v in logged] == [1000, 1001] and all(v.steps > 3 for v in logged)
    report = subprocess.run(
        [str(BIN / "lerobot-doctor"), str(root), "--json"], capture_output=True, text=True, timeout=300
    )
    checks = json.loads(report.stdout)["checks"]
    assert [c["name"] for c in checks if c["severity"] == "FAIL"] == [], report.stdout[-2000:]


def test_lerobot_rollout_base_on_ur5_sim_runs_and_returns_the_arm_home(tmp_path):
    verdicts = tmp_path / "verdicts.jsonl"
    args = ["--strategy.type=base", "--robot.type=ur5_sim", "--robot.seed=1000", "--duration=3"]
    proc = _rollout([*args, f"--robot.verdicts_file={verdicts}"], tmp_path / "log")
    text = (tmp_path / "log").read_text()
    assert proc.returncode == 0, text[-3000:]
    assert "Returning robot to initial position" in text and "Rollout finished" in text
    from lerobot_fold.evaluation.sim_verdicts import read_verdicts

    (verdict,) = read_verdicts(verdicts)  # the one run, ended when the arm was sent home
    assert verdict.seed == 1000 and verdict.steps > 3


def test_lerobot_fold_score_reads_the_recording_beside_the_simulators_verdicts(recording, tmp_path):
    root, verdicts = recording
    out = subprocess.run(
        [str(BIN / "lerobot-fold-score"), "--dataset.repo_id=local/rollout_test", f"--dataset.root={root}"]
        + [f"--verdicts_file={verdicts}", f"--output={tmp_path / 'score.json'}", "--task=left_fold"],
        capture_output=True,
        text=True,
        timeout=300,
        env=ENV,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    summary = json.loads((tmp_path / "score.json").read_text())
    assert summary["episodes"] == 2 and [r["seed"] for r in summary["per_episode"]] == [1000, 1001]
    # three seconds of a fold is no fold: neither the simulator nor the classifier counts one
    assert summary["simulator_success"] == 0 and summary["classifier_accepted"] == 0
    assert summary["agreement"] == 2


def _hand_eye_file(recording_root: Path, path: Path) -> Path:
    """The recording's camera pose as lerobot-fold-hand-eye writes it (solved from exact poses)."""
    from lerobot_fold.geometry.hand_eye import save_hand_eye, solve_camera_in_base
    from lerobot_fold.geometry.transforms import Pose

    _, frames = _frames(recording_root)
    e = frames["state"][0][13 + 4 : 13 + 11].astype(float)
    T_base_cam = Pose(e[:3], e[3:] / np.linalg.norm(e[3:]))
    rng = np.random.default_rng(0)
    plates = [Pose(rng.normal(size=3) * 0.1, rng.normal(size=4)) for _ in range(6)]
    save_hand_eye(path, solve_camera_in_base(plates, [T_base_cam.inverse() @ p for p in plates]), "workspace")
    return path


def _ur5_args(recording_root: Path, tmp_path: Path, replayed: Path | None = None) -> list[str]:
    """The real arm's flags: the fake controller, the camera replaying ``replayed`` (default the
    recording), calibrated as the recording's camera."""
    he = _hand_eye_file(recording_root, tmp_path / "hand_eye.json")
    camera = f"{{type: fold_replay, root: {replayed or recording_root}, episode: 0}}"
    return [
        "--robot.type=ur5",
        "--robot.rtde_factory=lerobot_robot_ur5.fake_rtde:factory",
        f"--robot.cameras={{workspace: {camera}}}",
        f"--robot.hand_eye_files={{workspace: {he}}}",
        *TWIN_BOX,
    ]


def _servo_l_steps(sent: list[dict]) -> list[tuple]:
    """(previous, next) plate poses of every two servoL commands in a row (a servoJ between two starts
    anew: the commanded pose is then where the joints put the plate)."""
    from lerobot_robot_ur5.ur5 import rotvec_to_pose

    pairs = []
    for a, b in zip(sent[:-1], sent[1:], strict=True):
        if a["command"] == b["command"] == "servoL":
            pairs.append((rotvec_to_pose(a["target"]), rotvec_to_pose(b["target"])))
    return pairs


def _lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def test_lerobot_rollout_on_the_real_arm_in_dry_run_stays_inside_the_safety_limits(recording, tmp_path):
    from lerobot_fold.geometry.transforms import rotation_angle
    from lerobot_robot_ur5 import UR5Config
    from lerobot_robot_ur5.ur5 import rotvec_to_pose

    root, _ = recording
    would, fake = tmp_path / "would_send.jsonl", tmp_path / "fake_rtde.jsonl"
    args = ["--strategy.type=episodic", *_ur5_args(root, tmp_path), "--robot.dry_run=true"]
    args += [f"--robot.dry_run_log={would}", *_dataset_args(tmp_path / "data", 1, 3)]
    proc = _rollout(args, tmp_path / "log", env={**ENV, "FAKE_RTDE_LOG": str(fake)})
    assert proc.returncode == 0, (tmp_path / "log").read_text()[-3000:]
    assert not [e for e in _lines(fake) if "command" in e]  # a dry run sends the controller nothing
    sent = _lines(would)
    servo_l = [e for e in sent if e["command"] == "servoL"]
    assert len(servo_l) >= 5 and any(e["command"] == "servoJ" for e in sent)  # the policy, then home
    cfg = UR5Config(workspace_low=(0.0, -0.65, 0.008), workspace_high=(1.1, 0.65, 0.73))
    poses = [rotvec_to_pose(e["target"]) for e in servo_l]
    for a, b in _servo_l_steps(sent):
        assert np.linalg.norm(b.position - a.position) <= cfg.max_linear_step + 1e-9
        assert rotation_angle(a.rotation, b.rotation) <= cfg.max_angular_step + 1e-6
    for pose in poses:
        assert np.all(pose.position >= np.array(cfg.workspace_low) - 1e-9)
        assert np.all(pose.position <= np.array(cfg.workspace_high) + 1e-9)
    assert all(e["speed"] <= 1.0 and e["acceleration"] <= 2.0 for e in sent)
    joints = [np.array(e["target"]) for e in sent if e["command"] == "servoJ"]
    for a, b in zip(joints[:-1], joints[1:], strict=True):
        assert np.abs(b - a).max() <= cfg.max_joint_step + 1e-9
    features, _ = _frames(tmp_path / "data")
    assert features["observation.state"]["names"] == list(robot_state_names(["workspace"]))
    assert calibration_feature_names("workspace")[0] in features["observation.state"]["names"]


def test_a_protective_stop_mid_rollout_halts_the_arm_names_the_cause_and_keeps_the_saved_episode(
    recording, tmp_path
):
    from lerobot.datasets import LeRobotDataset

    root, _ = recording
    stop, fake, log = tmp_path / "stop", tmp_path / "fake_rtde.jsonl", tmp_path / "log"
    args = ["--strategy.type=episodic", *_ur5_args(root, tmp_path), "--robot.dry_run=true"]
    args += _dataset_args(tmp_path / "data", 3, 3)
    env = {**ENV, "FAKE_RTDE_LOG": str(fake), "FAKE_RTDE_PROTECTIVE_STOP_FILE": str(stop)}
    proc = _rollout(args, log, env=env, wait=False)
    deadline = time.time() + 600
    while "Recording episode 1" not in log.read_text() and time.time() < deadline:
        assert proc.poll() is None, log.read_text()[-3000:]
        time.sleep(0.3)
    time.sleep(1.0)  # into the second episode
    stop.touch()
    assert proc.wait(timeout=300) != 0
    text = log.read_text()
    assert "protective stop" in text and "clear it on the teach pendant" in text
    calls = [e.get("call") for e in _lines(fake)]
    stopped = calls.index("protective_stop")
    assert "servoStop" in calls[stopped:] and "stopScript" in calls[stopped:]
    ds = LeRobotDataset("local/rollout_test", root=tmp_path / "data", video_backend="pyav")
    assert ds.num_episodes >= 1 and len(ds) > 0  # the first episode, saved before the stop


def test_one_short_training_iteration_on_the_real_arm_in_dry_run(recording, still_recording, tmp_path):
    """`lerobot-fold-train --robot.type=ur5` through the fake controller and a camera replaying the arm
    at rest (each rollout starts on a board in full view): one iteration of three 4-step rollouts, the
    rollout's demonstration encoded from the policy's recording, every command it would send inside
    the limits, a policy folder."""
    root, _ = recording
    encoded = tmp_path / "demo_stg"
    enc = subprocess.run(
        [str(BIN / "lerobot-fold-encode"), "--dataset.repo_id=local/rollout_test", f"--dataset.root={root}"]
        + [f"--output_root={encoded}", "--task=left_fold", "--progress=false"],
        capture_output=True,
        text=True,
        timeout=600,
        env=ENV,
    )
    assert enc.returncode == 0, enc.stderr[-2000:]
    would, out = tmp_path / "would_send.jsonl", tmp_path / "train"
    train = subprocess.run(
        [str(BIN / "lerobot-fold-train"), *_ur5_args(root, tmp_path, still_recording), "--robot.dry_run=true"]
        + [f"--robot.dry_run_log={would}", "--reset_time_s=0", "--task=left_fold", "--init=video"]
        + ["--demo.repo_id=local/rollout_test_stg", f"--demo.root={encoded}", "--horizon=4"]
        # a 16-frame recording that never folds: the dry run's commands are what is tested here
        + ["--demo.check=false"]
        + ["--iterations=1", "--rollouts_per_iteration=3", f"--output_dir={out}", "--logger=none"],
        capture_output=True,
        text=True,
        timeout=900,
        env=ENV,
        cwd=REPO,
    )
    assert train.returncode == 0, train.stderr[-3000:]
    summary = json.loads((out / "train_summary.json").read_text())
    assert summary["rollouts_used"] == 3 and (out / "pretrained_model" / "model.safetensors").exists()
    sent = _lines(would)
    assert sum(e["command"] == "servoL" for e in sent) == 3 * 4  # three rollouts of four steps
    from lerobot_robot_ur5 import UR5Config

    cfg = UR5Config()
    assert all(e["speed"] <= 1.0 and e["acceleration"] <= 2.0 for e in sent)
    steps = [np.linalg.norm(b.position - a.position) for a, b in _servo_l_steps(sent)]
    assert len(steps) == 3 * 3 and max(steps) <= cfg.max_linear_step + 1e-9
