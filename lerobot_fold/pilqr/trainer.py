"""PILQR training loop on TorchRL: batched env rollouts, per-iteration updates, loggers and checkpoints.

PILQR: Chebotar et al., arXiv 1703.03078 (the paper's Sec. III-C).
"""

from __future__ import annotations

import json
import logging
import pickle
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from safetensors.numpy import load_file, save_file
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
from tqdm.auto import tqdm

from lerobot_fold.pilqr.actor import TVLGActor, tvlg_module
from lerobot_fold.pilqr.algorithm import PILQR, PILQRConfig
from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.ray_backend import BACKENDS, RayRollouts
from lerobot_fold.pilqr.rollout_dataset import (
    RolloutDatasetWriter,
    RolloutRecord,
    RolloutsConfig,
    rollout_columns,
)
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.validation import require_choice

log = logging.getLogger(__name__)
LOGGERS = ("csv", "tensorboard", "both", "none")
CostModel = Callable[[np.ndarray, np.ndarray, np.ndarray], QuadraticCost]


@dataclass
class TrainingTask:
    """What the trainer learns on.

    Args:
        name: label for logs.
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


@dataclass
class TrainerConfig:
    """Args:
    iterations: PILQR iterations.
    rollouts_per_iteration: N rollouts sampled per iteration.
    num_envs: envs stepped together (rollouts are collected in ⌈N / num_envs⌉ rounds).
    parallel: ParallelEnv (one process per env) instead of SerialEnv.
    seed: seeds env resets and exploration noise; a run is reproducible from (config, seed).
    output_dir: checkpoints (iteration_XXXX/), logs (csv/ and tensorboard/), final policy.
    logger: csv, tensorboard, both or none.
    resume: continue from the newest checkpoint in output_dir.
    eval_rollouts: noise-free rollouts after each iteration (not used for learning), 0 to skip.
    rollouts: the rollouts dataset, ``output_dir/rollouts`` (`RolloutsConfig`).
    backend: local (this machine: ``num_envs`` envs, `ParallelEnv` or `SerialEnv`) or ray (the rounds
        of ``num_envs`` rollouts spread over Ray actors, `lerobot_fold.pilqr.ray_backend`); the same
        seeds give the same rollouts on both.
    ray_address: the Ray cluster (``auto``, ``host:port``); None starts a local one.
    ray_workers: Ray actors (one CPU each); None: one per round of the iteration.
    """

    iterations: int = 10
    rollouts_per_iteration: int = 10
    num_envs: int = 10
    parallel: bool = False
    seed: int = 0
    output_dir: Path = Path("outputs/pilqr")
    logger: str = "csv"
    resume: bool = False
    eval_rollouts: int = 0
    pilqr: PILQRConfig = field(default_factory=PILQRConfig)
    rollouts: RolloutsConfig = field(default_factory=RolloutsConfig)
    backend: str = "local"
    ray_address: str | None = None
    ray_workers: int | None = None

    def __post_init__(self):
        require_choice("logger", self.logger, LOGGERS)
        require_choice("backend", self.backend, BACKENDS)
        if self.ray_workers is not None and self.ray_workers < 1:
            raise ValueError(f"ray_workers={self.ray_workers} must be >= 1")
        if self.iterations < 1 or self.rollouts_per_iteration < 2 or self.num_envs < 1:
            raise ValueError(f"iterations={self.iterations} >= 1, rollouts_per_iteration={self.rollouts_per_iteration}"
                             f" >= 2 and num_envs={self.num_envs} >= 1 are required")
        if self.pilqr.mode != "lqr_flm" and self.pilqr.pi2_kl_step >= np.log(self.rollouts_per_iteration):
            raise ValueError(f"pi2_kl_step={self.pilqr.pi2_kl_step} must be < log(rollouts_per_iteration) = "
                             f"{np.log(self.rollouts_per_iteration):.3f}: raise rollouts_per_iteration or lower "
                             "pi2_kl_step (at log N the PI2 weights collapse onto one rollout)")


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


@dataclass
class Rollouts:
    """Arrays [N, T, ·] of one iteration: states, actions, noise, per-step costs."""

    X: np.ndarray
    U: np.ndarray
    noise: np.ndarray
    costs: np.ndarray
    success: np.ndarray | None = None  # [N] bool, if the task reports it
    columns: dict[str, np.ndarray] = field(default_factory=dict)  # the rollouts dataset's, [N, T, ...]

    def __len__(self) -> int:
        return len(self.X)

    def finite(self) -> tuple["Rollouts", int]:
        """The rollouts whose states, actions and costs are all finite, and how many were dropped."""
        ok = np.all(np.isfinite(self.costs), axis=1) & np.all(np.isfinite(self.X), axis=(1, 2)) \
            & np.all(np.isfinite(self.U), axis=(1, 2))
        success = None if self.success is None else self.success[ok]
        return Rollouts(self.X[ok], self.U[ok], self.noise[ok], self.costs[ok], success), int((~ok).sum())


def round_seed(seed: int, round_index: int, width: int) -> int:
    """The seed of round ``round_index`` of an iteration seeded ``seed``: its ``width`` env resets and
    the exploration noise of its rollouts."""
    return seed + round_index * width


def collect_round(env: EnvBase, actor: TVLGActor, horizon: int, seed: int):
    """One round: a rollout of ``actor`` in each of the batched ``env``'s envs, seeded ``seed``
    (a TensorDict [width, horizon])."""
    env.set_seed(seed)
    actor.reseed(seed)
    with torch.no_grad():
        return env.rollout(horizon, tvlg_module(actor), break_when_any_done=False)


def collect(env: EnvBase, actor: TVLGActor, n: int, horizon: int, seed: int,
            success_key: str | None = None, record: RolloutRecord | None = None) -> Rollouts:
    """n rollouts of ``actor`` in the batched ``env``, reproducible from ``seed``; with ``record``, their
    columns for the rollouts dataset too (`rollout_columns`)."""
    width = env.batch_size[0]
    parts = [collect_round(env, actor, horizon, round_seed(seed, r, width)) for r in range(int(np.ceil(n / width)))]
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
                record: RolloutRecord | None = None, deterministic: bool = False) -> Rollouts:
        actor = TVLGActor(policy, deterministic=deterministic)
        return collect(self.env, actor, n, self.task.horizon, seed, success_key, record)

    def close(self) -> None:
        self.env.close(raise_if_closed=False)  # never started when a resumed run had nothing left to do


class PILQRTrainer:
    """Runs PILQR iterations of ``task`` under ``config`` with checkpoints, resume and logging."""

    def __init__(self, task: TrainingTask, config: TrainerConfig):
        self.task, self.config = task, config
        self.output_dir = Path(config.output_dir)
        self.learner = PILQR(task.initial_policy(), config.pilqr, seed=config.seed)
        self.history: list[dict] = []
        self.rollouts_used = 0
        if config.resume:
            self._load_latest()

    # ------------------------------------------------------------------ checkpoints
    def _checkpoint_dir(self, iteration: int) -> Path:
        return self.output_dir / "checkpoints" / f"iteration_{iteration:04d}"

    def save_checkpoint(self) -> Path:
        d = self._checkpoint_dir(self.learner.iteration)
        d.mkdir(parents=True, exist_ok=True)
        p = self.learner.policy
        save_file({"K": p.K, "k": p.k, "cov": p.cov, "step_mult": self.learner.step_mult}, str(d / "tvlg.safetensors"))
        with open(d / "learner_state.pkl", "wb") as fh:
            pickle.dump({"prior": self.learner.prior, "iteration": self.learner.iteration}, fh)
        (d / "progress.json").write_text(json.dumps({"history": self.history, "rollouts_used": self.rollouts_used,
                                                     "task": self.task.name}, indent=1))
        return d

    def _load_latest(self) -> None:
        root = self.output_dir / "checkpoints"
        dirs = sorted(root.glob("iteration_*")) if root.exists() else []
        dirs = [d for d in dirs if (d / "progress.json").exists()]
        if not dirs:
            log.warning("resume: no checkpoint under %s, starting from iteration 0", root)
            return
        self.load_checkpoint(int(dirs[-1].name.split("_")[-1]))

    def load_checkpoint(self, iteration: int) -> None:
        """The learner (controller, step multipliers, dynamics prior) and progress as checkpointed after
        ``iteration`` updates (0: the initial controller and a fresh prior)."""
        if iteration == 0:
            self.learner = PILQR(self.task.initial_policy(), self.config.pilqr, seed=self.config.seed)
            self.history, self.rollouts_used = [], 0
            return
        d = self._checkpoint_dir(iteration)
        if not (d / "progress.json").exists():
            raise FileNotFoundError(f"no checkpoint of iteration {iteration}: {d} is missing or incomplete")
        arrays = load_file(str(d / "tvlg.safetensors"))
        policy = TVLG(arrays["K"], arrays["k"], arrays["cov"])
        init = self.learner.policy
        if (policy.T, policy.dX, policy.dU) != (init.T, init.dX, init.dU):
            raise ValueError(f"checkpoint {d} holds a TVLG of T={policy.T} dX={policy.dX} dU={policy.dU}, the task "
                             f"needs T={init.T} dX={init.dX} dU={init.dU}: use another output_dir")
        with open(d / "learner_state.pkl", "rb") as fh:
            state = pickle.load(fh)
        self.learner.policy, self.learner.step_mult = policy, arrays["step_mult"]
        self.learner.prior, self.learner.iteration = state["prior"], state["iteration"]
        progress = json.loads((d / "progress.json").read_text())
        self.history, self.rollouts_used = progress["history"], progress["rollouts_used"]
        log.info("loaded %s (iteration %d, %d rollouts used)", d, self.learner.iteration, self.rollouts_used)

    # ------------------------------------------------------------------ logging
    def _make_loggers(self) -> list:
        from torchrl.record.loggers import CSVLogger, TensorboardLogger

        kinds = {"csv": ["csv"], "tensorboard": ["tensorboard"], "both": ["csv", "tensorboard"], "none": []}
        loggers = []
        for kind in kinds[self.config.logger]:
            if kind == "csv":
                loggers.append(CSVLogger(exp_name="csv", log_dir=str(self.output_dir)))
            else:
                loggers.append(TensorboardLogger(exp_name="tensorboard", log_dir=str(self.output_dir)))
        return loggers

    # ------------------------------------------------------------------ training
    def iteration_seed(self, iteration: int) -> int:
        return self.config.seed * 1_000_003 + iteration * 10_007

    def evaluate(self, sampler: LocalRollouts | RayRollouts, n: int, seed: int) -> float:
        """Mean total cost of n noise-free rollouts of the current controller."""
        return float(sampler.collect(self.learner.policy, n, seed, deterministic=True).costs.sum(axis=1).mean())

    def train(self, progress: bool = True) -> TVLG:
        cfg = self.config
        self.output_dir.mkdir(parents=True, exist_ok=True)
        (self.output_dir / "trainer_config.json").write_text(json.dumps(asdict(cfg), default=str, indent=1))
        loggers = self._make_loggers()
        writer = None
        if cfg.rollouts.enabled:
            writer = RolloutDatasetWriter(self.output_dir / "rollouts", self.task.record or RolloutRecord(task=self.task.name),
                                          cfg.rollouts, self.task.state_names, self.task.action_names,
                                          episodes_expected=self.rollouts_used)
        width, videos = min(cfg.num_envs, cfg.rollouts_per_iteration), cfg.rollouts.enabled and cfg.rollouts.video
        if cfg.backend == "ray":
            rounds = int(np.ceil(cfg.rollouts_per_iteration / width))
            sampler = RayRollouts(self.task, width, videos, cfg.ray_workers or rounds, cfg.ray_address)
        else:
            sampler = LocalRollouts(self.task, width, cfg.parallel, videos)
        start = self.learner.iteration
        bar = tqdm(range(start, cfg.iterations), initial=start, total=cfg.iterations, disable=not progress,
                   desc=f"PILQR {self.task.name}")
        try:
            for it in bar:
                t0 = time.perf_counter()
                record = (self.task.record or RolloutRecord()) if writer else None
                batch = sampler.collect(self.learner.policy, cfg.rollouts_per_iteration, self.iteration_seed(it),
                                        self.task.success_key, record)
                t_write = time.perf_counter()
                if writer:
                    writer.write(it, batch.columns)
                t_write = time.perf_counter() - t_write
                self.rollouts_used += len(batch)
                success_rate = None if batch.success is None else float(batch.success.mean())
                batch, dropped = batch.finite()
                if dropped:
                    log.warning("iteration %d: skipped %d rollout(s) with NaN/inf states or costs "
                                "(a crashed simulation or a failing cost)", it, dropped)
                if len(batch) < 2:
                    raise RuntimeError(f"iteration {it}: only {len(batch)} usable rollout(s) of "
                                       f"{cfg.rollouts_per_iteration}; every rollout crashed or gave NaN costs")
                cost_model = self.task.cost_model(batch.X, batch.U, batch.costs)
                info = self.learner.update(batch.X, batch.U, batch.noise, batch.costs, cost_model)
                info.update(skipped_rollouts=dropped, rollouts_used=self.rollouts_used,
                            seconds=time.perf_counter() - t0, rollouts_write_seconds=t_write)
                if success_rate is not None:
                    info["success_rate"] = success_rate
                if cfg.eval_rollouts:
                    info["eval_cost"] = self.evaluate(sampler, cfg.eval_rollouts, self.iteration_seed(it) + 7)
                self.history.append(info)
                for lg in loggers:
                    for key, value in info.items():
                        if isinstance(value, (int, float, bool)):
                            lg.log_scalar(key, float(value), step=self.rollouts_used)
                self.save_checkpoint()
                bar.set_postfix(cost=f"{info['mean_cost']:.3g}", rollouts=self.rollouts_used)
        finally:
            sampler.close()
        return self.learner.policy
