"""Our config and input errors as one line under LeRobot's own commands (`lerobot-eval`, `lerobot-record`,
`lerobot-rollout`, `lerobot-train`, ...).

A LeRobot command parses its config with draccus, which wraps the `ValueError` of a plugin config's
`__post_init__` in a generic `ParsingError`: the message is buried in a long traceback. Each plugin
package calls `install(__name__)` on import; when the import comes from LeRobot's
`register_third_party_plugins()`, it sets a `sys.excepthook` (chained to the previous one). For an
uncaught exception whose cause/context chain holds one of our input errors, the hook prints
``<prog>: error: <message>`` (the innermost of ours) and exits with status 2, as `run_cli` does for the
`lerobot-fold-*` commands; any other exception goes to the previous hook unchanged.
``LEROBOT_FOLD_DEBUG=1`` prints the full traceback instead.

A config LeRobot decodes as an optional choice (`lerobot-rollout --robot.*`, `lerobot-train --env.*`,
`--policy.type=...`) goes through draccus's union decoder, which catches every `Exception` and LeRobot
then prints draccus's "Could not decode the value into any of the given types" and exits: no uncaught
exception is left for the hook. So the hook's install also wraps draccus's dataclass decoder: when
building a dataclass fails with one of our input errors, it raises `OwnConfigError`, a
`BaseException` that no ``except Exception`` catches, with our error as its cause, and the hook prints
that error as above. Nothing else changes for draccus (a failure that is not ours, or any decoding
outside LeRobot's commands).

An input error is ours when it is a `ValueError` or `FileNotFoundError` raised by a ``raise`` statement
in a module of `lerobot_fold` or of an installing plugin package. Errors raised by Python itself
(unpacking, ``int("x")``) or by a library called from our code keep their traceback.
"""

from __future__ import annotations

import dis
import functools
import os
import sys
from types import CodeType, TracebackType

from lerobot_fold.utils.cli import DEBUG_ENV, USAGE_ERROR_STATUS, _one_line

OUR_PACKAGES = {"lerobot_fold"}
_RAISES = {"RAISE_VARARGS"}
_INSTALLER = ("lerobot.utils.import_utils", "register_third_party_plugins")
# LeRobot's CLI config parsing (`lerobot.configs.parser.wrap`), where draccus's errors end in its
# "error: ..." and exit 1.
_LEROBOT_PARSER = ("lerobot.configs.parser", "wrapper_inner")


def install(package: str) -> None:
    """Count ``package`` as ours and, when LeRobot's plugin discovery is importing it, set the hook
    (once per process)."""
    OUR_PACKAGES.add(package.split(".")[0])
    if not _imported_by_lerobot() or getattr(sys.excepthook, "_lerobot_fold_hook", False):
        return
    previous = sys.excepthook

    def excepthook(kind: type[BaseException], exc: BaseException, tb: TracebackType | None) -> None:
        try:
            ours = own_input_error(exc)
        except Exception:  # never hide the original error behind one of the hook's own
            ours = None
        if ours is None or hasattr(sys, "ps1") or os.environ.get(DEBUG_ENV, "") not in ("", "0"):
            previous(kind, exc, tb)
            return
        prog = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "lerobot"
        sys.stdout.flush()
        print(
            f"{prog}: error: {_one_line(ours)} (rerun with {DEBUG_ENV}=1 for the traceback)",
            file=sys.stderr,
            flush=True,
        )
        sys.exit(USAGE_ERROR_STATUS)

    excepthook._lerobot_fold_hook = True
    sys.excepthook = excepthook
    _let_our_config_errors_escape_draccus()


class OwnConfigError(BaseException):
    """One of our config errors carried out of draccus's decoders, which catch every `Exception`, to
    the hook; its ``__cause__`` is the error."""


def _let_our_config_errors_escape_draccus() -> None:
    """Wrap `draccus.parsers.decoding.decode_dataclass` (looked up by name on every call, by
    `decode_choice_class` and the decoders `get_decoding_fn` builds) so that our input error in a
    dataclass's construction leaves as `OwnConfigError`, when LeRobot's own parser is decoding
    (`_LEROBOT_PARSER`: elsewhere, in our commands' draccus or a Python session, draccus is as it was).
    Skipped if draccus has no such function."""
    from draccus.parsers import decoding

    original = getattr(decoding, "decode_dataclass", None)
    if original is None or getattr(original, "_lerobot_fold_wrapped", False):
        return

    @functools.wraps(original)
    def decode_dataclass(*args, **kwargs):
        try:
            return original(*args, **kwargs)
        except Exception as exc:
            ours = own_input_error(exc)
            if ours is None or not _parsing_for_lerobot():
                raise
            raise OwnConfigError(str(ours)) from ours

    decode_dataclass._lerobot_fold_wrapped = True
    decoding.decode_dataclass = decode_dataclass


def own_input_error(exc: BaseException | None) -> BaseException | None:
    """The innermost exception of ``exc``'s cause/context chain that is one of our input errors, else
    None."""
    ours, seen = None, set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, (ValueError, FileNotFoundError)) and _raised_by_us(exc.__traceback__):
            ours = exc
        exc = exc.__cause__ or exc.__context__
    return ours


def _raised_by_us(tb: TracebackType | None) -> bool:
    """Whether the innermost frame of ``tb`` is a ``raise`` statement in one of our modules."""
    if tb is None:
        return False
    while tb.tb_next is not None:
        tb = tb.tb_next
    module = str(tb.tb_frame.f_globals.get("__name__", ""))
    return module.split(".")[0] in OUR_PACKAGES and _opname(tb.tb_frame.f_code, tb.tb_lasti) in _RAISES


def _opname(code: CodeType, offset: int) -> str | None:
    return next((i.opname for i in dis.get_instructions(code) if i.offset == offset), None)


def _parsing_for_lerobot() -> bool:
    return _called_from(_LEROBOT_PARSER)


def _imported_by_lerobot() -> bool:
    return _called_from(_INSTALLER)


def _called_from(function: tuple[str, str]) -> bool:
    """Whether ``function`` (module name, function name) is on the current call stack."""
    frame = sys._getframe(1)
    while frame is not None:
        if (frame.f_globals.get("__name__"), frame.f_code.co_name) == function:
            return True
        frame = frame.f_back
    return False
