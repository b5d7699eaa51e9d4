"""Table I's reference rows: what the robot does without learning, and the scripted expert.

- ``hold``: the initial controller of ``--init=hold`` without its noise (stay at the home pose).
- ``replay``: open loop, the mean per-step action of the UR5 expert's robot executions recorded on
  training seeds (a LeRobot dataset, `lerobot-fold-replay`'s rule: `mean_actions_per_step`).
- ``expert``: the scripted expert, which sees the simulator's board pose (an upper reference, not a
  learner: nothing trained from the video can see that pose).

Each is rolled out in the fold env on the held-out seeds with `lerobot-eval`'s episode length and scored
as `lerobot-eval` scores a cell: the env's sub-processes solved in order, success when all four are and
the clothing-state classifier accepts the garment.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from lerobot_fold.evaluation.table import REFERENCES
from lerobot_fold.geometry.action import ACTION_DIM, ActionLimits
from lerobot_fold.geometry.tasks import PHASES
from lerobot_fold.recording import RecordingSpec, record_expert_dataset
from lerobot_fold.sim.env import FoldEnv, FoldEnvOptions, FoldExpert
from lerobot_fold.utils.replay import dataset_mean_actions

# act(env, t, memory) -> the 7-D action at step t; memory is a dict kept over one episode
Act = Callable[[FoldEnv, int, dict], np.ndarray]


def replay_actions(task: str, train_seeds: list[int], root: Path, garment: str = "tshirt") -> np.ndarray:
    """The replay policy's actions [T, 7]: the UR5 expert's executions on ``train_seeds`` (training worlds,
    no variation), recorded as a LeRobot dataset at ``root``, averaged per step."""
    repo_id = f"local/{task}_exec"
    record_expert_dataset(
        RecordingSpec(
            repo_id=repo_id,
            root=root,
            task=task,
            embodiment="robot",
            garment=garment,
            episodes=len(train_seeds),
            seed0=train_seeds[0],
            image_width=64,
            image_height=48,
            depth=False,
        )
    )
    return dataset_mean_actions(repo_id, root)[0].astype(np.float32)


def reference_policy(name: str, task: str, train_seeds: list[int], garment: str = "tshirt") -> Act:
    """The ``act`` of reference ``name`` (one of `REFERENCES`) for ``task``."""
    still = np.zeros(ACTION_DIM, np.float32)
    if name == "hold":
        return lambda env, t, memory: still
    if name == "replay":
        if not train_seeds:
            raise ValueError("the replay reference needs training seeds to record the expert's executions on")
        with tempfile.TemporaryDirectory() as tmp:
            actions = replay_actions(task, train_seeds, Path(tmp) / "executions", garment)
        return lambda env, t, memory: actions[t] if t < len(actions) else still

    if name == "expert":

        def expert(env: FoldEnv, t: int, memory: dict) -> np.ndarray:
            if "expert" not in memory:
                memory["expert"] = FoldExpert(env)
            return memory["expert"].act() if not memory["expert"].done() else still

        return expert
    raise ValueError(f"unknown reference {name!r}: choose from {', '.join(REFERENCES)}")


def score_episodes(
    task: str,
    seeds: list[int],
    act: Act,
    episode_length: int | None = None,
    desc: str | None = None,
    garment: str = "tshirt",
    variation: str = "none",
    limits: ActionLimits | None = None,
) -> list[dict]:
    """Roll ``act`` out from each seed's reset (worlds of ``garment`` under ``variation``, the robot's safety
    ``limits``: None, the env's); per episode its seed, the sub-process flags (solved in order) and success,
    as `lerobot_fold.evaluation.table.episodes_from_eval` gives them."""
    env = FoldEnv(
        task=task,
        pixels=False,
        garment=garment,
        variation=variation,
        limits=limits,
        max_episode_steps=episode_length or FoldEnvOptions.max_episode_steps,
    )
    out = []
    try:
        for seed in tqdm(seeds, desc=desc or task, leave=False):
            env.reset(seed=seed)
            memory: dict = {}
            for t in range(env.config.max_episode_steps):
                _, _, terminated, truncated, info = env.step(act(env, t, memory))
                if terminated or truncated:
                    break
            solved = int(info["sub_processes"])
            out.append(
                {
                    "seed": seed,
                    **{phase: solved > k for k, phase in enumerate(PHASES)},
                    "success": bool(info["is_success"]),
                }
            )
    finally:
        env.close()
    return out
