"""How every ``lerobot-fold-*`` command reports a bad config or input: one line on stderr, exit status 2.

A config error (draccus), a `ValueError` raised where an input enters, or a missing file
(`FileNotFoundError`) prints ``error: <what was wrong and what to do>`` and exits with status 2, the
code argparse uses for a usage error. ``--debug`` (anywhere on the command line) or
``LEROBOT_FOLD_DEBUG=1`` lets the exception through with its traceback instead.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Callable, TypeVar

from draccus.utils import DecodingError, ParsingError

DEBUG_FLAG = "--debug"
DEBUG_ENV = "LEROBOT_FOLD_DEBUG"
USAGE_ERROR_STATUS = 2
INPUT_ERRORS = (ValueError, FileNotFoundError, ParsingError)


T = TypeVar("T")


def input_error_message(exc: BaseException) -> str:
    """The one line that says what was wrong: a draccus `DecodingError`'s own message (it names the
    flag), else the innermost `ValueError` / `FileNotFoundError` behind a draccus `ParsingError`."""
    chain, seen = [], set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        chain.append(exc)
        exc = exc.__cause__ or exc.__context__
    decoding = [e for e in chain if isinstance(e, DecodingError)]
    if decoding:
        return _one_line(decoding[0])
    causes = [
        e for e in chain if isinstance(e, (ValueError, FileNotFoundError)) and not isinstance(e, ParsingError)
    ]
    return _one_line(causes[-1] if causes else chain[0])


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def debug_requested(argv: list[str]) -> bool:
    """Whether ``argv`` or the environment asks for tracebacks; removes ``--debug`` from ``argv``."""
    debug = DEBUG_FLAG in argv
    while DEBUG_FLAG in argv:
        argv.remove(DEBUG_FLAG)
    return debug or os.environ.get(DEBUG_ENV, "") not in ("", "0")


def run_cli(main: Callable[[], T], prog: str | None = None) -> T:
    """Run a command's ``main`` (which parses ``sys.argv``); an input error becomes one line and exit 2."""
    debug = debug_requested(sys.argv)
    if debug:  # and for the plugins' excepthook (cli_hook) and the commands this one runs
        os.environ[DEBUG_ENV] = "1"
    try:
        return main()
    except INPUT_ERRORS as exc:
        if debug:
            raise
        name = prog or os.path.basename(sys.argv[0]) or "lerobot-fold"
        print(
            f"{name}: error: {input_error_message(exc)} (rerun with {DEBUG_FLAG} for the traceback)",
            file=sys.stderr,
        )
        raise SystemExit(USAGE_ERROR_STATUS) from None


def run_logged(cmd: list[str], log: Path, error: Callable[[str], BaseException] = RuntimeError) -> None:
    """Run one command with its output in ``log``; on failure raise ``error(message)``, the message naming
    the command, its exit status, the log and the log's last 15 lines."""
    import subprocess

    with log.open("w") as f:
        done = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if done.returncode != 0:
        tail = "".join(log.read_text().splitlines(keepends=True)[-15:])
        raise error(f"{Path(cmd[0]).name} failed (exit {done.returncode}); its log is {log}:\n{tail}")
