"""An iteration's rollouts collected on Ray: actors around our env, each sampling whole rounds.

The unit of work is the local collection's round (`collect_rounds`): ``width`` envs reset with the
round's seed and one noise generator seeded with it. A Ray actor builds the task's env once (its
own MuJoCo worlds, `SerialEnv` of ``width``) and samples the rounds it is given with the
iteration's controller, so the rollouts are the local backend's, bit for bit, whatever actor took
which round.

Not TorchRL's `RayCollector`: it hands a policy to remote collectors that each gather
``frames_per_batch`` frames as they come, with their own env seeding and without the per-round
noise generator PILQR needs to replay ε (the noise of rollout i must be the one its actions were
drawn with, and the same seeds must give the same rollouts locally). Round-level actors keep
that bookkeeping and still spread the work over the cluster.
"""

from __future__ import annotations

import logging

import numpy as np

from lerobot_fold.pilqr.sampling import collect_rounds, make_torchrl_env, rollouts_from, round_seed
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.ray_cluster import connect

log = logging.getLogger(__name__)
BACKENDS = ("local", "ray")


class _RoundWorker:
    """One Ray actor: the task's env (``width`` envs in one process) and the rounds it samples."""

    def __init__(self, task, width: int, videos: bool):
        self.env = make_torchrl_env(task, width, parallel=False, videos=videos)
        self.horizon = task.horizon

    def round(
        self,
        policy: tuple[np.ndarray, np.ndarray, np.ndarray],
        seed: int,
        deterministic: bool = False,
        world_seed: int | None = None,
    ):
        """The round seeded ``seed`` (its resets ``world_seed``) with the TVLG (K, k, cov) ``policy``."""
        return collect_rounds(self.env, TVLG(*policy), self.horizon, [(seed, world_seed)], deterministic)[0]

    def close(self) -> None:
        self.env.close(raise_if_closed=False)


class RayRollouts:
    """Collects an iteration's rollouts on a Ray cluster: ``address`` (None: start a local one with
    ``workers`` CPUs, shut down by `close`) and ``workers`` actors of one CPU each."""

    def __init__(self, task, width: int, videos: bool, workers: int, address: str | None = None):
        import ray

        self.own = connect(address, workers)
        self.task, self.width = task, width
        worker = ray.remote(num_cpus=1)(_RoundWorker)
        self.workers = [worker.remote(task, width, videos) for _ in range(workers)]
        log.info("ray: %d workers on %s", workers, ray.get_runtime_context().gcs_address)

    def collect(
        self,
        policy: TVLG,
        n: int,
        seed: int,
        success_key: str | None = None,
        record=None,
        deterministic: bool = False,
        world_seeds: list[int] | None = None,
    ):
        """n rollouts of ``policy``, as `lerobot_fold.pilqr.sampling.collect` samples them locally."""
        import ray

        rounds = int(np.ceil(n / self.width))
        arrays = ray.put((policy.K, policy.k, policy.cov))  # shipped once, read by every worker
        futures = [
            self.workers[r % len(self.workers)].round.remote(
                arrays,
                round_seed(seed, r, self.width),
                deterministic,
                world_seeds[r] if world_seeds else None,
            )
            for r in range(rounds)
        ]
        return rollouts_from(ray.get(futures), n, self.task.horizon, success_key, record)

    def close(self) -> None:
        import ray

        for w in self.workers:
            try:
                ray.get(w.close.remote(), timeout=60)
            except Exception as exc:  # a dead worker has nothing left to close
                log.warning("ray: a worker did not close cleanly (%s)", exc)
            ray.kill(w)
        if self.own:
            ray.shutdown()
