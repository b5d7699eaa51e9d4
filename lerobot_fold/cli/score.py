"""`lerobot-fold-score`: how many folds a recorded bench run got right, from its pixels.

    lerobot-rollout --strategy.type=episodic --robot.type=ur5_sim --robot.seed=1000 \\
        --robot.verdicts_file=outputs/rollout/left_fold/verdicts.jsonl ... \\
        --dataset.repo_id=local/rollout_left_fold --dataset.root=outputs/rollout/left_fold/data
    lerobot-fold-score --dataset.root=outputs/rollout/left_fold/data \\
        --verdicts_file=outputs/rollout/left_fold/verdicts.jsonl

Each episode's last frame is judged by the clothing-state classifier in the board's frame
(`lerobot_fold.evaluation.bench_score`: a real bench's recording has nothing more; it does not yet
agree with the simulator, see there). With ``--verdicts_file`` (`ur5_sim`'s log) the simulator's
verdict of Table I (the four sub-processes in order and the classifier) is set beside it, episode by
episode: the score of a simulated run. Prints one line per episode and a
JSON summary; ``--output`` also writes the summary there.
"""

import json
import logging
from dataclasses import asdict, dataclass, field
from pathlib import Path

import draccus

from lerobot_fold.evaluation.bench_score import score_recording
from lerobot_fold.evaluation.sim_verdicts import read_verdicts
from lerobot_fold.utils.cli import run_cli
from lerobot_fold.utils.files import write_json


@dataclass
class RecordingArgs:
    """Args: repo_id: the recording's id; root: its local folder."""

    repo_id: str = "local/bench_run"
    root: Path = Path("data/bench_run")


@dataclass
class ScoreConfig:
    """Args:
    dataset: the recorded run (lerobot-rollout's or lerobot-record's dataset).
    task: the fold (default: each episode's task string).
    camera: the RGB-D camera (default: the only one).
    verdicts_file: ur5_sim's verdicts of the same run (--robot.verdicts_file), set beside.
    output: also write the summary to this JSON file.
    """

    dataset: RecordingArgs = field(default_factory=RecordingArgs)
    task: str | None = None
    camera: str | None = None
    verdicts_file: Path | None = None
    output: Path | None = None


def score(cfg: ScoreConfig) -> dict:
    """The run's summary: per episode the classifier's verdict (and the simulator's), and the counts."""
    scores = score_recording(cfg.dataset.root, cfg.dataset.repo_id, cfg.task, cfg.camera)
    verdicts = read_verdicts(cfg.verdicts_file) if cfg.verdicts_file else None
    if verdicts is not None and len(verdicts) != len(scores):
        raise ValueError(
            f"--verdicts_file={cfg.verdicts_file} holds {len(verdicts)} episodes, the recording "
            f"{len(scores)}: give the verdicts of this run (a fresh file per run)"
        )
    episodes = []
    for k, s in enumerate(scores):
        row = asdict(s)
        if verdicts is not None:
            v = verdicts[k]
            row |= {
                "seed": v.seed,
                "sub_processes": v.sub_processes,
                "simulator_success": v.success,
                "success_step": v.success_step,
                "held": v.held,
            }
        episodes.append(row)
    summary = {
        "episodes": len(scores),
        "classifier_accepted": sum(s.accepted for s in scores),
        "per_episode": episodes,
    }
    if verdicts is not None:
        summary["simulator_success"] = sum(v.success for v in verdicts)
        summary["simulator_held"] = sum(bool(v.held) for v in verdicts)
        # the classifier sees the last frame: set it beside the simulator's verdict on that frame
        last = [v.success if v.held is None else v.held for v in verdicts]
        summary["agreement"] = sum(s.accepted == ok for s, ok in zip(scores, last, strict=True))
    return summary


@draccus.wrap()
def _main(cfg: ScoreConfig) -> None:
    summary = score(cfg)
    for row in summary["per_episode"]:
        sim = f", simulator {'success' if row['simulator_success'] else 'failure'} (seed {row['seed']}, "
        held = {True: ", held to the end", False: ", not held to the end", None: ""}[row.get("held")]
        sim = sim + f"{row['sub_processes']}/4 sub-processes{held})" if "seed" in row else ""
        print(f"episode {row['episode']}: classifier {'accepts' if row['accepted'] else 'rejects'}{sim}")
    if cfg.output:
        write_json(cfg.output, summary)
    print(json.dumps({k: v for k, v in summary.items() if k != "per_episode"}))


def main() -> None:
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    run_cli(_main)


if __name__ == "__main__":
    main()
