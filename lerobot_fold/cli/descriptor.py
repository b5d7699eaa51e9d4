"""`lerobot-fold-descriptor`: generate views, train and evaluate the dense correspondence descriptor.

The paper's Sec. III-A-2 descriptor, trained as Dense Object Nets (Florence et al., arXiv 1806.08756).

    lerobot-fold-descriptor generate --root=data/descriptor_train
    lerobot-fold-descriptor merge --sources='[data/views_a,data/views_b]' --root=data/descriptor_train
    lerobot-fold-descriptor train --root=data/descriptor_train --output_dir=outputs/descriptor
    lerobot-fold-descriptor train --root=data/descriptor_train --output_dir=outputs/descriptor --resume=true
    lerobot-fold-descriptor eval --weights=outputs/descriptor/model.safetensors \\
        --output_dir=outputs/descriptor_eval

``generate`` renders wrist-camera views of scenes (seeds x states) into a LeRobot dataset; ``merge``
joins such datasets into one (LeRobot's dataset aggregation); ``train``
generates the default training scenes first when ``--root`` does not exist; ``eval`` (held-out
seeds; the shipped weights without ``--weights``) writes ``eval.json`` and ``match_error_cdf.png``.
"""

import json
import logging
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_fold.descriptor.training import (
    DescriptorTrainConfig,
    DescriptorTrainer,
    save_descriptor,
    write_summary,
)
from lerobot_fold.geometry.tasks import GARMENTS
from lerobot_fold.renders.descriptor_scenes import SCENE_STATES, SceneSpec, TrajectoryConfig
from lerobot_fold.utils.cli import run_cli
from lerobot_fold.utils.datasets import check_local_dataset
from lerobot_fold.utils.files import partial_folder, write_json
from lerobot_fold.utils.subcommands import run_subcommand
from lerobot_fold.utils.validation import (
    require_at_least,
    require_choice,
    require_non_negative,
    require_nonempty,
)


@dataclass
class ScenesConfig:
    """Args: seeds: world seeds; states: scene states (bare, flat, after_left, after_left_right);
    garments: garment per seed, cycled; frames: wrist-camera views per scene; free_frames: free-camera
    views per scene, any azimuth (`TrajectoryConfig.free_frames`); num_workers: render processes."""

    seeds: list[int] = field(default_factory=lambda: list(range(10)))
    states: list[str] = field(default_factory=lambda: list(SCENE_STATES))
    garments: list[str] = field(default_factory=lambda: ["tshirt", "shorts"])
    frames: int = 30
    free_frames: int = 15
    num_workers: int = 2

    def __post_init__(self):
        owner = "ScenesConfig"
        require_nonempty(owner, seeds=self.seeds, states=self.states, garments=self.garments)
        require_non_negative(
            owner, free_frames=self.free_frames, **{f"seeds[{k}]": s for k, s in enumerate(self.seeds)}
        )
        for state in self.states:
            require_choice(f"{owner}.states", state, SCENE_STATES)
        for garment in self.garments:
            require_choice(f"{owner}.garments", garment, GARMENTS)
        require_at_least(owner, 1, frames=self.frames, num_workers=self.num_workers)

    def specs(self) -> list[SceneSpec]:
        return [
            SceneSpec(seed, state, self.garments[k % len(self.garments)])
            for k, seed in enumerate(self.seeds)
            for state in self.states
        ]


@dataclass
class GenerateConfig:
    root: str = "data/descriptor_train"
    repo_id: str = "local/fold_descriptor_views"
    scenes: ScenesConfig = field(default_factory=ScenesConfig)
    overwrite: bool = False


@dataclass
class MergeConfig:
    """Args: sources: descriptor datasets (roots) to merge; root: the merged dataset; repo_id: its id."""

    sources: list[str] = field(default_factory=list)
    root: str = "data/descriptor_train"
    repo_id: str = "local/fold_descriptor_views"
    overwrite: bool = False


@dataclass
class TrainConfig:
    root: str = "data/descriptor_train"
    repo_id: str = "local/fold_descriptor_views"
    output_dir: str = "outputs/descriptor"
    resume: bool = False
    scenes: ScenesConfig = field(default_factory=ScenesConfig)
    train: DescriptorTrainConfig = field(default_factory=DescriptorTrainConfig)


@dataclass
class EvalConfig:
    weights: str = ""
    root: str = "data/descriptor_eval"
    repo_id: str = "local/fold_descriptor_eval"
    output_dir: str = "outputs/descriptor_eval"
    scenes: ScenesConfig = field(
        default_factory=lambda: ScenesConfig(seeds=[50, 51, 52], states=["bare", "flat", "after_left"])
    )
    pairs_per_scene: int = 4
    queries: int = 100
    transfer_seeds: list[int] = field(default_factory=lambda: [60, 61, 62, 63])

    def __post_init__(self):
        require_at_least("EvalConfig", 1, pairs_per_scene=self.pairs_per_scene, queries=self.queries)
        require_non_negative(
            "EvalConfig", **{f"transfer_seeds[{k}]": s for k, s in enumerate(self.transfer_seeds)}
        )


def generate(cfg: GenerateConfig) -> dict:
    from lerobot_fold.renders.descriptor_scenes import write_dataset

    root = Path(cfg.root)
    if root.exists():
        if not cfg.overwrite:
            raise FileExistsError(
                f"{root} exists; pass --overwrite=true to replace it or choose another --root"
            )
        shutil.rmtree(root)
    t = time.perf_counter()
    with partial_folder(root) as partial:  # an interrupted run leaves no dataset that loads as whole
        ds = write_dataset(
            cfg.scenes.specs(),
            partial,
            cfg.repo_id,
            TrajectoryConfig(frames=cfg.scenes.frames, free_frames=cfg.scenes.free_frames),
            num_workers=cfg.scenes.num_workers,
        )
        episodes, frames = ds.meta.total_episodes, ds.meta.total_frames
    return {"root": str(root), "episodes": episodes, "frames": frames, "seconds": time.perf_counter() - t}


def merge(cfg: MergeConfig) -> dict:
    """Several descriptor datasets as one (LeRobot's `aggregate_datasets`): more worlds without
    re-rendering."""
    from lerobot.datasets import LeRobotDatasetMetadata
    from lerobot.datasets.aggregate import aggregate_datasets

    from lerobot_fold.descriptor.dataset import CAMERA, require_descriptor_features

    if len(cfg.sources) < 2:
        raise ValueError(f"--sources={cfg.sources}: name at least two descriptor datasets to merge")
    root = Path(cfg.root)
    if root.exists():
        if not cfg.overwrite:
            raise FileExistsError(
                f"{root} exists; pass --overwrite=true to replace it or choose another --root"
            )
        shutil.rmtree(root)
    ids, shapes = [f"local/merge_source_{k}" for k in range(len(cfg.sources))], []
    for repo_id, source in zip(ids, cfg.sources, strict=True):
        check_local_dataset(source, arg="--sources")
        meta = LeRobotDatasetMetadata(repo_id, root=source)
        require_descriptor_features(meta.features, source)
        shapes.append(tuple(meta.features[f"observation.images.{CAMERA}"]["shape"]))
        if shapes[-1] != shapes[0]:
            raise ValueError(
                f"{source} has {shapes[-1][1]} x {shapes[-1][0]} views, {cfg.sources[0]} "
                f"{shapes[0][1]} x {shapes[0][0]}: merge views of one size"
            )
    aggregate_datasets(ids, cfg.repo_id, roots=[Path(s) for s in cfg.sources], aggr_root=root)
    merged = LeRobotDatasetMetadata(cfg.repo_id, root=root)
    return {
        "root": str(root),
        "sources": cfg.sources,
        "episodes": merged.total_episodes,
        "frames": merged.total_frames,
    }


def _ensure_dataset(root: str, repo_id: str, scenes: ScenesConfig) -> None:
    if not Path(root).exists():
        logging.info("no dataset at %s: generating it", root)
        generate(GenerateConfig(root=root, repo_id=repo_id, scenes=scenes))


def train(cfg: TrainConfig) -> dict:
    from lerobot_fold.descriptor.dataset import load_scenes

    _ensure_dataset(cfg.root, cfg.repo_id, cfg.scenes)
    scenes = load_scenes(cfg.root, cfg.repo_id)
    out = Path(cfg.output_dir)
    trainer = DescriptorTrainer(scenes, cfg.train, out)
    if cfg.resume:
        logging.info("resumed at step %d", trainer.resume())
    elif trainer.checkpoints():
        raise FileExistsError(f"{out} holds checkpoints; pass --resume=true or choose another --output_dir")
    result = trainer.train()
    save_descriptor(trainer.net, out / "model.safetensors")
    extra = {
        "dataset": cfg.root,
        "scenes": len(scenes),
        "frames": int(sum(len(s.rgb) for s in scenes)),
        "weights": str(out / "model.safetensors"),
    }
    write_summary(out, cfg.train, result, extra)
    return {**extra, **{k: v for k, v in result.items() if k != "history"}}


def evaluate(cfg: EvalConfig) -> dict:
    import numpy as np

    from lerobot_fold.descriptor.dataset import load_scenes
    from lerobot_fold.descriptor.evaluation import match_errors, plot_cdf, transfer_board_corners
    from lerobot_fold.perception.descriptor import DenseDescriptor
    from lerobot_fold.sim.world import FoldWorld, WorldConfig

    descriptor = DenseDescriptor.from_pretrained(cfg.weights or None)  # before a minute of rendering
    _ensure_dataset(cfg.root, cfg.repo_id, cfg.scenes)
    errors = match_errors(descriptor, load_scenes(cfg.root, cfg.repo_id), cfg.pairs_per_scene, cfg.queries)
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    plot_cdf(errors, out / "match_error_cdf.png")
    transfers = []
    for seed in cfg.transfer_seeds:
        demo = FoldWorld(WorldConfig(seed=seed, embodiment="human"))
        robot = FoldWorld(WorldConfig(seed=seed + 1000, embodiment="robot"))
        demo.step(100)
        robot.step(100)
        transfers.append(transfer_board_corners(descriptor, demo, robot))
        demo.close()
        robot.close()

    def mm(key: str, q: float = 50) -> float | None:
        errors = [t[key] for t in transfers if key in t]
        return float(np.percentile(np.concatenate(errors), q) * 1e3) if errors else None

    report = {
        "weights": cfg.weights or "shipped",
        "match": errors.summary(),
        "corner_transfer": {
            "pairs_of_worlds": len(transfers),
            "key_points": int(sum(t["key_points"] for t in transfers)),
            "descriptor_only_median_mm": mm("descriptor_only_m"),
            "with_harris_median_mm": mm("with_harris_m"),
            "voted_frame_median_mm": mm("pose_m"),
            "transferred_median_mm": mm("transferred_m"),
            "transferred_p90_mm": mm("transferred_m", 90),
            "transfers_decided": sum("transferred_m" in t for t in transfers),
            "votes": [t.get("votes") for t in transfers],
            "failures": [t["transfer_error"] for t in transfers if "transfer_error" in t],
        },
        "cdf_png": str(out / "match_error_cdf.png"),
    }
    write_json(out / "eval.json", report, indent=2)
    return report


COMMANDS = {
    "generate": (GenerateConfig, generate),
    "merge": (MergeConfig, merge),
    "train": (TrainConfig, train),
    "eval": (EvalConfig, evaluate),
}


def run_command(argv: list[str]) -> dict:
    """Run ``generate``, ``merge``, ``train`` or ``eval`` with draccus flags; returns the report."""
    report = run_subcommand("lerobot-fold-descriptor", COMMANDS, argv)
    print(json.dumps(report, indent=2, default=str))
    return report


def main() -> None:
    run_cli(lambda: run_command(sys.argv[1:]))


if __name__ == "__main__":
    main()
