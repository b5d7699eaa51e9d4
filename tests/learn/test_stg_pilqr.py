"""The fold side of PILQR: the oracle graph state, the oracle cost, the stg_pilqr LeRobot policy."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from lerobot_fold.geometry.board import panel_corners
from lerobot_fold.learn.fold_task import ExpertReference, FoldPILQREnv, OracleCostWeights, oracle_cost_model
from lerobot_fold.pilqr import TVLG
from lerobot_fold.pilqr.cost import StateQuadraticCost
from lerobot_fold.sim.env import FoldEnv, FoldExpert
from lerobot_fold.stg.state import FOLD_STATE_DIM, STATE_KEYS, assemble_state, state_parts

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def test_state_assembly_numpy_and_torch_agree():
    rng = np.random.default_rng(0)
    agent, graph = rng.normal(size=13), rng.normal(size=13)
    parts = state_parts(agent, graph)
    x_np = np.concatenate([parts[k] for k in STATE_KEYS])
    x_t = assemble_state(
        torch.as_tensor(agent[None], dtype=torch.float32), torch.as_tensor(graph[None], dtype=torch.float32)
    )
    assert x_np.shape == (FOLD_STATE_DIM,) and x_t.shape == (1, FOLD_STATE_DIM)
    np.testing.assert_allclose(x_t[0].numpy(), x_np, atol=1e-6)
    np.testing.assert_allclose(
        parts["anchor_distances"][1], np.linalg.norm(graph[10:13] - graph[:3]), rtol=1e-5
    )
    with pytest.raises(ValueError, match="environment_state"):
        assemble_state(torch.zeros(1, 13), torch.zeros(1, 7))


def test_oracle_graph_state_follows_the_panel():
    env = FoldEnv(task="left_fold", seed=2, pixels=False, oracle_state=True)
    obs, _ = env.reset()
    assert "pixels" not in obs and obs["environment_state"].shape == (13,)
    w = env.world
    np.testing.assert_allclose(
        obs["environment_state"][7:13].reshape(2, 3), panel_corners(w.board, "left")[2:4], atol=1e-5
    )
    plate_base = w.in_base(w.board_pose).transform(obs["environment_state"][:3].astype(float))
    np.testing.assert_allclose(plate_base, obs["agent_pos"][6:9], atol=1e-5)
    expert = FoldExpert(env)
    start = obs["environment_state"][7:13].copy()
    while not expert.done():
        obs, _, terminated, _, info = env.step(expert.act())
        if terminated:
            break
    assert info["is_success"]
    moved = np.linalg.norm(obs["environment_state"][7:13].reshape(2, 3) - start.reshape(2, 3), axis=1)
    assert np.all(moved > 0.25), moved  # the free edge flipped over (0.18 m panel -> ~0.33 m)
    env.close()


def test_oracle_cost_model_is_the_black_box_cost_and_zero_on_the_reference():
    rng = np.random.default_rng(1)
    T = 6
    ref = ExpertReference(
        rng.normal(size=(T, 3)), rng.normal(size=(T, 4)), rng.normal(size=(T, 6)), np.zeros((T, 7))
    )
    w = OracleCostWeights(relation=3.0, anchor=2.0, rotation=5.0, action=0.5)
    cost = oracle_cost_model(ref, w)
    x = np.zeros((1, T, FOLD_STATE_DIM))
    x[0, :, 0:3], x[0, :, 9:15], x[0, :, 17:21] = ref.plate, ref.anchors, ref.quat
    np.testing.assert_allclose(cost.evaluate(x, np.zeros((1, T, 7))), 0.0, atol=1e-10)
    X, U = rng.normal(size=(2, T, FOLD_STATE_DIM)), rng.normal(size=(2, T, 7))
    p, a, q = X[..., 0:3], X[..., 9:15].reshape(2, T, 2, 3), X[..., 17:21]
    rel = (p[..., None, :] - a) - (ref.plate[:, None] - ref.anchors.reshape(T, 2, 3))
    expected = 0.5 * (
        3.0 * (rel**2).sum((-1, -2))
        + 2.0 * ((a - ref.anchors.reshape(T, 2, 3)) ** 2).sum((-1, -2))
        + 5.0 * ((q - ref.quat) ** 2).sum(-1)
        + 0.5 * (U**2).sum(-1)
    )
    np.testing.assert_allclose(cost.evaluate(X, U), expected, rtol=1e-10)


def test_training_env_reports_minus_the_oracle_cost_and_survives_a_crash():
    rng = np.random.default_rng(2)
    T = 5
    ref = ExpertReference(
        rng.normal(size=(T, 3)), rng.normal(size=(T, 4)), rng.normal(size=(T, 6)), np.zeros((T, 7))
    )
    cost = oracle_cost_model(ref, OracleCostWeights())
    env = FoldPILQREnv(
        FoldEnv(task="left_fold", seed=0, pixels=False, oracle_state=True),
        StateQuadraticCost(cost, STATE_KEYS),
    )
    obs, _ = env.reset()
    x = np.concatenate([obs[k] for k in STATE_KEYS]).astype(float)
    u = np.array([0.01, 0, 0, 0, 0, 0, 0])
    _, reward, terminated, _, _ = env.step(u)
    assert reward == pytest.approx(-cost.evaluate(x[None, None], u[None, None])[0, 0], rel=1e-6)
    assert not terminated
    env.unwrapped.world.data.qvel[:] = np.nan  # a diverged simulation
    _, reward, _, _, info = env.step(u)
    assert np.isnan(reward) and info["crashed"]
    _, reward, _, _, _ = env.step(u)
    assert np.isnan(reward)
    env.close()


def _policy(tmp_path, T=5):
    from lerobot_policy_stg_pilqr.train import save_policy

    rng = np.random.default_rng(3)
    A = rng.normal(size=(T, 7, 7))
    tvlg = TVLG(
        rng.normal(size=(T, 7, FOLD_STATE_DIM)) * 0.01,
        rng.normal(size=(T, 7)) * 0.01,
        A @ A.transpose(0, 2, 1) * 1e-4 + 1e-5 * np.eye(7),
    )
    return tvlg, save_policy(tvlg, tmp_path / "policy", "left_fold", "oracle")


def test_policy_round_trip_and_mean_action(tmp_path):
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_policy_stg_pilqr import StgPilqrConfig, StgPilqrPolicy

    tvlg, path = _policy(tmp_path)
    cfg = StgPilqrConfig.from_pretrained(path)
    cfg.pretrained_path = path
    policy = StgPilqrPolicy.from_pretrained(path)
    assert tuple(policy.K.shape) == (5, 7, FOLD_STATE_DIM) and tuple(policy.chol.shape) == (5, 7, 7)
    np.testing.assert_allclose(policy.to_tvlg().cov, tvlg.cov, rtol=1e-4, atol=1e-9)
    pre, _ = make_pre_post_processors(cfg, pretrained_path=str(path))
    rng = np.random.default_rng(4)
    agent, graph = rng.normal(size=13), rng.normal(size=13)
    batch = pre(
        {
            "observation.state": torch.tensor(agent, dtype=torch.float32),
            "observation.environment_state": torch.tensor(graph, dtype=torch.float32),
        }
    )
    parts = state_parts(agent, graph)
    x = np.concatenate([parts[k] for k in STATE_KEYS])
    policy.reset()
    for t in range(7):
        u = policy.select_action(batch)[0].numpy()
        want = tvlg.act(t, x) if t < 5 else np.zeros(7)
        np.testing.assert_allclose(u, want, atol=1e-5)
    policy.reset()
    np.testing.assert_allclose(policy.select_action(batch)[0].numpy(), tvlg.act(0, x), atol=1e-5)
    with pytest.raises(KeyError, match="graph_state=oracle"):
        pre({"observation.state": torch.tensor(agent, dtype=torch.float32)})


def test_a_board_frame_policy_sends_its_action_through_the_perceived_board(tmp_path):
    """action_frame=board: the policy's u = M(board) (K x + k) for each batch entry's perceived board,
    the saved folder keeps the frame, and the likelihood of a base-frame action is the board-frame one."""
    from lerobot_fold.geometry.action import frame_to_base
    from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, quat_from_matrix
    from lerobot_policy_stg_pilqr import StgPilqrConfig, StgPilqrPolicy
    from lerobot_policy_stg_pilqr.keys import BOARD_POSE, PILQR_STATE
    from lerobot_policy_stg_pilqr.train import save_policy

    tvlg, _ = _policy(tmp_path)
    path = save_policy(tvlg, tmp_path / "board", "mid_fold", "graph", action_frame="board")
    assert StgPilqrConfig.from_pretrained(path).action_frame == "board"
    policy = StgPilqrPolicy.from_pretrained(path)
    boards = [
        Pose([0.4, 0.03, 0.0], quat_from_matrix(axis_angle_matrix([0, 0, 1], yaw))) for yaw in (0.15, -0.1)
    ]
    rng = np.random.default_rng(8)
    x = rng.normal(size=(2, FOLD_STATE_DIM))
    plates = [quat_from_matrix(axis_angle_matrix([1, 0, 0], angle)) for angle in (0.3, 2.9)]
    batch = {
        PILQR_STATE: torch.tensor(x, dtype=torch.float32),
        "observation.state": torch.tensor(
            np.stack([np.r_[np.zeros(9), q] for q in plates]), dtype=torch.float32
        ),
        BOARD_POSE: torch.tensor(np.stack([np.r_[b.position, b.quat] for b in boards]), dtype=torch.float32),
    }
    u = policy.action_at(2, batch).numpy()
    maps = [frame_to_base(board, q) for board, q in zip(boards, plates, strict=True)]
    for i, M in enumerate(maps):
        np.testing.assert_allclose(u[i], M @ tvlg.act(2, x[i]), atol=1e-5)
    assert not np.allclose(u[0], tvlg.act(2, x[0]), atol=1e-4)
    base = StgPilqrPolicy.from_tvlg(StgPilqrConfig(horizon=5), tvlg)
    nll_base, _ = base.forward(
        {
            **batch,
            "frame_index": torch.tensor([2, 2]),
            "action": torch.tensor(np.stack([tvlg.act(2, xi) + 0.01 for xi in x])),
        }
    )
    sent = np.stack([M @ (tvlg.act(2, xi) + 0.01) for M, xi in zip(maps, x, strict=True)])
    nll_board, _ = policy.forward(
        {**batch, "frame_index": torch.tensor([2, 2]), "action": torch.tensor(sent)}
    )
    assert float(nll_board) == pytest.approx(float(nll_base), rel=1e-4)
    with pytest.raises(KeyError, match="board_pose"):
        policy.action_at(0, {PILQR_STATE: batch[PILQR_STATE]})
    with pytest.raises(ValueError, match="graph_source=perception"):
        StgPilqrConfig(horizon=5, graph_source="oracle", action_frame="board")


def test_policy_config_refuses_wrong_shapes():
    from lerobot_policy_stg_pilqr import StgPilqrConfig

    with pytest.raises(ValueError, match="state_dim"):
        StgPilqrConfig(state_dim=17)
    with pytest.raises(ValueError, match="graph_source"):
        StgPilqrConfig(graph_source="pixels")


@pytest.mark.slow
def test_lerobot_fold_train_then_lerobot_eval(tmp_path):
    """The CLI path a user takes: a tiny PILQR run, resumed, then lerobot-eval of its policy folder."""
    env = dict(os.environ, HF_HUB_OFFLINE="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    out = tmp_path / "train"
    args = [
        str(BIN / "lerobot-fold-train"),
        "--task=left_fold",
        "--cost=oracle",
        "--rollouts_per_iteration=3",
        "--num_envs=3",
        "--parallel=false",
        f"--output_dir={out}",
        "--logger=csv",
    ]
    subprocess.run([*args, "--iterations=1"], check=True, env=env, cwd=ROOT, capture_output=True, timeout=600)
    subprocess.run(
        [*args, "--iterations=2", "--resume=true"],
        check=True,
        env=env,
        cwd=ROOT,
        capture_output=True,
        timeout=600,
    )
    summary = json.loads((out / "train_summary.json").read_text())
    assert summary["iterations"] == 2 and summary["rollouts_used"] == 6
    assert (out / "checkpoints" / "iteration_0002" / "tvlg.safetensors").exists()
    ev = subprocess.run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={out / 'pretrained_model'}",
            "--env.type=fold",
            "--env.task=left_fold",
            "--env.graph_state=oracle",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--env.episode_length=20",
            "--seed=0",
            "--policy.device=cpu",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert ev.returncode == 0, ev.stderr[-3000:]
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1


def _batched(obs: dict) -> dict:
    """One env's observation as a vector env of one sends it."""
    return {
        k: ({c: v[None] for c, v in val.items()} if isinstance(val, dict) else val[None])
        for k, val in obs.items()
    }


@pytest.mark.slow
def test_stg_encoder_step_reads_the_state_from_the_camera():
    """The online encoder on the robot's camera through a left fold: its PILQR state against simulator
    state."""
    from lerobot.envs.utils import preprocess_observation

    from lerobot_fold.sim.env import FoldEnv, FoldExpert
    from lerobot_policy_stg_pilqr.processor_stg_pilqr import StgEncoderProcessorStep

    env = FoldEnv(task="left_fold", cameras=("workspace",), flat_keys=True, oracle_state=True, seed=3)
    step = StgEncoderProcessorStep(camera="workspace", task="left_fold")
    errors, first_encoder = [], None
    for episode in range(2):
        obs, _ = env.reset(seed=3 + episode)
        expert = FoldExpert(env)
        while not expert.done() and (episode == 0 or len(errors) < 100):
            o = step.observation(preprocess_observation(_batched(obs)))
            first_encoder = first_encoder or step._encoders[0]
            x = o["observation.pilqr_state"][0].numpy()
            ref = assemble_state(o["observation.state"], o["observation.environment_state"])[0].numpy()
            errors.append(
                [
                    np.linalg.norm(x[:3] - ref[:3]),
                    np.linalg.norm(x[9:12] - ref[9:12]),
                    np.linalg.norm(x[12:15] - ref[12:15]),
                    np.abs(x[3:9] - ref[3:9]).max(),
                ]
            )
            obs, *_ = env.step(expert.act())
    board = env.world.in_base(env.world.board_pose)  # the simulator's T_base_board
    env.close()
    e = np.array(errors)
    assert step._encoders[0] is not first_encoder  # frame_index 0 started a new graph
    perceived = o["observation.stg.board_pose"][0].double().numpy()  # what a board-frame policy maps through
    assert np.linalg.norm(perceived[:3] - board.position) < 0.01 and abs(perceived[3:] @ board.quat) > 0.9995
    assert np.median(e[:, 0]) < 0.008 and np.median(e[:, 1:3]) < 0.005 and e[:, 3].max() < 1e-6
    # the flags and vertices entries are there, with their shapes
    assert tuple(o["observation.stg.board"].shape) == (1, 48) and tuple(o["observation.stg.flags"].shape) == (
        1,
        16,
    )
