"""`lerobot-fold-replay`: turn recorded robot executions into an open-loop replay policy.

    lerobot-fold-replay --dataset.repo_id=local/fold_exec --dataset.root=DIR --output_dir=POLICY_DIR

The policy sends, at step t of an episode, the mean of the recorded actions at frame t over the
episodes that reach t (a time-varying policy with zero feedback: the "no learning" reference).
The folder is a LeRobot pretrained policy (config.json, model.safetensors, processors), usable as
``lerobot-eval --policy.path=POLICY_DIR``.
"""

import logging
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import torch

from lerobot_fold.utils.cli import run_cli
from lerobot_fold.utils.replay import dataset_mean_actions
from lerobot_policy_fold_replay.configuration_fold_replay import FoldReplayConfig
from lerobot_policy_fold_replay.modeling_fold_replay import FoldReplayPolicy
from lerobot_policy_fold_replay.processor_fold_replay import make_fold_replay_pre_post_processors


@dataclass
class ReplayDatasetConfig:
    repo_id: str = "local/fold_exec"
    root: Path | None = None


@dataclass
class MakeReplayConfig:
    dataset: ReplayDatasetConfig = field(default_factory=ReplayDatasetConfig)
    output_dir: Path = Path("outputs/fold_replay")


def make_replay_policy(repo_id: str, root: Path | None, output_dir: Path) -> FoldReplayPolicy:
    mean, counts, episodes = dataset_mean_actions(repo_id, root)
    config = FoldReplayConfig(horizon=len(mean))
    policy = FoldReplayPolicy.from_actions(
        config, torch.as_tensor(mean, dtype=torch.float32), torch.as_tensor(counts, dtype=torch.float32)
    )
    output_dir = Path(output_dir)
    policy.save_pretrained(output_dir)
    pre, post = make_fold_replay_pre_post_processors(config)
    pre.save_pretrained(output_dir)
    post.save_pretrained(output_dir)
    logging.info("replay policy of %d steps from %d episodes written to %s", len(mean), episodes, output_dir)
    return policy


@draccus.wrap()
def _main(cfg: MakeReplayConfig) -> None:
    make_replay_policy(cfg.dataset.repo_id, cfg.dataset.root, cfg.output_dir)
    print(f"wrote {cfg.output_dir}")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    run_cli(_main)


if __name__ == "__main__":
    main()
