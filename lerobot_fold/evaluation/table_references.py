"""Table I's reference rows without learning (hold, replay, expert), each fold's scored on the cells'
held-out seeds and recorded in ``<output_dir>/reference/<name>/<fold>/cell.json``
(`lerobot_fold.evaluation.references` rolls them out)."""

import time
from pathlib import Path

from tqdm.auto import tqdm

from lerobot_fold.evaluation.table import REFERENCES
from lerobot_fold.evaluation.table_cells import finished_cell, set_conditions
from lerobot_fold.evaluation.table_config import TableConfig
from lerobot_fold.utils.files import write_json


def reference_settings(cfg: TableConfig, name: str, fold: str) -> dict:
    """What a finished reference row without learning must have been scored with to be reused."""
    seeds = list(range(cfg.eval_seed, cfg.eval_seed + cfg.eval_episodes))
    settings = {
        "fold": fold,
        "reference": name,
        "eval_seeds": seeds,
        "replay_executions": cfg.replay_executions if name == "replay" else None,
    }
    return settings | set_conditions(cfg.garment, cfg.variation)


def reference_folder(cfg: TableConfig, name: str, fold: str) -> Path:
    """Where the reference row ``name`` of ``fold`` is recorded."""
    return Path(cfg.output_dir) / "reference" / name / fold


def run_references(cfg: TableConfig, run: bool = True) -> list[dict]:
    """Every reference row without learning of every fold, on this machine: ``{"fold", "reference",
    "episodes", "extra"}``; a finished one is read back (``run=False``: only those)."""
    from lerobot_fold.evaluation.references import reference_policy, score_episodes

    seeds = list(range(cfg.eval_seed, cfg.eval_seed + cfg.eval_episodes))
    pairs = [(name, fold) for fold in cfg.folds for name in cfg.references if name in REFERENCES]
    rows = []
    for name, fold in tqdm(pairs, desc="Table I references"):
        folder = reference_folder(cfg, name, fold)
        settings = reference_settings(cfg, name, fold)
        if (row := finished_cell(folder, settings)) is None and not run:
            continue
        if row is None:
            t0 = time.perf_counter()
            act = reference_policy(name, fold, list(range(cfg.replay_executions)), cfg.garment)
            episodes = score_episodes(
                fold, seeds, act, desc=f"{name}/{fold}", garment=cfg.garment, variation=cfg.variation
            )
            row = {
                "fold": fold,
                "reference": name,
                "episodes": episodes,
                "extra": {"settings": settings, "seconds": round(time.perf_counter() - t0, 1)},
            }
            write_json(folder / "cell.json", row)
        rows.append(row)
    return rows
