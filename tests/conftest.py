import os
from pathlib import Path

import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import lerobot_fold.sim  # noqa: E402,F401  (chooses the GL backend before any test imports mujoco)


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory, worker_id) -> Path:
    """A folder of this test run shared by its xdist workers (pytest's own base folder without xdist)."""
    base = tmp_path_factory.getbasetemp()
    return base if worker_id == "master" else base.parent


@pytest.fixture(scope="session", autouse=True)
def mid_fold_cache(run_dir):
    """Every test run computes the mid-fold start states from nothing, in one cache its workers share
    (the entries are keyed by the world and written atomically), unless ``LEROBOT_FOLD_CACHE`` is set."""
    if "LEROBOT_FOLD_CACHE" not in os.environ:
        os.environ["LEROBOT_FOLD_CACHE"] = str(run_dir / "lerobot_fold_cache")
    yield


@pytest.fixture(scope="session")
def build_once(run_dir):
    """``build_once(name, build)``: the folder ``name`` of this run, made by ``build(folder)`` in the first
    worker that asks for it while the others wait (a file lock), then shared: for what several tests read
    and none changes (a recorded dataset)."""
    from filelock import FileLock

    def _build(name: str, build) -> Path:
        folder, done = run_dir / "shared" / name, run_dir / "shared" / f"{name}.done"
        folder.parent.mkdir(parents=True, exist_ok=True)
        with FileLock(str(folder) + ".lock"):
            if not done.exists():
                build(folder)
                done.touch()
        return folder

    return _build


def _ordinary_scheduling() -> str | None:
    """Put this process's main thread back on the ordinary scheduler if something moved it to a real-time
    one; returns the policy found then. LeRobot's SVT-AV1 video encoder leaves a root caller on
    SCHED_FIFO 99 (`lerobot_fold.utils.scheduling`, which our dataset writers use); a test worker left
    so handed it to every process it started, and a real-time process that busy-waits (ParallelEnv's
    wait for its workers, a Ray agent) starved the others on two cores: a CI run stalled. This guard
    names any test that still leaves it."""
    policy = os.sched_getscheduler(0)
    if policy in (os.SCHED_FIFO, os.SCHED_RR):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        return {os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}[policy]
    return None


@pytest.fixture(autouse=True)
def ordinary_scheduling(request):
    _ordinary_scheduling()
    yield
    found = _ordinary_scheduling()
    if found:
        import warnings

        warnings.warn(
            f"{request.node.nodeid} left the test process on {found}; reset to SCHED_OTHER", stacklevel=1
        )


@pytest.fixture(scope="module")
def robot_world():
    from lerobot_fold.sim.world import FoldWorld, WorldConfig

    w = FoldWorld(WorldConfig(seed=0))
    yield w
    w.close()


@pytest.fixture(scope="module")
def human_world():
    from lerobot_fold.sim.world import FoldWorld, WorldConfig

    w = FoldWorld(WorldConfig(seed=1, embodiment="human"))
    yield w
    w.close()


@pytest.fixture
def synthetic_graph():
    """A graph of len(ages) frames on the flat board: the plate moving on a line, random flags, the
    given plate ages (0: the marker seen)."""
    import numpy as np

    from lerobot_fold.geometry.board import HINGED, BoardGeometry, board_corners
    from lerobot_fold.stg.graph import GraphFrame, SpatioTemporalGraph
    from lerobot_fold.stg.sources import BOARD_IDS

    board = board_corners(BoardGeometry(), dict.fromkeys(HINGED, 0.0))

    def _synthetic_graph(ages):
        rng = np.random.default_rng(0)
        frames = []
        for k, age in enumerate(ages):
            ee = np.array([[0.01 * k, 0.1, 0.3 - 0.01 * k]])
            flags = rng.random((1, 16)) > 0.5
            frames.append(
                GraphFrame(
                    0.1 * k,
                    ee,
                    [[1.0, 0, 0, 0]],
                    board + 0.001 * k,
                    BOARD_IDS,
                    np.zeros((4, 3)),
                    flags=flags,
                    ee_age=[age],
                )
            )
        return SpatioTemporalGraph(tuple(frames))

    return _synthetic_graph
