"""PILQR's rollouts on Ray: a local cluster (head on 127.0.0.1, two workers) gives the local backend's
rollouts for the same seeds, and a wrong address is a clear error."""

import os
import secrets
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import cloudpickle
import numpy as np
import pytest

from lerobot_fold.pilqr import PILQRConfig
from lerobot_fold.pilqr.rollout_dataset import read_rollouts
from lerobot_fold.pilqr.toy_task import (
    PointContactParams,
    point_contact_task,
)
from lerobot_fold.pilqr.trainer import PILQRTrainer, TrainerConfig, TrainingTask

RAY = Path(sys.executable).parent / "ray"
PARAMS = PointContactParams(horizon=15)
cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test module


def toy_task() -> TrainingTask:
    return point_contact_task(PARAMS)


def config(out, **kw) -> TrainerConfig:
    return TrainerConfig(
        iterations=2,
        rollouts_per_iteration=8,
        num_envs=4,
        seed=11,
        output_dir=out,
        logger="none",
        pilqr=PILQRConfig(damping=10.0, pi2_kl_step=1.0),
        **kw,
    )


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A Ray head on 127.0.0.1 with 2 CPUs and its own authentication token, stopped at the end."""
    port, temp = free_port(), tmp_path_factory.mktemp("ray")
    previous = os.environ.get("RAY_AUTH_TOKEN")
    os.environ["RAY_AUTH_TOKEN"] = secrets.token_hex(32)  # Ray 2.5x refuses a cluster without one
    start = [
        str(RAY),
        "start",
        "--head",
        "--node-ip-address=127.0.0.1",
        f"--port={port}",
        "--num-cpus=2",
        "--include-dashboard=false",
        "--disable-usage-stats",
        f"--temp-dir={temp}",
    ]
    res = subprocess.run(start, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    try:
        yield f"127.0.0.1:{port}"
    finally:
        import ray

        ray.shutdown()
        subprocess.run([str(RAY), "stop", "--force"], capture_output=True, timeout=120)
        shutil.rmtree(temp, ignore_errors=True)
        if previous is None:
            os.environ.pop("RAY_AUTH_TOKEN")
        else:
            os.environ["RAY_AUTH_TOKEN"] = previous


@pytest.mark.slow
def test_ray_workers_give_the_local_rollouts_for_the_same_seeds(cluster, tmp_path):
    local = PILQRTrainer(toy_task(), config(tmp_path / "local", parallel=True))
    local.train(progress=False)
    remote = PILQRTrainer(
        toy_task(), config(tmp_path / "ray", backend="ray", ray_address=cluster, ray_workers=2)
    )
    remote.train(progress=False)
    for it in (0, 1):
        a, b = (
            read_rollouts(tmp_path / "local" / "rollouts", it),
            read_rollouts(tmp_path / "ray" / "rollouts", it),
        )
        np.testing.assert_array_equal(a.X, b.X)
        np.testing.assert_array_equal(a.noise, b.noise)
        np.testing.assert_array_equal(a.costs, b.costs)
    np.testing.assert_array_equal(local.learner.policy.K, remote.learner.policy.K)
    assert remote.rollouts_used == local.rollouts_used == 16
    # In the same test: `ray stop --force` ends every Ray process of the machine, so a second test on
    # a cluster of its own in another xdist worker would have it killed under it.
    _table_cells_as_ray_tasks(cluster, tmp_path / "table")


def _table_cells_as_ray_tasks(cluster, tmp_path):
    """lerobot-fold-table's cells as Ray tasks: one shipped cell scored on the cluster."""
    from lerobot_fold.cli.table import TableConfig, make_table

    cfg = TableConfig(
        output_dir=tmp_path / "cells",
        folds=["left_fold"],
        methods=["refined_stg"],
        shipped=True,
        quick=True,
        references=[],
        backend="ray",
        ray_address=cluster,
        results_path=tmp_path / "table1.json",
        report_path=tmp_path / "results.md",
        images_dir=tmp_path / "images",
    )
    (cell,) = make_table(cfg)["cells"]
    assert cell["policy_path"] == "policies/pretrained/refined_stg/left_fold"
    assert cell["episodes"] == [
        {"approaching": True, "lifting": True, "rotating": True, "pushing": True, "success": True}
    ]  # the shipped left fold on held-out seed 1000
    assert (tmp_path / "cells" / "refined_stg" / "left_fold" / "cell.json").exists()


def test_a_ray_address_with_no_cluster_is_a_clear_error(tmp_path):
    trainer = PILQRTrainer(
        toy_task(),
        config(tmp_path / "ray", backend="ray", ray_address=f"127.0.0.1:{free_port()}", ray_workers=1),
    )
    with pytest.raises(ConnectionError, match="no Ray cluster at --ray_address=127.0.0.1"):
        trainer.train(progress=False)


def test_an_unknown_backend_is_refused(tmp_path):
    with pytest.raises(ValueError, match="backend"):
        config(tmp_path, backend="dask")
