"""The protocol is not trivial: open-loop replay and the hold controller on held-out seeds, per fold.

The reference rows of `lerobot-fold-table` (`lerobot_fold.evaluation.references`), on their own: the
open-loop replay of the UR5 expert's robot executions recorded on training seeds, the initial hold
controller (zero delta pose: stay at home) and, as an upper reference, the scripted expert (it sees
the simulator's board pose), each rolled out on held-out seeds and scored as Table I does
(sub-processes in order, then the clothing-state classifier).

    .venv/bin/python benchmarks/protocol_baselines.py --folds left_fold,right_fold,mid_fold \\
        --train_seeds 0-7 --eval_seeds 1000-1007 --output outputs/benchmarks/protocol_baselines.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from lerobot_fold.evaluation.references import reference_policy, score_episodes
from lerobot_fold.evaluation.table import REFERENCES, conditional_counts


def seed_range(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folds", default="left_fold,right_fold,mid_fold")
    parser.add_argument("--train_seeds", default="0-7")
    parser.add_argument("--eval_seeds", default="1000-1007")
    parser.add_argument("--variation", default="none", help="the held-out worlds' generalisation condition")
    parser.add_argument("--output", type=Path, default=Path("outputs/benchmarks/protocol_baselines.json"))
    args = parser.parse_args()
    train, held_out = seed_range(args.train_seeds), seed_range(args.eval_seeds)
    results, t0 = {}, time.perf_counter()
    for task in args.folds.split(","):
        results[task] = {}
        for name in REFERENCES:
            runs = score_episodes(
                task,
                held_out,
                reference_policy(name, task, train),
                desc=f"{name}/{task}",
                variation=args.variation,
            )
            results[task][name] = runs
            counts = " ".join(f"{k}/{n}" for k, n in conditional_counts(runs))
            print(f"{task:10s} {name:7s} approach, lift, rotate, push, success: {counts}", flush=True)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(
        json.dumps(
            {
                "train_seeds": train,
                "eval_seeds": held_out,
                "variation": args.variation,
                "results": results,
                "wall_time_s": round(time.perf_counter() - t0, 1),
            },
            indent=1,
        )
    )
    print(f"wrote {args.output} ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
