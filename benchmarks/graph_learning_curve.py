"""A first PILQR learning curve from the graph cost: lerobot-fold-train --cost=graph on the left fold.

Runs the training (or reads a finished run's train_summary.json with --summary), plots the sampled
rollouts' mean cost (refined Eq. (1) + action term) and share of folds per iteration against the
rollouts used, and prints the last iteration's cost as a ratio of the first's.

    .venv/bin/python benchmarks/graph_learning_curve.py --config configs/train/left_fold_graph.json
    .venv/bin/python benchmarks/graph_learning_curve.py \\
        --summary outputs/train/left_fold_graph/train_summary.json
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot(summary: dict, path: Path) -> None:
    costs = summary["mean_cost_per_iteration"]
    success = summary["rollout_success_per_iteration"]
    per_iteration = summary["rollouts_used"] / len(costs)
    rollouts = [per_iteration * (i + 1) for i in range(len(costs))]
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    ax.plot(rollouts, costs, "o-", color="tab:blue")
    ax.set_xlabel("rollouts used")
    ax.set_ylabel("mean cost of the sampled rollouts", color="tab:blue")
    twin = ax.twinx()
    twin.plot(rollouts, success, "s--", color="tab:green")
    twin.set_ylabel("share of rollouts that folded", color="tab:green")
    twin.set_ylim(0, 1.05)
    ax.set_title(f"{summary['task']}, --cost={summary['cost']}, T = {summary['horizon']}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def summary_from_csv(run: Path) -> dict:
    """The fields `plot` reads, from a run's csv logger (``csv/scalars/<name>.csv``: step,value rows)."""

    def column(name: str) -> list[float]:
        rows = (run / "csv" / "scalars" / f"{name}.csv").read_text().split()
        return [float(r.split(",")[1]) for r in rows if r and r[0].isdigit()]

    config = (
        json.loads((run / "trainer_config.json").read_text())
        if (run / "trainer_config.json").exists()
        else {}
    )
    costs, seconds = column("mean_cost"), column("seconds")
    return {
        "task": run.name,
        "cost": "graph",
        "horizon": config.get("horizon", "the demonstration's length"),
        "mean_cost_per_iteration": costs,
        "rollout_success_per_iteration": column("success_rate"),
        "rollouts_used": int(column("rollouts_used")[-1]),
        "wall_time_s": round(sum(seconds), 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=Path("configs/train/left_fold_graph.json"))
    parser.add_argument("--summary", type=Path, default=None, help="a finished run's train_summary.json")
    parser.add_argument(
        "--run",
        type=Path,
        default=None,
        help="a run's output_dir, finished or not: the curve from its csv logger",
    )
    parser.add_argument("--output", type=Path, default=Path("docs/images/left_fold_graph_learning_curve.png"))
    args = parser.parse_args()
    if args.run is not None:
        summary = summary_from_csv(args.run)
    elif args.summary is None:
        subprocess.run(
            [str(Path(sys.executable).parent / "lerobot-fold-train"), f"--config_path={args.config}"],
            check=True,
        )
        out = json.loads(args.config.read_text())["output_dir"]
        args.summary = Path(out) / "train_summary.json"
    if args.run is None:
        summary = json.loads(args.summary.read_text())
    plot(summary, args.output)
    costs = summary["mean_cost_per_iteration"]
    print(
        json.dumps(
            {
                "rollouts_used": summary["rollouts_used"],
                "wall_time_s": summary["wall_time_s"],
                "first_cost": costs[0],
                "last_cost": costs[-1],
                "last_over_first": round(costs[-1] / costs[0], 3),
                "success_first": summary["rollout_success_per_iteration"][0],
                "success_last": summary["rollout_success_per_iteration"][-1],
                "figure": str(args.output),
            }
        )
    )


if __name__ == "__main__":
    main()
