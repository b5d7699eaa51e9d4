"""Sampling PILQR's rollouts with TorchRL on this machine: the task, its batched env, the rounds.

An iteration's N rollouts are sampled in rounds of ``width`` envs; round r resets its envs and
seeds the controller's exploration noise with `round_seed`, so a round is reproducible wherever it
runs (`LocalRollouts` here, `lerobot_fold.pilqr.ray_backend.RayRollouts` on Ray workers).

Each env of the batch (`RolloutEnv`) samples its rollouts itself, TorchRL's `EnvBase.rollout` of
the TVLG with its seed and its row of each round's noise (`batch_seeds`, `round_noise`: what
stepping the batch together gave it), called on every env of the batch at once through
`SerialEnv` / `ParallelEnv`'s method dispatch. Under `ParallelEnv` a worker process so samples all
its rollouts of an iteration without an exchange with the trainer: the trainer hands out the
controller, the seeds and the noise, and gets the rollouts back. (Stepping a `ParallelEnv` from the
trainer costs a round trip of every step's camera frame, and the workers wait for each other at
every step; `benchmarks/iteration_profile.py` measures both.)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from torchrl._utils import seed_generator
from torchrl.envs import (
    CatTensors,
    Compose,
    EnvBase,
    ExcludeTransform,
    GymWrapper,
    ParallelEnv,
    RemoveEmptySpecs,
    SerialEnv,
    StepCounter,
    Transform,
    TransformedEnv,
)
from torchrl.envs.gym_like import default_info_dict_reader

from lerobot_fold.pilqr.actor import TVLGActor, round_noise, tvlg_module
from lerobot_fold.pilqr.cost import StepCost
from lerobot_fold.pilqr.rollout_dataset import RolloutRecord, Rollouts, rollout_columns
from lerobot_fold.pilqr.tvlg import TVLG


@dataclass
class TrainingTask:
    """What the trainer learns on.

    Args:
        name: label for logs, and what a resumed run checks its checkpoint against.
        make_env: builds one gymnasium env whose Dict observation holds ``state_keys``; it must not
            terminate early. Its reward (after ``transforms``) is −``cost.step_cost`` of (x_t, u_t).
        state_keys: observation entries concatenated (in this order) into the TVLG state x.
        horizon: T, steps per rollout.
        cost: the per-step loss (`StepCost`); the trainer takes the LQR step's model from its ``model``.
        initial_policy: the TVLG the first iteration samples with.
        success_key: a boolean ``info`` entry of the env; the share of rollouts where it was ever
            true is logged as ``success_rate`` (None: not logged).
        transforms: builds the TorchRL transforms applied to each env after its step counter and
            before the state is concatenated (e.g. one that computes the state and cost from pixels).
        record: what the rollouts dataset stores besides x, u, noise and cost (None: only those);
            its ``outcomes`` are read from ``info`` too, and its ``videos`` are dropped from the
            rollouts when they are not recorded.
        state_names, action_names: the entries of x and u, for the dataset's feature names.
        bench: ``make_env`` drives one robot (`lerobot_fold.learn.bench_env.RobotFoldEnv`): rollouts one
            at a time, each kept as soon as it is done (`lerobot_fold.pilqr.bench_sampling`).
    """

    name: str
    make_env: Callable[[], gym.Env]
    state_keys: tuple[str, ...]
    horizon: int
    cost: StepCost
    initial_policy: Callable[[], TVLG]
    success_key: str | None = None
    transforms: Callable[[], list[Transform]] | None = None
    record: RolloutRecord | None = None
    state_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None
    bench: bool = False

    def info_keys(self) -> list[str]:
        """The ``info`` entries the rollouts carry: success, and the record's outcomes."""
        keys = [self.success_key] if self.success_key else []
        outcomes = self.record.outcomes.values() if self.record else ()
        return keys + [key for key, _ in outcomes if key not in keys]


class RolloutEnv(TransformedEnv):
    """One env of a task's batch, under its transforms, that samples whole rollouts of a TVLG itself
    (`sample_rollouts`); ``index``: its place in the batch, which seed and row of noise it takes."""

    def __init__(self, env: EnvBase, transform: Transform, index: int = 0):
        super().__init__(env, transform)
        self.__dict__["rollout_index"] = index

    def sample_rollouts(
        self,
        policy: tuple[np.ndarray, np.ndarray, np.ndarray],
        rounds: list[tuple[list[int], np.ndarray | None]],
        horizon: int,
    ) -> list:
        """This env's rollout [horizon] of each round, with the TVLG (K, k, cov) ``policy``: a round is the
        batch's seeds (`batch_seeds`) and its noise [width, horizon, dU] (`round_noise`; None: the mean
        action, ε = 0); the env takes its own entry of each."""
        out, tvlg = [], TVLG(*policy)
        for seeds, noise in rounds:
            self.set_seed(seeds[self.rollout_index])
            own = None if noise is None else noise[self.rollout_index]
            actor = TVLGActor(tvlg, deterministic=noise is None, noise=own)
            with torch.no_grad():
                out.append(self.rollout(horizon, tvlg_module(actor), break_when_any_done=False))
        return out


def batch_seeds(seed: int, width: int) -> list[int]:
    """The seed each of ``width`` batched envs gets from TorchRL's ``set_seed(seed)`` on the batch (the
    first ``seed``, each next one TorchRL's successor of the one before)."""
    seeds = [seed]
    for _ in range(width - 1):
        seeds.append(seed_generator(seeds[-1]))
    return seeds


def make_torchrl_env(task: TrainingTask, num_envs: int, parallel: bool, videos: bool = False) -> EnvBase:
    """The task's gymnasium env under GymWrapper, StepCounter(T), the task's transforms and
    CatTensors(state_keys -> observation), ``num_envs`` `RolloutEnv`s in a `ParallelEnv` (one process
    each; with ``parallel``) or a `SerialEnv`; ``videos``: keep the frames its record names."""
    frames = list(task.record.videos.values()) if task.record and not videos else []

    def make(index: int = 0) -> EnvBase:
        base = GymWrapper(task.make_env())
        if task.info_keys():
            base.set_info_dict_reader(default_info_dict_reader(task.info_keys()))
        drop = [ExcludeTransform(*frames), RemoveEmptySpecs()] if frames else []
        return RolloutEnv(
            base,
            Compose(
                StepCounter(max_steps=task.horizon),
                *(task.transforms() if task.transforms else []),
                *drop,
                CatTensors(in_keys=list(task.state_keys), out_key="observation", del_keys=False, sort=False),
            ),
            index,
        )

    indices = [{"index": i} for i in range(num_envs)]
    if parallel and num_envs > 1:
        # no shared step buffers: the workers are never stepped from here (and with them the trainer
        # would spin on their done flags, a core's worth of CPU on a 2-core machine)
        return ParallelEnv(num_envs, make, create_env_kwargs=indices, use_buffers=False)
    return SerialEnv(num_envs, make, create_env_kwargs=indices)


def round_seed(seed: int, round_index: int, width: int) -> int:
    """The seed of round ``round_index`` of an iteration seeded ``seed``: its ``width`` env resets and
    the exploration noise of its rollouts."""
    return seed + round_index * width


def world_rounds(first_seed: int, pool: int, width: int, iteration: int, rounds: int) -> list[int] | None:
    """The reset seeds of an iteration's ``rounds`` rounds when training on a fixed ``pool`` of worlds
    (None for ``pool=0``: every round a fresh world). The pool is the ``pool // width`` rounds seeded
    as an iteration seeded ``first_seed`` would be; iterations take them in turn."""
    if not pool:
        return None
    seeds = [round_seed(first_seed, r, width) for r in range(pool // width)]
    return [seeds[(iteration * rounds + r) % len(seeds)] for r in range(rounds)]


def collect_rounds(
    env: EnvBase,
    policy: TVLG,
    horizon: int,
    rounds: list[tuple[int, int | None]],
    deterministic: bool = False,
) -> list:
    """Rounds of rollouts of ``policy``, each a TensorDict [width, horizon] of a rollout in each of the
    batched ``env``'s `RolloutEnv`s: round (seed, world_seed) seeds the exploration noise with
    ``seed`` and the env resets with ``world_seed`` (None: ``seed``); ``deterministic``: the mean
    action. Every env samples all its rounds in one call, the envs of a `ParallelEnv` side by side."""
    width = env.batch_size[0]
    jobs = [
        round_job(seed, world_seed, width, horizon, policy.dU, deterministic) for seed, world_seed in rounds
    ]
    return sample_jobs(env, policy, horizon, jobs)


def round_job(
    seed: int, world_seed: int | None, width: int, horizon: int, action_dim: int, deterministic: bool
) -> tuple[list[int], np.ndarray | None]:
    """A round's job for `sample_jobs`: the reset seed of each of its ``width`` envs (from
    ``world_seed``, None: ``seed``) and its exploration noise [width, horizon, dU] (None when
    ``deterministic``)."""
    resets = batch_seeds(seed if world_seed is None else world_seed, width)
    return resets, None if deterministic else round_noise(seed, width, horizon, action_dim)


def sample_jobs(env: EnvBase, policy: TVLG, horizon: int, jobs: list) -> list:
    """One TensorDict [width, horizon] per job (reset seeds, noise) of the batched ``env``."""
    if env.is_closed:
        env.start()
    per_env = env.sample_rollouts((policy.K, policy.k, policy.cov), jobs, horizon)
    return [torch.stack([rollouts[r] for rollouts in per_env], 0) for r in range(len(jobs))]


def collect(
    env: EnvBase,
    policy: TVLG,
    n: int,
    horizon: int,
    seed: int,
    success_key: str | None = None,
    record: RolloutRecord | None = None,
    world_seeds: list[int] | None = None,
    deterministic: bool = False,
) -> Rollouts:
    """n rollouts of ``policy`` in the batched ``env``, reproducible from ``seed``; with ``record``, their
    columns for the rollouts dataset too (`rollout_columns`); ``world_seeds``: round r resets its
    envs with ``world_seeds[r]`` (`world_rounds`); ``deterministic``: the mean action."""
    width = env.batch_size[0]
    rounds = [
        (round_seed(seed, r, width), world_seeds[r] if world_seeds else None)
        for r in range(int(np.ceil(n / width)))
    ]
    parts = collect_rounds(env, policy, horizon, rounds, deterministic)
    return rollouts_from(parts, n, horizon, success_key, record)


def rollouts_from(
    parts: list, n: int, horizon: int, success_key: str | None = None, record: RolloutRecord | None = None
) -> Rollouts:
    """The first n rollouts of the rounds ``parts`` (TensorDicts [width, horizon], in round order)."""
    td = torch.cat(parts, 0)[:n]
    step_success = (
        None if success_key is None else td["next", success_key].reshape(n, horizon, -1).any(dim=2).numpy()
    )
    batch = Rollouts(
        td["observation"].double().numpy(),
        td["action"].double().numpy(),
        td["noise"].double().numpy(),
        -td["next", "reward"].double().numpy()[..., 0],
        None if step_success is None else step_success.any(axis=1),
    )
    if record is not None:
        extras = {name: td[key].numpy() for name, (key, _) in record.observations.items()}
        extras |= {
            name: td["next", key].reshape(n, horizon, -1).numpy()
            for name, (key, _) in record.outcomes.items()
        }
        extras |= {name: td[key].numpy() for name, key in record.videos.items() if key in td.keys(True)}
        batch.columns = rollout_columns(
            td["observation"].numpy(),
            td["action"].numpy(),
            td["noise"].numpy(),
            -td["next", "reward"].numpy()[..., 0],
            step_success,
            extras,
        )
    return batch


class LocalRollouts:
    """Collects an iteration's rollouts on this machine: ``width`` envs (`ParallelEnv` with
    ``parallel``, else `SerialEnv`), in rounds (`collect`)."""

    def __init__(self, task: TrainingTask, width: int, parallel: bool, videos: bool):
        self.task, self.env = task, make_torchrl_env(task, width, parallel, videos=videos)

    def collect(
        self,
        policy: TVLG,
        n: int,
        seed: int,
        success_key: str | None = None,
        record: RolloutRecord | None = None,
        deterministic: bool = False,
        world_seeds: list[int] | None = None,
    ) -> Rollouts:
        return collect(
            self.env, policy, n, self.task.horizon, seed, success_key, record, world_seeds, deterministic
        )

    def close(self) -> None:
        self.env.close(raise_if_closed=False)  # never started when a resumed run had nothing left to do
