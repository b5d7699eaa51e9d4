"""PILQR on a robot through the LeRobot Robot API (`RobotFoldEnv`, `BenchRollouts`), on `ur5_sim`: the
simulated workspace's rollouts, each kept as it is done, and a run stopped mid-iteration by the robot
resumed with nothing lost."""

import logging

import numpy as np
import pytest

from lerobot_fold.learn.bench_env import BenchStopError, RobotFoldEnv
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.graph_cost import GraphCostWeights
from lerobot_fold.learn.graph_task import make_graph_task
from lerobot_fold.pilqr.algorithm import PILQRConfig
from lerobot_fold.pilqr.trainer import PILQRTrainer, TrainerConfig
from lerobot_robot_ur5.config_ur5_sim import UR5SimConfig
from lerobot_robot_ur5.ur5_sim import UR5Sim

AGES = [3, 2, 1, 0, 1, 0, 0, 1, 2]
HORIZON, ROLLOUTS = 4, 3

pytestmark = pytest.mark.slow


def _task(demo, bench: bool):
    make_env = (lambda: RobotFoldEnv(lambda: UR5Sim(UR5SimConfig(seed=1)))) if bench else None
    return make_graph_task(
        demo,
        "graph",
        GraphCostWeights(),
        np.full(7, 0.003),
        horizon=HORIZON,
        init="video",
        seed=1,
        make_env=make_env,
    )


def _config(out, iterations: int, resume: bool = False, num_envs: int = 1) -> TrainerConfig:
    return TrainerConfig(
        iterations=iterations,
        rollouts_per_iteration=ROLLOUTS,
        num_envs=num_envs,
        seed=1,
        output_dir=out,
        logger="none",
        resume=resume,
        pilqr=PILQRConfig(damping=10.0, pi2_kl_step=1.0),
    )


def _rollouts(root) -> dict[str, np.ndarray]:
    from lerobot.datasets import LeRobotDataset

    table = LeRobotDataset("local/rollouts", root=root, video_backend="pyav").hf_dataset.with_format("numpy")
    return {
        k: np.stack(table[k]) for k in ("action", "observation.tvlg_state", "pilqr.cost", "pilqr.rollout")
    }


@pytest.fixture
def demo(synthetic_graph):
    return DemoGraph.from_graph(synthetic_graph(AGES), "left_fold")


def test_training_on_ur5_sim_samples_the_simulated_workspaces_rollouts(demo, tmp_path):
    """The same config and seeds through the robot and through `FoldEnv`'s two envs per round: the same
    rollouts, one after another, up to the robot's depth, whole millimetres (uint16, LeRobot's
    convention), which the board perceived at the start (where the video's plate path is mapped) and
    every state read through."""
    PILQRTrainer(_task(demo, bench=False), _config(tmp_path / "env", 1, num_envs=2)).train(progress=False)
    PILQRTrainer(_task(demo, bench=True), _config(tmp_path / "bench", 1, num_envs=2)).train(progress=False)
    env, bench = _rollouts(tmp_path / "env" / "rollouts"), _rollouts(tmp_path / "bench" / "rollouts")
    assert len(bench["action"]) == ROLLOUTS * HORIZON
    np.testing.assert_allclose(bench["action"], env["action"], atol=1e-3)  # metres and quaternion units
    np.testing.assert_array_equal(bench["pilqr.rollout"], env["pilqr.rollout"])
    # the board frame the states are in: found within millimetres of the float depth's
    np.testing.assert_allclose(bench["observation.tvlg_state"], env["observation.tvlg_state"], atol=5e-3)
    np.testing.assert_allclose(bench["pilqr.cost"], env["pilqr.cost"], rtol=0.01, atol=0.01)
    assert not (tmp_path / "bench" / "bench_rollouts" / "iteration_0000").exists()  # checkpointed: gone


def test_a_bench_run_stopped_by_the_robot_mid_iteration_resumes_with_nothing_lost(
    demo, tmp_path, monkeypatch, caplog
):
    reference = PILQRTrainer(_task(demo, bench=True), _config(tmp_path / "whole", 2))
    reference.train(progress=False)

    send = UR5Sim.send_action
    deltas = {"n": 0}
    stop_at = ROLLOUTS * HORIZON + HORIZON + 2  # iteration 1: its first rollout done, the second under way

    def failing(self, action):
        if "delta_x.vel" in action:
            deltas["n"] += 1
            if deltas["n"] == stop_at:
                raise ConnectionError("RTDE connection to the UR5 was lost mid-episode")
        return send(self, action)

    out = tmp_path / "stopped"
    monkeypatch.setattr(UR5Sim, "send_action", failing)
    with pytest.raises(BenchStopError, match="lost mid-episode"):
        PILQRTrainer(_task(demo, bench=True), _config(out, 2)).train(progress=False)
    monkeypatch.setattr(UR5Sim, "send_action", send)
    assert (out / "checkpoints" / "iteration_0001" / "progress.json").exists()  # iteration 0 is kept
    assert sorted(p.name for p in (out / "bench_rollouts" / "iteration_0001").iterdir()) == ["rollout_000.pt"]
    assert len(_rollouts(out / "rollouts")["action"]) == (ROLLOUTS + 1) * HORIZON  # each written when done

    with caplog.at_level(logging.INFO, logger="lerobot_fold.pilqr.bench_sampling"):
        resumed = PILQRTrainer(_task(demo, bench=True), _config(out, 2, resume=True))
        resumed.train(progress=False)
    assert "rollout 0 read back" in caplog.text  # not sampled on the robot again
    for a, b in (
        (resumed.learner.policy.K, reference.learner.policy.K),
        (resumed.learner.policy.k, reference.learner.policy.k),
    ):
        np.testing.assert_array_equal(a, b)
    whole, kept = _rollouts(tmp_path / "whole" / "rollouts"), _rollouts(out / "rollouts")
    for key in whole:
        np.testing.assert_array_equal(kept[key], whole[key])
    assert not (out / "bench_rollouts" / "iteration_0001").exists()
