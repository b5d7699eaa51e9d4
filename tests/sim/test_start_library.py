"""The shipped library of mid-fold starts: what it holds, where a start is placed, which worlds take one."""

import numpy as np
import pytest

from lerobot_fold.sim.mid_fold_start import START_RECIPE, garment_on_board, mid_fold_start
from lerobot_fold.sim.start_library import (
    OWN_SEEDS,
    POOL_SEEDS,
    SIDE_FOLDED_SHARE,
    library_entry,
    library_meta,
    over_middle_share,
    place_entry,
    read_entry,
    shipped_library,
)
from lerobot_fold.sim.world import FoldWorld, WorldConfig

GARMENTS = ("tshirt", "shorts")


@pytest.fixture(scope="module", params=GARMENTS)
def garment_world(request):
    w = FoldWorld(WorldConfig(garment=request.param, seed=7))
    yield w
    w.close()


def test_the_shipped_libraries_hold_every_own_seed_and_the_pool_for_the_default_world(garment_world):
    library = shipped_library(garment_world.config.garment)
    assert library is not None
    assert library.meta["world"] == library_meta(garment_world, START_RECIPE)
    for embodiment, seeds in OWN_SEEDS.items():
        assert all(library.own(s, embodiment) is not None for s in seeds), embodiment
    for embodiment, seeds in POOL_SEEDS.items():
        pool = [e.seed for e in library.pool(embodiment)]
        assert pool == sorted(pool) and set(pool) <= set(seeds) and len(pool) >= 0.75 * len(seeds), pool
    n = garment_world.model.flex_vertnum[garment_world.garment_flex]
    assert all(e.vertices.shape == (n, 3) and np.all(np.isfinite(e.vertices)) for e in library.entries)


def test_the_shipped_starts_are_the_garment_side_folded_on_the_board(garment_world):
    """Flat, the garment's sides (sleeves, legs) reach out over the side panels; the side folds lay
    them over the middle panel: every pool start, and the own starts but where the expert's side fold
    left a leg out (they are kept as the computed start was)."""
    garment_world.reset()
    flat = over_middle_share(garment_world)
    library = shipped_library(garment_world.config.garment)
    shares = {}
    for entry in library.entries:
        place_entry(garment_world, entry)
        assert garment_on_board(garment_world), (entry.seed, entry.embodiment)
        shares[entry.role, entry.embodiment, entry.seed] = over_middle_share(garment_world)
    pool = [s for (role, *_), s in shares.items() if role == "pool"]
    own = [s for (role, *_), s in shares.items() if role == "own"]
    assert flat < 0.65 and min(pool) >= SIDE_FOLDED_SHARE, (flat, shares)
    # a flat garment has at most 0.6 there, one with a sleeve left out (the T-shirt's seed 0) 0.68
    assert np.mean(np.array(own) >= SIDE_FOLDED_SHARE) >= 0.9 and min(own) > 0.65, shares


def test_a_start_is_placed_on_the_board_of_the_world_that_takes_it(garment_world):
    """The pool entry of another seed, on this world's board: the same garment in the board frame, moved
    with the board in the world; the tool at home; read back, the same velocities and hinges."""
    w = garment_world
    entry = shipped_library(w.config.garment).pool()[3]
    place_entry(w, entry)
    np.testing.assert_allclose(w.garment_vertices_board(), entry.vertices, atol=1e-9)
    assert np.linalg.norm(w.garment_vertices() - entry.vertices, axis=1).mean() > 0.005  # the board moved
    np.testing.assert_allclose(w.plate_pose().position, w.home_pose.position, atol=1e-6)
    back = read_entry(w, entry.seed, entry.embodiment, entry.role)
    for field in ("vertices", "velocities", "hinge_q", "hinge_v"):
        np.testing.assert_allclose(getattr(back, field), getattr(entry, field), atol=1e-9, err_msg=field)


@pytest.mark.parametrize(
    ("config", "expected"),
    [
        ({"seed": 1000}, ("own", "robot", 1000)),
        ({"seed": 2007}, ("own", "robot", 2007)),
        ({"seed": 3, "embodiment": "human"}, ("own", "human", 3)),
        ({"seed": 3}, ("pool", "robot", 3)),  # the demonstration's seed, for the robot
        ({"seed": 31}, ("pool", "robot", 31)),
        ({"seed": 5, "embodiment": "human"}, ("pool", "human", 5)),
        ({"seed": 7, "garment": "shorts", "variation": "table"}, ("pool", "robot", 7)),
        ({"seed": 1500}, None),  # a test seed without an own start: never a training world's
        ({"seed": 1000, "embodiment": "human"}, None),
        ({"seed": 7, "variation": "placement"}, None),  # farther off than any entry
        ({"seed": 7, "solver_iterations": 10}, None),  # other physics
        ({"seed": 7, "randomize": False}, None),
    ],
)
def test_which_worlds_take_a_shipped_start(config, expected):
    w = FoldWorld(WorldConfig(**config))
    try:
        if expected and expected[0] == "pool":  # the embodiment's pool entry seed % len(pool)
            pool = shipped_library(w.config.garment).pool(expected[1])
            expected = ("pool", expected[1], pool[expected[2] % len(pool)].seed)
        entry = library_entry(w, START_RECIPE)
        assert (entry and (entry.role, entry.embodiment, entry.seed)) == expected
        assert library_entry(w, START_RECIPE + 1) is None  # a library of another recipe is not used
    finally:
        w.close()


def test_a_mid_fold_start_from_the_library_runs_no_fold():
    def no_fold(world, task):
        raise AssertionError(f"the expert's {task} ran")

    w = FoldWorld(WorldConfig(seed=12))
    try:
        state = mid_fold_start(w, no_fold)
        w.reset()
        w.set_state({"physics": state, "plate_target": w.home_pose, "joint_target": w.home_q.copy()})
        pool = shipped_library("tshirt").pool()
        entry = pool[12 % len(pool)]
        np.testing.assert_allclose(w.garment_vertices_board(), entry.vertices, atol=1e-9)
    finally:
        w.close()


def test_a_library_that_cannot_be_read_is_refused_naming_it_and_the_rebuild(tmp_path):
    from lerobot_fold.sim.start_library import StartLibrary

    torn = tmp_path / "mid_fold_tshirt.npz"
    torn.write_bytes(b"not an npz archive")
    with pytest.raises(ValueError, match=r"mid_fold_tshirt.npz cannot be read.*build_mid_fold_starts.py"):
        StartLibrary.load(torn, "tshirt")
    library = shipped_library("tshirt")
    library.save(tmp_path / "copy.npz")
    back = StartLibrary.load(tmp_path / "copy.npz", "tshirt")
    assert back.meta == library.meta and len(back.entries) == len(library.entries)
    np.testing.assert_array_equal(back.entries[-1].vertices, library.entries[-1].vertices)
