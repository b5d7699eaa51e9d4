"""Iteration 0 of the main job's recipe in the simulated workspace with ``--num_envs`` envs per round
(the bench run's: its seeds and noise), against the first ten rollouts a
`lerobot-fold-train --robot.type=ur5_sim` run recorded.

    .venv/bin/python benchmarks/bench_iteration0.py outputs/bench/left_fold/rollouts

Prints each rollout's total cost both ways, the largest action and state differences, and the share
of rollouts whose costs agree within 1 %.
"""

import argparse

import numpy as np

from lerobot_fold.learn.graph_cost import GraphCostWeights
from lerobot_fold.pilqr.sampling import LocalRollouts
from lerobot_fold.utils.datasets import read_local_frames
from lerobot_policy_stg_pilqr.train import make_training_task
from lerobot_policy_stg_pilqr.train_config import DemoArgs, FoldTrainConfig


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("rollouts", help="the bench run's rollouts dataset")
    parser.add_argument("--demo_root", default="outputs/demo/demonstration_stg")
    parser.add_argument("--n", type=int, default=10)
    parser.add_argument("--num_envs", type=int, default=2, help="the bench run's --num_envs")
    args = parser.parse_args()
    cfg = FoldTrainConfig(
        task="left_fold",
        cost="graph",
        init="video",
        init_std_position=0.003,
        init_std_orientation=0.003,
        graph_weights=GraphCostWeights(rotation=20.0),
        demo=DemoArgs(repo_id="local/fold_demo_stg", root=args.demo_root),
        num_envs=args.num_envs,
        output_dir="outputs/benchmarks/bench_iteration0",
    )
    task, _ = make_training_task(cfg)
    sampler = LocalRollouts(task, args.num_envs, False, False)
    env = sampler.collect(task.initial_policy(), args.n, 0, "is_success")  # iteration 0's seed
    sampler.close()
    frames = read_local_frames("local/rollouts", args.rollouts).columns
    episode = frames["episode_index"].reshape(-1)
    bench = {
        key: np.stack([frames[key][episode == e] for e in range(args.n)])
        for key in ("observation.tvlg_state", "action", "pilqr.cost")
    }
    env_cost, bench_cost = env.costs.sum(1), bench["pilqr.cost"].reshape(args.n, -1).sum(1)
    print("cost, simulated workspace:", np.round(env_cost, 1).tolist())
    print("cost, through the robot:  ", np.round(bench_cost, 1).tolist())
    print("largest action difference:", float(np.abs(bench["action"] - env.U).max()))
    print(
        "largest state difference per rollout:",
        np.round(np.abs(bench["observation.tvlg_state"] - env.X).max(axis=(1, 2)), 4).tolist(),
    )
    agree = np.abs(bench_cost - env_cost) <= 0.01 * np.abs(env_cost)
    print(f"rollouts whose costs agree within 1 %: {int(agree.sum())}/{args.n} = {agree.mean():.2f}x of all")


if __name__ == "__main__":
    main()
