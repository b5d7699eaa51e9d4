"""Run the scripted expert for one fold in `FoldEnv`: the summary of an episode, or a replay."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from lerobot_fold.sim.env import FoldEnv, FoldExpert


@dataclass
class EpisodeSummary:
    task: str
    garment: str
    seed: int
    embodiment: str
    phases: dict[str, bool]
    success: bool
    fold_error_m: float
    fold_fraction: float
    sim_seconds: float
    wall_seconds: float
    steps: int
    clipped_steps: int
    frames: list = field(default_factory=list, repr=False)

    def to_json(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k != "frames"}
        d["phases"] = {k: bool(v) for k, v in self.phases.items()}
        return d


def run_expert_episode(env: FoldEnv, seed: int, record: bool = False) -> EpisodeSummary:
    """Reset ``env`` with ``seed`` and let the expert fold until success or the plan ends.

    ``record``: keep every rendered frame of the env's first camera in ``summary.frames``.
    """
    obs, info = env.reset(seed=seed)
    expert = FoldExpert(env)
    frames = [obs["pixels"][env.cameras[0]]] if record else []
    start, steps, clipped = time.perf_counter(), 0, 0
    while True:
        obs, _, terminated, truncated, info = env.step(expert.act())
        steps += 1
        clipped += bool(info["clipped"])
        if record:
            frames.append(obs["pixels"][env.cameras[0]])
        if terminated or truncated or expert.done():
            break
    return EpisodeSummary(
        task=env.task,
        garment=env.garment,
        seed=seed,
        embodiment=env.embodiment,
        phases=info["phases"],
        success=bool(info["is_success"]),
        fold_error_m=float(info["fold_error_m"]),
        fold_fraction=float(info["fold_fraction"]),
        sim_seconds=round(steps * env.control_dt, 3),
        wall_seconds=time.perf_counter() - start,
        steps=steps,
        clipped_steps=clipped,
        frames=frames,
    )


def replay_demonstrator(task: str, garment: str, seed: int, oracle_state: bool = False) -> tuple[dict, dict]:
    """The scripted demonstrator's fold in the world of ``seed``, without rendering, as the recorders
    record it (one frame before each action, until the plan ends): ``agent_pos`` per frame [N, 13]
    (the recording's ``observation.state``), with ``oracle_state`` the board-frame graph state
    ``environment_state`` [N, 13] too, and the last step's ``info``."""
    env = FoldEnv(
        task=task, garment=garment, embodiment="human", seed=seed, pixels=False, oracle_state=oracle_state
    )
    keys = ("agent_pos", "environment_state") if oracle_state else ("agent_pos",)
    frames = {key: [] for key in keys}
    try:
        obs, info = env.reset(seed=seed)
        expert = FoldExpert(env)
        while True:
            action = expert.act()
            for key in keys:
                frames[key].append(obs[key])
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated or expert.done():
                break
    finally:
        env.close()
    return {key: np.array(v, np.float64) for key, v in frames.items()}, info
