"""Write the table of bad inputs tried and the error each gives, for docs/reliability.md.

    .venv/bin/python scripts/reliability_table.py > /tmp/table.md

Runs every case of the table-driven tests (tests/bad_input/: the `TABLE_MODULES`, test_cli_errors.py,
test_dataset_errors.py) and prints one Markdown row per case: class, input, outcome (the exception
type, or "accepted" / a raw library error, which the tests forbid) and the message's first 160
characters.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "bad_input"))

CLEAR = (ValueError, FileNotFoundError)
# The table-driven test modules of tests/bad_input/ whose ROWS are (class, input, culprit, call).
TABLE_MODULES = (
    "test_bad_inputs",
    "test_api_inputs",
    "test_api_perception",
    "test_runs_and_files",
    "test_mismatched_inputs",
)


def _outcome(call) -> tuple[str, str]:
    try:
        call()
    except CLEAR as exc:
        return type(exc).__name__, " ".join(str(exc).split())
    except SystemExit as exc:
        return f"exit {exc.code}", ""
    except Exception as exc:  # a raw library error: the tests fail on these
        return f"RAW {type(exc).__name__}", " ".join(str(exc).split())
    return "ACCEPTED", ""


def _cli_call(module: str, argv: list[str]):
    def call():
        old = sys.argv
        sys.argv = [f"lerobot-fold-{module.split('.')[-1].replace('_', '-')}", *argv]
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err):
                importlib.import_module(module).main()
        except SystemExit as exc:
            raise SystemExit(f"{exc.code}: {err.getvalue().strip()}") from None
        finally:
            sys.argv = old

    return call


def rows() -> list[tuple[str, str, str, str]]:
    import test_cli_errors
    import test_dataset_errors

    out = []
    for module in TABLE_MODULES:
        out += [(cls, name, *_outcome(call)) for cls, name, _, call in importlib.import_module(module).ROWS]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for module, argv, _ in test_cli_errors.CASES:
            fill = {"missing": str(tmp / "missing"), "tmp": str(tmp)}
            argv = [a.format(**fill) for a in argv]
            try:
                _cli_call(module, argv)()
                kind, message = "ACCEPTED", ""
            except SystemExit as exc:
                status, _, message = str(exc.code).partition(": ")
                kind = f"exit {status}"
            out.append(
                (
                    "CLI",
                    f"{module.split('.')[-1]} {' '.join(argv).replace(str(tmp), '<tmp>')}",
                    kind,
                    message.replace(str(tmp), "<tmp>"),
                )
            )
        pristine = test_dataset_errors.make_pristine(tmp / "pristine")
        for name, damage, _, _ in test_dataset_errors.DAMAGE:
            root = tmp / "dataset"
            shutil.rmtree(root, ignore_errors=True)
            shutil.copytree(pristine, root)
            damage(root)
            from lerobot_fold.utils.datasets import open_local_dataset

            kind, message = _outcome(lambda r=root: open_local_dataset("local/damage", r))
            out.append(("datasets", name, kind, message.replace(str(tmp), "<tmp>")))
    return out


def main() -> None:
    table = rows()
    print("| class | input | outcome | message (first 160 characters) |")
    print("| --- | --- | --- | --- |")
    for cls, name, kind, message in table:
        text = message[:160].replace("|", "\\|")
        print(f"| {cls} | {name.replace('|', '/')} | {kind} | {text} |")
    bad = [r for r in table if r[2].startswith(("RAW", "ACCEPTED"))]
    print(f"\n{len(table)} cases; {len(bad)} accepted or raw library errors.")


if __name__ == "__main__":
    main()
