"""The state a ``mid_fold`` episode starts from: the garment as the left and right folds left it.

The expert folds left, then right, in the same world (same seed and embodiment); after each fold
the panel is laid open again, the tool is sent home and the cloth settles. The resulting physics state
is cached in memory and on disk (``$LEROBOT_FOLD_CACHE`` or ``~/.cache/lerobot_fold``), keyed by
everything that shapes the world, so async eval workers and later runs reuse it.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from lerobot_fold import __version__
from lerobot_fold.sim.world import FoldWorld

_MEMORY: dict[str, np.ndarray] = {}
SETTLE_SECONDS = 0.5


def cache_dir() -> Path:
    return Path(os.environ.get("LEROBOT_FOLD_CACHE", Path.home() / ".cache" / "lerobot_fold"))


def cache_key(world: FoldWorld) -> str:
    cfg = asdict(world.config)
    cfg.pop("image_width"), cfg.pop("image_height"), cfg.pop("render_forearm")
    payload = json.dumps({"config": cfg, "board": asdict(world.board), "tool": asdict(world.tool),
                          "version": __version__}, sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()[:20]


def mid_fold_start(world: FoldWorld, run_fold) -> np.ndarray:
    """Physics state (``mjSTATE_INTEGRATION``) after the left and right folds, panels open again.

    ``run_fold(world, task)`` must run the expert for ``task`` on ``world`` from its current state.
    """
    key = cache_key(world)
    if key in _MEMORY:
        return _MEMORY[key]
    path = cache_dir() / f"mid_fold_start_{key}.npy"
    if path.exists():
        try:
            state = np.load(path)
            _MEMORY[key] = state
            return state
        except (OSError, ValueError):
            path.unlink(missing_ok=True)  # a torn write: recompute below
    world.reset()
    for task in ("left_fold", "right_fold"):
        run_fold(world, task)
        # As with a real folding board, a flipped panel is laid open again before the next fold.
        reopen_panels_and_home(world)
        world.step(int(round(SETTLE_SECONDS / world.model.opt.timestep)))
    state = world.get_state()["physics"]
    _MEMORY[key] = state
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npy")
    np.save(tmp, state)
    os.replace(tmp, path)
    return state


def reopen_panels_and_home(world: FoldWorld) -> None:
    """Lay the side panels flat again and put the tool at home, at rest (garment untouched)."""
    d = world.data
    for panel in ("left", "right", "bottom"):
        d.qpos[world.hinge_qpos[panel]] = 0.0
        d.qvel[world.model.jnt_dofadr[world.model.joint(f"hinge_{panel}").id]] = 0.0
    if world.config.embodiment == "robot":
        d.qpos[world.arm_qpos] = world.home_q
        d.qvel[world.arm_dof] = 0.0
        d.ctrl[:6] = world.home_q
        world.joint_target = world.home_q.copy()
    else:
        m = world.model
        free = m.jnt_qposadr[m.joint("tool_free").id]
        dof = m.jnt_dofadr[m.joint("tool_free").id]
        d.qpos[free:free + 3] = world.home_pose.position
        d.qpos[free + 3:free + 7] = world.home_pose.quat
        d.qvel[dof:dof + 6] = 0.0
        d.mocap_pos[world.hand_mocap] = world.home_pose.position
        d.mocap_quat[world.hand_mocap] = world.home_pose.quat
    world.plate_target = world.home_pose
    import mujoco

    mujoco.mj_forward(world.model, d)
