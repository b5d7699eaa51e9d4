"""Writing a folder so that an interrupted run never leaves one that looks whole."""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def partial_folder(final: str | Path):
    """Yield a hidden sibling of ``final`` to write into; on success it is renamed to ``final`` (which
    must not exist), on any exception or interruption it is removed. ``final`` never holds half a write."""
    final = Path(final)
    if final.exists():
        raise FileExistsError(f"{final} exists: choose another output folder or remove it")
    final.parent.mkdir(parents=True, exist_ok=True)
    partial = final.with_name(f".{final.name}.partial-{os.getpid()}")
    shutil.rmtree(partial, ignore_errors=True)
    try:
        yield partial
        partial.rename(final)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
