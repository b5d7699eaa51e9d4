"""The main job's one-page picture report: the demonstration, the learned fold, its learning curve and
Table I's counts.

Reads what the pipeline's commands wrote: the demonstration dataset's video, `lerobot-fold-train`'s
``train_summary.json``, `lerobot-eval`'s ``eval_info.json`` and episode videos. The fold env's
reward is the share of the four sub-processes solved, so an episode's ``max_reward`` x 4 is how
many it solved in order (`lerobot_fold.sim.env`).
"""

from __future__ import annotations

from pathlib import Path

import av
import matplotlib
import numpy as np

from lerobot_fold.geometry.tasks import PHASES
from lerobot_fold.utils.files import write_json

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def video_frames(path: str | Path, picks: tuple[float, ...] = (0.0, 0.5, 1.0)) -> list[np.ndarray]:
    """Frames of the video at ``path`` at the given fractions of its length (RGB uint8)."""
    with av.open(str(path)) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    if not frames:
        raise ValueError(f"{path} holds no video frames")
    return [frames[round(p * (len(frames) - 1))] for p in picks]


def table_counts(eval_info: dict, first_seed: int | None = None) -> dict:
    """Table I's counts from `lerobot-eval`'s eval_info.json (LeRobot 0.6: ``per_task[i].metrics``
    holds each episode's ``max_rewards`` and ``successes``): how many episodes reached each
    sub-process in order, how many succeeded (the classifier's verdict included), and each episode's
    sub-processes. ``first_seed``: lerobot-eval's ``--seed`` (episode i ran on first_seed + i)."""
    if "per_task" not in eval_info:
        raise ValueError(f"not a lerobot-eval eval_info (keys {sorted(eval_info)}; expected per_task)")
    rewards = [r for task in eval_info["per_task"] for r in task["metrics"]["max_rewards"]]
    successes = [bool(s) for task in eval_info["per_task"] for s in task["metrics"]["successes"]]
    solved = [int(round(4 * float(r))) for r in rewards]
    counts = {phase: sum(s > k for s in solved) for k, phase in enumerate(PHASES)}
    seeds = None if first_seed is None else [first_seed + i for i in range(len(solved))]
    return {
        "episodes": len(solved),
        **counts,
        "success": sum(successes),
        "sub_processes": solved,
        "seeds": seeds,
    }


def write_main_job_report(
    out_dir: str | Path,
    demo_video: str | Path,
    train_summary: dict,
    eval_dir: str | Path,
    counts: dict,
    title: str,
) -> Path:
    """``out_dir``/report.png (and report.json): demonstration strip, the first and last frame of up to
    four episodes of the evaluation in ``eval_dir``, the learning curve, and ``counts`` (`table_counts`)."""
    out_dir, eval_dir = Path(out_dir), Path(eval_dir)
    videos = sorted((eval_dir / "videos").rglob("*.mp4"))[:4]
    fig = plt.figure(figsize=(12, 9.5))
    grid = fig.add_gridspec(3, 4, height_ratios=[1, 1, 1.1])
    for i, frame in enumerate(video_frames(demo_video, (0.0, 0.33, 0.66, 1.0))):
        ax = fig.add_subplot(grid[0, i])
        ax.imshow(frame), ax.set_axis_off()
        ax.set_title(f"demonstration, {('start', 'a third', 'two thirds', 'end')[i]}", fontsize=9)
    for i, path in enumerate(videos):
        first, last = video_frames(path, (0.0, 1.0))
        ax = fig.add_subplot(grid[1, i])
        ax.imshow(np.concatenate([first, last], axis=1)), ax.set_axis_off()
        ax.set_title(f"learned policy, episode {i}: start | end", fontsize=9)
    costs, success = train_summary["mean_cost_per_iteration"], train_summary["rollout_success_per_iteration"]
    per_iteration = train_summary["rollouts_used"] / max(len(costs), 1)
    rollouts = [per_iteration * (k + 1) for k in range(len(costs))]
    ax = fig.add_subplot(grid[2, :2])
    ax.plot(rollouts, costs, "o-", color="tab:blue")
    ax.set_xlabel("rollouts used"), ax.set_ylabel("mean cost of the sampled rollouts", color="tab:blue")
    twin = ax.twinx()
    twin.plot(rollouts, [s if s is not None else np.nan for s in success], "s--", color="tab:green")
    twin.set_ylabel("share of rollouts that folded", color="tab:green"), twin.set_ylim(0, 1.05)
    ax.set_title("learning curve", fontsize=10)
    ax = fig.add_subplot(grid[2, 2:])
    names = [*PHASES, "success"]
    ax.bar(names, [counts[n] for n in names], color=["tab:gray"] * 4 + ["tab:green"])
    ax.set_ylim(0, counts["episodes"] + 0.5)
    ax.set_title(
        f"lerobot-eval, {counts['episodes']} held-out seeds: sub-processes reached in order", fontsize=10
    )
    fig.suptitle(title, fontsize=12)
    fig.tight_layout()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "report.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    write_json(
        out_dir / "report.json",
        {
            "title": title,
            "table": counts,
            "train": {
                k: train_summary[k]
                for k in (
                    "rollouts_used",
                    "wall_time_s",
                    "mean_cost_per_iteration",
                    "rollout_success_per_iteration",
                )
            },
        },
        indent=1,
    )
    return path
