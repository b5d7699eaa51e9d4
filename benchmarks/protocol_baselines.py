"""The protocol is not trivial: open-loop replay and the hold controller on held-out seeds, per fold.

For each fold: the scripted expert's robot executions are recorded on training seeds as a LeRobot
dataset (`lerobot_fold.recording`, what `lerobot-fold-record-expert` writes), the open-loop replay
policy is their mean action per step (`lerobot-fold-replay`'s `mean_actions_per_step`), and both it
and the initial hold controller (zero delta pose: stay at home) are rolled out on held-out seeds in
the fold env, scored as Table I does (sub-processes in order, then the clothing-state classifier).
As a reference, the expert itself (it sees the simulator's board pose) on the same seeds.

    .venv/bin/python benchmarks/protocol_baselines.py --folds left_fold,right_fold,mid_fold \\
        --train_seeds 0-7 --eval_seeds 1000-1007 --output outputs/benchmarks/protocol_baselines.json
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from lerobot_fold.recording import RecordingSpec, record_expert_dataset
from lerobot_fold.sim.env import FoldEnv, FoldExpert


def seed_range(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def replay_actions(task: str, seeds: list[int], root: Path) -> np.ndarray:
    """The replay policy's actions [T, 7] from the expert's robot executions recorded on ``seeds``."""
    import pandas as pd

    from lerobot_policy_fold_replay.make_replay import mean_actions_per_step

    record_expert_dataset(RecordingSpec(repo_id=f"local/{task}_exec", root=root, task=task, embodiment="robot",
                                        episodes=len(seeds), seed0=seeds[0], image_width=64, image_height=48,
                                        depth=False))
    table = pd.concat([pd.read_parquet(p) for p in sorted((root / "data").rglob("*.parquet"))])
    mean, _ = mean_actions_per_step(table["episode_index"].to_numpy(), table["frame_index"].to_numpy(),
                                    np.stack(table["action"].to_numpy()))
    return mean


def score(task: str, seeds: list[int], act) -> list[dict]:
    """Roll ``act(env, t)`` out on each seed; Table I's counts per episode."""
    env = FoldEnv(task=task, pixels=False, max_episode_steps=120)
    out = []
    try:
        for seed in tqdm(seeds, desc=task, leave=False):
            env.reset(seed=seed)
            state = {}
            for t in range(env._max_episode_steps):
                _, _, terminated, truncated, info = env.step(act(env, t, state))
                if terminated or truncated:
                    break
            out.append({"seed": seed, "sub_processes": info["sub_processes"], "success": bool(info["is_success"])})
    finally:
        env.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folds", default="left_fold,right_fold,mid_fold")
    parser.add_argument("--train_seeds", default="0-7")
    parser.add_argument("--eval_seeds", default="1000-1007")
    parser.add_argument("--output", type=Path, default=Path("outputs/benchmarks/protocol_baselines.json"))
    args = parser.parse_args()
    train, held_out = seed_range(args.train_seeds), seed_range(args.eval_seeds)
    results, t0 = {}, time.perf_counter()
    for task in args.folds.split(","):
        with tempfile.TemporaryDirectory() as tmp:
            replay = replay_actions(task, train, Path(tmp) / "exec")

        def replayed(env, t, state, replay=replay):
            return replay[t] if t < len(replay) else np.zeros(7, np.float32)

        def hold(env, t, state):
            return np.zeros(7, np.float32)

        def expert(env, t, state):
            if "expert" not in state:
                state["expert"] = FoldExpert(env)
            e = state["expert"]
            return e.act() if not e.done() else np.zeros(7, np.float32)

        results[task] = {name: score(task, held_out, act)
                         for name, act in (("replay", replayed), ("hold", hold), ("expert", expert))}
        for name, runs in results[task].items():
            counts = [sum(r["sub_processes"] > k for r in runs) for k in range(4)]
            print(f"{task:10s} {name:7s} success {sum(r['success'] for r in runs)}/{len(runs)}  "
                  f"sub-processes reached (approach, lift, rotate, push): {counts}", flush=True)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({"train_seeds": train, "eval_seeds": held_out, "results": results,
                                       "wall_time_s": round(time.perf_counter() - t0, 1)}, indent=1))
    print(f"wrote {args.output} ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
