"""The PILQR trainer on TorchRL: learning, resume, skipped crashed rollouts, logs."""

import logging

import numpy as np
import pytest

from lerobot_fold.pilqr import TVLG, PILQRConfig
from lerobot_fold.pilqr.toy_task import (
    PointContactCost,
    PointContactEnv,
    PointContactParams,
    point_contact_task,
)
from lerobot_fold.pilqr.trainer import PILQRTrainer, TrainerConfig, TrainingTask

PARAMS = PointContactParams(horizon=25)


def toy_task(make_env=None) -> TrainingTask:
    return point_contact_task(PARAMS, make_env)


def config(tmp_path, name, iterations, **kw) -> TrainerConfig:
    return TrainerConfig(
        iterations=iterations,
        rollouts_per_iteration=12,
        num_envs=12,
        seed=3,
        output_dir=tmp_path / name,
        pilqr=PILQRConfig(damping=10.0, pi2_kl_step=1.0),
        **kw,
    )


def test_pilqr_lowers_the_true_cost(tmp_path):
    trainer = PILQRTrainer(toy_task(), config(tmp_path, "run", 6))
    trainer.train(progress=False)
    costs = [h["mean_cost"] for h in trainer.history]
    assert costs[-1] < 0.3 * costs[0], costs
    assert trainer.rollouts_used == 72
    csv = list((tmp_path / "run").rglob("mean_cost.csv"))
    assert csv and len(csv[0].read_text().strip().splitlines()) == 6


def test_resume_reproduces_an_uninterrupted_run(tmp_path):
    full = PILQRTrainer(toy_task(), config(tmp_path, "full", 4))
    full.train(progress=False)
    part = PILQRTrainer(toy_task(), config(tmp_path, "part", 2))
    part.train(progress=False)
    resumed = PILQRTrainer(toy_task(), config(tmp_path, "part", 4, resume=True))
    assert resumed.learner.iteration == 2
    resumed.train(progress=False)
    np.testing.assert_allclose(resumed.learner.policy.k, full.learner.policy.k, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(resumed.learner.policy.K, full.learner.policy.K, rtol=1e-9, atol=1e-12)
    assert [h["mean_cost"] for h in resumed.history] == pytest.approx([h["mean_cost"] for h in full.history])
    # Resuming a finished run does nothing more and gives its controller back.
    again = PILQRTrainer(toy_task(), config(tmp_path, "part", 4, resume=True))
    np.testing.assert_array_equal(again.train(progress=False).k, resumed.learner.policy.k)
    assert again.rollouts_used == resumed.rollouts_used


def test_a_checkpoint_of_another_task_is_not_resumed(tmp_path):
    PILQRTrainer(toy_task(), config(tmp_path, "run", 1)).train(progress=False)
    other = toy_task()
    other.name = "point_contact_board"
    with pytest.raises(ValueError, match="another cost, action frame or variation"):
        PILQRTrainer(other, config(tmp_path, "run", 2, resume=True))


class CrashingEnv(PointContactEnv):
    """Raises in step 5 of the episodes whose start lands left of x = 0 (about half of them)."""

    def reset(self, *, seed=None, options=None):
        out = super().reset(seed=seed, options=options)
        self.crash_at = 5 if self.p[0] < 0 else None
        self.steps = 0
        return out

    def step(self, action):
        self.steps += 1
        if self.crash_at is not None and self.steps == self.crash_at:
            raise RuntimeError("the simulation diverged")
        return super().step(action)


class CrashSafe(PointContactEnv):
    """A CrashingEnv whose crash becomes NaN costs for the rest of the episode (as FoldPILQREnv does)."""

    def __init__(self):
        super().__init__(PARAMS)
        self.inner = CrashingEnv(PARAMS)
        self.crashed = False

    def reset(self, *, seed=None, options=None):
        self.crashed = False
        return self.inner.reset(seed=seed, options=options)

    def step(self, action):
        if self.crashed:
            return self.inner._obs(), float("nan"), False, False, {}
        try:
            return self.inner.step(action)
        except RuntimeError:
            self.crashed = True
            return self.inner._obs(), float("nan"), False, False, {}


def test_crashed_rollouts_are_skipped_and_logged(tmp_path, caplog):
    trainer = PILQRTrainer(toy_task(CrashSafe), config(tmp_path, "crash", 2))
    with caplog.at_level(logging.WARNING):
        trainer.train(progress=False)
    skipped = [h["skipped_rollouts"] for h in trainer.history]
    assert all(0 < s < 12 for s in skipped), skipped
    assert "skipped" in caplog.text
    assert np.all(np.isfinite(trainer.learner.policy.k))


def test_all_rollouts_crashing_is_a_clear_error(tmp_path):
    class AlwaysNaN(PointContactEnv):
        def step(self, action):
            obs, _, term, trunc, info = super().step(action)
            return obs, float("nan"), term, trunc, info

    with pytest.raises(RuntimeError, match="usable rollout"):
        PILQRTrainer(toy_task(lambda: AlwaysNaN(PARAMS)), config(tmp_path, "nan", 1)).train(progress=False)


def test_a_pi2_step_that_would_collapse_the_weights_is_refused_up_front(tmp_path):
    with pytest.raises(ValueError, match="rollouts_per_iteration"):
        TrainerConfig(rollouts_per_iteration=2, pilqr=PILQRConfig(pi2_kl_step=1.0), output_dir=tmp_path)
    TrainerConfig(
        rollouts_per_iteration=2, pilqr=PILQRConfig(mode="lqr_flm", pi2_kl_step=1.0), output_dir=tmp_path
    )


def test_resume_refuses_a_checkpoint_of_another_shape(tmp_path):
    PILQRTrainer(toy_task(), config(tmp_path, "shape", 1)).train(progress=False)
    other = TrainingTask(
        "other",
        lambda: PointContactEnv(PARAMS),
        ("position", "velocity"),
        10,
        PointContactCost(PARAMS),
        lambda: TVLG.initial(10, 4, 2, std=1.0),
    )
    with pytest.raises(ValueError, match="another output_dir"):
        PILQRTrainer(other, config(tmp_path, "shape", 2, resume=True))


def test_a_world_pool_resets_into_the_same_worlds_with_fresh_noise(tmp_path):
    from lerobot_fold.pilqr.sampling import LocalRollouts, world_rounds

    assert world_rounds(5, 0, 2, 3, 4) is None
    pool = world_rounds(5, 6, 2, 0, 3)
    assert pool == [5, 7, 9]  # iteration 0's own round seeds: a pool changes nothing in iteration 0
    assert world_rounds(5, 6, 2, 1, 2) == [9, 5]  # later iterations take the pool's rounds in turn
    sampler = LocalRollouts(toy_task(), 4, parallel=False, videos=False)
    policy = TVLG.initial(PARAMS.horizon, 4, 2, std=1.0)
    try:
        first = sampler.collect(policy, 8, seed=100, world_seeds=[1, 2])
        again = sampler.collect(policy, 8, seed=200, world_seeds=[1, 2])
        fresh = sampler.collect(policy, 8, seed=200)
    finally:
        sampler.close()
    np.testing.assert_array_equal(first.X[:, 0], again.X[:, 0])  # the same 8 starts
    assert np.abs(first.noise - again.noise).max() > 0.1  # but other exploration
    assert np.abs(first.X[:, 0] - fresh.X[:, 0]).max() > 1e-3
    assert len({tuple(x) for x in first.X[:, 0].round(9)}) == 8  # 8 distinct worlds in the pool


def test_a_world_pool_that_splits_a_round_is_refused(tmp_path):
    with pytest.raises(ValueError, match="world_pool=5 must be 0 or a positive multiple of the 12"):
        config(tmp_path, "pool", 1, world_pool=5)


@pytest.mark.parametrize("parallel", [False, True])
def test_each_env_sampling_its_rollouts_gives_what_stepping_the_batch_together_gives(parallel):
    """`collect` has every env of the batch sample its rollouts in one call (in its own process under
    ParallelEnv); the rollouts are those of TorchRL stepping the batch with one actor drawing the noise."""
    import torch

    from lerobot_fold.pilqr.actor import TVLGActor, tvlg_module
    from lerobot_fold.pilqr.sampling import collect, make_torchrl_env, round_seed

    task = toy_task()
    rng = np.random.default_rng(0)
    policy = TVLG.initial(PARAMS.horizon, 4, 2, std=0.5, k=rng.normal(size=(PARAMS.horizon, 2)))
    policy.K[:] = 0.1 * rng.normal(size=policy.K.shape)
    env = make_torchrl_env(task, 3, parallel=parallel)
    try:
        got = collect(env, policy, 5, PARAMS.horizon, seed=40)
        rounds = []
        for r in range(2):  # the batch stepped together, as a single TorchRL rollout
            seed = round_seed(40, r, 3)
            env.set_seed(seed)
            with torch.no_grad():
                rounds.append(
                    env.rollout(
                        PARAMS.horizon, tvlg_module(TVLGActor(policy, seed=seed)), break_when_any_done=False
                    )
                )
    finally:
        env.close()
    td = torch.cat(rounds, 0)[:5]
    np.testing.assert_array_equal(got.noise, td["noise"].double().numpy())
    np.testing.assert_array_equal(got.U, td["action"].double().numpy())
    np.testing.assert_array_equal(got.X, td["observation"].double().numpy())
    assert len({tuple(x) for x in got.X[:, 0].round(9)}) == 5  # five worlds


def test_keep_lowest_cost_returns_the_controller_its_cheapest_rollouts_came_from(tmp_path):
    """Iteration i's rollouts are the controller after i updates (checkpoint iteration_<i>): the run
    returns that one, not the last update, which no rollout has measured."""
    trainer = PILQRTrainer(toy_task(), config(tmp_path, "run", 4, keep="lowest_cost"))
    kept = trainer.train(progress=False)
    costs = [h["mean_cost"] for h in trainer.history]
    best = int(np.argmin(costs))
    assert trainer.kept_iteration == best and trainer.learner.iteration == 4
    assert best > 0  # the toy learns: an updated controller is the cheapest
    from safetensors.numpy import load_file

    saved = load_file(str(tmp_path / "run" / "checkpoints" / f"iteration_{best:04d}" / "tvlg.safetensors"))
    np.testing.assert_array_equal(kept.k, saved["k"])
    assert not np.allclose(kept.k, trainer.learner.policy.k)
    last = PILQRTrainer(toy_task(), config(tmp_path, "run", 4, keep="last", resume=True))
    np.testing.assert_array_equal(last.train(progress=False).k, trainer.learner.policy.k)
    assert last.kept_iteration == 4


def test_patience_stops_a_run_whose_cost_no_longer_falls(tmp_path):
    """A cost that no controller can lower (every weight 0): iteration 0 stays the lowest (a tie is not
    lower), so patience 2 stops after iterations 1 and 2, and the initial controller is kept."""
    flat = PointContactParams(horizon=25, w_pos=0.0, w_u=0.0, bonus=0.0)
    task = point_contact_task(flat)
    trainer = PILQRTrainer(task, config(tmp_path, "flat", 10, keep="lowest_cost", patience=2))
    kept = trainer.train(progress=False)
    assert len(trainer.history) == 3 and trainer.rollouts_used == 36
    assert trainer.kept_iteration == 0
    np.testing.assert_array_equal(kept.k, task.initial_policy().k)
    # Resumed with its patience spent, it samples nothing more.
    again = PILQRTrainer(task, config(tmp_path, "flat", 10, keep="lowest_cost", patience=2, resume=True))
    again.train(progress=False)
    assert again.rollouts_used == 36


@pytest.mark.parametrize(
    ("costs", "patience", "stopped"),
    [
        ([5.0, 4.0, 3.0], 1, False),
        ([5.0, 4.0, 4.5], 1, True),
        ([5.0, 6.0, 7.0], 2, True),
        ([5.0, 6.0], 2, False),
    ],
)
def test_stopped_improving(costs, patience, stopped):
    from lerobot_fold.pilqr.keep import stopped_improving

    assert stopped_improving(costs, patience) is stopped
    assert stopped_improving(costs, None) is False
