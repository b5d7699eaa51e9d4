"""`lerobot-fold-encode`: a LeRobot dataset of RGB-D episodes -> its copy with the STG observations added.

    lerobot-fold-encode --dataset.repo_id=local/fold_demo --dataset.root=data/fold_demo \\
        --output_root=data/fold_demo_stg

Every original feature is kept; ``observation.stg.{ee,board,cloth,flags,age,state}`` are added per
frame, with statistics (`lerobot_fold.stg.dataset_transform`, docs/stg.md). The input is a
demonstration recorded with ``lerobot-record --robot.type=fold_demonstrator`` (or
``lerobot-fold-record-expert``) or robot executions (``ur5_sim``, ``ur5``), at the controller's rate
(``--dataset.fps=10``); a NaN or inf in its frames is refused by column, episode and frame.
"""

import logging
from dataclasses import dataclass, field
from pathlib import Path

import draccus

from lerobot_fold.stg.dataset_transform import EE_SOURCE_CHOICES, EncodeOptions, encode_dataset
from lerobot_fold.stg.sources import GraphSourceConfig
from lerobot_fold.utils.cli import run_cli
from lerobot_fold.utils.validation import require_choice


@dataclass
class DatasetArgs:
    """Args: repo_id: the dataset's id; root: its local folder."""

    repo_id: str = "local/fold_demo"
    root: Path = Path("data/fold_demo")


@dataclass
class EncodeConfig:
    """Args:
    dataset: the dataset to encode (read only).
    output_root: the encoded copy's folder; must not exist.
    output_repo_id: its id (default ``<repo_id>_stg``).
    camera: the RGB-D camera to encode (default: the only one).
    ee_source: auto (marker for fold_demonstrator recordings, the arm's kinematics for robots),
        marker or kinematics.
    task: the fold filmed (default: from each episode's task string; one naming another fold is refused).
    graph: the graph's settings (cloth vertex count, flag rule, refined flow); see GraphSourceConfig.
    progress: show a progress bar.
    """

    dataset: DatasetArgs = field(default_factory=DatasetArgs)
    output_root: Path = Path("data/fold_demo_stg")
    output_repo_id: str | None = None
    camera: str | None = None
    ee_source: str = "auto"
    task: str | None = None
    graph: GraphSourceConfig = field(default_factory=GraphSourceConfig)
    progress: bool = True

    def __post_init__(self):
        require_choice("--ee_source", self.ee_source, EE_SOURCE_CHOICES)
        if Path(self.output_root).exists():
            raise ValueError(
                f"--output_root={self.output_root} exists: the encoded copy goes to a new folder"
            )


@draccus.wrap()
def _main(cfg: EncodeConfig) -> None:
    options = EncodeOptions(camera=cfg.camera, ee_source=cfg.ee_source, task=cfg.task, graph=cfg.graph)
    ds = encode_dataset(
        cfg.dataset.repo_id,
        cfg.dataset.root,
        cfg.output_root,
        cfg.output_repo_id,
        options,
        progress=cfg.progress,
    )
    print(
        f"{ds.meta.total_episodes} episodes, {ds.meta.total_frames} frames STG-encoded in {cfg.output_root}"
    )


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    run_cli(_main)


if __name__ == "__main__":
    main()
