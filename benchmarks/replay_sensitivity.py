"""Which part of the board's placement open-loop replay absorbs: one placement component at a time, per fold.

The replay reference of `lerobot-fold-table` (`lerobot_fold.evaluation.references`: the mean per-step
action of the UR5 expert's executions recorded on training seeds, open loop) rolled out in worlds that
differ from the nominal one (board square on the table, garment centred, cameras unmoved) in one respect
only: the board's offset along each table axis, its yaw, or the work table's height (with the lower safety
floor of `--variation=table`). Each world is scored as Table I does (sub-processes in order, then the
clothing-state classifier); the expert is scored beside it, to tell a world out of reach from one the
replay misses.

    .venv/bin/python benchmarks/replay_sensitivity.py --folds left_fold,mid_fold \\
        --output outputs/benchmarks/replay_sensitivity.json
    .venv/bin/python benchmarks/replay_sensitivity.py --folds mid_fold --only "(8|12|20) cm" \\
        --output outputs/benchmarks/replay_reach.json          # placements beyond the protocol's
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import time
from pathlib import Path
from unittest import mock

import numpy as np
from protocol_baselines import seed_range  # the sibling script's seed-range parser

import lerobot_fold.sim.world as world_module
from lerobot_fold.evaluation.references import reference_policy, score_episodes
from lerobot_fold.geometry.action import ActionLimits
from lerobot_fold.sim.variations import variation_limits
from lerobot_fold.sim.world import Randomization

# World axes: the robot stands at -y and faces +y, so y is the approach direction and x is lateral.
PROBES = {
    "nominal": {},
    "board 5 cm to -x": {"board_offset": (-0.05, 0.0)},
    "board 5 cm to +x": {"board_offset": (0.05, 0.0)},
    "board 5 cm nearer the robot": {"board_offset": (0.0, -0.05)},
    "board 5 cm farther": {"board_offset": (0.0, 0.05)},
    "board turned -10 degrees": {"board_yaw": float(np.deg2rad(-10.0))},
    "board turned +10 degrees": {"board_yaw": float(np.deg2rad(10.0))},
    "table 3 cm lower": {"table_height": -0.03},
    "table 1.5 cm lower": {"table_height": -0.015},
    "table 0.75 cm lower": {"table_height": -0.0075},
    "table 1.5 cm higher": {"table_height": 0.015},
    "table 3 cm higher": {"table_height": 0.03},
    # beyond the protocol's placement, along the mid fold's approach axis (appended: earlier probes keep
    # their seeds)
    "board 8 cm farther": {"board_offset": (0.0, 0.08)},
    "board 12 cm farther": {"board_offset": (0.0, 0.12)},
    "board 20 cm farther": {"board_offset": (0.0, 0.20)},
    "board 8 cm nearer the robot": {"board_offset": (0.0, -0.08)},
}
PROBE_SEED0 = 9000  # the probes' worlds are asked for by these seeds (none of the training or held-out ones)


def probe_worlds(sample):
    """``sample_randomization`` with each probe's seed giving the nominal world changed in that probe's
    respect."""
    probes = {
        PROBE_SEED0 + i: dataclasses.replace(Randomization(), **change)
        for i, change in enumerate(PROBES.values())
    }

    def sample_randomization(seed: int, enabled: bool = True, embodiment: str = "robot") -> Randomization:
        return probes[seed] if embodiment == "robot" and seed in probes else sample(seed, enabled, embodiment)

    return sample_randomization


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folds", default="left_fold,mid_fold")
    parser.add_argument("--train_seeds", default="0-7")
    parser.add_argument(
        "--only",
        default="",
        help="run only the probes whose name this regular expression matches (default: all)",
    )
    parser.add_argument("--output", type=Path, default=Path("outputs/benchmarks/replay_sensitivity.json"))
    args = parser.parse_args()
    train = seed_range(args.train_seeds)
    results, t0 = {}, time.perf_counter()
    with mock.patch.object(
        world_module, "sample_randomization", probe_worlds(world_module.sample_randomization)
    ):
        for task in args.folds.split(","):
            policies = {name: reference_policy(name, task, train) for name in ("replay", "expert")}
            results[task] = {}
            for i, (probe, change) in enumerate(PROBES.items()):
                if not re.search(args.only, probe):
                    continue
                limits = variation_limits(ActionLimits(), "table" if "table_height" in change else "none")
                row = {
                    name: score_episodes(
                        task, [PROBE_SEED0 + i], act, desc=f"{name}/{task}/{probe}", limits=limits
                    )[0]
                    for name, act in policies.items()
                }
                results[task][probe] = row
                print(
                    f"{task:10s} {probe:28s} replay success {row['replay']['success']!s:5s} "
                    f"(approaching {row['replay']['approaching']!s:5s})  expert success "
                    f"{row['expert']['success']}",
                    flush=True,
                )
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(
        json.dumps(
            {
                "train_seeds": train,
                "probes": PROBES,
                "results": results,
                "wall_time_s": round(time.perf_counter() - t0, 1),
            },
            indent=1,
        )
    )
    print(f"wrote {args.output} ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
