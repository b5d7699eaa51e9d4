"""How well each method's representation aligns a robot execution with the demonstration video in time.

For every frame s of a robot execution (the scripted expert on the UR5, seen by the robot's own camera)
the nearest demonstration frame t* is found under each representation: the TCN embedding (squared
distance, the TCN reward's term), pure STG (Eq. (1), every edge) and refined STG (Eq. (1) with the
demonstration's refined-flow flags F^E_t). The error is |t*/(N-1) - s/(M-1)|, the phase of the
nearest demonstration frame against the execution's own, averaged over the execution (0: aligned;
about 1/3 for a representation that carries no time). Reference in the same run: the TCN untrained
(the same network, its initial weights).

    .venv/bin/python benchmarks/alignment.py --task left_fold \\
        --demo outputs/train/left_fold_graph_video/demo_stg --executions data/fold_exec_left_fold

The executions are recorded first when their folder does not exist (8 robot executions, seeds 0-7,
the workspace camera with depth), and STG-encoded into ``--work`` once.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from lerobot_fold.baselines.tcn import TCN, alignment_error, embed, load_tcn, phase_error, shipped_tcn
from lerobot_fold.baselines.tcn_data import multiview_episodes
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.tcn_task import demonstration_embeddings
from lerobot_fold.stg.cost import graph_cost


def eq1_distances(demo: DemoGraph, execution: DemoGraph, refined: bool) -> np.ndarray:
    """Eq. (1) between every demonstration frame and every execution frame [N, M]."""
    m = len(execution)
    out = np.zeros((len(demo), m))
    for t in range(len(demo)):
        flags = demo.flags[t][None] if refined else None
        out[t] = graph_cost(
            np.repeat(demo.ee[t][None, None], m, 0),
            np.repeat(demo.board[t][None], m, 0),
            execution.ee[:, None],
            execution.board,
            flags=flags,
        )
    return out


def encoded(root: Path, repo_id: str, work: Path, task: str) -> tuple[Path, str]:
    """``root`` and ``repo_id`` if it is STG-encoded, else its encoding in ``work`` (made once) and its
    repo id."""
    from lerobot_fold.stg.dataset_transform import EncodeOptions, encode_dataset, is_stg_encoded
    from lerobot_fold.stg.sources import GraphSourceConfig

    info = json.loads((root / "meta" / "info.json").read_text())
    if is_stg_encoded(info["features"]):
        return root, repo_id
    out = work / f"{root.name}_stg"
    if not out.exists():
        encode_dataset(
            repo_id, root, out, f"{repo_id}_stg", EncodeOptions(task=task, graph=GraphSourceConfig(task=task))
        )
    return out, f"{repo_id}_stg"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="left_fold")
    parser.add_argument("--demo", type=Path, default=Path("outputs/train/left_fold_graph_video/demo_stg"))
    parser.add_argument("--demo_repo_id", default="local/fold_demo_stg")
    parser.add_argument("--executions", type=Path, default=Path("data/fold_exec_left_fold"))
    parser.add_argument("--executions_repo_id", default="local/fold_exec_left_fold")
    parser.add_argument(
        "--tcn", type=Path, default=None, help="a TCN folder (default: the one shipped for --task)"
    )
    parser.add_argument("--work", type=Path, default=Path("outputs/benchmarks/alignment"))
    parser.add_argument("--output", type=Path, default=Path("outputs/benchmarks/alignment.json"))
    args = parser.parse_args()
    t0 = time.perf_counter()
    args.work.mkdir(parents=True, exist_ok=True)
    if not args.executions.exists():
        from lerobot_fold.recording import RecordingSpec, record_expert_dataset

        record_expert_dataset(
            RecordingSpec(
                repo_id=args.executions_repo_id,
                root=args.executions,
                task=args.task,
                embodiment="robot",
                episodes=8,
                seed0=0,
                cameras=("workspace",),
            )
        )
    executions, executions_stg_id = encoded(args.executions, args.executions_repo_id, args.work, args.task)
    demo = DemoGraph.from_dataset(args.demo_repo_id, args.demo, 0, task=args.task)
    folder = args.tcn or shipped_tcn(args.task)
    trained = load_tcn(folder)
    torch.manual_seed(0)
    untrained = TCN(trained.config).eval()
    z_demo = {
        name: demonstration_embeddings(net, args.demo_repo_id, args.demo, 0)
        for name, net in (("trained", trained), ("untrained", untrained))
    }
    c = trained.config
    frames = multiview_episodes(
        args.executions_repo_id,
        args.executions,
        ("workspace",),
        c.image_height,
        c.image_width,
        progress=False,
    )
    rows = {"tcn": [], "tcn_untrained": [], "stg": [], "refined_stg": []}
    for episode, video in enumerate(frames):
        graph = DemoGraph.from_dataset(executions_stg_id, executions, episode, task=args.task)
        rows["tcn"].append(alignment_error(z_demo["trained"], embed(trained, video[:, 0])))
        rows["tcn_untrained"].append(alignment_error(z_demo["untrained"], embed(untrained, video[:, 0])))
        rows["stg"].append(phase_error(eq1_distances(demo, graph, refined=False)))
        rows["refined_stg"].append(phase_error(eq1_distances(demo, graph, refined=True)))
    report = {
        "task": args.task,
        "demo": str(args.demo),
        "executions": str(args.executions),
        "tcn": str(folder),
        "episodes": len(frames),
        "per_execution": rows,
        "mean_phase_error": {k: float(np.mean(v)) for k, v in rows.items()},
        "seconds": round(time.perf_counter() - t0, 1),
    }
    means = report["mean_phase_error"]
    report["ratio_tcn_over_stg"] = means["tcn"] / max(means["stg"], 1e-9)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(report, indent=1))
    for name, value in means.items():
        print(f"{name:>14}: mean phase error {value:.3f}")
    print(f"TCN / pure STG: {report['ratio_tcn_over_stg']:.2f}x ({report['seconds']} s)")


if __name__ == "__main__":
    main()
