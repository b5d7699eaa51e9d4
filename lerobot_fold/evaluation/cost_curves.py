"""Eq. (1) against time for correct and wrong imitations of one demonstration (the paper's Fig. 4(e)),
and each cost's ROC AUC of correct vs wrong.

Per fold: the demonstration is the scripted demonstrator's fold filmed by the demonstrator camera
(plate from the ArUco cube); the executions are the UR5's, filmed by its own workspace camera (plate
from its kinematics): correct ones (the demonstrated fold on other seeds, some filmed from the
demonstrator's viewpoint instead) and wrong ones (`lerobot_fold.sim.imitations.MISTAKES`). Every graph
comes from pixels through `StgEncoder`, the code path of `lerobot-fold-encode`, frame by frame on the
rendered frames (no video compression). An execution is resampled to the demonstration's length
(`resample_index`) and scored per step by Eq. (1) with the demonstration's flags (refined STG) or
every edge (pure STG), and, for the folds whose TCN weights ship, by the TCN baseline's loss -R between
the frames' embeddings (`lerobot_fold.baselines.tcn`); its score is the sum over steps (lower: a
better imitation).
"""

from __future__ import annotations

import logging
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from functools import partial
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from lerobot_fold.baselines.tcn import embed, load_tcn, shipped_tcn, tcn_reward
from lerobot_fold.baselines.tcn_data import tcn_frame
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.graph_cost import GraphCost, GraphCostWeights
from lerobot_fold.sim.env import FoldEnv, FoldExpert
from lerobot_fold.sim.expert import plan_fold
from lerobot_fold.sim.imitations import MISTAKES, mistaken_plan
from lerobot_fold.stg.encoder import StgEncoder, StgEncoderConfig, decode_frame
from lerobot_fold.stg.graph import GraphFrame, SpatioTemporalGraph, resample_index
from lerobot_fold.stg.sources import GraphSourceConfig
from lerobot_fold.utils.files import write_json
from lerobot_fold.utils.validation import require_choice

log = logging.getLogger(__name__)
METHODS = ("refined", "pure", "tcn")
METHOD_LABELS = {"refined": "refined STG", "pure": "pure STG", "tcn": "TCN"}


@dataclass
class CostCurvesConfig:
    """Args:
    tasks: the folds to test.
    garment: tshirt or shorts.
    demo_seed: world seed of the demonstration.
    correct_seeds: seeds of correct executions seen by the robot's camera.
    viewpoint_seeds: seeds of correct executions seen from the demonstrator's viewpoint.
    wrong_seeds: seeds on which each mistake is executed.
    workers: processes (each renders and encodes whole executions).
    tcn: the TCN baseline's loss too, on the folds whose TCN weights ship (`shipped_tcn`).
    output: the figure (PNG); report: the costs and AUCs (JSON).
    """

    tasks: tuple[str, ...] = TASKS
    garment: str = "tshirt"
    demo_seed: int = 0
    correct_seeds: tuple[int, ...] = (101, 102, 103, 104, 105, 106)
    viewpoint_seeds: tuple[int, ...] = (107, 108)
    wrong_seeds: tuple[int, ...] = (111, 112)
    workers: int = 2
    tcn: bool = True
    output: Path = Path("docs/images/cost_curves.png")
    report: Path = Path("outputs/cost_curves/report.json")

    def __post_init__(self):
        for task in self.tasks:
            require_choice("--tasks", task, TASKS)
        require_choice("--garment", self.garment, GARMENTS)
        if len(self.correct_seeds) + len(self.viewpoint_seeds) < 1 or not self.wrong_seeds:
            raise ValueError("at least one correct and one wrong execution are needed for an ROC AUC")


def film(
    task: str,
    seed: int,
    garment: str,
    embodiment: str,
    camera: str,
    mistake: str | None = None,
    frame_size: tuple[int, int] | None = None,
) -> tuple[SpatioTemporalGraph, np.ndarray | None]:
    """The graph of one scripted execution seen by ``camera``: the demonstrator's (plate from the marker)
    or the robot's (plate from its kinematics), with ``mistake`` or correct; with ``frame_size`` (height,
    width), also its frames as the TCN takes them [T, 3, height, width] uint8 (`tcn_frame`)."""
    planner = plan_fold if mistake is None else partial(mistaken_plan, mistake)
    env = FoldEnv(
        task=task,
        garment=garment,
        embodiment=embodiment,
        seed=seed,
        cameras=(camera,),
        flat_keys=True,
        max_episode_steps=10_000,
    )
    ee_source = "marker" if embodiment == "human" else "kinematics"
    frames: list[GraphFrame] = []
    images: list[np.ndarray] = []
    try:
        obs, _ = env.reset(seed=seed)
        expert = FoldExpert(env, planner)
        h, w = obs["pixels"][camera].shape[:2]
        config = StgEncoderConfig(graph=GraphSourceConfig(task=task), ee_source=ee_source)
        encoder = StgEncoder.from_calibration(
            obs[f"intrinsics.{camera}"], obs[f"extrinsics.{camera}"], w, h, config, fps=1 / env.control_dt
        )
        while True:
            for f in encoder.update(obs["pixels"][camera], obs[f"depth.{camera}"][..., 0], obs["agent_pos"]):
                frames.append(decode_frame(len(frames) * env.control_dt, f))
            if frame_size is not None:
                images.append(tcn_frame(obs["pixels"][camera], *frame_size))
            if expert.done():
                break
            obs, *_ = env.step(expert.act())
        encoder.close()
    finally:
        env.close()
    return SpatioTemporalGraph(tuple(frames)), np.stack(images) if images else None


def step_costs(
    demo: DemoGraph,
    execution: SpatioTemporalGraph,
    z_demo: np.ndarray | None = None,
    z_execution: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Eq. (1) per demonstration step of ``execution`` (resampled to it), refined and pure [T] each;
    with the TCN embeddings of the demonstration's frames (one per graph frame) and the execution's
    (resampled on their own), the TCN loss -R too."""
    index = resample_index(len(execution), len(demo))
    ee, quat, board = (
        execution.stack("ee")[index, 0],
        execution.stack("ee_quat")[index, 0],
        execution.stack("board")[index],
    )
    weights = GraphCostWeights(graph=1.0, action=0.0)
    zero = np.zeros(7)
    out = {}
    for method in ("refined", "pure"):
        cost = GraphCost(demo, weights, use_flags=method == "refined")
        out[method] = np.array([cost.graph_loss(t, ee[t], board[t], quat[t], zero) for t in range(len(demo))])
    if z_demo is not None and z_execution is not None:
        out["tcn"] = -tcn_reward(z_demo, z_execution[resample_index(len(z_execution), len(demo))])
    return out


def _film(job: tuple) -> tuple[SpatioTemporalGraph, np.ndarray | None]:
    return film(*job)


def _tcn_models(cfg: CostCurvesConfig) -> dict:
    """The shipped TCN of each fold that has one (none without ``cfg.tcn``)."""
    out = {}
    for task in cfg.tasks if cfg.tcn else ():
        try:
            out[task] = load_tcn(shipped_tcn(task))
        except FileNotFoundError:
            log.info("%s: no TCN weights ship, its curves have no TCN row", task)
    return out


def run_cost_curves(cfg: CostCurvesConfig) -> dict:
    """Film every demonstration and execution, score them, and return the report (curves and AUCs)."""
    tcns = _tcn_models(cfg)
    size = {task: (m.config.image_height, m.config.image_width) for task, m in tcns.items()}
    jobs = []
    for task in cfg.tasks:
        common = (cfg.garment, "robot")
        jobs += [(task, s, *common, "workspace", None, size.get(task)) for s in cfg.correct_seeds]
        jobs += [(task, s, *common, "demonstrator", None, size.get(task)) for s in cfg.viewpoint_seeds]
        jobs += [
            (task, s, *common, "workspace", m, size.get(task)) for m in MISTAKES for s in cfg.wrong_seeds
        ]
    demo_jobs = [
        (task, cfg.demo_seed, cfg.garment, "human", "demonstrator", None, size.get(task))
        for task in cfg.tasks
    ]
    with ProcessPoolExecutor(cfg.workers, mp_context=get_context("spawn")) as pool:
        demos = list(pool.map(_film, demo_jobs))
        executions = [
            {
                "task": job[0],
                "seed": job[1],
                "camera": job[4],
                "mistake": job[5],
                "graph": graph,
                "frames": frames,
            }
            for job, (graph, frames) in zip(jobs, pool.map(_film, jobs), strict=True)
        ]
    report = {
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()},
        "tasks": {},
    }
    for task, (graph, demo_frames) in zip(cfg.tasks, demos, strict=True):
        demo = DemoGraph.from_graph(graph, task)
        z_demo = (
            embed(tcns[task], demo_frames[resample_index(len(demo_frames), len(demo))])
            if task in tcns
            else None
        )
        runs = []
        for ex in (e for e in executions if e["task"] == task):
            z = embed(tcns[task], ex["frames"]) if task in tcns else None
            costs = step_costs(demo, ex["graph"], z_demo, z)
            runs.append(
                {
                    "seed": ex["seed"],
                    "camera": ex["camera"],
                    "mistake": ex["mistake"],
                    "correct": ex["mistake"] is None,
                    **{m: c.tolist() for m, c in costs.items()},
                }
            )
        report["tasks"][task] = {
            "dt": float(demo_graph_dt(graph)),
            "demo_frames": len(demo),
            "demo_measured": int(demo.measured.sum()),
            "runs": runs,
            **discrimination(runs),
        }
        entry = report["tasks"][task]
        log.info(
            "%s: ROC AUC %s (%d runs)",
            task,
            ", ".join(f"{m} {a:.3f}" for m, a in entry["auc"].items()),
            len(runs),
        )
    return report


def demo_graph_dt(graph: SpatioTemporalGraph) -> float:
    """Seconds between a filmed graph's frames."""
    return float(np.diff(graph.times).mean()) if len(graph) > 1 else 0.0


def discrimination(runs: list[dict]) -> dict:
    """Per method the runs were scored by: the ROC AUC of correct vs wrong (score: minus the summed
    cost) and the separation, the lowest wrong score over the highest correct one (> 1: every wrong run
    costs more)."""
    from sklearn.metrics import roc_auc_score

    labels = np.array([r["correct"] for r in runs])
    methods = [m for m in METHODS if all(m in r for r in runs)]
    totals = {m: np.array([np.sum(r[m]) for r in runs]) for m in methods}
    return {
        "auc": {m: float(roc_auc_score(labels, -totals[m])) for m in methods},
        "separation": {
            m: float(totals[m][~labels].min() / max(totals[m][labels].max(), 1e-12)) for m in methods
        },
    }


def plot_cost_curves(report: dict, path: Path) -> Path:
    """Each method's per-step cost against time, one column per fold, refined STG, pure STG and (where it
    was scored) TCN from top to bottom; correct green, wrong red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(report["tasks"])
    methods = [m for m in METHODS if any(m in report["tasks"][t]["auc"] for t in tasks)]
    fig, axes = plt.subplots(
        len(methods), len(tasks), figsize=(4.2 * len(tasks), 3.2 * len(methods)), squeeze=False, sharex="col"
    )
    styles = dict(zip(MISTAKES, ("-", "--", ":", "-."), strict=True))
    for col, task in enumerate(tasks):
        entry = report["tasks"][task]
        for row, method in enumerate(methods):
            ax = axes[row, col]
            if method not in entry["auc"]:
                ax.set_title(f"{task}, {METHOD_LABELS[method]}: not scored", fontsize=10)
                continue
            for run in entry["runs"]:
                t = np.arange(len(run[method])) * entry["dt"]
                if run["correct"]:
                    ax.plot(
                        t,
                        run[method],
                        color="tab:green",
                        lw=1.0,
                        alpha=0.8,
                        ls="-" if run["camera"] == "workspace" else (0, (4, 1)),
                    )
                else:
                    ax.plot(t, run[method], color="tab:red", lw=1.0, alpha=0.8, ls=styles[run["mistake"]])
            ax.set_title(f"{task}, {METHOD_LABELS[method]} (AUC {entry['auc'][method]:.2f})", fontsize=10)
            ax.set_ylabel(("-R per step" if method == "tcn" else "Eq. (1) per step (m)") if col == 0 else "")
            if row == len(methods) - 1:
                ax.set_xlabel("time (s)")
    handles = [
        plt.Line2D([], [], color="tab:green", label="correct (robot camera)"),
        plt.Line2D([], [], color="tab:green", ls=(0, (4, 1)), label="correct (other viewpoint)"),
    ]
    handles += [
        plt.Line2D([], [], color="tab:red", ls=styles[m], label=m.replace("_", " ")) for m in MISTAKES
    ]
    ncol = min(len(handles), 3 * len(tasks))
    rows = -(-len(handles) // ncol)
    fig.legend(handles=handles, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.025 * rows * 3 / len(methods), 1, 1))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_cost_curve_report(report: dict, path: Path) -> Path:
    """``report`` (`run_cost_curves`: the costs and AUCs) as JSON at ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, report, indent=1)
    return path
