"""The state a ``mid_fold`` episode starts from: the garment as the left and right folds left it.

The expert folds left, then right, in the same world (same seed and embodiment); after each fold
the tool is sent home, the panel is lifted off the fold and laid open again, and the cloth settles
(`lay_open`, `fold_sides`). Most worlds take that garment from the shipped library
(`lerobot_fold.sim.start_library`: their own seed's, or a pool entry placed on their board); the
others compute it. The resulting physics state is cached in memory and, when computed, on disk
(``$LEROBOT_FOLD_CACHE`` or ``~/.cache/lerobot_fold``), keyed by everything that shapes the world, so
async eval workers and later runs reuse it.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from lerobot_fold import __version__
from lerobot_fold.geometry.tasks import FOLDS
from lerobot_fold.geometry.transforms import minimum_jerk
from lerobot_fold.sim.expert import expert_params
from lerobot_fold.sim.start_library import library_entry, place_entry
from lerobot_fold.sim.world import FoldWorld

_MEMORY: dict[str, np.ndarray] = {}
SETTLE_SECONDS = 0.5
# The version of how a start is made, part of the cache key: changing the recipe changes it, so that
# no cached start of another recipe is reused.
START_RECIPE = 4


def cache_dir() -> Path:
    return Path(os.environ.get("LEROBOT_FOLD_CACHE", Path.home() / ".cache" / "lerobot_fold"))


def cache_key(world: FoldWorld) -> str:
    cfg = asdict(world.config)
    cfg.pop("image_width"), cfg.pop("image_height"), cfg.pop("render_forearm")
    if cfg.get("variation") == "none":  # a nominal world's key has no variation entry (its caches stay valid)
        cfg.pop("variation")
    m = world.model
    sizes = [m.nq, m.nv, m.nu, m.na, m.nmocap, m.nflexvert, m.ngeom]
    payload = json.dumps(
        {
            "config": cfg,
            "board": asdict(world.board),
            "tool": asdict(world.tool),
            "expert": asdict(expert_params(world.config.embodiment)),
            "sizes": sizes,
            "version": __version__,
            "randomization": asdict(world.randomization),
            "recipe": START_RECIPE,
        },
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(payload.encode()).hexdigest()[:20]


def mid_fold_start(world: FoldWorld, run_fold) -> np.ndarray:
    """Physics state (``mjSTATE_INTEGRATION``) after the left and right folds, panels open again.

    ``run_fold(world, task)`` must run the expert for ``task`` on ``world`` from its current state.
    """
    key = cache_key(world)
    if key in _MEMORY:
        return _MEMORY[key]
    entry = library_entry(world, START_RECIPE)
    if entry is not None:
        place_entry(world, entry)
        _MEMORY[key] = world.get_state()["physics"]
        return _MEMORY[key]
    path = cache_dir() / f"mid_fold_start_{key}.npy"
    if path.exists():
        try:
            state = np.load(path)
            if state.shape == (_state_size(world),):
                _MEMORY[key] = state
                return state
        except (OSError, ValueError):
            pass
        path.unlink(missing_ok=True)  # torn or stale: recompute below
    fold_sides(world, run_fold)
    state = world.get_state()["physics"]
    _MEMORY[key] = state
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npy")
    np.save(tmp, state)
    os.replace(tmp, path)
    return state


def fold_sides(world: FoldWorld, run_fold) -> bool:
    """From the world's initial state: the folds before the mid fold (`FoldSpec.after`: the expert's
    left fold, then its right), each laid open after (as on a real folding board, before the next
    fold). Returns whether the garment ends on the board."""
    world.reset()
    on_board = True
    for task in FOLDS["mid_fold"].after:
        run_fold(world, task)
        on_board = lay_open(world)
    return on_board


def _state_size(world: FoldWorld) -> int:
    import mujoco

    return mujoco.mj_stateSize(world.model, mujoco.mjtState.mjSTATE_INTEGRATION)


def lay_open(world: FoldWorld, contact_free_above: float = np.pi / 2) -> bool:
    """After a fold: the tool goes home, flipped panels are laid open, the cloth comes to rest.

    The tool leaves first: a fold ends with the plate pressing the flipped panel, and a panel swung
    away from under it would leave the plate in the folded cloth. ``contact_free_above``: see
    `reopen_panels`. Cloth pressed flat under a panel can spring off the board as the panel lifts
    clear (`garment_on_board` tells); then the panel is laid open again from the folded state with
    its contacts kept all the way. Returns whether the garment ends on the board.
    """
    send_tool_home(world)
    folded = world.get_state()
    _reopen_and_settle(world, contact_free_above)
    if garment_on_board(world) or not np.isfinite(contact_free_above):
        return garment_on_board(world)
    world.set_state(folded)
    _reopen_and_settle(world, np.inf)
    return garment_on_board(world)


def _reopen_and_settle(world: FoldWorld, contact_free_above: float) -> None:
    reopen_panels(world, contact_free_above=contact_free_above)
    world.step(int(round(SETTLE_SECONDS / world.model.opt.timestep)))


def garment_on_board(world: FoldWorld, share: float = 0.95, margin: float = 0.02) -> bool:
    """Whether ``share`` of the garment's vertices lie over the board's footprint, none down on the table."""
    b = world.board
    v = world.garment_vertices_board()
    inside = (
        (np.abs(v[:, 0]) <= b.total_width / 2 + margin)
        & (v[:, 1] >= -(b.bottom_depth + b.hinge_gap) - margin)
        & (v[:, 1] <= b.middle_depth + margin)
        & (v[:, 2] > -(b.base_height + 0.5 * b.panel_thickness))
    )
    return bool(inside.mean() >= share)


def reopen_panels(
    world: FoldWorld,
    seconds: float = 2.0,
    kp: float = 6.0,
    kd: float = 0.6,
    contact_free_above: float = np.pi / 2,
) -> None:
    """Lay flipped panels open again with their hinge motors, then idle the motors.

    Each motor tracks a minimum-jerk path from the panel's angle down to flat (PD, torque-limited).
    A flipped panel lies on the cloth it folded: it swings back without contacts until it stands
    beyond ``contact_free_above`` (rad; upright by default), as a hand lifts a panel clear of the
    fold, so its friction cannot drag the folded cloth open again. It then has its contacts back for
    the way down, so cloth drooping over the hinge is pushed aside, not passed through. Done through
    the physics, not by setting hinge angles: a panel teleported flat would land on that cloth.
    """
    m, d, dt = world.model, world.data, world.model.opt.timestep
    start = {p: float(d.qpos[world.hinge_qpos[p]]) for p in world.hinge_motor}
    lifted = {p: m.geom(f"board_{p}").id for p, angle in start.items() if angle > contact_free_above}
    contacts = {g: (int(m.geom_contype[g]), int(m.geom_conaffinity[g])) for g in lifted.values()}
    for g in lifted.values():
        m.geom_contype[g], m.geom_conaffinity[g] = 0, 0
    n = int(round(seconds / dt))
    try:
        for i in range(n + int(round(0.3 / dt))):
            s = min(i / n, 1.0)
            s = minimum_jerk(s)
            for panel, motor in world.hinge_motor.items():
                angle = d.qpos[world.hinge_qpos[panel]]
                d.ctrl[motor] = kp * (start[panel] * (1.0 - s) - angle) - kd * d.qvel[world.hinge_dof[panel]]
                if panel in lifted and angle < contact_free_above:
                    _restore(m, lifted.pop(panel), contacts)
            world.step()
    finally:
        for g in lifted.values():
            _restore(m, g, contacts)
        for motor in world.hinge_motor.values():
            d.ctrl[motor] = 0.0


def _restore(model, geom: int, contacts: dict[int, tuple[int, int]]) -> None:
    model.geom_contype[geom], model.geom_conaffinity[geom] = contacts[geom]


def send_tool_home(world: FoldWorld) -> None:
    """Put the tool at home, at rest (the arm is clear of the cloth after a fold's retreat)."""
    import mujoco

    d = world.data
    if world.config.embodiment == "robot":
        d.qpos[world.arm_qpos] = world.home_q
        d.qvel[world.arm_dof] = 0.0
        d.ctrl[world.arm_actuators] = world.home_q
        world.joint_target = world.home_q.copy()
    else:
        m = world.model
        free = m.jnt_qposadr[m.joint("tool_free").id]
        dof = m.jnt_dofadr[m.joint("tool_free").id]
        d.qpos[free : free + 3] = world.home_pose.position
        d.qpos[free + 3 : free + 7] = world.home_pose.quat
        d.qvel[dof : dof + 6] = 0.0
        d.mocap_pos[world.hand_mocap] = world.home_pose.position
        d.mocap_quat[world.hand_mocap] = world.home_pose.quat
    world.plate_target = world.home_pose
    mujoco.mj_forward(world.model, d)
