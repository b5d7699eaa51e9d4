"""One PILQR iteration's rollouts on Ray with 1 and with 2 workers, and locally, in one run.

Task: the left fold in the MuJoCo world (cloth, UR5, board) without rendering (the oracle graph
state, `make_fold_task`), its scripted demonstrator's deltas as the controller with 3 mm noise.
Each backend samples ``--rollouts`` rollouts of ``--horizon`` steps, one env per round (width 1),
after a warm-up that builds its worlds; the figure is seconds per iteration and the speed-up of
2 workers over 1 (and over the local `SerialEnv` of one process), measured in the same run.

    .venv/bin/python benchmarks/ray_scaling.py [--rollouts 4] [--horizon 40]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def main() -> None:
    import ray

    from lerobot_fold.learn.fold_task import OracleCostWeights, make_fold_task, record_expert_reference
    from lerobot_fold.pilqr.ray_backend import RayRollouts
    from lerobot_fold.pilqr.sampling import LocalRollouts

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=4)
    ap.add_argument("--horizon", type=int, default=40)
    args = ap.parse_args()

    reference = record_expert_reference("left_fold")
    task = make_fold_task("left_fold", reference, OracleCostWeights(), np.full(7, 0.003), init="oracle")
    task.horizon = min(args.horizon, task.horizon)
    policy = task.initial_policy()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    seconds = {}
    try:
        for workers in (1, 2):
            sampler = RayRollouts(task, 1, videos=False, workers=workers)
            sampler.collect(policy, workers, seed=1)  # warm-up: every worker builds its world
            t0 = time.perf_counter()
            batch = sampler.collect(policy, args.rollouts, seed=7)
            seconds[f"ray_{workers}"] = time.perf_counter() - t0
            sampler.close()
            costs = batch.costs.sum(axis=1)
        local = LocalRollouts(task, 1, parallel=False, videos=False)
        local.collect(policy, 1, seed=1)
        t0 = time.perf_counter()
        same = local.collect(policy, args.rollouts, seed=7)
        seconds["local_serial"] = time.perf_counter() - t0
        local.close()
    finally:
        ray.shutdown()
    result = {
        "rollouts": args.rollouts,
        "horizon": task.horizon,
        "seconds_per_iteration": {k: round(v, 2) for k, v in seconds.items()},
        "speedup_2_over_1_workers": round(seconds["ray_1"] / seconds["ray_2"], 2),
        "speedup_2_workers_over_local": round(seconds["local_serial"] / seconds["ray_2"], 2),
        "same_rollouts_as_local": bool(np.array_equal(costs, same.costs.sum(axis=1))),
    }
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
