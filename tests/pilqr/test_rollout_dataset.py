"""Training rollouts as a LeRobot v3 dataset: what PILQR used, refittable, consistent after a resume."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from lerobot_fold.pilqr import PILQRConfig
from lerobot_fold.pilqr.rollout_dataset import read_rollouts
from lerobot_fold.pilqr.toy_task import (
    PointContactParams,
    point_contact_task,
)
from lerobot_fold.pilqr.trainer import PILQRTrainer, TrainerConfig, TrainingTask

PARAMS = PointContactParams(horizon=20)
N = 8


def toy_task() -> TrainingTask:
    return point_contact_task(PARAMS, state_names=("x", "y", "vx", "vy"), action_names=("fx", "fy"))


def config(out, iterations, **kw) -> TrainerConfig:
    return TrainerConfig(
        iterations=iterations,
        rollouts_per_iteration=N,
        num_envs=N,
        seed=5,
        output_dir=out,
        pilqr=PILQRConfig(damping=10.0, pi2_kl_step=1.0),
        **kw,
    )


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rollouts") / "run"
    trainer = PILQRTrainer(toy_task(), config(out, 3))
    trainer.train(progress=False)
    return out, trainer


def total_episodes(root) -> int:
    return json.loads((root / "meta" / "info.json").read_text())["total_episodes"]


def test_every_rollout_is_an_episode_holding_what_pilqr_used(run):
    out, trainer = run
    root = out / "rollouts"
    assert total_episodes(root) == trainer.rollouts_used == 3 * N
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["features"]["observation.tvlg_state"]["names"] == ["x", "y", "vx", "vy"]
    assert info["features"]["action"]["names"] == ["fx", "fy"]
    stored = read_rollouts(root, 2)
    assert stored.X.shape == (N, PARAMS.horizon, 4) and stored.noise.shape == (N, PARAMS.horizon, 2)
    # the logged mean cost of iteration 2 is the stored per-step costs' mean total
    assert stored.costs.sum(axis=1).mean() == pytest.approx(trainer.history[2]["mean_cost"], rel=1e-6)


def test_one_iterations_update_refit_from_the_stored_rollouts_gives_the_checkpoints_controller(run):
    out, _ = run
    task = toy_task()
    refit = PILQRTrainer(task, config(out, 3))
    refit.load_checkpoint(1)  # the learner before iteration 1's update
    stored = read_rollouts(out / "rollouts", 1)
    refit.learner.update(
        stored.X, stored.U, stored.noise, stored.costs, task.cost.model(stored.X, stored.U, stored.costs)
    )
    saved = PILQRTrainer(task, config(out, 3))
    saved.load_checkpoint(2)
    for name in ("K", "k", "cov"):
        np.testing.assert_allclose(
            getattr(refit.learner.policy, name),
            getattr(saved.learner.policy, name),
            rtol=1e-9,
            atol=1e-12,
            err_msg=name,
        )
    # and a wrong iteration's rollouts do not give it
    other = read_rollouts(out / "rollouts", 0)
    wrong = PILQRTrainer(task, config(out, 3))
    wrong.load_checkpoint(1)
    wrong.learner.update(
        other.X, other.U, other.noise, other.costs, task.cost.model(other.X, other.U, other.costs)
    )
    assert not np.allclose(wrong.learner.policy.k, saved.learner.policy.k)


def test_a_resume_after_a_crash_between_writing_and_checkpoint_duplicates_nothing(run, tmp_path):
    out, trainer = run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    shutil.rmtree(copy / "checkpoints" / "iteration_0003")  # iteration 2 wrote its rollouts, then crashed
    resumed = PILQRTrainer(toy_task(), config(copy, 3, resume=True))
    assert resumed.rollouts_used == 2 * N
    resumed.train(progress=False)
    assert total_episodes(copy / "rollouts") == resumed.rollouts_used == 3 * N
    again, first = read_rollouts(copy / "rollouts", 2), read_rollouts(out / "rollouts", 2)
    np.testing.assert_array_equal(again.X, first.X)
    np.testing.assert_array_equal(again.costs, first.costs)


def test_a_resume_whose_rollouts_are_missing_is_refused(run, tmp_path):
    out, _ = run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    shutil.rmtree(copy / "rollouts")
    resumed = PILQRTrainer(toy_task(), config(copy, 4, resume=True))
    with pytest.raises(ValueError, match="rollouts dataset .* is missing.*--rollouts.enabled=false"):
        resumed.train(progress=False)


def test_the_rollouts_load_with_lerobot_in_a_fresh_process(run):
    out, trainer = run
    code = (
        "import sys; from lerobot.datasets import LeRobotDataset; "
        "ds = LeRobotDataset('local/rollouts', root=sys.argv[1]); "
        "f = ds[len(ds) - 1]; "
        "print(ds.meta.total_episodes, len(ds), int(f['pilqr.iteration']), int(f['pilqr.rollout']), "
        "bool(f['next.done']))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code, str(out / "rollouts")], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-2000:]
    episodes, frames, iteration, rollout, done = result.stdout.split()[-5:]
    assert int(episodes) == trainer.rollouts_used and int(frames) == trainer.rollouts_used * PARAMS.horizon
    assert (int(iteration), int(rollout), done) == (2, N - 1, "True")


def test_the_streamed_videos_hold_every_frame_of_every_rollout(tmp_path):
    """The rollouts' camera frames are encoded as they are added (LeRobot's streaming encoder, which drops
    frames when its queue is full): each episode's video decodes to all its frames, in order."""
    from lerobot.datasets import LeRobotDataset

    from lerobot_fold.pilqr.rollout_dataset import (
        RolloutDatasetWriter,
        RolloutRecord,
        RolloutsConfig,
        rollout_columns,
    )

    n, T = 2, 45
    frames = np.zeros((n, T, 48, 64, 3), np.uint8)
    for i in range(n):
        for t in range(T):  # a bright bar sweeping across: each frame tells its index
            frames[i, t, :, t + i : t + i + 8] = 255
    columns = rollout_columns(
        np.zeros((n, T, 4)),
        np.zeros((n, T, 2)),
        np.zeros((n, T, 2)),
        np.zeros((n, T)),
        None,
        {"observation.images.cam": frames},
    )
    record = RolloutRecord(fps=10.0, task="sweep", videos={"observation.images.cam": "pixels"})
    RolloutDatasetWriter(tmp_path / "rollouts", record, RolloutsConfig()).write(0, columns)
    ds = LeRobotDataset("local/rollouts", root=tmp_path / "rollouts", video_backend="pyav")
    assert ds.num_episodes == n and ds.num_frames == n * T
    for k in (0, T - 1, T, 2 * T - 1):  # first and last frames of both episodes
        i, t = divmod(k, T)
        image = ds[k]["observation.images.cam"].numpy().mean(axis=(0, 1))  # [W], 0..1
        assert abs(int(np.argmax(image > 0.5)) - (t + i)) <= 1, (k, np.flatnonzero(image > 0.5)[:3])
