"""The video's initial controller, open loop, in the two action frames: how much of a fold the perceived
board carries before any learning.

The controller is `--init=video`'s mean (no noise, K = 0): the plate path perceived in the demonstration
video, on the training run's timeline (lead-in from the robot's start, lead-out, approach anchors),
planned in the training run's first world (seed ``--seed``). Three ways to send it on each held-out seed:

- ``base``: its deltas mapped once through that world's perceived board and sent unchanged, as
  `--action_frame=base` trains from;
- ``board``: its board-frame deltas sent through the board each episode's camera perceives at its first
  frame, as `--action_frame=board` trains from (this turns the path with the board; the board's shift
  still moves where the path ends against the robot's start);
- ``replanned`` (a reference, no trained controller does this): the path planned again in each episode,
  from its own start and through its own perceived board.

Each is scored as lerobot-eval scores a cell (sub-processes in order, success with the classifier
accepting).

    .venv/bin/python benchmarks/video_init_frames.py --task mid_fold

The demonstration is recorded and encoded once into ``--work`` (the training run's ``demo_stg``).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from lerobot_fold.evaluation.references import score_episodes
from lerobot_fold.geometry.action import ACTION_DIM, frame_to_base
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.imitation import fold_imitation
from lerobot_fold.sim.env import FoldEnv


def board_frame_act(k: np.ndarray, board):
    """``act`` for `score_episodes`: the board-frame deltas ``k`` [T, 7] sent through ``board`` (T_base_board)
    at the plate's current quaternion, as the board-frame policy sends them."""

    def act(env: FoldEnv, t: int, memory: dict) -> np.ndarray:
        if t >= len(k):
            return np.zeros(ACTION_DIM, np.float32)
        plate = env.world.in_base(env.world.plate_pose()).quat  # the agent_pos entry the policy reads
        return (frame_to_base(board, plate) @ k[t]).astype(np.float32)

    return act


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="mid_fold")
    parser.add_argument("--seed", type=int, default=0, help="the training run's first world (base frame)")
    parser.add_argument("--eval_seed", type=int, default=1000)
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument(
        "--work", type=Path, default=None, help="default: outputs/benchmarks/video_init_<task>"
    )
    parser.add_argument("--output", type=Path, default=None)
    args = parser.parse_args()
    from lerobot_policy_stg_pilqr.train import FoldTrainConfig, encoded_demonstration

    work = args.work or Path(f"outputs/benchmarks/video_init_{args.task}")
    t0 = time.perf_counter()
    repo_id, root = encoded_demonstration(FoldTrainConfig(task=args.task, init="video", output_dir=work))
    demo = DemoGraph.from_dataset(repo_id, root, 0, task=args.task)
    std = np.full(ACTION_DIM, 0.003)
    imitation = dict(init="video", quat_reference=demo.quat_reference(), approach_anchors=True)
    first = fold_imitation(
        demo, std, seed=args.seed, action_frame="board", **imitation
    )  # one reset, both frames
    k_base, k_board = replace(first, action_frame="base").initial().k, first.initial().k
    rows = []
    for seed in range(args.eval_seed, args.eval_seed + args.episodes):
        own = fold_imitation(demo, std, seed=seed, action_frame="board", **imitation)
        acts = {
            "base": lambda env, t, memory: (k_base[t] if t < len(k_base) else np.zeros(ACTION_DIM)).astype(
                np.float32
            ),
            "board": board_frame_act(k_board, own.board_pose),
            "replanned": board_frame_act(own.initial().k, own.board_pose),
        }
        for frame, act in acts.items():
            (episode,) = score_episodes(args.task, [seed], act, desc=f"{frame}/{seed}")
            rows.append({"action_frame": frame, **episode})
    summary = {}
    for frame in ("base", "board", "replanned"):
        mine = [r for r in rows if r["action_frame"] == frame]
        summary[frame] = {
            "success": sum(r["success"] for r in mine),
            "approaching": sum(r["approaching"] for r in mine),
            "episodes": len(mine),
        }
    report = {
        "task": args.task,
        "seeds": [args.eval_seed, args.eval_seed + args.episodes - 1],
        "summary": summary,
        "episodes": rows,
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(summary))
    print(
        f"board frame folds {summary['board']['success']}/{args.episodes}, base frame "
        f"{summary['base']['success']}/{args.episodes}, replanned {summary['replanned']['success']}/"
        f"{args.episodes} ({report['wall_time_s']} s)"
    )
    output = args.output or work / "video_init_frames.json"
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
