"""Whether a demonstration the scripted demonstrator recorded folded: its world replayed, then judged.

A simulated demonstration comes from a seed (`lerobot-fold-demo --demo_seed`, `lerobot-fold-train`
without ``--demo.root``). Replaying the demonstrator in that seed's world without rendering gives the
recording's frames again (checked against its ``observation.state``, `require_same_world`) and the
env's verdict on the fold (Table I's sub-processes and the clothing-state classifier), which the
recording itself does not hold. It is the simulated bench's check that a demonstration is worth
imitating before anything learns from it, as a person who demonstrates sees whether the fold worked;
the learner never reads it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_fold.geometry.layout import agent_pos_of
from lerobot_fold.learn.oracle_task import require_same_world
from lerobot_fold.sim.rollout import replay_demonstrator


def replayed_demonstration(task: str, garment: str, seed: int) -> tuple[np.ndarray, dict]:
    """``observation.state`` [N, 13] of the scripted demonstrator's fold in the world of ``seed`` and
    the last step's ``info`` (`replay_demonstrator`)."""
    frames, info = replay_demonstrator(task, garment, seed)
    return frames["agent_pos"], info


def require_folded(info: dict, task: str, seed: int, arg: str = "--demo_seed") -> None:
    """``ValueError`` unless ``info`` (an episode's last) says the fold succeeded."""
    if info.get("is_success"):
        return
    unsolved = [name for name, solved in info.get("phases", {}).items() if not solved]
    error_cm = 100 * float(info.get("fold_error_m", np.nan))
    raise ValueError(
        f"the scripted demonstrator's {task} of seed {seed} did not fold (sub-processes not solved: "
        f"{', '.join(unsolved) or 'none'}; clothing-state classifier accepted: "
        f"{info.get('classifier_accepted')}; fold error {error_cm:.1f} cm): "
        f"a policy would imitate a failed fold; record the demonstration with another seed ({arg}=<seed>)"
    )


def require_scripted_demonstration_folded(
    task: str,
    garment: str,
    seed: int,
    repo_id: str | None = None,
    root: str | Path | None = None,
    episode: int = 0,
    arg: str = "--demo_seed",
) -> dict:
    """The replayed demonstration's last ``info``; ``ValueError`` if it did not fold, or (with ``root``)
    if episode ``episode`` of the dataset there is not the replay's world, frame for frame (its frames
    after the plan's end, which `lerobot-record` keeps until it closes the episode, aside)."""
    agent, info = replayed_demonstration(task, garment, seed)
    if root is not None:
        from lerobot_fold.utils.datasets import read_local_frames

        frames = read_local_frames(repo_id, root, episodes=[episode], arg="--demo.root")
        recorded = agent_pos_of(
            frames.columns["observation.state"].astype(np.float64),
            frames.meta.features["observation.state"].get("names"),
        )
        # lerobot-record keeps a few frames after the plan ends (the tool held still until the episode
        # closes): the replay's frames are the recording's first ones
        require_same_world(agent, recorded[: len(agent)] if len(recorded) >= len(agent) else recorded, seed)
    require_folded(info, task, seed, arg)
    return info
