"""Nothing a user keeps is lost, one run per output folder, damaged files named (docs/reliability.md).

`CASES` is a table by class, (name, what the message must name, the call), as in test_bad_inputs.py:
"lost" (a table run that would drop recorded rows), "guarded" (a training run that would overwrite or
clash with another), "damaged" (a truncated file read back). The behaviours follow as ordinary tests:
the merged results file, a failed run that leaves it byte-identical, the output folder's lock."""

import json
import logging
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path
from unittest import mock

import pytest

from lerobot_fold.evaluation.table import write_results
from lerobot_fold.evaluation.table_cache import reuse_recorded
from lerobot_fold.evaluation.table_cells import finished_cell
from lerobot_fold.evaluation.table_config import TableConfig
from lerobot_fold.learn.graph_cost import GraphCostWeights
from lerobot_fold.pilqr import PILQRConfig
from lerobot_fold.pilqr.rollout_dataset import RolloutsConfig
from lerobot_fold.pilqr.toy_task import PointContactParams, point_contact_task
from lerobot_fold.pilqr.trainer import PILQRTrainer, TrainerConfig

REPO = Path(__file__).resolve().parents[2]
RECORDED_TABLE = REPO / "results" / "table1.json"


def _task():
    return point_contact_task(PointContactParams(horizon=5))


def _config(out: Path, **kw) -> TrainerConfig:
    base = dict(
        iterations=1,
        rollouts_per_iteration=4,
        num_envs=4,
        seed=0,
        output_dir=out,
        logger="none",
        pilqr=PILQRConfig(damping=10.0, pi2_kl_step=1.0),
        rollouts=RolloutsConfig(enabled=False),
    )
    return TrainerConfig(**(base | kw))


def _tmp() -> Path:
    return Path(tempfile.mkdtemp())


def _a_file() -> Path:
    path = _tmp() / "not_a_folder"
    path.write_text("x")
    return path


def _trained(**kw) -> Path:
    """A toy run of one iteration (one checkpoint); its output folder."""
    out = _tmp() / "run"
    PILQRTrainer(_task(), _config(out, **kw)).train(progress=False)
    return out


def _resumed(out: Path, **kw) -> PILQRTrainer:
    return PILQRTrainer(_task(), _config(out, **({"iterations": 2, "resume": True} | kw)))


def _truncated(path: Path) -> Path:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return path


def _damaged_checkpoint(name: str) -> Path:
    out = _trained()
    _truncated(out / "checkpoints" / "iteration_0001" / name)
    return out


def _lock(folder: Path, pid: int, host: str | None = None) -> Path:
    """A lock file of ``folder`` naming the run of ``pid`` (on ``host``: this one by default)."""
    folder.mkdir(parents=True, exist_ok=True)
    holder = {
        "pid": pid,
        "host": host or socket.gethostname(),
        "command": "lerobot-fold-train --output_dir=" + str(folder),
        "started": "2026-12-30 10:00:00 +0000",
    }
    (folder / "run.lock").write_text(json.dumps(holder))
    return folder / "run.lock"


def _fold_config(**kw):
    from lerobot_policy_stg_pilqr.train_config import FoldTrainConfig

    return FoldTrainConfig(**kw)


def _fold_train(cfg):
    """`lerobot-fold-train` of ``cfg`` up to its demonstration, which stops a run that got past the
    checks at once."""
    from lerobot_policy_stg_pilqr import train

    stop = RuntimeError("the run got past the checks")
    with mock.patch.object(train, "encoded_demonstration", side_effect=stop):
        return train.train_fold_policy(cfg, progress=False)


def _fold_train_resumed(recorded: dict, **given):
    """`lerobot-fold-train --resume=true` with ``given`` in a folder whose train_config.json records
    ``recorded``."""
    from lerobot_policy_stg_pilqr.train_config import FoldTrainConfig

    out = _tmp() / "run"
    out.mkdir()
    (out / "train_config.json").write_text(
        json.dumps(asdict(FoldTrainConfig(output_dir=out, **recorded)), default=str)
    )
    return _fold_train(FoldTrainConfig(output_dir=out, resume=True, **given))


def _fold_train_locked():
    from lerobot_policy_stg_pilqr.train_config import FoldTrainConfig

    out = _tmp() / "run"
    _lock(out, os.getppid())  # the process that started this one: alive
    return _fold_train(FoldTrainConfig(output_dir=out))


def _damaged_policy() -> Path:
    from lerobot_fold.pilqr.tvlg import TVLG
    from lerobot_policy_stg_pilqr.configuration_stg_pilqr import StgPilqrConfig
    from lerobot_policy_stg_pilqr.modeling_stg_pilqr import StgPilqrPolicy

    folder, cfg = _tmp() / "pretrained_model", StgPilqrConfig(horizon=3)
    StgPilqrPolicy.from_tvlg(cfg, TVLG.initial(3, cfg.state_dim, cfg.action_dim, std=0.1)).save_pretrained(
        folder
    )
    _truncated(folder / "model.safetensors")
    return folder


def _load_policy(folder: Path):
    from lerobot_policy_stg_pilqr.modeling_stg_pilqr import StgPilqrPolicy

    return StgPilqrPolicy.from_pretrained(folder)


def _damaged_results() -> Path:
    path = _tmp() / "table1.json"
    path.write_bytes(RECORDED_TABLE.read_bytes()[:5000])
    return path


def _table_config(results: Path, **kw) -> TableConfig:
    out = results.parent
    paths = dict(output_dir=out / "cells", report_path=out / "results.md", images_dir=out / "images")
    return TableConfig(results_path=results, **(paths | kw))


def _damaged_cell() -> Path:
    folder = _tmp() / "cell"
    folder.mkdir()
    (folder / "cell.json").write_text('{"fold": "left_fold", "method": "st')
    return folder


CASES = {
    "lost": [
        ("--folds empty", "--folds=[]", lambda: TableConfig(folds=[])),
        ("--methods and --references empty", "--methods=[]", lambda: TableConfig(methods=[], references=[])),
        (
            "results file damaged, merged into",
            "table1.json is damaged",
            lambda: write_results([], _damaged_results()),
        ),
    ],
    "guarded": [
        ("TrainerConfig num_envs 0", "num_envs=0", lambda: _config(_tmp(), num_envs=0)),
        (
            "TrainerConfig rollouts_per_iteration 0",
            "rollouts_per_iteration=0",
            lambda: _config(_tmp(), rollouts_per_iteration=0),
        ),
        ("TrainerConfig output_dir a file", "output_dir=", lambda: _config(_a_file())),
        ("--num_envs=0", "--num_envs=0", lambda: _fold_config(num_envs=0)),
        (
            "--rollouts_per_iteration=0",
            "--rollouts_per_iteration=0",
            lambda: _fold_config(rollouts_per_iteration=0),
        ),
        ("--output_dir a file", "--output_dir=", lambda: _fold_config(output_dir=_a_file())),
        ("resume with another seed", "--seed recorded 0, given 7", lambda: _resumed(_trained(), seed=7)),
        (
            "resume with other rollouts per iteration",
            "--rollouts_per_iteration recorded 4, given 6",
            lambda: _resumed(_trained(), rollouts_per_iteration=6, num_envs=2),
        ),
        (
            "resume with other PILQR settings",
            "--pilqr.damping recorded 10.0, given 3.0",
            lambda: _resumed(_trained(), pilqr=PILQRConfig(damping=3.0, pi2_kl_step=1.0)),
        ),
        (
            "lerobot-fold-train resume with other cost weights",
            "--graph_weights.graph recorded 10.0, given 2.0",
            lambda: _fold_train_resumed({}, graph_weights=GraphCostWeights(graph=2.0)),
        ),
        (
            "lerobot-fold-train resume with another --num_envs",
            "--num_envs recorded 2, given 1",
            lambda: _fold_train_resumed({"num_envs": 2}, num_envs=1),
        ),
        ("lerobot-fold-train into a folder in use", "is in use by another run", _fold_train_locked),
        (
            "trainer into a folder locked on another host",
            "on another-host",
            lambda: PILQRTrainer(_task(), _config(_lock(_tmp() / "run", 1, "another-host").parent)).train(
                progress=False
            ),
        ),
    ],
    "damaged": [
        (
            "checkpoint tvlg.safetensors truncated",
            "iteration_0001/tvlg.safetensors is damaged",
            lambda: _resumed(_damaged_checkpoint("tvlg.safetensors")),
        ),
        (
            "checkpoint learner_state.pkl truncated",
            "iteration_0001/learner_state.pkl is damaged",
            lambda: _resumed(_damaged_checkpoint("learner_state.pkl")),
        ),
        (
            "checkpoint progress.json truncated",
            "iteration_0001/progress.json is damaged",
            lambda: _resumed(_damaged_checkpoint("progress.json")),
        ),
        (
            "policy model.safetensors truncated",
            "model.safetensors are damaged",
            lambda: _load_policy(_damaged_policy()),
        ),
        (
            "results file truncated, --reuse_results",
            "table1.json is damaged",
            lambda: reuse_recorded(_table_config(_damaged_results(), reuse_results=True), []),
        ),
        (
            "cell.json truncated",
            "cell.json is damaged",
            lambda: finished_cell(_damaged_cell(), {}),
        ),
    ],
}


ROWS = [(cls, name, culprit, call) for cls, cases in CASES.items() for name, culprit, call in cases]


@pytest.mark.parametrize(("cls", "name", "culprit", "call"), ROWS, ids=[f"{r[0]}: {r[1]}" for r in ROWS])
def test_a_bad_run_or_file_raises_a_value_error_naming_it(cls, name, culprit, call):
    with pytest.raises(ValueError) as raised:
        call()
    assert culprit in str(raised.value), str(raised.value)


def test_the_damaged_checkpoint_message_says_which_folder_to_delete():
    out = _damaged_checkpoint("tvlg.safetensors")
    with pytest.raises(ValueError, match="delete the checkpoint folder .*iteration_0001 to resume from"):
        _resumed(out)


# ------------------------------------------------------------------------------------- nothing lost
def _cell(fold: str, method: str, settings: dict, successes: int) -> dict:
    episodes = [{"success": i < successes} for i in range(8)]
    return {
        "fold": fold,
        "method": method,
        "policy_path": "p",
        "rollouts_used": 3,
        "eval_args": [],
        "episodes": episodes,
        "extra": {"settings": settings},
    }


def test_a_run_of_one_cell_keeps_the_other_cells_and_reference_rows(tmp_path):
    results = tmp_path / "table1.json"
    shutil.copy(RECORDED_TABLE, results)
    before = json.loads(results.read_text())
    old = before["cells"][1]
    new = {**old, "episodes": [{"success": True}] * 8}  # the same fold, method and settings: replaced
    other = _cell(old["fold"], old["method"], {**old["extra"]["settings"], "quick": True}, 1)  # kept beside
    ref = {**before["references"][0], "episodes": [{"success": False}]}
    write_results([new, other], results, {"references": [ref], "command": "lerobot-fold-table --folds=[x]"})
    after = json.loads(results.read_text())
    assert len(after["cells"]) == len(before["cells"]) + 1 and len(after["references"]) == len(
        before["references"]
    )
    assert after["cells"][1]["episodes"] == new["episodes"] and after["cells"][-1]["extra"] == other["extra"]
    assert [c for i, c in enumerate(after["cells"][:-1]) if i != 1] == [
        c for i, c in enumerate(before["cells"]) if i != 1
    ]
    assert (
        after["references"][0]["episodes"] == ref["episodes"]
        and after["references"][1:] == before["references"][1:]
    )
    assert after["command"] == "lerobot-fold-table --folds=[x]"  # the run's own keys are the last run's


def test_a_failed_table_run_leaves_the_results_file_byte_identical(tmp_path):
    from lerobot_fold.cli.table import make_table

    results = tmp_path / "table1.json"
    shutil.copy(RECORDED_TABLE, results)
    images = tmp_path / "images"
    images.write_text("a file where the plots' folder should be")  # the report fails
    cfg = _table_config(
        results, folds=["left_fold"], references=["hold"], report_only=True, images_dir=images
    )
    with pytest.raises(OSError):
        make_table(cfg)
    assert results.read_bytes() == RECORDED_TABLE.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["images", "table1.json"]  # no temporary file left


# ----------------------------------------------------------------------------------------- runs guarded
def test_a_second_run_is_refused_by_the_lock_and_the_first_runs_config_is_untouched(tmp_path):
    out = tmp_path / "run"
    PILQRTrainer(_task(), _config(out)).train(progress=False)
    recorded = (out / "trainer_config.json").read_bytes()
    checkpoint = (out / "checkpoints" / "iteration_0001" / "tvlg.safetensors").read_bytes()
    first = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])  # the first run, alive
    try:
        lock = _lock(out, first.pid)
        with pytest.raises(ValueError, match=f"in use by another run \\(pid {first.pid} on") as refused:
            PILQRTrainer(_task(), _config(out, seed=5)).train(progress=False)
        assert str(lock) in str(refused.value) and "lerobot-fold-train --output_dir=" in str(refused.value)
        assert (out / "trainer_config.json").read_bytes() == recorded
        assert (out / "checkpoints" / "iteration_0001" / "tvlg.safetensors").read_bytes() == checkpoint
        assert json.loads(lock.read_text())["pid"] == first.pid  # the first run keeps its lock
    finally:
        first.kill()
        first.wait()


def test_the_lock_names_the_run_while_it_trains_and_is_released_after(tmp_path, monkeypatch):
    out, seen = tmp_path / "run", []
    save = PILQRTrainer.save_checkpoint

    def save_and_look(trainer):
        lock = out / "run.lock"
        seen.append(json.loads(lock.read_text()) if lock.exists() else None)
        return save(trainer)

    monkeypatch.setattr(PILQRTrainer, "save_checkpoint", save_and_look)
    PILQRTrainer(_task(), _config(out, iterations=2)).train(progress=False)
    assert len(seen) == 2 and all(s is not None for s in seen), seen
    assert seen[0]["pid"] == os.getpid() and seen[0]["host"] == socket.gethostname()
    assert {"command", "started"} <= set(seen[0])
    assert not (out / "run.lock").exists()


def test_a_stale_lock_of_a_dead_process_is_taken_over_with_a_warning(tmp_path, caplog):
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    out = tmp_path / "run"
    _lock(out, gone.pid)
    with caplog.at_level(logging.WARNING, logger="lerobot_fold.utils.files"):
        PILQRTrainer(_task(), _config(out)).train(progress=False)
    assert any("stale lock" in r.getMessage() and f"pid {gone.pid}" in r.getMessage() for r in caplog.records)
    assert (out / "checkpoints" / "iteration_0001" / "progress.json").exists()
    assert not (out / "run.lock").exists()


def test_a_resume_may_train_longer_but_not_with_other_settings(tmp_path):
    out = tmp_path / "run"
    PILQRTrainer(_task(), _config(out)).train(progress=False)
    recorded = (out / "trainer_config.json").read_bytes()
    with pytest.raises(ValueError) as refused:
        _resumed(out, seed=7, num_envs=2)
    message = str(refused.value)
    assert "--seed recorded 0, given 7" in message and "--num_envs recorded 4, given 2" in message
    assert "--iterations" in message  # what a resume may change
    assert (out / "trainer_config.json").read_bytes() == recorded
    resumed = _resumed(out, iterations=3, logger="csv", rollouts=RolloutsConfig(enabled=False, video=False))
    resumed.train(progress=False)
    assert resumed.learner.iteration == 3
    assert json.loads((out / "trainer_config.json").read_text())["iterations"] == 3
