"""`lerobot-fold-table`: Table I in simulation, fold x method cells trained with one recipe and scored by
`lerobot-eval` on the same held-out seeds.

Each cell is a folder ``<output_dir>/<method>/<fold>/``: ``train/`` (a `lerobot-fold-train` run with the
fold's recipe, only the cost changed: refined_stg ``--cost=graph``, stg ``--cost=stg``, tcn ``--cost=tcn``
with the TCN shipped for the fold, or one recorded and trained in the cell's ``tcn/``), ``eval/``
(`lerobot-eval`) and ``cell.json`` once it is done. A rerun reuses finished cells and resumes unfinished
training. ``--shipped=true`` scores the policies shipped under ``policies/pretrained/<method>/<fold>``
where one exists instead of training. The reference rows (``--references``) are folders
``<output_dir>/reference/<name>/<fold>/`` scored on the same seeds: hold, open-loop replay and the
scripted expert, which learn nothing (`lerobot_fold.evaluation.references`), and the oracle cost, a
cell like a method's, trained with ``--cost=oracle_video`` (or shipped under
``policies/ablations/oracle/<fold>``). ``--reuse_results=true`` counts the cells and rows recorded in
``--results_path`` with the same settings as finished (a fresh clone then runs only what is new).
``--backend=ray`` runs the cells as Ray tasks (each with the CPUs its two rollout envs use). Writes
``docs/results.md`` with the plots and merges the run's cells and rows into ``results/table1.json`` (the
others recorded there are kept; a run that fails leaves it as it was). The cells, the reference rows,
their backends and the report are `lerobot_fold.evaluation.table_*`; this module runs them in turn.

    lerobot-fold-table --shipped=true
    lerobot-fold-table --methods='[refined_stg,stg]' --backend=ray --ray_address=auto
"""

import sys
import time
from dataclasses import asdict
from pathlib import Path

import draccus

import lerobot_fold  # noqa: F401  (gym registration)
from lerobot_fold.evaluation.table import read_results, write_results
from lerobot_fold.evaluation.table_backends import run_cells
from lerobot_fold.evaluation.table_cache import reuse_recorded
from lerobot_fold.evaluation.table_cells import (
    cell_settings,
    cell_specs,
    finished_cell,
    trained_reference_specs,
)
from lerobot_fold.evaluation.table_config import DEFAULT_RECIPES, METHOD_COST, REFERENCE_COST, TableConfig
from lerobot_fold.evaluation.table_references import run_references
from lerobot_fold.evaluation.table_report import write_table_report
from lerobot_fold.utils.cli import run_cli

# The command's public names: its config, the folds' default recipes and the whole run (tests import them).
__all__ = ["DEFAULT_RECIPES", "TableConfig", "main", "make_table"]


def make_table(cfg: TableConfig, command: str = "lerobot-fold-table") -> dict:
    """Run (or, with ``report_only``, read back) every cell and reference row, then write the report and
    merge them into the results file (`write_results`), last: a run that fails leaves the file as it
    was, and a damaged one is refused before anything runs. ``command`` is what the report says wrote it."""
    t0 = time.perf_counter()
    read_results(cfg.results_path)
    specs, reference_specs = cell_specs(cfg), trained_reference_specs(cfg)
    if cfg.reuse_results:
        reuse_recorded(cfg, [*specs, *reference_specs])
    if cfg.report_only:
        found = (
            finished_cell(Path(spec.folder), cell_settings(spec), report_only=True)
            for spec in [*specs, *reference_specs]
        )
        done = [cell for cell in found if cell is not None]
    else:
        done = run_cells([*specs, *reference_specs], cfg.backend, cfg.ray_address)
    cells = [c for c in done if c["method"] in METHOD_COST]
    rows = {(r["reference"], r["fold"]): r for r in run_references(cfg, run=not cfg.report_only)}
    rows |= {
        (c["method"], c["fold"]): {**c, "reference": c["method"]}
        for c in done
        if c["method"] in REFERENCE_COST
    }
    references = [
        rows[k] for k in ((name, fold) for fold in cfg.folds for name in cfg.references) if k in rows
    ]
    wall = time.perf_counter() - t0
    report = write_table_report(cfg, cells, wall, command, references)
    results = write_results(
        cells,
        cfg.results_path,
        {"references": references, "wall_time_s": round(wall, 1), "config": asdict(cfg), "command": command},
    )
    return {
        "cells": cells,
        "references": references,
        "results": str(results),
        "report": str(report),
        "wall_time_s": wall,
    }


@draccus.wrap()
def _main(cfg: TableConfig) -> None:
    out = make_table(cfg, "lerobot-fold-table " + " ".join(sys.argv[1:]))
    for c in out["cells"]:
        print(
            f"{c['method']}/{c['fold']}: {sum(e['success'] for e in c['episodes'])}/"
            f"{len(c['episodes'])} folded"
        )
    for r in out["references"]:
        print(
            f"reference {r['reference']}/{r['fold']}: {sum(e['success'] for e in r['episodes'])}/"
            f"{len(r['episodes'])} folded"
        )
    print(f"results {out['results']}, report {out['report']}, {out['wall_time_s']:.0f} s")


def main() -> None:
    run_cli(_main)


if __name__ == "__main__":
    main()
