"""Build the shipped library of mid-fold starts (`lerobot_fold.sim.start_library`).

Each entry runs the expert's left and right folds on its seed's world and records the garment in the
board frame; two processes share the work. About 20 s of physics per entry on one core.

    .venv/bin/python scripts/build_mid_fold_starts.py            # both garments, every entry
    .venv/bin/python scripts/build_mid_fold_starts.py --garments tshirt --processes 1
"""

from __future__ import annotations

import argparse
import datetime
import platform
from multiprocessing import get_context

import mujoco
from tqdm import tqdm

from lerobot_fold.sim.expert_steps import run_expert_fold
from lerobot_fold.sim.mid_fold_start import START_RECIPE, fold_sides
from lerobot_fold.sim.start_library import (
    OWN_SEEDS,
    POOL_SEEDS,
    SIDE_FOLDED_SHARE,
    StartLibrary,
    library_meta,
    library_path,
    over_middle_share,
    read_entry,
)
from lerobot_fold.sim.world import FoldWorld, WorldConfig


def jobs(garment: str) -> list[tuple[str, str, int, str]]:
    own = [(garment, body, seed, "own") for body, seeds in OWN_SEEDS.items() for seed in seeds]
    return own + [(garment, body, seed, "pool") for body, seeds in POOL_SEEDS.items() for seed in seeds]


def build(job: tuple[str, str, int, str]):
    garment, embodiment, seed, role = job
    world = FoldWorld(WorldConfig(garment=garment, embodiment=embodiment, seed=seed))
    try:
        on_board = fold_sides(world, run_expert_fold)
        entry = read_entry(world, seed, embodiment, role)
        return entry, on_board, over_middle_share(world), library_meta(world, START_RECIPE)
    finally:
        world.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--garments", nargs="+", default=["tshirt", "shorts"])
    parser.add_argument("--processes", type=int, default=2)
    args = parser.parse_args()
    for garment in args.garments:
        todo = jobs(garment)
        with get_context("spawn").Pool(args.processes) as pool:
            built = list(tqdm(pool.imap(build, todo), total=len(todo), desc=f"mid-fold starts, {garment}"))
        shares = [share for _, _, share, _ in built]
        kept = [i for i, (e, *_) in enumerate(built) if e.role == "own" or shares[i] >= SIDE_FOLDED_SHARE]
        entries = tuple(built[i][0] for i in kept)
        meta = {
            "world": built[0][3],
            "on_board": [bool(built[i][1]) for i in kept],
            "over_middle_share": [round(shares[i], 4) for i in kept],
            "left_out_of_pool": {
                f"{e.embodiment} {e.seed}": round(shares[i], 4)
                for i, (e, *_) in enumerate(built)
                if i not in kept
            },
            "built": {
                "date": datetime.date.today().isoformat(),
                "cpu": platform.processor() or platform.machine(),
                "mujoco": mujoco.__version__,
            },
        }
        StartLibrary(garment, meta, entries).save(library_path(garment))
        off = [f"{e.embodiment} {e.seed}" for e, b, *_ in built if not b]
        print(
            f"{library_path(garment)}: {len(entries)} starts; garment off the board after: {off or 'none'}; "
            f"left out of the pool (not side-folded): {meta['left_out_of_pool'] or 'none'}"
        )


if __name__ == "__main__":
    main()
