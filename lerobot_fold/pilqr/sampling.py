"""Sampling PILQR's rollouts with TorchRL on this machine: the task, its batched env, the rounds.

An iteration's N rollouts are sampled in rounds of ``width`` envs; round r resets its envs and
seeds the controller's exploration noise with `round_seed`, so a round is reproducible wherever it
runs (`LocalRollouts` here, `lerobot_fold.pilqr.ray_backend.RayRollouts` on Ray workers).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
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

from lerobot_fold.pilqr.actor import TVLGActor, tvlg_module
from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.rollout_dataset import RolloutRecord, Rollouts, rollout_columns
from lerobot_fold.pilqr.tvlg import TVLG

CostModel = Callable[[np.ndarray, np.ndarray, np.ndarray], QuadraticCost]


@dataclass
class TrainingTask:
    """What the trainer learns on.

    Args:
        name: label for logs, and what a resumed run checks its checkpoint against.
        make_env: builds one gymnasium env whose reward is minus the black-box per-step cost of
            (x_t, u_t) and whose Dict observation holds ``state_keys``; it must not terminate early.
        state_keys: observation entries concatenated (in this order) into the TVLG state x.
        horizon: T, steps per rollout.
        cost_model: (X [N,T,dX], U [N,T,dU], costs [N,T]) -> QuadraticCost (analytic surrogate or regression).
        initial_policy: the TVLG the first iteration samples with.
        success_key: a boolean ``info`` entry of the env; the share of rollouts where it was ever
            true is logged as ``success_rate`` (None: not logged).
        transforms: builds the TorchRL transforms applied to each env after its step counter and
            before the state is concatenated (e.g. one that computes the state and cost from pixels).
        record: what the rollouts dataset stores besides x, u, noise and cost (None: only those);
            its ``outcomes`` are read from ``info`` too, and its ``videos`` are dropped from the
            rollouts when they are not recorded.
        state_names, action_names: the entries of x and u, for the dataset's feature names.
    """

    name: str
    make_env: Callable[[], gym.Env]
    state_keys: tuple[str, ...]
    horizon: int
    cost_model: CostModel
    initial_policy: Callable[[], TVLG]
    success_key: str | None = None
    transforms: Callable[[], list[Transform]] | None = None
    record: RolloutRecord | None = None
    state_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None

    def info_keys(self) -> list[str]:
        """The ``info`` entries the rollouts carry: success, and the record's outcomes."""
        keys = [self.success_key] if self.success_key else []
        outcomes = self.record.outcomes.values() if self.record else ()
        return keys + [key for key, _ in outcomes if key not in keys]


def make_torchrl_env(task: TrainingTask, num_envs: int, parallel: bool, videos: bool = False) -> EnvBase:
    """The task's gymnasium env under GymWrapper, StepCounter(T), the task's transforms and
    CatTensors(state_keys -> observation); ``videos``: keep the frames its record names."""
    frames = list(task.record.videos.values()) if task.record and not videos else []

    def make() -> EnvBase:
        base = GymWrapper(task.make_env())
        if task.info_keys():
            base.set_info_dict_reader(default_info_dict_reader(task.info_keys()))
        drop = [ExcludeTransform(*frames), RemoveEmptySpecs()] if frames else []
        return TransformedEnv(base, Compose(
            StepCounter(max_steps=task.horizon), *(task.transforms() if task.transforms else []), *drop,
            CatTensors(in_keys=list(task.state_keys), out_key="observation", del_keys=False, sort=False)))

    cls = ParallelEnv if parallel and num_envs > 1 else SerialEnv
    return cls(num_envs, make)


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


def collect_round(env: EnvBase, actor: TVLGActor, horizon: int, seed: int, world_seed: int | None = None):
    """One round: a rollout of ``actor`` in each of the batched ``env``'s envs, seeded ``seed``
    (a TensorDict [width, horizon]); ``world_seed``: the env resets' seed instead (the noise keeps
    ``seed``)."""
    env.set_seed(seed if world_seed is None else world_seed)
    actor.reseed(seed)
    with torch.no_grad():
        return env.rollout(horizon, tvlg_module(actor), break_when_any_done=False)


def collect(env: EnvBase, actor: TVLGActor, n: int, horizon: int, seed: int,
            success_key: str | None = None, record: RolloutRecord | None = None,
            world_seeds: list[int] | None = None) -> Rollouts:
    """n rollouts of ``actor`` in the batched ``env``, reproducible from ``seed``; with ``record``, their
    columns for the rollouts dataset too (`rollout_columns`); ``world_seeds``: round r resets its
    envs with ``world_seeds[r]`` (`world_rounds`)."""
    width = env.batch_size[0]
    parts = [collect_round(env, actor, horizon, round_seed(seed, r, width), world_seeds[r] if world_seeds else None)
             for r in range(int(np.ceil(n / width)))]
    return rollouts_from(parts, n, horizon, success_key, record)


def rollouts_from(parts: list, n: int, horizon: int, success_key: str | None = None,
                  record: RolloutRecord | None = None) -> Rollouts:
    """The first n rollouts of the rounds ``parts`` (TensorDicts [width, horizon], in round order)."""
    td = torch.cat(parts, 0)[:n]
    step_success = None if success_key is None else td["next", success_key].reshape(n, horizon, -1).any(dim=2).numpy()
    batch = Rollouts(td["observation"].double().numpy(), td["action"].double().numpy(),
                     td["noise"].double().numpy(), -td["next", "reward"].double().numpy()[..., 0],
                     None if step_success is None else step_success.any(axis=1))
    if record is not None:
        extras = {name: td[key].numpy() for name, (key, _) in record.observations.items()}
        extras |= {name: td["next", key].reshape(n, horizon, -1).numpy() for name, (key, _) in record.outcomes.items()}
        extras |= {name: td[key].numpy() for name, key in record.videos.items() if key in td.keys(True)}
        batch.columns = rollout_columns(td["observation"].numpy(), td["action"].numpy(), td["noise"].numpy(),
                                        -td["next", "reward"].numpy()[..., 0], step_success, extras)
    return batch


class LocalRollouts:
    """Collects an iteration's rollouts on this machine: ``width`` envs (`ParallelEnv` with
    ``parallel``, else `SerialEnv`), in rounds (`collect`)."""

    def __init__(self, task: TrainingTask, width: int, parallel: bool, videos: bool):
        self.task, self.env = task, make_torchrl_env(task, width, parallel, videos=videos)

    def collect(self, policy: TVLG, n: int, seed: int, success_key: str | None = None,
                record: RolloutRecord | None = None, deterministic: bool = False,
                world_seeds: list[int] | None = None) -> Rollouts:
        actor = TVLGActor(policy, deterministic=deterministic)
        return collect(self.env, actor, n, self.task.horizon, seed, success_key, record, world_seeds)

    def close(self) -> None:
        self.env.close(raise_if_closed=False)  # never started when a resumed run had nothing left to do
