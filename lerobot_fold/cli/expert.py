"""`lerobot-fold-expert`: run the scripted expert for one fold and write a summary and a video.

    lerobot-fold-expert --task=left_fold --garment=tshirt --seed=0 --embodiment=robot \\
        --output_dir=outputs/expert

Writes ``OUTPUT_DIR/summary.json`` (task, garment, seed, embodiment, phases, success, fold_error_m,
sim_seconds, wall_seconds, ...) and ``OUTPUT_DIR/<task>_<embodiment>_seed<seed>.mp4``.
"""

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import draccus

import lerobot_fold  # noqa: F401  (gym registration)
from lerobot_fold.sim.env import FoldEnv
from lerobot_fold.sim.rollout import run_expert_episode
from lerobot_fold.utils.cli import run_cli
from lerobot_fold.utils.files import write_json
from lerobot_fold.utils.video import write_mp4


@dataclass
class ExpertConfig:
    """Args:
    task: left_fold, right_fold or mid_fold (mid starts from the garment the side folds left).
    garment: tshirt or shorts.
    seed: seeds the world's randomisation.
    embodiment: robot (UR5) or human (the demonstrator's arm-less tool, demonstrator camera).
    output_dir: where summary.json and the video go.
    randomize: randomise colour, board pose, garment pose and cameras from the seed.
    image_width, image_height: rendered size in pixels.
    video: write the MP4.
    """

    task: str = "left_fold"
    garment: str = "tshirt"
    seed: int = 0
    embodiment: str = "robot"
    output_dir: Path = Path("outputs/expert")
    randomize: bool = True
    image_width: int = 320
    image_height: int = 240
    video: bool = True

    def __post_init__(self):
        from lerobot_fold.geometry.tasks import GARMENTS, TASKS
        from lerobot_fold.sim.world import EMBODIMENTS
        from lerobot_fold.utils.validation import require_choice

        require_choice("--task", self.task, TASKS)
        require_choice("--garment", self.garment, GARMENTS)
        require_choice("--embodiment", self.embodiment, EMBODIMENTS)


def run(cfg: ExpertConfig) -> dict:
    env = FoldEnv(
        task=cfg.task,
        garment=cfg.garment,
        embodiment=cfg.embodiment,
        seed=cfg.seed,
        randomize=cfg.randomize,
        image_width=cfg.image_width,
        image_height=cfg.image_height,
        depth=False,
    )
    try:
        summary = run_expert_episode(env, cfg.seed, record=cfg.video)
    finally:
        env.close()
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = summary.to_json()
    if cfg.video:
        video = write_mp4(
            out / f"{cfg.task}_{cfg.embodiment}_seed{cfg.seed}.mp4",
            summary.frames,
            fps=env.metadata["render_fps"],
        )
        data["video"] = str(video)
    write_json(out / "summary.json", data, indent=2)
    return data


@draccus.wrap()
def _main(cfg: ExpertConfig) -> None:
    print(json.dumps(run(cfg), indent=2))


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    run_cli(_main)


if __name__ == "__main__":
    main()
