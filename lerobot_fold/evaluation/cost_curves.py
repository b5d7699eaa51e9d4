"""Eq. (1) against time for correct and wrong imitations of one demonstration (the paper's Fig. 4(e)),
and each cost's ROC AUC of correct vs wrong.

Per fold: the demonstration is the scripted demonstrator's fold filmed by the demonstrator camera
(plate from the ArUco cube); the executions are the UR5's, filmed by its own workspace camera (plate
from its kinematics): correct ones (the demonstrated fold on other seeds, some filmed from the
demonstrator's viewpoint instead) and wrong ones (`lerobot_fold.sim.imitations.MISTAKES`). Every graph
comes from pixels through `StgEncoder`, the code path of `lerobot-fold-encode`, frame by frame on the
rendered frames (no video compression). An execution is resampled to the demonstration's length
(`resample_index`) and scored per step by Eq. (1) with the demonstration's flags (refined STG) or
every edge (pure STG); its score is the sum over steps (lower: a better imitation).
"""

from __future__ import annotations

import json
import logging
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from functools import partial
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.learn.graph_task import DemoGraph, GraphCost, GraphCostWeights
from lerobot_fold.sim.env import FoldEnv, FoldExpert
from lerobot_fold.sim.expert import plan_fold
from lerobot_fold.sim.imitations import MISTAKES, mistaken_plan
from lerobot_fold.stg.encoder import StgEncoder, StgEncoderConfig, decode_frame
from lerobot_fold.stg.graph import GraphFrame, SpatioTemporalGraph, resample_index
from lerobot_fold.stg.sources import GraphSourceConfig
from lerobot_fold.utils.validation import require_choice

log = logging.getLogger(__name__)
METHODS = ("refined", "pure")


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
    output: the figure (PNG); report: the costs and AUCs (JSON).
    """

    tasks: tuple[str, ...] = TASKS
    garment: str = "tshirt"
    demo_seed: int = 0
    correct_seeds: tuple[int, ...] = (101, 102, 103, 104, 105, 106)
    viewpoint_seeds: tuple[int, ...] = (107, 108)
    wrong_seeds: tuple[int, ...] = (111, 112)
    workers: int = 2
    output: Path = Path("docs/images/cost_curves.png")
    report: Path = Path("outputs/cost_curves/report.json")

    def __post_init__(self):
        for task in self.tasks:
            require_choice("--tasks", task, TASKS)
        require_choice("--garment", self.garment, GARMENTS)
        if len(self.correct_seeds) + len(self.viewpoint_seeds) < 1 or not self.wrong_seeds:
            raise ValueError("at least one correct and one wrong execution are needed for an ROC AUC")


def film(task: str, seed: int, garment: str, embodiment: str, camera: str, mistake: str | None = None
         ) -> SpatioTemporalGraph:
    """The graph of one scripted execution seen by ``camera``: the demonstrator's (plate from the marker)
    or the robot's (plate from its kinematics), with ``mistake`` or correct."""
    planner = plan_fold if mistake is None else partial(mistaken_plan, mistake)
    env = FoldEnv(task=task, garment=garment, embodiment=embodiment, seed=seed, cameras=(camera,),
                  flat_keys=True, max_episode_steps=10_000)
    ee_source = "marker" if embodiment == "human" else "kinematics"
    frames: list[GraphFrame] = []
    try:
        obs, _ = env.reset(seed=seed)
        expert = FoldExpert(env, planner)
        h, w = obs["pixels"][camera].shape[:2]
        config = StgEncoderConfig(graph=GraphSourceConfig(task=task), ee_source=ee_source)
        encoder = StgEncoder.from_calibration(obs[f"intrinsics.{camera}"], obs[f"extrinsics.{camera}"], w, h,
                                              config, fps=1 / env.control_dt)
        while True:
            for f in encoder.update(obs["pixels"][camera], obs[f"depth.{camera}"][..., 0], obs["agent_pos"]):
                frames.append(decode_frame(len(frames) * env.control_dt, f))
            if expert.done():
                break
            obs, *_ = env.step(expert.act())
        encoder.close()
    finally:
        env.close()
    return SpatioTemporalGraph(tuple(frames))


def step_costs(demo: DemoGraph, execution: SpatioTemporalGraph) -> dict[str, np.ndarray]:
    """Eq. (1) per demonstration step of ``execution`` (resampled to it), refined and pure [T] each."""
    index = resample_index(len(execution), len(demo))
    ee, quat, board = (execution.stack("ee")[index, 0], execution.stack("ee_quat")[index, 0],
                       execution.stack("board")[index])
    weights = GraphCostWeights(graph=1.0, action=0.0)
    zero = np.zeros(7)
    out = {}
    for method in METHODS:
        cost = GraphCost(demo, weights, use_flags=method == "refined")
        out[method] = np.array([cost.step_cost(t, ee[t], board[t], quat[t], zero) for t in range(len(demo))])
    return out


def _film(job: tuple) -> SpatioTemporalGraph:
    return film(*job)


def run_cost_curves(cfg: CostCurvesConfig) -> dict:
    """Film every demonstration and execution, score them, and return the report (curves and AUCs)."""
    jobs = []
    for task in cfg.tasks:
        jobs += [(task, s, cfg.garment, "robot", "workspace", None) for s in cfg.correct_seeds]
        jobs += [(task, s, cfg.garment, "robot", "demonstrator", None) for s in cfg.viewpoint_seeds]
        jobs += [(task, s, cfg.garment, "robot", "workspace", m) for m in MISTAKES for s in cfg.wrong_seeds]
    demo_jobs = [(task, cfg.demo_seed, cfg.garment, "human", "demonstrator", None) for task in cfg.tasks]
    with ProcessPoolExecutor(cfg.workers, mp_context=get_context("spawn")) as pool:
        demos = list(pool.map(_film, demo_jobs))
        executions = [{"task": job[0], "seed": job[1], "camera": job[4], "mistake": job[5], "graph": graph}
                      for job, graph in zip(jobs, pool.map(_film, jobs), strict=True)]
    report = {"config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()},
              "tasks": {}}
    for task, graph in zip(cfg.tasks, demos, strict=True):
        demo = DemoGraph.from_graph(graph, task)
        runs = []
        for ex in (e for e in executions if e["task"] == task):
            costs = step_costs(demo, ex["graph"])
            runs.append({"seed": ex["seed"], "camera": ex["camera"], "mistake": ex["mistake"],
                         "correct": ex["mistake"] is None, **{m: costs[m].tolist() for m in METHODS}})
        report["tasks"][task] = {"dt": float(demo_graph_dt(graph)), "demo_frames": len(demo),
                                 "demo_measured": int(demo.measured.sum()), "runs": runs,
                                 **discrimination(runs)}
        entry = report["tasks"][task]
        log.info("%s: ROC AUC refined %.3f, pure %.3f; separation %.2f, %.2f (%d runs)", task,
                 entry["auc"]["refined"], entry["auc"]["pure"], entry["separation"]["refined"],
                 entry["separation"]["pure"], len(runs))
    return report


def demo_graph_dt(graph: SpatioTemporalGraph) -> float:
    """Seconds between a filmed graph's frames."""
    return float(np.diff(graph.times).mean()) if len(graph) > 1 else 0.0


def discrimination(runs: list[dict]) -> dict:
    """Per method: the ROC AUC of correct vs wrong (score: minus the summed cost) and the separation,
    the lowest wrong score over the highest correct one (> 1: every wrong run costs more)."""
    from sklearn.metrics import roc_auc_score

    labels = np.array([r["correct"] for r in runs])
    totals = {m: np.array([np.sum(r[m]) for r in runs]) for m in METHODS}
    return {"auc": {m: float(roc_auc_score(labels, -totals[m])) for m in METHODS},
            "separation": {m: float(totals[m][~labels].min() / max(totals[m][labels].max(), 1e-12))
                           for m in METHODS}}


def plot_cost_curves(report: dict, path: Path) -> Path:
    """Eq. (1) against time, one column per fold, refined STG above pure STG; correct green, wrong red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(report["tasks"])
    fig, axes = plt.subplots(len(METHODS), len(tasks), figsize=(4.2 * len(tasks), 6.4), squeeze=False,
                             sharex="col")
    styles = dict(zip(MISTAKES, ("-", "--", ":", "-."), strict=True))
    for col, task in enumerate(tasks):
        entry = report["tasks"][task]
        for row, method in enumerate(METHODS):
            ax = axes[row, col]
            for run in entry["runs"]:
                t = np.arange(len(run[method])) * entry["dt"]
                if run["correct"]:
                    ax.plot(t, run[method], color="tab:green", lw=1.0, alpha=0.8,
                            ls="-" if run["camera"] == "workspace" else (0, (4, 1)))
                else:
                    ax.plot(t, run[method], color="tab:red", lw=1.0, alpha=0.8, ls=styles[run["mistake"]])
            ax.set_title(f"{task}, {method} STG (AUC {entry['auc'][method]:.2f})", fontsize=10)
            ax.set_ylabel("Eq. (1) per step (m)" if col == 0 else "")
            if row == len(METHODS) - 1:
                ax.set_xlabel("time (s)")
    handles = [plt.Line2D([], [], color="tab:green", label="correct (robot camera)"),
               plt.Line2D([], [], color="tab:green", ls=(0, (4, 1)), label="correct (other viewpoint)")]
    handles += [plt.Line2D([], [], color="tab:red", ls=styles[m], label=m.replace("_", " "))
                for m in MISTAKES]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(report: dict, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=1))
    return path
