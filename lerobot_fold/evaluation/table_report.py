"""Table I's Markdown report (``docs/results.md``): the paper's layout per fold, ours beside the paper's,
the reference rows, the plots, and how to re-run each cell; hand-written notes below `NOTES_MARK` are
kept when it is written again."""

from pathlib import Path

from lerobot_fold.evaluation.table import (
    METHOD_TITLES,
    REFERENCE_TITLES,
    TRAINED_REFERENCES,
    markdown_table,
    plot_cost_curves,
    plot_success_bars,
)
from lerobot_fold.evaluation.table_cells import set_conditions
from lerobot_fold.evaluation.table_config import TableConfig
from lerobot_fold.utils.files import atomic_write

REFERENCE_NOTES = {
    "hold": "the initial hold controller without noise (stays at home)",
    "replay": "the mean per-step action of the expert's recorded robot executions, open loop",
    "expert": "the scripted expert, which sees the simulator's board pose",
    "oracle": "PILQR with the fold's recipe, its training cost from simulator state (--cost=oracle_video), "
    "scored from pixels like the methods",
}
# What follows this line in the report is written by hand and kept when the table is written again.
NOTES_MARK = "<!-- notes: kept by lerobot-fold-table -->"


def write_table_report(
    cfg: TableConfig, cells: list[dict], wall_s: float, command: str, references: list[dict] = ()
) -> Path:
    """``cfg.report_path``: the paper's layout per fold (ours beside the paper's), the plots (in
    ``cfg.images_dir``), how to re-run; each file written whole (`atomic_write`)."""
    images = Path(cfg.images_dir)
    images.mkdir(parents=True, exist_ok=True)
    bars = plot_success_bars(cells, cfg.folds, cfg.methods, images / "table1_success.png", references)
    trained = [r for r in references if r["reference"] in TRAINED_REFERENCES]
    curves = plot_cost_curves([*cells, *trained], cfg.folds, images / "table1_cost_curves.png")
    report = Path(cfg.report_path)
    rel = lambda p: Path(p).resolve().relative_to(report.parent.resolve(), walk_up=True)  # noqa: E731
    this_run = (
        "this command ran none of them (--report_only)"
        if cfg.report_only
        else f"this command {wall_s / 60:.1f} min (a rerun reuses finished cells)"
    )
    lines = [
        "# Table I in simulation",
        "",
        f"Written by `{command}`: the cells took "
        f"{sum(c['extra'].get('seconds', 0) for c in [*cells, *references]) / 60:.1f} "
        f"min of their own runs, {this_run}. "
        f"Held-out seeds {cfg.eval_seed}-{cfg.eval_seed + cfg.eval_episodes - 1}, "
        'start at the home pose 50 cm above the board; a sub-process reads "k/n": k of the n runs '
        "that reached it (the paper's convention), Summary the runs that solved all four and whose "
        "garment the clothing-state classifier accepted.",
        "",
    ]
    if set_conditions(cfg.garment, cfg.variation):
        lines += [
            f"Worlds: garment {cfg.garment}, variation {cfg.variation} (`lerobot_fold.sim.variations`); "
            "the paper's columns are its own runs, under its nominal conditions.",
            "",
        ]
    if references:
        notes = {
            **REFERENCE_NOTES,
            "replay": REFERENCE_NOTES["replay"] + f" (seeds 0-{cfg.replay_executions - 1})",
        }
        names = dict.fromkeys(r["reference"] for r in references)
        lines += [
            "Reference rows, not in the paper. "
            + "; ".join(f"{REFERENCE_TITLES[n]}: {notes[n]}" for n in names)
            + ".",
            "",
        ]
    for fold in cfg.folds:
        lines += [
            f"## {fold.replace('_', ' ').capitalize()}",
            "",
            markdown_table(cells, fold, cfg.methods, references),
            "",
        ]
    lines += [
        f"![success]({rel(bars)})",
        "",
        f"![cost curves]({rel(curves)})",
        "",
        "## Cells",
        "",
        "| fold | method | policy | rollouts | source | re-run |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    titles = {**METHOD_TITLES, **REFERENCE_TITLES}
    for c in [*cells, *trained]:
        source = "shipped" if c["extra"].get("shipped") else "trained here"
        lines.append(
            f"| {c['fold']} | {titles[c['method']]} | `{c['policy_path']}` | {c['rollouts_used']} | "
            f"{source} | `lerobot-eval {' '.join(c['eval_args'])}` |"
        )
    kept = report.read_text().partition(NOTES_MARK)[2] if report.exists() else ""
    return atomic_write(report, "\n".join(lines) + "\n" + (NOTES_MARK + kept if kept else ""))
