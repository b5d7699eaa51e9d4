"""`lerobot-fold-tcn`: the TCN baseline's data, training and alignment check (`lerobot_fold.baselines.tcn`).

    lerobot-fold-tcn record --task=left_fold --root=data/tcn_left_fold      # 8 + 8 two-view episodes
    lerobot-fold-tcn train --root=data/tcn_left_fold --output_dir=outputs/tcn/left_fold
    lerobot-fold-tcn eval --root=data/tcn_left_fold --weights=outputs/tcn/left_fold

``record``: the paper's TCN data, 8 demonstrator folds and 8 robot executions (the scripted expert),
each filmed by the two synchronised cameras of the world (``workspace`` and ``demonstrator``), as two
LeRobot datasets ``<root>/demonstrations`` and ``<root>/executions``. ``train``: the time-contrastive
triplet loss over both. ``eval``: how well the embedding aligns each execution (robot camera) with the
first demonstration (demonstrator camera) in time, against the same network untrained; the same across
only the embodiment and only the camera; and the TCN loss each execution sums against the
demonstration beside holding still.
"""

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import lerobot_fold  # noqa: F401
from lerobot_fold.baselines.tcn_data import RECORDED
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.utils.cli import run_cli
from lerobot_fold.utils.files import write_json
from lerobot_fold.utils.subcommands import run_subcommand
from lerobot_fold.utils.validation import require_at_least, require_choice

VIEWS = ("workspace", "demonstrator")
DEMO_SEED0, EXEC_SEED0 = 0, 100  # the executions' worlds are not the demonstrations'


@dataclass
class RecordConfig:
    """Args: task: the fold; root: where the two datasets go (must not exist); episodes: per dataset
    (the paper's 8); image_width, image_height: the recorded frames; garment: the folded garment."""

    task: str = "left_fold"
    root: Path = Path("data/tcn_left_fold")
    episodes: int = 8
    image_width: int = 160
    image_height: int = 120
    garment: str = "tshirt"

    def __post_init__(self):
        require_choice("--task", self.task, TASKS)
        require_choice("--garment", self.garment, GARMENTS)
        require_at_least("RecordConfig", 1, episodes=self.episodes)


@dataclass
class TrainConfig:
    """Args: root: `record`'s output; output_dir: weights (model.safetensors), config and loss curve;
    steps, batch, lr, margin, min_gap, seed: the triplet training (`TCNTrainConfig`); image_height,
    image_width: the network's input; device: cpu or cuda. 800 steps: the shipped weights' (the triplet
    loss falls from 0.15 over the first 100 steps to 0.03 over the last 100, 6 min on 2 cores)."""

    root: Path = Path("data/tcn_left_fold")
    output_dir: Path = Path("outputs/tcn/left_fold")
    steps: int = 800
    batch: int = 32
    lr: float = 1e-3
    margin: float = 0.2
    min_gap: int = 5
    seed: int = 0
    image_height: int = 96
    image_width: int = 128
    device: str = "cpu"


@dataclass
class EvalConfig:
    """Args: root: `record`'s output; weights: a `train` output_dir; output: the report (JSON)."""

    root: Path = Path("data/tcn_left_fold")
    weights: Path = Path("outputs/tcn/left_fold")
    output: Path | None = None


def record(cfg: RecordConfig) -> dict:
    from lerobot_fold.recording import RecordingSpec, record_expert_dataset

    out = {}
    for name, embodiment, seed0 in (
        ("demonstrations", "human", DEMO_SEED0),
        ("executions", "robot", EXEC_SEED0),
    ):
        root = Path(cfg.root) / name
        record_expert_dataset(
            RecordingSpec(
                repo_id=f"local/tcn_{name}",
                root=root,
                task=cfg.task,
                embodiment=embodiment,
                episodes=cfg.episodes,
                seed0=seed0,
                cameras=VIEWS,
                image_width=cfg.image_width,
                image_height=cfg.image_height,
                depth=False,
                garment=cfg.garment,
            )
        )
        out[name] = str(root)
    write_json((Path(cfg.root) / RECORDED), out, indent=2)  # both datasets are complete
    return out


def _episodes(root: Path, height: int, width: int, cameras=VIEWS) -> dict[str, list[np.ndarray]]:
    from lerobot_fold.baselines.tcn_data import multiview_episodes

    return {
        name: multiview_episodes(f"local/tcn_{name}", Path(root) / name, cameras, height, width)
        for name in ("demonstrations", "executions")
    }


def train(cfg: TrainConfig) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lerobot_fold.baselines.tcn import TCN, TCNConfig, TCNTrainConfig, save_tcn, train_tcn

    data = _episodes(cfg.root, cfg.image_height, cfg.image_width)
    net = TCNConfig(image_height=cfg.image_height, image_width=cfg.image_width)
    model, losses = train_tcn(
        data["demonstrations"] + data["executions"],
        TCNTrainConfig(cfg.steps, cfg.batch, cfg.lr, cfg.margin, cfg.min_gap, cfg.seed),
        TCN(net),
        device=cfg.device,
    )
    out = save_tcn(model, cfg.output_dir)
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.plot(losses), ax.set_xlabel("step"), ax.set_ylabel("triplet loss")
    fig.tight_layout(), fig.savefig(out / "loss.png", dpi=100), plt.close(fig)
    report = {
        "weights": str(out / "model.safetensors"),
        "steps": cfg.steps,
        "loss_first_100": float(np.mean(losses[:100])),
        "loss_last_100": float(np.mean(losses[-100:])),
        "episodes": {k: len(v) for k, v in data.items()},
    }
    write_json(out / "train.json", report, indent=2)
    return report


def evaluate(cfg: EvalConfig) -> dict:
    import torch

    from lerobot_fold.baselines.tcn import TCN, alignment_error, embed, load_tcn

    model = load_tcn(cfg.weights)
    torch.manual_seed(0)
    untrained = TCN(model.config)
    h, w = model.config.image_height, model.config.image_width
    data = _episodes(cfg.root, h, w)
    demo = data["demonstrations"][0][:, VIEWS.index("demonstrator")]
    execs = [e[:, VIEWS.index("workspace")] for e in data["executions"]]
    z = {
        name: (embed(net, demo), [embed(net, e) for e in execs])  # each video embedded once per network
        for name, net in (("trained", model), ("untrained", untrained))
    }
    errors = {
        name: [alignment_error(z_demo, z_exec) for z_exec in z_execs] for name, (z_demo, z_execs) in z.items()
    }
    report = {
        "alignment_error_trained": float(np.mean(errors["trained"])),
        "alignment_error_untrained": float(np.mean(errors["untrained"])),
        "per_execution": errors,
        "executions": len(execs),
    }
    report["ratio_untrained_over_trained"] = report["alignment_error_untrained"] / max(
        report["alignment_error_trained"], 1e-9
    )
    report |= _views_and_cost(model, data, *z["trained"])
    out = cfg.output or Path(cfg.weights) / "eval.json"
    write_json(Path(out), report, indent=2)
    return report


def _views_and_cost(model, data: dict, z_demo: np.ndarray, z_execs: list[np.ndarray]) -> dict:
    """What the trained embedding aligns across (the robot camera's executions ``z_execs`` against the
    first demonstration filmed by the robot's own camera: another embodiment; against the first
    execution filmed by the demonstrator camera: another view), and the TCN loss -R each execution sums
    against the demonstration ``z_demo``, beside the same execution's first frame held throughout."""
    from lerobot_fold.baselines.tcn import alignment_error, embed, tcn_reward
    from lerobot_fold.stg.graph import resample_index

    human_robot_camera = embed(model, data["demonstrations"][0][:, VIEWS.index("workspace")])
    robot_other_view = embed(model, data["executions"][0][:, VIEWS.index("demonstrator")])
    sums = {"execution": [], "hold_first_frame": []}
    for z in z_execs:
        aligned = z[resample_index(len(z), len(z_demo))]
        sums["execution"].append(float(-tcn_reward(z_demo, aligned).sum()))
        sums["hold_first_frame"].append(
            float(-tcn_reward(z_demo, np.repeat(aligned[:1], len(z_demo), 0)).sum())
        )
    return {
        "alignment_error_other_embodiment_same_camera": float(
            np.mean([alignment_error(human_robot_camera, z) for z in z_execs])
        ),
        "alignment_error_same_embodiment_other_camera": float(
            np.mean([alignment_error(robot_other_view, z) for z in z_execs[1:]])
        )
        if len(z_execs) > 1
        else None,
        "episode_loss_mean": {k: float(np.mean(v)) for k, v in sums.items()},
    }


COMMANDS = {"record": (RecordConfig, record), "train": (TrainConfig, train), "eval": (EvalConfig, evaluate)}


def run_command(argv: list[str]) -> dict:
    report = run_subcommand("lerobot-fold-tcn", COMMANDS, argv)
    print(json.dumps(report, indent=2, default=str))
    return report


def main() -> None:
    run_cli(lambda: run_command(sys.argv[1:]))


if __name__ == "__main__":
    main()
