"""A shipped library of mid-fold starts: the garment as the expert's left and right folds left it,
recorded once per seed in the board frame, so that a ``mid_fold`` reset places a start instead of
running two folds (about 20 s of physics on one core).

Two kinds of entry, per garment (``starts/mid_fold_<garment>.npz``, built by
``scripts/build_mid_fold_starts.py``):

- **own** entries (`OWN_SEEDS`): the seeds results are reported on (test, 1000-1007) or chosen on
  (validation, 2000-2007) and the demonstrations' seeds, each the world's own side folds, as
  `mid_fold_start.fold_sides` makes them. A shipped start is the same on every CPU, where a computed
  one is not (MuJoCo's cloth is chaotic across CPUs, docs/world.md).
- **pool** entries (`POOL_SEEDS`, a range no other role uses), per embodiment (the demonstrator's side
  folds leave the garment otherwise than the robot's, and its mid fold pushes less well from the
  robot's): a world of any other seed (training rollouts, tests) starts from its embodiment's pool
  entry ``seed % len(pool)``, placed on its own board (its board pose, table height, cameras and colour
  stay its own; the garment's place on the board is the pool seed's).
  A pool seed whose side folds left less than `SIDE_FOLDED_SHARE` of the garment over the middle panel
  (a sleeve or leg not laid over) is left out of the pool: a training world starts from a side-folded
  garment. Own entries are kept as they come, as the computed start was.

A seed of the test or validation ranges that has no own entry, a ``placement`` world (its garment lies
farther off than any entry's), a world with other physics settings than the library's, or a library
of another recipe (`START_RECIPE`) gets no entry: its start is computed as before.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from lerobot_fold.geometry.board import HINGED
from lerobot_fold.sim.world import FoldWorld

LIBRARY_DIR = Path(__file__).parent / "starts"
# The seeds whose own start is shipped, by embodiment: test 1000-1007 and validation 2000-2007 (the
# robot's), the demonstrations' seeds (the demonstrator's: `FoldSpec.demo_seed` of the mid fold, which
# `lerobot-fold-demo` records, and 0, `lerobot-fold-train --demo_seed`'s default).
OWN_SEEDS = {"robot": (*range(1000, 1008), *range(2000, 2008)), "human": (0, 3)}
POOL_SEEDS = {"robot": tuple(range(5000, 5024)), "human": tuple(range(5000, 5012))}
# Seeds that are reported or chosen on: without an own entry they compute their own start, never a
# pool entry, so no reported world starts from a start that training worlds start from.
ROLE_SEEDS = range(1000, 3000)
# A start is side-folded when this share of its garment's vertices lies over the middle panel
# (`over_middle_share`): flat, either garment has 0.53-0.6 of them there, side-folded 0.75-1.0 (a side
# fold that left a sleeve or a leg out, 0.66-0.74).
SIDE_FOLDED_SHARE = 0.75
# The world settings a start depends on besides the seed; a world that differs in one gets no entry.
PHYSICS_FIELDS = ("timestep", "solver_iterations", "solver_tolerance", "cloth_spacing", "cloth_radius")
REBUILD = ".venv/bin/python scripts/build_mid_fold_starts.py"


def library_path(garment: str) -> Path:
    return LIBRARY_DIR / f"mid_fold_{garment}.npz"


@dataclass(frozen=True)
class StartEntry:
    """One start in the board frame: the garment's vertices and velocities, the hinges' angles and rates."""

    seed: int
    embodiment: str
    role: str  # own or pool
    vertices: np.ndarray  # (V, 3) metres
    velocities: np.ndarray  # (V, 3) m/s
    hinge_q: np.ndarray  # (3,) in `HINGED` order: left, right, bottom
    hinge_v: np.ndarray  # (3,)


@dataclass(frozen=True)
class StartLibrary:
    garment: str
    meta: dict
    entries: tuple[StartEntry, ...]

    def own(self, seed: int, embodiment: str) -> StartEntry | None:
        return next(
            (e for e in self.entries if e.role == "own" and e.seed == seed and e.embodiment == embodiment),
            None,
        )

    def pool(self, embodiment: str = "robot") -> tuple[StartEntry, ...]:
        return tuple(e for e in self.entries if e.role == "pool" and e.embodiment == embodiment)

    def save(self, path: Path) -> None:
        e = self.entries
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            path,
            meta=np.array(json.dumps(self.meta, sort_keys=True)),
            seeds=np.array([x.seed for x in e], dtype=np.int64),
            embodiments=np.array([x.embodiment for x in e]),
            roles=np.array([x.role for x in e]),
            vertices=np.stack([x.vertices for x in e]),
            velocities=np.stack([x.velocities for x in e]),
            hinge_q=np.stack([x.hinge_q for x in e]),
            hinge_v=np.stack([x.hinge_v for x in e]),
        )

    @classmethod
    def load(cls, path: Path, garment: str) -> StartLibrary:
        """The library at ``path``; one that cannot be read is refused naming it and how to rebuild it."""
        try:
            return cls._load(path, garment)
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as e:
            raise ValueError(
                f"the mid-fold start library {path} cannot be read ({type(e).__name__}: {e}): restore it "
                f"(git checkout -- {path.name} in its folder) or rebuild it with {REBUILD}"
            ) from e

    @classmethod
    def _load(cls, path: Path, garment: str) -> StartLibrary:
        with np.load(path, allow_pickle=False) as z:
            entries = tuple(
                StartEntry(int(s), str(b), str(r), v, u, q, w)
                for s, b, r, v, u, q, w in zip(
                    z["seeds"],
                    z["embodiments"],
                    z["roles"],
                    z["vertices"],
                    z["velocities"],
                    z["hinge_q"],
                    z["hinge_v"],
                    strict=True,
                )
            )
            return cls(garment, json.loads(str(z["meta"])), entries)


def library_meta(world: FoldWorld, recipe: int) -> dict:
    """What a library's starts depend on besides the seeds (its ``meta["world"]``): checked against each
    world that asks."""
    cfg = world.config
    return {
        "garment": cfg.garment,
        "physics": {f: getattr(cfg, f) for f in PHYSICS_FIELDS},
        "vertices": int(world.model.flex_vertnum[world.garment_flex]),
        "recipe": recipe,
    }


@lru_cache(maxsize=4)
def shipped_library(garment: str) -> StartLibrary | None:
    path = library_path(garment)
    return StartLibrary.load(path, garment) if path.exists() else None


def library_entry(world: FoldWorld, recipe: int) -> StartEntry | None:
    """The entry ``world`` starts its mid fold from, or None where its start must be computed."""
    cfg = world.config
    if cfg.variation == "placement" or not cfg.randomize:
        return None
    library = shipped_library(cfg.garment)
    if library is None or library.meta.get("world") != library_meta(world, recipe):
        return None
    own = library.own(cfg.seed, cfg.embodiment)
    if own is not None:
        return own
    pool = library.pool(cfg.embodiment)
    if cfg.seed in ROLE_SEEDS or not pool:
        return None
    return pool[cfg.seed % len(pool)]


def over_middle_share(world: FoldWorld, margin: float = 0.01) -> float:
    """The share of the garment's vertices over the middle panel's width (board x, ``margin`` metres
    either side)."""
    x = world.garment_vertices_board()[:, 0]
    return float(np.mean(np.abs(x) <= world.board.middle_width / 2 + margin))


def _vertex_dofs(world: FoldWorld) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per garment vertex: its body, and the qpos and dof addresses of its three slide joints."""
    m = world.model
    start, n = m.flex_vertadr[world.garment_flex], m.flex_vertnum[world.garment_flex]
    bodies = m.flex_vertbodyid[start : start + n]
    if np.any(m.body_jntnum[bodies] != 3):
        raise RuntimeError("expected three slide joints per garment vertex body")
    joints = m.body_jntadr[bodies][:, None] + np.arange(3)
    return bodies, m.jnt_qposadr[joints], m.jnt_dofadr[joints]


def read_entry(world: FoldWorld, seed: int, embodiment: str, role: str) -> StartEntry:
    """The world's garment and hinges as they are now, in its board frame."""
    bodies, _, dofs = _vertex_dofs(world)
    d = world.data
    R_board = world.board_pose.rotation
    xmat = d.xmat[bodies].reshape(-1, 3, 3)
    v_world = np.einsum("nij,nj->ni", xmat, d.qvel[dofs])
    return StartEntry(
        seed,
        embodiment,
        role,
        world.garment_vertices_board(),
        v_world @ R_board,
        np.array([d.qpos[world.hinge_qpos[p]] for p in HINGED]),
        np.array([d.qvel[world.hinge_dof[p]] for p in HINGED]),
    )


def place_entry(world: FoldWorld, entry: StartEntry) -> None:
    """Reset ``world`` and lay ``entry``'s garment on its board (tool at home, hinges as recorded)."""
    bodies, qadr, dofs = _vertex_dofs(world)
    world.reset()
    d = world.data
    d.qpos[qadr] = 0.0
    mujoco.mj_kinematics(world.model, d)
    xpos0, xmat = d.xpos[bodies].copy(), d.xmat[bodies].reshape(-1, 3, 3).copy()
    pose, R_board = world.board_pose, world.board_pose.rotation
    target = entry.vertices @ R_board.T + pose.position
    d.qpos[qadr] = np.einsum("nji,nj->ni", xmat, target - xpos0)
    d.qvel[dofs] = np.einsum("nji,nj->ni", xmat, entry.velocities @ R_board.T)
    for i, p in enumerate(HINGED):
        d.qpos[world.hinge_qpos[p]] = entry.hinge_q[i]
        d.qvel[world.hinge_dof[p]] = entry.hinge_v[i]
    world.forward()
