"""The scripted expert folds: every phase of every fold succeeds, and the cloth stays physical."""

import numpy as np
import pytest

from lerobot_fold.sim.env import FoldEnv
from lerobot_fold.sim.rollout import run_expert_episode

SEEDS = range(10)
# Edge stretch (length / rest length - 1) after a fold. The cloth as a whole stays near its rest
# lengths (99th percentile); a few edges caught in the crease of a three-layer stack stretch more,
# but none tears away (the maximum).
MAX_EDGE_STRETCH_P99 = 0.2
MAX_EDGE_STRETCH = 0.5


def _edge_stretch(env) -> tuple[float, float]:
    w = env.world
    e = w.garment_mesh.edges
    rest = np.linalg.norm(w.garment_mesh.vertices[e[:, 0]] - w.garment_mesh.vertices[e[:, 1]], axis=1)
    v = w.garment_vertices()
    ratio = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1) / rest - 1.0
    return float(np.percentile(ratio, 99)), float(ratio.max())


def _fold(task, garment, seed, embodiment="robot"):
    env = FoldEnv(
        task=task,
        garment=garment,
        embodiment=embodiment,
        seed=seed,
        pixels=False,  # the camera stream is not needed: the success judge renders its own view
    )
    try:
        summary = run_expert_episode(env, seed)
        assert np.isfinite(env.world.garment_vertices()).all()
        stretch = _edge_stretch(env)
    finally:
        env.close()
    return summary, stretch


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_expert_folds_a_tshirt_left_then_right(seed):
    for task in ("left_fold", "right_fold"):
        summary, stretch = _fold(task, "tshirt", seed)
        assert summary.phases == dict.fromkeys(summary.phases, True), (task, summary.to_json())
        assert summary.success and summary.fold_fraction >= 0.8
        assert stretch[0] < MAX_EDGE_STRETCH_P99 and stretch[1] < MAX_EDGE_STRETCH, (task, stretch)


@pytest.mark.slow
def test_expert_folds_the_mid_fold_on_eight_seeds_in_ten():
    """The mid fold, from the garment the side folds left, over the ten seeds. A seed counts when it
    folds and keeps its cloth physical. Two may not (docs/world.md, measured 2026-12-17): the
    protocol's board placement puts the bottom panel out of the UR5's reach when the board lies
    4-5 cm nearer the robot and turned (seed 0: 4.6 cm, -9.7 degrees), and the push ends in chaotic
    cloth contact that can stop it short or stretch the cloth under the plate (seed 2: 20.1% at the
    99th percentile)."""
    good = []
    for seed in SEEDS:
        summary, stretch = _fold("mid_fold", "tshirt", seed)
        good.append(
            (
                seed,
                bool(
                    summary.success
                    and summary.fold_fraction >= 0.8
                    and stretch[0] < MAX_EDGE_STRETCH_P99
                    and stretch[1] < MAX_EDGE_STRETCH
                ),
                round(summary.fold_fraction, 2),
                tuple(round(s, 3) for s in stretch),
            )
        )
    assert sum(ok for _, ok, _, _ in good) >= 8, good


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("task", ["left_fold", "right_fold"])
def test_expert_folds_shorts(task, seed):
    summary, stretch = _fold(task, "shorts", seed)
    assert summary.success, summary.to_json()
    assert stretch[0] < MAX_EDGE_STRETCH_P99 and stretch[1] < MAX_EDGE_STRETCH, stretch


@pytest.mark.slow
@pytest.mark.parametrize("task", ["left_fold", "mid_fold"])
def test_the_demonstrators_tool_folds_on_three_seeds_in_four(task):
    """The demonstrator's hand-held tool folds too. A rate over seeds, not one seed: MuJoCo's cloth
    differs between CPUs, and the mid fold of seed 0 misses the push on an AMD EPYC (AVX-512; fold error
    4.9 cm) though it folds on another machine."""
    outcomes = [(seed, _fold(task, "tshirt", seed, embodiment="human")[0]) for seed in range(4)]
    assert sum(s.success for _, s in outcomes) >= 3, [(seed, s.to_json()) for seed, s in outcomes]


@pytest.mark.slow
@pytest.mark.parametrize("ls_iterations", [19, 18])
def test_the_main_jobs_mid_fold_demonstration_folds_when_the_physics_is_perturbed(ls_iterations):
    """The demonstration `lerobot-fold-demo --task=mid_fold` records by default folds under the kind of
    difference another CPU makes: the solver's line search cut short by a step or two changes a
    fold's outcome by millimetres, as the floating point of another CPU does."""
    from lerobot_fold.cli.demo import DEMO_SEEDS

    seed = DEMO_SEEDS["mid_fold"]
    env = FoldEnv(
        task="mid_fold",
        garment="tshirt",
        embodiment="human",
        seed=seed,
        pixels=False,  # the camera stream is not needed: the success judge renders its own view
    )
    try:
        env.reset(seed=seed)
        env.world.model.opt.ls_iterations = ls_iterations
        summary = run_expert_episode(env, seed)
    finally:
        env.close()
    assert summary.success, summary.to_json()
