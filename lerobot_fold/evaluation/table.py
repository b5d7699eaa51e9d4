"""Table I in simulation: per-episode sub-process flags, the paper's conditional counts, the results file
(`results/table1.json`, the schema of DESIGN.md "Results"), the Markdown report and its plots.

The paper prints each sub-process as "k/n": k runs solved it among the n that reached it (solved the
one before); Approaching and Summary count over all runs (Sec. IV-B, Table I).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import matplotlib
import numpy as np

from lerobot_fold.geometry.tasks import PHASES
from lerobot_fold.utils.files import atomic_write, read_json, write_json

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROWS = (*PHASES, "summary")
METHOD_TITLES = {"refined_stg": "Ref. STG", "stg": "STG", "tcn": "TCN"}
REFERENCES = (
    "hold",
    "replay",
    "expert",
)  # the reference rows without learning (`lerobot_fold.evaluation.references`)
# The reference rows learned like a method's cell: PILQR on the same protocol, its cost from simulator state.
TRAINED_REFERENCES = ("oracle",)
REFERENCE_TITLES = {
    "hold": "Hold",
    "replay": "Replay",
    "expert": "Expert (sim. board)",
    "oracle": "Oracle cost",
}
# The paper's Table I (T-shirt), as printed: (k, n) per sub-process.
PAPER_TABLE = {
    "left_fold": {
        "refined_stg": ((8, 8), (8, 8), (8, 8), (7, 8), (7, 8)),
        "stg": ((8, 8), (7, 8), (6, 7), (5, 6), (5, 8)),
        "tcn": ((3, 8), (2, 3), (2, 2), (1, 2), (1, 8)),
    },
    "right_fold": {
        "refined_stg": ((8, 8), (8, 8), (8, 8), (8, 8), (8, 8)),
        "stg": ((8, 8), (8, 8), (7, 8), (5, 7), (5, 8)),
        "tcn": ((4, 8), (3, 4), (3, 3), (1, 3), (1, 8)),
    },
    "mid_fold": {
        "refined_stg": ((8, 8), (7, 8), (7, 7), (6, 7), (6, 8)),
        "stg": ((8, 8), (7, 8), (6, 7), (4, 6), (4, 8)),
        "tcn": ((3, 8), (2, 3), (1, 2), (0, 1), (0, 8)),
    },
}


def episodes_from_eval(eval_info: dict) -> list[dict]:
    """Each episode's sub-process flags and success from `lerobot-eval`'s eval_info.json (LeRobot 0.6:
    ``per_task[i].metrics`` holds ``max_rewards`` and ``successes``; the fold env's reward is the share
    of the four sub-processes solved in order, so max_reward x 4 is how many were)."""
    if "per_task" not in eval_info:
        raise ValueError(f"not a lerobot-eval eval_info (keys {sorted(eval_info)}; expected per_task)")
    out = []
    for task in eval_info["per_task"]:
        for reward, success in zip(task["metrics"]["max_rewards"], task["metrics"]["successes"], strict=True):
            solved = int(round(4 * float(reward)))
            out.append({**{phase: solved > k for k, phase in enumerate(PHASES)}, "success": bool(success)})
    return out


def conditional_counts(episodes: list[dict]) -> tuple[tuple[int, int], ...]:
    """(k, n) per row of `ROWS`, as the paper prints them: a sub-process over the runs that solved the one
    before it (Approaching over all runs), Summary the successes over all runs."""
    reached, out = len(episodes), []
    for phase in PHASES:
        k = sum(e[phase] and all(e[p] for p in PHASES[: PHASES.index(phase)]) for e in episodes)
        out.append((k, reached))
        reached = k
    out.append((sum(e["success"] for e in episodes), len(episodes)))
    return tuple(out)


CELL_KEYS = ("fold", "method", "policy_path", "rollouts_used", "eval_args", "episodes")


def read_results(path: str | Path) -> dict:
    """The results file at ``path`` ({} when there is none); a damaged one raises a `ValueError` naming
    it, before a run merges its cells into it or reuses them."""
    path = Path(path)
    if not path.exists():
        return {}
    todo = f"restore it (git checkout -- {path}, or a copy) or move it away to start a new one"
    body = read_json(path, todo, what="the Table I results file --results_path=")
    if not isinstance(body, dict) or not all(
        isinstance(body.get(k, []), list) for k in ("cells", "references")
    ):
        raise ValueError(f"--results_path={path} holds no Table I results (cells, references): {todo}")
    return body


def _row_key(row: dict, name: str) -> tuple:
    """A recorded row's identity: its fold, method (``name``: or reference) and settings."""
    settings = json.dumps(row.get("extra", {}).get("settings"), sort_keys=True, default=str)
    return row.get("fold"), row.get(name), settings


def merge_rows(recorded: list[dict], new: list[dict], name: str) -> list[dict]:
    """``recorded`` with each row of ``new`` in place of the one of the same fold, ``name`` (method or
    reference) and settings; the new rows that replace none follow."""
    by_key = {_row_key(r, name): r for r in new}
    merged = [by_key.pop(_row_key(r, name), r) for r in recorded]
    return merged + [r for r in new if _row_key(r, name) in by_key]


def write_results(cells: list[dict], path: str | Path, extra: dict | None = None) -> Path:
    """``results/table1.json``: ``{"cells": [{fold, method, policy_path, rollouts_used, eval_args, episodes}],
    ...extra}`` (the reference rows among ``extra``), merged into the file already there: this run's cells
    and reference rows replace those of the same fold, method (reference) and settings, every other one
    recorded is kept; the other keys of ``extra`` (the run's config, command, wall time) are this run's.
    Written whole or not at all (`atomic_write`)."""
    extra = dict(extra or {})
    recorded = read_results(path)
    rows = [{k: c[k] for k in CELL_KEYS} | {"extra": c.get("extra", {})} for c in cells]
    body = {**recorded, **extra, "cells": merge_rows(recorded.get("cells", []), rows, "method")}
    if "references" in recorded or "references" in extra:
        body["references"] = merge_rows(
            recorded.get("references", []), extra.get("references", []), "reference"
        )
    body = {"cells": body.pop("cells"), **body}
    return write_json(path, body, default=str)


def _fraction(kn: tuple[int, int]) -> str:
    return f"{kn[0]}/{kn[1]}"


def markdown_table(cells: list[dict], fold: str, methods: list[str], references: list[dict] = ()) -> str:
    """One fold's sub-table in the paper's layout: our counts, the paper's beside them; then the reference
    rows' counts (``references``: ``{"fold", "reference", "episodes"}``, no paper column)."""
    by_method = {c["method"]: conditional_counts(c["episodes"]) for c in cells if c["fold"] == fold}
    refs = [(r["reference"], conditional_counts(r["episodes"])) for r in references if r["fold"] == fold]
    titles = [
        "Process",
        *(f"{METHOD_TITLES[m]} ({whose})" for m in methods for whose in ("ours", "paper")),
        *(REFERENCE_TITLES[name] for name, _ in refs),
    ]
    lines = ["| " + " | ".join(titles) + " |", "|" + " --- |" * len(titles)]
    for i, row in enumerate(ROWS):
        cols = []
        for m in methods:
            ours = _fraction(by_method[m][i]) if m in by_method else "not run"
            cols += [ours, _fraction(PAPER_TABLE[fold][m][i])]
        cols += [_fraction(counts[i]) for _, counts in refs]
        lines.append(f"| {row.capitalize()} | " + " | ".join(cols) + " |")
    return "\n".join(lines)


def training_curve(train_dir: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(rollouts used, mean rollout cost) per iteration from a `lerobot-fold-train` run's CSV log."""
    files = sorted(Path(train_dir).rglob("mean_cost.csv"))
    if not files:
        return np.zeros(0), np.zeros(0)
    with files[0].open() as f:
        rows = [(float(a), float(b)) for a, b in csv.reader(f)]
    data = np.array(rows).reshape(-1, 2)
    return data[:, 0], data[:, 1]


def plot_success_bars(
    cells: list[dict], folds: list[str], methods: list[str], path: str | Path, references: list[dict] = ()
) -> Path:
    """Grouped bars: successes of 8 per fold and method, ours beside the paper's; then the reference rows
    in grey."""
    fig, axes = plt.subplots(
        1, len(folds), figsize=(4 * len(folds) + 1.5 * bool(references), 3.2), squeeze=False
    )
    for ax, fold in zip(axes[0], folds, strict=True):
        by_method = {c["method"]: conditional_counts(c["episodes"]) for c in cells if c["fold"] == fold}
        for j, m in enumerate(methods):
            for s, (label, counts) in enumerate(
                (("ours", by_method.get(m)), ("paper", PAPER_TABLE[fold][m]))
            ):
                if counts is None:
                    continue
                k, n = counts[-1]
                ax.bar(
                    2 * j + s,
                    k / max(n, 1),
                    color=f"C{j}",
                    alpha=1.0 if s == 0 else 0.4,
                    label=f"{METHOD_TITLES[m]} ({label})",
                )
        ticks = [(2 * j + 0.5, METHOD_TITLES[m]) for j, m in enumerate(methods)]
        for i, r in enumerate(r for r in references if r["fold"] == fold):
            x = 2 * len(methods) + i
            k, n = conditional_counts(r["episodes"])[-1]
            ax.bar(x, k / max(n, 1), color="0.6")
            ticks.append((x, REFERENCE_TITLES[r["reference"]].split(" (")[0]))
        ax.set_xticks([x for x, _ in ticks], [t for _, t in ticks], fontsize=8)
        ax.set_ylim(0, 1.05), ax.set_title(fold.replace("_", " ")), ax.set_ylabel("success rate")
    axes[0][0].legend(fontsize=7)
    return _save_figure(fig, path)


def plot_cost_curves(cells: list[dict], folds: list[str], path: str | Path) -> Path:
    """Mean rollout cost against rollouts used, per fold, one line per method or trained reference row
    (from the run's CSV log, or a shipped policy's training summary), relative to its first iteration's
    (the methods' costs have their own units)."""
    fig, axes = plt.subplots(1, len(folds), figsize=(4 * len(folds), 3.2), squeeze=False)
    for ax, fold in zip(axes[0], folds, strict=True):
        for c in cells:
            if c["fold"] != fold:
                continue
            x, y = training_curve(c["train_dir"]) if c.get("train_dir") else (np.zeros(0), np.zeros(0))
            costs = c.get("extra", {}).get("mean_cost_per_iteration")
            if not len(x) and costs and c.get("rollouts_used"):  # a shipped policy: its training summary
                y = np.asarray(costs, float)
                x = np.arange(1, len(y) + 1) * c["rollouts_used"] / len(y)
            if len(x):
                ax.plot(
                    x, y / y[0], marker="o", ms=3, label={**METHOD_TITLES, **REFERENCE_TITLES}[c["method"]]
                )
        (
            ax.set_xlabel("rollouts"),
            ax.set_ylabel("mean cost / first iteration's"),
            ax.set_title(fold.replace("_", " ")),
        )
        if ax.lines:
            ax.legend(fontsize=7)
    return _save_figure(fig, path)


def _save_figure(fig, path: str | Path) -> Path:
    """``fig`` as a PNG in ``path``, written whole (`atomic_write`), then closed."""
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return atomic_write(path, buffer.getvalue())
