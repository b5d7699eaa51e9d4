"""The simulated bench's verdict on each of its episodes, beside a recording: a metric, never an input.

`ur5_sim` ends an episode when the arm is sent home (or the expert's fold is over). With
``--robot.verdicts_file`` it then appends the simulator's verdict on that episode to a JSON-lines
file: the episode and its world seed, the steps it ran, each sub-process of Table I solved in order
and the success (the four and the clothing-state classifier, as `FoldEnv` judges it). The success is
lerobot-eval's: the fold succeeded at some step (the fold env ends its episode there), with the step
and the sub-processes of that step; a robot's episode runs on until its time is up, so ``held``
says whether the fold still stood at its last step (a flipped panel resting on the cloth can let it
creep out of the fold's tolerance: docs/experiments/bench_runs.md). A recording
of `lerobot-rollout` or `lerobot-record` holds the same episodes in the same order, so
`lerobot-fold-score` sets the two side by side. The verdicts stay out of the robot's observation:
a policy trained on the recording never sees them.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from lerobot_fold.geometry.tasks import PHASES


@dataclass(frozen=True)
class SimVerdict:
    episode: int
    seed: int
    steps: int
    phases: dict[str, bool]
    sub_processes: int  # solved in order, 0..4
    success: bool  # at some step, as lerobot-eval judges
    success_step: int | None = None  # the first step the fold succeeded (1-based)
    held: bool | None = None  # the fold still a success at the episode's last step (None: not known)


def verdict_of(
    info: dict,
    episode: int,
    seed: int,
    steps: int,
    success_info: dict | None = None,
    success_step: int | None = None,
) -> SimVerdict:
    """The verdict on an episode of ``steps`` actions: ``info`` is its last `FoldEnv` step's,
    ``success_info`` the step's where it first succeeded (``success_step``; None: it never did)."""
    judged = success_info if success_info is not None else info
    phases = {p: bool(judged.get("phases", {}).get(p, False)) for p in PHASES}
    return SimVerdict(
        episode,
        seed,
        steps,
        phases,
        int(judged.get("sub_processes", 0)),
        bool(judged.get("is_success", False)),
        success_step,
        bool(info.get("is_success", False)),
    )


def append_verdict(path: str | Path, verdict: SimVerdict) -> None:
    """Add one episode's verdict to the JSON-lines file ``path`` (created with its folder)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps(asdict(verdict)) + "\n")


def read_verdicts(path: str | Path) -> list[SimVerdict]:
    """Every verdict in ``path``, in order; ValueError naming the line that is not one."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no verdicts file at {path}: run ur5_sim with --robot.verdicts_file={path}")
    verdicts = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            verdicts.append(SimVerdict(**json.loads(line)))
        except (json.JSONDecodeError, TypeError) as e:
            raise ValueError(f"{path}, line {number}, is not a ur5_sim verdict ({e}): {line[:80]!r}") from e
    return verdicts
