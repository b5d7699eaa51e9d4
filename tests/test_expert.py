"""The scripted expert folds: every phase of every fold succeeds, and the cloth stays physical."""

import numpy as np
import pytest

from lerobot_fold.sim.env import FoldEnv
from lerobot_fold.sim.rollout import run_expert_episode

SEEDS = range(10)
MAX_EDGE_STRETCH = 0.3  # no mesh edge longer than 1.3x its rest length


def _edge_stretch(env) -> float:
    w = env.world
    e = w.garment_mesh.edges
    rest = np.linalg.norm(w.garment_mesh.vertices[e[:, 0]] - w.garment_mesh.vertices[e[:, 1]], axis=1)
    v = w.garment_vertices()
    return float((np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1) / rest).max() - 1.0)


def _fold(task, garment, seed, embodiment="robot"):
    env = FoldEnv(task=task, garment=garment, embodiment=embodiment, seed=seed, depth=False,
                  image_width=160, image_height=120)
    try:
        summary = run_expert_episode(env, seed)
        assert np.isfinite(env.world.garment_vertices()).all()
        stretch = _edge_stretch(env)
    finally:
        env.close()
    return summary, stretch


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_expert_folds_a_tshirt_left_right_then_mid(seed):
    for task in ("left_fold", "right_fold", "mid_fold"):
        summary, stretch = _fold(task, "tshirt", seed)
        assert summary.phases == {p: True for p in summary.phases}, (task, summary.to_json())
        assert summary.success and summary.fold_fraction >= 0.8
        assert stretch < MAX_EDGE_STRETCH, (task, stretch)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("task", ["left_fold", "right_fold"])
def test_expert_folds_shorts(task, seed):
    summary, stretch = _fold(task, "shorts", seed)
    assert summary.success, summary.to_json()
    assert stretch < MAX_EDGE_STRETCH


@pytest.mark.slow
@pytest.mark.parametrize("task", ["left_fold", "mid_fold"])
def test_demonstrator_tool_folds_too(task):
    summary, _ = _fold(task, "tshirt", 0, embodiment="human")
    assert summary.success, summary.to_json()
