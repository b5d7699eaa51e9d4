"""Under LeRobot's own commands a config error of ours is the last line, ``<prog>: error: <message>``,
with exit status 2 (`lerobot_fold.utils.cli_hook`); LeRobot's own errors and ``LEROBOT_FOLD_DEBUG=1``
keep their traceback."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from lerobot_fold.utils.cli_hook import own_input_error
from lerobot_fold.utils.validation import require_choice

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]
POLICY = str(REPO / "policies" / "pretrained" / "refined_stg" / "left_fold")
EVAL = ["--eval.n_episodes=1", "--eval.batch_size=1", "--policy.device=cpu"]
LOG_LINE = re.compile(r"^(INFO|WARNING|DEBUG)\b")

# (command, its flags, what the one line must name)
CASES = [
    (
        "lerobot-eval",
        ["--env.type=fold", "--env.task=fold_left", f"--policy.path={POLICY}", *EVAL],
        "--env.task='fold_left'",
    ),
    (
        "lerobot-eval",
        ["--env.type=fold", "--env.observation_width=1", f"--policy.path={POLICY}", *EVAL],
        "--env.observation_width=1",
    ),
    (
        "lerobot-record",
        [
            "--robot.type=ur5_sim",
            "--robot.task=bogus",
            "--teleop.type=fold_expert",
            "--dataset.repo_id=local/never",
            "--dataset.root={tmp}/dataset",
            "--dataset.single_task=fold",
            "--dataset.push_to_hub=false",
        ],
        "--robot.task='bogus'",
    ),
    (
        "lerobot-rollout",
        ["--robot.type=ur5_sim", f"--policy.path={POLICY}", "--policy.horizon=0"],
        "horizon=0",
    ),
    # configs LeRobot decodes as an optional choice (draccus's union decoder catches every Exception)
    (
        "lerobot-rollout",
        ["--robot.type=ur5_sim", "--robot.task=bogus", f"--policy.path={POLICY}", "--strategy.type=episodic"],
        "--robot.task='bogus'",
    ),
    (
        "lerobot-train",
        [
            "--env.type=fold",
            "--env.task=bogus",
            "--policy.type=stg_pilqr",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=local/never",
            "--output_dir={tmp}/out",
        ],
        "--env.task='bogus'",
    ),
    (
        "lerobot-train",
        [
            "--policy.type=stg_pilqr",
            "--policy.horizon=0",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=local/never",
            "--output_dir={tmp}/out",
        ],
        "horizon=0",
    ),
    (
        "lerobot-train",
        [
            f"--policy.path={POLICY}",
            "--policy.horizon=0",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=local/never",
            "--output_dir={tmp}/out",
        ],
        "horizon=0",
    ),
]


def _lerobot(
    command: str, flags: list[str], tmp_path: Path, debug: bool = False
) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "LEROBOT_FOLD_DEBUG"}
    env["HF_HUB_OFFLINE"] = "1"
    if debug:
        env["LEROBOT_FOLD_DEBUG"] = "1"
    argv = [str(BIN / command), *(f.format(tmp=tmp_path) for f in flags)]
    return subprocess.run(argv, capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)


@pytest.mark.parametrize(
    ("command", "flags", "culprit"), CASES, ids=[f"{c}-{culprit}" for c, _, culprit in CASES]
)
def test_our_config_error_is_the_last_line_with_exit_status_2(command, flags, culprit, tmp_path):
    done = _lerobot(command, flags, tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr[-3000:]
    assert lines[-1].startswith(f"{command}: error: ") and culprit in lines[-1], lines[-1]
    assert "Traceback" not in done.stderr
    # what comes before is LeRobot's log (plugin imports, torchcodec's fallback), never a traceback
    assert all(LOG_LINE.match(line) for line in lines[:-1]), lines
    assert not (tmp_path / "dataset").exists() and not (tmp_path / "out").exists()


def test_debug_env_keeps_the_traceback(tmp_path):
    command, flags, _ = CASES[0]
    done = _lerobot(command, flags, tmp_path, debug=True)
    assert done.returncode == 1
    assert "Traceback" in done.stderr and "ValueError: --env.task='fold_left'" in done.stderr
    assert "lerobot-eval: error:" not in done.stderr


def test_an_error_that_is_not_ours_keeps_lerobots_output(tmp_path):
    """A policy folder that does not exist is refused by LeRobot (huggingface_hub's repo-id check)."""
    missing = tmp_path / "no_such_policy"
    done = _lerobot("lerobot-eval", ["--env.type=fold", f"--policy.path={missing}", *EVAL], tmp_path)
    assert done.returncode == 1
    assert "Traceback" in done.stderr and "HFValidationError" in done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith("draccus.utils.ParsingError")
    assert "error: " not in done.stderr.strip().splitlines()[-1]


def test_ours_is_a_raise_in_our_modules_not_python_or_a_library():
    def caught(fn):
        try:
            fn()
        except Exception as exc:
            return exc

    ours = caught(lambda: require_choice("--env.task", "bogus", ["left_fold"]))
    assert own_input_error(ours) is ours
    try:
        raise RuntimeError("wrapped") from ours
    except RuntimeError as wrapped:
        assert own_input_error(wrapped) is ours
    assert own_input_error(caught(lambda: int("abc"))) is None  # Python's own ValueError
    assert own_input_error(caught(lambda: exec("raise ValueError('x')", {"__name__": "lerobot"}))) is None


def test_importing_a_plugin_outside_lerobots_discovery_leaves_the_excepthook():
    code = (
        "import sys; hook = sys.excepthook\n"
        "from draccus.parsers import decoding; decoder = decoding.decode_dataclass\n"
        "import lerobot_env_fold, lerobot_robot_ur5, lerobot_policy_stg_pilqr\n"
        "assert sys.excepthook is hook and decoding.decode_dataclass is decoder\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
