"""Every lerobot-fold-* command reports a bad config or input in one line with exit status 2
(`lerobot_fold.utils.cli`), before any work, and lets the traceback through with ``--debug``."""

import importlib
import os
import sys

import pytest
from draccus.utils import ParsingError

from lerobot_fold.utils.cli import DEBUG_ENV, input_error_message, run_cli

# (command's module, its argv after the program name, what the one line must name)
CASES = [
    ("lerobot_policy_stg_pilqr.train", ["--task=bogus"], "--task='bogus'"),
    ("lerobot_policy_stg_pilqr.train", ["--iterations=abc"], "iterations"),
    ("lerobot_policy_stg_pilqr.train", ["--horizon=1"], "--horizon=1"),
    ("lerobot_policy_stg_pilqr.train", ["--init=oracle"], "--init"),
    ("lerobot_policy_stg_pilqr.train", ["--config_path=/no/such/config.json"], "/no/such/config.json"),
    ("lerobot_policy_stg_pilqr.train", ["--backend=dask"], "--backend='dask'"),
    ("lerobot_policy_stg_pilqr.train", ["--backend=ray", "--ray_workers=0"], "--ray_workers=0"),
    ("lerobot_policy_stg_pilqr.train", ["--variation=fog"], "--variation='fog'"),
    (
        "lerobot_policy_stg_pilqr.train",
        ["--cost=oracle", "--variation=table"],
        "--variation belongs to the video",
    ),
    ("lerobot_fold.cli.expert", ["--task=bogus"], "bogus"),
    ("lerobot_fold.cli.record_expert", ["--episodes=0"], "episodes"),
    (
        "lerobot_policy_stg_pilqr.train",
        ["--demo.root={missing}", "--output_dir={tmp}/out"],
        "--demo.root={missing}",
    ),
    ("lerobot_fold.cli.encode", ["--dataset.root={missing}", "--output_root={tmp}/out"], "{missing}"),
    ("lerobot_fold.cli.demo", ["--rollouts=2"], "rollouts=2"),
    ("lerobot_fold.cli.demo", ["--recipe={missing}", "--output_dir={tmp}/out"], "--recipe={missing}"),
    ("lerobot_fold.cli.demo", ["--garment=sock"], "sock"),
    ("lerobot_fold.cli.classifier", ["train", "--labels=bogus"], "labels"),
    ("lerobot_fold.cli.classifier", ["train", "--seeds=[-3]"], "seeds[0]=-3"),
]


@pytest.mark.parametrize(
    ("module", "argv", "culprit"), CASES, ids=[f"{m.split('.')[-1]}{a}" for m, a, _ in CASES]
)
def test_a_bad_flag_is_one_line_naming_it_and_exit_status_2(
    module, argv, culprit, tmp_path, monkeypatch, capsys
):
    missing = tmp_path / "missing"
    fill = {"missing": str(missing), "tmp": str(tmp_path)}
    argv = [a.format(**fill) for a in argv]
    monkeypatch.setattr(sys, "argv", [f"lerobot-fold-{module}", *argv])
    monkeypatch.delenv("LEROBOT_FOLD_DEBUG", raising=False)
    main = importlib.import_module(module).main
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error: " in err[0] and culprit.format(**fill) in err[0], err
    assert not missing.exists()  # nothing is created where a read was asked
    assert not (tmp_path / "out").exists()


def test_debug_lets_the_traceback_through(monkeypatch):
    from lerobot_policy_stg_pilqr.train import main

    monkeypatch.setenv(DEBUG_ENV, "0")  # restored after the test: --debug sets it to 1
    monkeypatch.setattr(sys, "argv", ["lerobot-fold-train", "--task=bogus", "--debug"])
    with pytest.raises(ParsingError) as raised:
        main()
    assert "bogus" in str(raised.value.__cause__)  # draccus's own exception, its cause intact
    assert "--debug" not in sys.argv
    # the plugins' excepthook and the commands this one runs see it too
    assert os.environ[DEBUG_ENV] == "1"


def test_the_message_is_the_innermost_input_error():
    try:
        try:
            raise ValueError("--seed=-1 must be >= 0")
        except ValueError as inner:
            raise RuntimeError("wrapper") from inner
    except RuntimeError as outer:
        assert input_error_message(outer) == "--seed=-1 must be >= 0"
    with pytest.raises(RuntimeError):  # not an input error: untouched
        run_cli(lambda: (_ for _ in ()).throw(RuntimeError("a bug")))


def test_the_torchcodec_fallback_warning_is_one_line_once(caplog):
    import logging

    import lerobot_fold  # noqa: F401  (installs the filter)
    from lerobot_fold.utils.logs import IMPORT_UTILS_LOGGER, ONE_LINE, TorchcodecFallbackFilter

    logger = logging.getLogger(IMPORT_UTILS_LOGGER)
    assert sum(isinstance(f, TorchcodecFallbackFilter) for f in logger.filters) == 1
    noisy = (
        "OSError: libavutil.so.60\n" * 50
        + "'torchcodec' is installed but cannot be loaded. Falling back to 'pyav'"
    )
    fresh = TorchcodecFallbackFilter()
    records = [
        logging.LogRecord(IMPORT_UTILS_LOGGER, logging.WARNING, __file__, 1, noisy, (), None)
        for _ in range(3)
    ]
    kept = [r for r in records if fresh.filter(r)]
    assert len(kept) == 1 and kept[0].getMessage() == ONE_LINE
    other = logging.LogRecord(IMPORT_UTILS_LOGGER, logging.WARNING, __file__, 1, "something else", (), None)
    assert fresh.filter(other)
    with caplog.at_level(logging.WARNING, logger=IMPORT_UTILS_LOGGER):
        from lerobot.utils.import_utils import get_safe_default_video_backend

        get_safe_default_video_backend(), get_safe_default_video_backend()
    assert all("\n" not in r.getMessage() for r in caplog.records) and len(caplog.records) <= 1
