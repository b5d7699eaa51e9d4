"""`lerobot-fold-record-expert`: record scripted-expert folds as a LeRobot v3 dataset.

    lerobot-fold-record-expert --repo_id=local/fold_exec --root=data/fold_exec --task=left_fold --episodes=8

Robot executions (``--embodiment=robot``, the UR5's workspace camera) or demonstrations
(``--embodiment=human``, the demonstrator camera). See ``lerobot_fold.recording``.
"""

import logging
from dataclasses import dataclass
from pathlib import Path

import draccus

import lerobot_fold  # noqa: F401
from lerobot_fold.recording import RecordingSpec, record_expert_dataset
from lerobot_fold.utils.cli import run_cli


@dataclass
class RecordExpertConfig:
    """Args:
    repo_id: dataset id (``user/name``); stays local unless you push it yourself.
    root: dataset folder; must not exist yet.
    task, garment, embodiment: what is folded, and by whom.
    episodes: number of episodes, seeds seed0 .. seed0 + episodes - 1.
    """

    repo_id: str = "local/fold_exec"
    root: Path = Path("data/fold_exec")
    task: str = "left_fold"
    garment: str = "tshirt"
    embodiment: str = "robot"
    episodes: int = 8
    seed0: int = 0
    image_width: int = 320
    image_height: int = 240
    depth: bool = True

    def __post_init__(self):
        if Path(self.root).exists():
            raise ValueError(f"--root={self.root} exists: LeRobot datasets are created in a new folder")
        if self.episodes < 1:
            raise ValueError(f"--episodes={self.episodes} must be >= 1")


@draccus.wrap()
def _main(cfg: RecordExpertConfig) -> None:
    ds = record_expert_dataset(
        RecordingSpec(
            repo_id=cfg.repo_id,
            root=cfg.root,
            task=cfg.task,
            garment=cfg.garment,
            embodiment=cfg.embodiment,
            episodes=cfg.episodes,
            seed0=cfg.seed0,
            image_width=cfg.image_width,
            image_height=cfg.image_height,
            depth=cfg.depth,
        )
    )
    print(f"{ds.meta.total_episodes} episodes, {ds.meta.total_frames} frames in {cfg.root}")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    run_cli(_main)


if __name__ == "__main__":
    main()
