"""Sampling PILQR's rollouts on one robot, one rollout at a time, each kept the moment it is done.

A robot's rollouts are dear (each one a garment laid out by hand on the real bench), so
`BenchRollouts` keeps every finished rollout twice before the next begins: as a file of the
iteration under ``output_dir/bench_rollouts/iteration_XXXX/`` (what a resumed run reads back instead
of sampling it again) and as an episode of the rollouts dataset. An interruption (Ctrl-C, a protective
stop, a lost link) so loses at most the rollout under way; ``--resume`` takes the iteration up at its
next rollout. The files of an iteration go once its checkpoint is written. Rollout j takes the world
seed and exploration noise of env ``j % width`` in round ``j // width`` of the simulated workspace with
``width`` envs per round (`lerobot_fold.pilqr.sampling`), so a `ur5_sim` bench samples, one after
another, the rollouts the simulated workspace samples side by side with the same config.
"""

from __future__ import annotations

import io
import logging
import shutil
from pathlib import Path

import torch

from lerobot_fold.pilqr.rollout_dataset import RolloutDatasetWriter, RolloutRecord, Rollouts
from lerobot_fold.pilqr.sampling import (
    TrainingTask,
    make_torchrl_env,
    rollouts_from,
    round_job,
    round_seed,
    sample_jobs,
)
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.files import atomic_write

log = logging.getLogger(__name__)


class BenchRollouts:
    """An iteration's rollouts of ``task`` on its robot, kept in ``folder`` and written by ``writer``
    (None: no rollouts dataset) as each is done; seeded as the simulated workspace's rounds of ``width``
    envs; set ``iteration`` before each `collect`."""

    def __init__(
        self,
        task: TrainingTask,
        videos: bool,
        folder: Path,
        writer: RolloutDatasetWriter | None,
        width: int = 1,
    ):
        self.task, self.folder, self.writer, self.width = task, Path(folder), writer, width
        self.env = make_torchrl_env(task, 1, parallel=False, videos=videos)
        self.iteration = 0

    def _file(self, iteration: int, index: int) -> Path:
        return self.folder / f"iteration_{iteration:04d}" / f"rollout_{index:03d}.pt"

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
        parts = []
        for r in range(n):
            kept = None if deterministic else self._file(self.iteration, r)
            if kept is not None and kept.exists():
                td = torch.load(kept, weights_only=False)
                log.info("iteration %d: rollout %d read back from %s", self.iteration, r, kept)
            else:
                td = self._sample(policy, seed, r, deterministic, world_seeds)
                if kept is not None:
                    buffer = io.BytesIO()
                    torch.save(td, buffer)
                    atomic_write(kept, buffer.getvalue())
            if self.writer is not None and record is not None and not deterministic:
                one = rollouts_from([td], 1, self.task.horizon, success_key, record)
                self.writer.write(self.iteration, one.columns, first_rollout=r)
            parts.append(td)
        return rollouts_from(parts, n, self.task.horizon, success_key, record)

    def _sample(
        self, policy: TVLG, seed: int, index: int, deterministic: bool, world_seeds: list[int] | None
    ):
        """Rollout ``index``: the world and noise of its env in its round of the simulated workspace."""
        round_index, slot = divmod(index, self.width)
        world_seed = world_seeds[round_index] if world_seeds else None
        resets, noise = round_job(
            round_seed(seed, round_index, self.width),
            world_seed,
            self.width,
            self.task.horizon,
            policy.dU,
            deterministic,
        )
        job = (resets[slot : slot + 1], None if noise is None else noise[slot : slot + 1])
        (td,) = sample_jobs(self.env, policy, self.task.horizon, [job])
        return td

    def checkpointed(self, iteration: int) -> None:
        """Iteration ``iteration``'s checkpoint is written: its kept rollouts are no longer needed."""
        shutil.rmtree(self.folder / f"iteration_{iteration:04d}", ignore_errors=True)

    def close(self) -> None:
        self.env.close(raise_if_closed=False)


def require_bench_settings(cfg) -> None:
    """ValueError if ``cfg`` asks a robot for what only the simulated workspace does."""
    if cfg.backend != "local" or cfg.world_pool:
        raise ValueError(
            f"training on a robot samples its rollouts one at a time on this machine, each in the world "
            f"laid out for it: --backend=local and --world_pool=0 (got backend={cfg.backend}, "
            f"world_pool={cfg.world_pool})"
        )
