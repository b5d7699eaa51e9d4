"""`ur5_sim` as a bench: LeRobot's joint-position commands, the next episode laid out when the arm is
sent home, the simulator's verdict kept beside (not inside) the observation, and a robot's frame read
by the stg_pilqr preprocessor as the env's."""

import json

import numpy as np
import pytest
import torch

from lerobot_fold.evaluation.sim_verdicts import append_verdict, read_verdicts, verdict_of
from lerobot_fold.geometry.action import ACTION_NAMES
from lerobot_fold.geometry.layout import AGENT_POS_NAMES, JOINT_FEATURE_NAMES, calibration_feature_names
from lerobot_fold.sim.env import FoldEnv
from lerobot_fold.sim.session import get_session
from lerobot_robot_ur5.config_ur5_sim import UR5SimConfig
from lerobot_robot_ur5.ur5_sim import MAX_JOINT_STEP, UR5Sim

W, H = 64, 48


def _joints(obs: dict) -> np.ndarray:
    return np.array([obs[n] for n in JOINT_FEATURE_NAMES])


@pytest.fixture
def robot(tmp_path):
    r = UR5Sim(
        UR5SimConfig(seed=1000, image_width=W, image_height=H, verdicts_file=str(tmp_path / "v.jsonl"))
    )
    r.connect()
    yield r
    if r.is_connected:
        r.disconnect()


def test_sent_home_the_twin_lays_the_next_seeded_world_out_and_logs_the_verdict(robot, tmp_path):
    first = robot.get_observation()
    home = _joints(first)
    for _ in range(3):
        robot.send_action(dict(zip(ACTION_NAMES, [0.02, 0.0, -0.02, 0, 0, 0, 0], strict=True)))
    moved = robot.get_observation()
    assert np.max(np.abs(_joints(moved) - home)) > 0.01
    # lerobot-rollout's return to the initial position: every `.pos` entry interpolated, joints included
    ts = np.linspace(0.0, 1.0, 30)[1:]
    for t in ts:
        robot.send_action({k: moved[k] * (1 - t) + first[k] * t for k in first if k.endswith(".pos")})
        # the episode ends with the command that reaches home, the next world laid out there and then
        assert (tmp_path / "v.jsonl").exists() == (t == ts[-1])
    assert get_session(robot.key).world_seed == 1001
    nxt = robot.get_observation()
    np.testing.assert_allclose(_joints(nxt), home, atol=1e-9)  # home, in a new world
    env = FoldEnv(cameras=("workspace",), image_width=W, image_height=H, flat_keys=True)
    try:
        o, _ = env.reset(seed=1001)
        np.testing.assert_array_equal(nxt["workspace"], o["pixels"]["workspace"])
        calibration = [nxt[n] for n in calibration_feature_names("workspace")[4:]]
        np.testing.assert_allclose(calibration, o["extrinsics.workspace"], atol=1e-6)
        depth_m = nxt["workspace_depth"][..., 0] / 1000.0
        near = o["depth.workspace"][..., 0] < 60
        error = (o["depth.workspace"][..., 0] - depth_m)[near]
        assert error.min() >= 0.0 and error.max() < 0.001  # whole millimetres, floored
    finally:
        env.close()
    (verdict,) = read_verdicts(tmp_path / "v.jsonl")
    assert (verdict.episode, verdict.seed, verdict.steps) == (0, 1000, 3)
    assert verdict.sub_processes == 0 and not verdict.success
    assert verdict.success_step is None and verdict.held is False
    robot.send_action({k: first[k] for k in first if k.endswith(".pos")})  # home again: no new world
    assert get_session(robot.key).world_seed == 1001
    robot.disconnect()  # the open episode never acted: no verdict of it
    assert len(read_verdicts(tmp_path / "v.jsonl")) == 1


def test_a_joint_command_moves_each_joint_at_most_its_step_and_refuses_a_partial_action(robot):
    start = _joints(robot.get_observation())  # the actuators' targets are home, within their tracking
    sent = robot.send_action(dict(zip(JOINT_FEATURE_NAMES, start + 0.5, strict=True)))
    np.testing.assert_allclose(
        np.array([sent[n] for n in JOINT_FEATURE_NAMES]) - start, MAX_JOINT_STEP, atol=1e-3
    )
    with pytest.raises(ValueError, match="delta_qz.vel"):
        robot.send_action(dict.fromkeys(ACTION_NAMES[:-1], 0.0))


def test_lay_out_garment_gives_the_envs_world_of_that_seed(robot):
    robot.lay_out_garment(1005)
    obs = robot.get_observation()
    env = FoldEnv(cameras=("workspace",), image_width=W, image_height=H, flat_keys=True)
    try:
        o, _ = env.reset(seed=1005)
        np.testing.assert_array_equal(obs["workspace"], o["pixels"]["workspace"])
        np.testing.assert_allclose([obs[n] for n in AGENT_POS_NAMES], o["agent_pos"], atol=1e-6)
    finally:
        env.close()
    assert robot.episode_verdict()["sub_processes"] == 0


@pytest.mark.slow
def test_the_stg_encoder_reads_a_robots_frame_as_the_envs():
    """The same world through lerobot-eval's path (the fold env's keys) and lerobot-rollout's (a robot's
    `.pos` state with the calibration after the proprioception, uint16 depth as a camera): the same
    PILQR state, up to the millimetre of the robot's depth."""
    from lerobot.envs.utils import preprocess_observation
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.utils import prepare_observation_for_inference
    from lerobot.utils.feature_utils import build_dataset_frame, hw_to_dataset_features

    from lerobot_policy_stg_pilqr.configuration_stg_pilqr import StgPilqrConfig

    path = "policies/pretrained/refined_stg/left_fold"
    config = StgPilqrConfig.from_pretrained(path)

    def state_of(batch):
        pre, _ = make_pre_post_processors(config, pretrained_path=path)
        return pre(batch)["observation.pilqr_state"][0]

    env = FoldEnv(cameras=("workspace",), flat_keys=True, robot_state=True)
    robot = UR5Sim(UR5SimConfig(seed=3))
    try:
        obs, _ = env.reset(seed=3)
        assert obs["agent_pos"].shape == (24,)
        env_batch = preprocess_observation(
            {
                k: ({c: v[None] for c, v in val.items()} if isinstance(val, dict) else val[None])
                for k, val in obs.items()
            }
        )
        env_batch["task"] = ["left fold"]
        robot.connect()
        raw = robot.get_observation()
        features = hw_to_dataset_features(robot.observation_features, "observation")
        frame = build_dataset_frame(features, raw, prefix="observation")
        robot_batch = prepare_observation_for_inference(frame, torch.device("cpu"), "left fold", "ur5_sim")
        np.testing.assert_allclose(robot_batch["observation.state"][0].numpy(), obs["agent_pos"], atol=1e-6)
        x_env, x_robot = state_of(env_batch), state_of(robot_batch)
    finally:
        env.close()
        robot.disconnect()
    np.testing.assert_allclose(x_robot.numpy(), x_env.numpy(), atol=2e-3)


def test_a_verdict_counts_a_fold_that_succeeded_at_some_step_and_says_whether_it_held(tmp_path):
    phases = {"approaching": True, "lifting": True, "rotating": True}
    folded = {"is_success": True, "sub_processes": 4, "phases": phases | {"pushing": True}}
    crept = {"is_success": False, "sub_processes": 3, "phases": phases | {"pushing": False}}
    v = verdict_of(crept, episode=1, seed=1001, steps=181, success_info=folded, success_step=74)
    # lerobot-eval's fold env ends the episode at step 74: the same fold counts, and did not hold
    assert (v.success, v.sub_processes, v.phases["pushing"]) == (True, 4, True)
    assert (v.success_step, v.held) == (74, False)
    never = verdict_of(crept, episode=2, seed=1002, steps=120)
    assert (never.success, never.sub_processes, never.success_step, never.held) == (False, 3, None, False)
    path = tmp_path / "v.jsonl"
    append_verdict(path, v)
    # a verdicts file written before success_step and held were logged still reads (unknown: None)
    old = {"episode": 2, "seed": 1002, "steps": 90, "phases": {}, "sub_processes": 0, "success": False}
    with path.open("a") as f:
        f.write(json.dumps(old) + "\n")
    assert [(r.success_step, r.held) for r in read_verdicts(path)] == [(74, False), (None, None)]
