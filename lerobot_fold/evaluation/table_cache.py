"""Reusing the cells and reference rows recorded in a results file (`lerobot-fold-table --reuse_results`):
each one recorded with the settings asked for is written into its empty folder, where it counts as
finished."""

from collections.abc import Callable
from pathlib import Path

from lerobot_fold.evaluation.table import REFERENCES, read_results
from lerobot_fold.evaluation.table_cells import CellSpec, cell_settings
from lerobot_fold.evaluation.table_config import TableConfig
from lerobot_fold.evaluation.table_references import reference_folder, reference_settings
from lerobot_fold.utils.files import write_json


def reuse_recorded(cfg: TableConfig, specs: list[CellSpec]) -> None:
    """Write each cell and reference row recorded in ``cfg.results_path`` with the settings asked for into
    its folder of ``cfg.output_dir`` where that folder holds none (a damaged results file: a `ValueError`
    naming it)."""
    body = read_results(cfg.results_path)
    recorded = [*body.get("cells", []), *body.get("references", [])]

    def reuse(folder: Path, settings: dict, same: Callable[[dict], bool]) -> None:
        if (folder / "cell.json").exists():
            return
        row = next((r for r in recorded if same(r) and r.get("extra", {}).get("settings") == settings), None)
        if row is not None:
            write_json(folder / "cell.json", row)

    for spec in specs:
        reuse(
            Path(spec.folder),
            cell_settings(spec),
            lambda r, s=spec: (r["fold"], r.get("method")) == (s.fold, s.method),
        )
    for fold in cfg.folds:
        for name in (k for k in cfg.references if k in REFERENCES):
            reuse(
                reference_folder(cfg, name, fold),
                reference_settings(cfg, name, fold),
                lambda r, f=fold, k=name: (r["fold"], r.get("reference")) == (f, k),
            )
