"""PILQR training loop on TorchRL: batched env rollouts, per-iteration updates, loggers and checkpoints.

PILQR: Chebotar et al., arXiv 1703.03078 (the paper's Sec. III-C).
"""

from __future__ import annotations

import logging
import pickle
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from safetensors.numpy import save
from threadpoolctl import threadpool_limits
from tqdm.auto import tqdm

from lerobot_fold.pilqr.algorithm import PILQR, PILQRConfig
from lerobot_fold.pilqr.bench_sampling import BenchRollouts, require_bench_settings
from lerobot_fold.pilqr.keep import KEEP, lowest_cost_iteration, stopped_improving
from lerobot_fold.pilqr.ray_backend import BACKENDS, RayRollouts
from lerobot_fold.pilqr.resume import (
    check_resume_settings,
    read_checkpoint_file,
    read_learner_state,
    read_progress,
    read_tvlg,
)
from lerobot_fold.pilqr.rollout_dataset import RolloutDatasetWriter, RolloutRecord, RolloutsConfig
from lerobot_fold.pilqr.sampling import (  # noqa: F401  (re-exported: the trainer's public names)
    LocalRollouts,
    Rollouts,
    TrainingTask,
    collect,
    make_torchrl_env,
    world_rounds,
)
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.files import atomic_write, run_lock, write_json
from lerobot_fold.utils.validation import require_choice

log = logging.getLogger(__name__)
LOGGERS = ("csv", "tensorboard", "both", "none")
TRAINER_CONFIG = "trainer_config.json"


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
    resume: continue from the newest checkpoint in output_dir, with the settings recorded in its
        trainer_config.json (another value of one is refused, but for `pilqr.resume.RESUME_MAY_CHANGE`'s:
        iterations, patience, keep, logger, parallel, backend, ray_address, ray_workers and rollouts.*).
    eval_rollouts: noise-free rollouts after each iteration (not used for learning), 0 to skip.
    rollouts: the rollouts dataset, ``output_dir/rollouts`` (`RolloutsConfig`).
    backend: local (this machine: ``num_envs`` envs, `ParallelEnv` or `SerialEnv`) or ray (the rounds
        of ``num_envs`` rollouts spread over Ray actors, `lerobot_fold.pilqr.ray_backend`); the same
        seeds give the same rollouts on both.
    ray_address: the Ray cluster (``auto``, ``host:port``); None starts a local one.
    ray_workers: Ray actors (one CPU each); None: one per round of the iteration.
    world_pool: 0: every rollout resets into a fresh seeded world; N (a multiple of the envs per
        round): the same N worlds (seeded as iteration 0's) every iteration, taken in turn, with fresh
        exploration noise: GPS-style training conditions, for tasks whose resets are dear.
    keep: the controller the run returns: last (after the last update) or lowest_cost (the one whose
        own training rollouts had the lowest mean cost, the initial controller included: the
        learner's own measure, no held-out world is looked at).
    patience: stop before ``iterations`` once this many iterations in a row sampled no lower mean cost
        than the lowest so far (None: run every iteration).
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
    world_pool: int = 0
    keep: str = "last"
    patience: int | None = None

    def __post_init__(self):
        require_choice("logger", self.logger, LOGGERS)
        require_choice("keep", self.keep, KEEP)
        if self.patience is not None and self.patience < 1:
            raise ValueError(f"patience={self.patience} must be >= 1 (or None: every iteration)")
        if self.iterations < 1 or self.rollouts_per_iteration < 2 or self.num_envs < 1:
            raise ValueError(
                f"iterations={self.iterations} >= 1, rollouts_per_iteration={self.rollouts_per_iteration}"
                f" >= 2 and num_envs={self.num_envs} >= 1 are required"
            )
        if Path(self.output_dir).exists() and not Path(self.output_dir).is_dir():
            raise ValueError(
                f"output_dir={self.output_dir} is a file: give a folder (it holds the checkpoints and logs)"
            )
        width = min(self.num_envs, self.rollouts_per_iteration)
        if self.world_pool < 0 or self.world_pool % width:
            raise ValueError(
                f"world_pool={self.world_pool} must be 0 or a positive multiple of the {width} "
                "envs of a round"
            )
        require_choice("backend", self.backend, BACKENDS)
        if self.ray_workers is not None and self.ray_workers < 1:
            raise ValueError(f"ray_workers={self.ray_workers} must be >= 1")
        if self.pilqr.mode != "lqr_flm" and self.pilqr.pi2_kl_step >= np.log(self.rollouts_per_iteration):
            raise ValueError(
                f"pi2_kl_step={self.pilqr.pi2_kl_step} must be < log(rollouts_per_iteration) = "
                f"{np.log(self.rollouts_per_iteration):.3f}: raise rollouts_per_iteration or lower "
                "pi2_kl_step (at log N the PI2 weights collapse onto one rollout)"
            )


def _timed(fn, *args) -> float:
    """Run ``fn(*args)``; its wall time in seconds."""
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


class PILQRTrainer:
    """Runs PILQR iterations of ``task`` under ``config`` with checkpoints, resume and logging."""

    def __init__(self, task: TrainingTask, config: TrainerConfig):
        self.task, self.config = task, config
        self.output_dir = Path(config.output_dir)
        self.learner = PILQR(task.initial_policy(), config.pilqr, seed=config.seed)
        self.history: list[dict] = []
        self.rollouts_used = 0
        self.kept_iteration: int | None = None  # the updates behind the returned controller
        self._after_checkpoint = None  # called with an iteration once its checkpoint is written
        if config.resume:
            check_resume_settings(self.output_dir / TRAINER_CONFIG, asdict(config))
            self._load_latest()

    # ------------------------------------------------------------------ checkpoints
    def _checkpoint_dir(self, iteration: int) -> Path:
        return self.output_dir / "checkpoints" / f"iteration_{iteration:04d}"

    def save_checkpoint(self) -> Path:
        """The checkpoint of the current iteration, each file written whole (`atomic_write`), progress.json
        (which marks the checkpoint complete) last."""
        d = self._checkpoint_dir(self.learner.iteration)
        d.mkdir(parents=True, exist_ok=True)
        p = self.learner.policy
        atomic_write(
            d / "tvlg.safetensors",
            save({"K": p.K, "k": p.k, "cov": p.cov, "step_mult": self.learner.step_mult}),
        )
        state = {"prior": self.learner.prior, "iteration": self.learner.iteration}
        atomic_write(d / "learner_state.pkl", pickle.dumps(state))
        progress = {"history": self.history, "rollouts_used": self.rollouts_used, "task": self.task.name}
        write_json(d / "progress.json", progress)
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
        progress = read_checkpoint_file(d, "progress.json", read_progress)
        if progress.get("task", self.task.name) != self.task.name:
            raise ValueError(
                f"checkpoint {d} was written by task {progress['task']!r}, this run is "
                f"{self.task.name!r} (another cost, action frame or variation): use another output_dir"
            )
        policy, step_mult = read_checkpoint_file(d, "tvlg.safetensors", read_tvlg)
        init = self.learner.policy
        if (policy.T, policy.dX, policy.dU) != (init.T, init.dX, init.dU):
            raise ValueError(
                f"checkpoint {d} holds a TVLG of T={policy.T} dX={policy.dX} dU={policy.dU}, the task "
                f"needs T={init.T} dX={init.dX} dU={init.dU}: use another output_dir"
            )
        state = read_checkpoint_file(d, "learner_state.pkl", read_learner_state)
        self.learner.policy, self.learner.step_mult = policy, step_mult
        self.learner.prior, self.learner.iteration = state["prior"], state["iteration"]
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

    def mean_costs(self) -> list[float]:
        """The sampled rollouts' mean cost of each iteration so far."""
        return [h["mean_cost"] for h in self.history]

    def kept_policy(self) -> TVLG:
        """The controller ``keep`` names (`kept_iteration` records its updates)."""
        if self.config.keep == "last" or not self.history:
            self.kept_iteration = self.learner.iteration
            return self.learner.policy
        best = lowest_cost_iteration(self.mean_costs())  # below learner.iteration: its update was sampled
        self.kept_iteration = best
        if best == 0:
            return self.task.initial_policy()
        d = self._checkpoint_dir(best)
        return read_checkpoint_file(d, "tvlg.safetensors", read_tvlg)[0]

    def evaluate(self, sampler: LocalRollouts | RayRollouts, n: int, seed: int) -> float:
        """Mean total cost of n noise-free rollouts of the current controller."""
        return float(
            sampler.collect(self.learner.policy, n, seed, deterministic=True).costs.sum(axis=1).mean()
        )

    def _checkpoint_written(self, written: Future | None, info: dict, loggers: list) -> None:
        """Wait for an iteration's rollouts to be written (its ``info`` then gets the seconds it took),
        log the iteration and checkpoint it."""
        info["rollouts_write_seconds"] = written.result() if written else 0.0
        self.history.append(info)
        for lg in loggers:
            for key, value in info.items():
                if isinstance(value, (int, float, bool)):
                    lg.log_scalar(key, float(value), step=info["rollouts_used"])
        self.save_checkpoint()
        if self._after_checkpoint is not None:
            self._after_checkpoint(self.learner.iteration - 1)

    def train(self, progress: bool = True) -> TVLG:
        """Run the iterations left to ``config.iterations`` (fewer once ``patience`` is spent); the
        controller ``keep`` names. The output folder's lock (`run_lock`) is held throughout, and its
        trainer_config.json records this run's settings."""
        with run_lock(self.output_dir):
            write_json(self.output_dir / TRAINER_CONFIG, asdict(self.config), default=str)
            if not stopped_improving(self.mean_costs(), self.config.patience):
                self._train(progress)
            return self.kept_policy()

    def _train(self, progress: bool) -> None:
        cfg = self.config
        loggers = self._make_loggers()
        writer, record = None, None
        if cfg.rollouts.enabled:
            record = self.task.record or RolloutRecord(task=self.task.name)
            writer = RolloutDatasetWriter(
                self.output_dir / "rollouts",
                record,
                cfg.rollouts,
                self.task.state_names,
                self.task.action_names,
                episodes_expected=self.rollouts_used,
            )
        width, videos = (
            min(cfg.num_envs, cfg.rollouts_per_iteration),
            cfg.rollouts.enabled and cfg.rollouts.video,
        )
        if self.task.bench:
            require_bench_settings(cfg)
            sampler = BenchRollouts(self.task, videos, self.output_dir / "bench_rollouts", writer, width)
            self._after_checkpoint = sampler.checkpointed
        elif cfg.backend == "ray":
            rounds = int(np.ceil(cfg.rollouts_per_iteration / width))
            sampler = RayRollouts(self.task, width, videos, cfg.ray_workers or rounds, cfg.ray_address)
        else:
            sampler = LocalRollouts(self.task, width, cfg.parallel, videos)
        start = self.learner.iteration
        bar = tqdm(
            range(start, cfg.iterations),
            initial=start,
            total=cfg.iterations,
            disable=not progress,
            desc=f"PILQR {self.task.name}",
        )
        # Iteration i's rollouts are written to the dataset by a thread while the next iteration samples
        # (after the update, which the writer would slow 4x by holding the GIL); iteration i is
        # checkpointed once they are written (before anything of i + 1 is applied), so a checkpoint's
        # rollouts are always in the dataset, and an interruption keeps what was sampled before it.
        pending: tuple[Future | None, dict] | None = None
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rollouts-writer")
        try:
            for it in bar:
                t0 = time.perf_counter()
                if self.task.bench:
                    sampler.iteration = it
                worlds = world_rounds(
                    self.iteration_seed(0),
                    cfg.world_pool,
                    width,
                    it,
                    int(np.ceil(cfg.rollouts_per_iteration / width)),
                )
                batch = sampler.collect(
                    self.learner.policy,
                    cfg.rollouts_per_iteration,
                    self.iteration_seed(it),
                    self.task.success_key,
                    record,
                    world_seeds=worlds,
                )
                if pending:
                    done, pending = pending, None
                    self._checkpoint_written(*done, loggers)
                columns = batch.columns
                self.rollouts_used += len(batch)
                success_rate = None if batch.success is None else float(batch.success.mean())
                batch, dropped = batch.finite()
                if dropped:
                    log.warning(
                        "iteration %d: skipped %d rollout(s) with NaN/inf states or costs "
                        "(a crashed simulation or a failing cost)",
                        it,
                        dropped,
                    )
                if len(batch) < 2:
                    raise RuntimeError(
                        f"iteration {it}: only {len(batch)} usable rollout(s) of "
                        f"{cfg.rollouts_per_iteration}; every rollout crashed or gave NaN costs"
                    )
                # one BLAS thread: the update's matrices are small, and threads only cost (a GMM fit of
                # 600 x 49 samples: 8x slower with OpenBLAS's default threads, 20x with two such
                # processes on two cores, measured 2026-12-18)
                with threadpool_limits(limits=1, user_api="blas"):
                    cost_model = self.task.cost.model(batch.X, batch.U, batch.costs)
                    info = self.learner.update(batch.X, batch.U, batch.noise, batch.costs, cost_model)
                # a bench's sampler wrote each rollout as it was done
                written = (
                    pool.submit(_timed, writer.write, it, columns) if writer and not self.task.bench else None
                )
                info.update(
                    skipped_rollouts=dropped,
                    rollouts_used=self.rollouts_used,
                    seconds=time.perf_counter() - t0,
                )
                if success_rate is not None:
                    info["success_rate"] = success_rate
                if cfg.eval_rollouts:
                    info["eval_cost"] = self.evaluate(sampler, cfg.eval_rollouts, self.iteration_seed(it) + 7)
                pending = (written, info)
                bar.set_postfix(cost=f"{info['mean_cost']:.3g}", rollouts=self.rollouts_used)
                costs = [*self.mean_costs(), info["mean_cost"]]  # this iteration's info is still pending
                if stopped_improving(costs, cfg.patience):
                    best = lowest_cost_iteration(costs)
                    log.info(
                        "iteration %d: no lower mean cost in %d iterations (the lowest, %.4g, at "
                        "iteration %d): stopping",
                        it,
                        cfg.patience,
                        costs[best],
                        best,
                    )
                    break
        finally:
            try:
                if pending:
                    self._checkpoint_written(*pending, loggers)
            finally:
                pool.shutdown(wait=True)
                sampler.close()
