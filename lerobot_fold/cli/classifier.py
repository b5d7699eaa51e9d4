"""`lerobot-fold-classifier`: train or evaluate the clothing-state SVC on masks rendered in simulation.

The paper's Sec. III-A-3 classifier (features of its Eqs. (3)-(5), `lerobot_fold.classify.features`).

    lerobot-fold-classifier train --output=outputs/classifier/clothing_state_svc.joblib
    lerobot-fold-classifier eval --model=outputs/classifier/clothing_state_svc.joblib --seeds='[200,201]'

``train`` renders (or reuses, from ``--data_dir``) correct and deliberately wrong fold states of each
garment and seed from the named cameras and random viewpoints, fits one SVC per fold and writes the
model plus a JSON summary; ``eval`` reports accuracy on other seeds per fold, outcome, garment and
view. ``eval`` without ``--model`` evaluates the shipped model.
"""

import json
import logging
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_fold.classify.classifier import DEFAULT_MODEL, ClothingStateClassifier, SVCConfig
from lerobot_fold.classify.dataset import LABELS, FeatureSet, load_feature_sets
from lerobot_fold.geometry.tasks import GARMENTS
from lerobot_fold.renders.clothing_sessions import render_sessions
from lerobot_fold.utils.cli import run_cli
from lerobot_fold.utils.files import write_json
from lerobot_fold.utils.subcommands import run_subcommand
from lerobot_fold.utils.validation import (
    require_at_least,
    require_choice,
    require_non_negative,
    require_nonempty,
    require_vector,
)


@dataclass
class ClassifierTrainConfig:
    """Args:
    garments: garments to render.
    seeds: world seeds of the training sessions (each seed also changes colour, board and camera poses).
    random_views: random viewpoints per state besides the workspace and demonstrator cameras.
    data_dir: cache of rendered features.
    output: where the model goes (a JSON summary lands beside it).
    num_workers: rendering processes.
    labels: attempt (a state is correct when the expert's fold was run) or simulator (when the
        simulator's fold metrics pass).
    svc: the SVC's hyper-parameters.
    """

    garments: list[str] = field(default_factory=lambda: list(GARMENTS))
    seeds: list[int] = field(default_factory=lambda: list(range(100, 110)))
    random_views: int = 4
    data_dir: str = "outputs/classifier/data"
    output: str = "outputs/classifier/clothing_state_svc.joblib"
    num_workers: int = 2
    labels: str = "simulator"
    svc: SVCConfig = field(default_factory=SVCConfig)

    def __post_init__(self):
        _check_sessions(self)


@dataclass
class ClassifierEvalConfig:
    """Args:
    model: a saved classifier; empty for the shipped one.
    garments, seeds, random_views, data_dir, num_workers: as for train (use seeds it never saw).
    output: the JSON report.
    board_pose_noise: (metres, degrees) standard deviations of a random in-plane error put on each
        view's board pose before its mask is warped into the board's frame, as board tracking would
        make it; (0, 0) uses the true pose.
    """

    model: str = ""
    garments: list[str] = field(default_factory=lambda: list(GARMENTS))
    seeds: list[int] = field(default_factory=lambda: list(range(200, 206)))
    random_views: int = 4
    data_dir: str = "outputs/classifier/data"
    output: str = "outputs/classifier/eval.json"
    num_workers: int = 2
    labels: str = "simulator"
    board_pose_noise: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        _check_sessions(self)
        require_vector("ClassifierEvalConfig", "board_pose_noise", self.board_pose_noise, 2)
        require_non_negative(
            "ClassifierEvalConfig",
            **{f"board_pose_noise[{k}]": v for k, v in enumerate(self.board_pose_noise)},
        )


def _check_sessions(cfg: ClassifierTrainConfig | ClassifierEvalConfig) -> None:
    """The fields train and eval share: which sessions are rendered, and how."""
    owner = type(cfg).__name__
    require_nonempty(owner, garments=cfg.garments, seeds=cfg.seeds)
    for g in cfg.garments:
        require_choice(f"{owner}.garments", g, GARMENTS)
    require_non_negative(
        owner, random_views=cfg.random_views, **{f"seeds[{k}]": s for k, s in enumerate(cfg.seeds)}
    )
    require_at_least(owner, 0, num_workers=cfg.num_workers)
    require_choice(f"{owner}.labels", cfg.labels, LABELS)


def accuracy_report(clf: ClothingStateClassifier, data: FeatureSet) -> dict:
    """Accuracy overall and per fold, outcome, garment, colour and view; false accept/reject counts."""
    pred = clf.predict(data.features, data.fold)
    hit = pred == data.correct
    report = {
        "n": int(len(data)),
        "accuracy": float(hit.mean()),
        "false_accepts": int((pred & ~data.correct).sum()),
        "false_rejects": int((~pred & data.correct).sum()),
    }
    for key in ("fold", "outcome", "garment", "colour", "view"):
        values = getattr(data, key)
        groups = (
            sorted(set(values))
            if key != "view"
            else sorted({v if not v.startswith("random") else "random" for v in values})
        )
        names = (
            values
            if key != "view"
            else np.array([v if not v.startswith("random") else "random" for v in values])
        )
        report[f"by_{key}"] = {
            str(g): {"n": int((names == g).sum()), "accuracy": float(hit[names == g].mean())} for g in groups
        }
    return report


def train(cfg: ClassifierTrainConfig) -> dict:
    render_sessions(cfg.garments, cfg.seeds, cfg.random_views, cfg.data_dir, cfg.num_workers)
    data = load_feature_sets(cfg.garments, cfg.seeds, cfg.random_views, cfg.data_dir, labels=cfg.labels)
    meta = {
        "labels": cfg.labels,
        "garments": cfg.garments,
        "seeds": cfg.seeds,
        "random_views": cfg.random_views,
        "n_samples": len(data),
        "colours": sorted(set(data.colour.tolist())),
    }
    clf = ClothingStateClassifier.fit(data.features, data.fold, data.correct, cfg.svc, meta, groups=data.seed)
    path = clf.save(cfg.output)
    report = {"model": str(path), **meta, "training": accuracy_report(clf, data)}
    logging.info(
        "trained on %d masks (%s): training accuracy %.3f -> %s",
        len(data),
        ", ".join(cfg.garments),
        report["training"]["accuracy"],
        path,
    )
    return report


def evaluate(cfg: ClassifierEvalConfig) -> dict:
    clf = ClothingStateClassifier.load(cfg.model or None)
    seen = set(clf.meta.get("seeds", []))
    overlap = sorted(seen & set(cfg.seeds))
    if overlap:
        logging.warning("seeds %s were used in training: this is not a held-out evaluation", overlap)
    render_sessions(cfg.garments, cfg.seeds, cfg.random_views, cfg.data_dir, cfg.num_workers)
    data = load_feature_sets(
        cfg.garments,
        cfg.seeds,
        cfg.random_views,
        cfg.data_dir,
        labels=cfg.labels,
        board_pose_noise=tuple(cfg.board_pose_noise),
    )
    report = {
        "model": cfg.model or str(DEFAULT_MODEL),
        "seeds": cfg.seeds,
        "held_out": not overlap,
        "board_pose_noise": list(cfg.board_pose_noise),
        **accuracy_report(clf, data),
    }
    out = Path(cfg.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(out, report, indent=2)
    logging.info("accuracy %.3f on %d held-out masks -> %s", report["accuracy"], report["n"], out)
    return report


COMMANDS = {"train": (ClassifierTrainConfig, train), "eval": (ClassifierEvalConfig, evaluate)}


def run_command(argv: list[str]) -> dict:
    """Run ``train`` or ``eval`` with draccus flags; returns the report."""
    report = run_subcommand("lerobot-fold-classifier", COMMANDS, argv)
    print(
        json.dumps(
            {k: v for k, v in report.items() if not k.startswith("by_") and k != "training"}
            | {"by_fold": report.get("by_fold", report.get("training", {}).get("by_fold"))},
            indent=2,
        )
    )
    return report


def main() -> None:
    run_cli(lambda: run_command(sys.argv[1:]))


if __name__ == "__main__":
    main()
