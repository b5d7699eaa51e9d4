"""Writing files and folders so that an interrupted or failed run never leaves one half written, and one
run per output folder at a time.

- `partial_folder`: a folder written under a hidden name and renamed when complete.
- `atomic_write` / `write_json`: a file written to a hidden sibling, flushed to disk and renamed over the
  old one: a reader sees the old file or the new one, never a part.
- `read_json`: a JSON file, or a `ValueError` naming it and what to do when it is damaged.
- `run_lock`: ``<folder>/run.lock`` names the run that holds the folder (pid, host, command, start);
  another run is refused while that process lives, a lock left by a dead process is taken over.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import socket
import sys
import tempfile
import time
import uuid
from contextlib import contextmanager, suppress
from pathlib import Path

log = logging.getLogger(__name__)
RUN_LOCK = "run.lock"
_HELD: dict[Path, int] = {}  # the locks this process holds, and how deeply nested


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


def _new_file_mode(path: Path) -> int:
    """The permissions the file at ``path`` has, or a new file's (0o666 less the umask)."""
    if path.exists():
        return path.stat().st_mode & 0o7777
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def atomic_write(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` whole or not at all: into a hidden temporary sibling,
    fsynced, then renamed over ``path``. An error or interruption leaves the previous file as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(temp, _new_file_mode(path))
        os.replace(temp, path)
    except BaseException:
        with suppress(FileNotFoundError):
            os.unlink(temp)
        raise
    _fsync_folder(path.parent)
    return path


def _fsync_folder(folder: Path) -> None:
    """Flush the folder's entries (the rename) to disk where the platform allows it."""
    with suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_json(path: str | Path, obj, indent: int = 1, **dumps) -> Path:
    """``obj`` as JSON (``json.dumps`` with ``indent`` and ``dumps``) in ``path``, by `atomic_write`."""
    return atomic_write(path, json.dumps(obj, indent=indent, **dumps))


def read_json(path: str | Path, todo: str, what: str = ""):
    """The JSON in ``path``; a damaged file raises a `ValueError` that names it (``what`` before the
    path: ``"--results_path="``) and says ``todo``."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{what}{path} is damaged (not valid JSON: {exc}): {todo}") from exc


# ---------------------------------------------------------------------------------------------- run lock
def _this_host() -> str:
    return socket.gethostname()


def _holder_text(holder: dict) -> str:
    return (
        f"pid {holder.get('pid')} on {holder.get('host')}, started {holder.get('started')}: "
        f"{holder.get('command')}"
    )


def _read_holder(lock: Path) -> dict | None:
    """The holder the lock file names ({} when it is unreadable), None when there is no lock file."""
    try:
        holder = json.loads(lock.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {}
    return holder if isinstance(holder, dict) else {}


def _process_lives(holder: dict) -> bool:
    """Whether the lock's holder may still run: its process is alive, or it is on another host (whose
    processes cannot be seen from here)."""
    if holder.get("host") != _this_host():
        return True
    pid = holder.get("pid")
    if not isinstance(pid, int) or pid <= 0 or pid == os.getpid():
        return False  # not a process, or this one, which holds no lock of that folder
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's live process
    return True


def _try_create(lock: Path, holder: dict) -> bool:
    """Create ``lock`` holding ``holder`` if there is none (a complete file, by a hard link); whether it
    was created."""
    fd, temp = tempfile.mkstemp(dir=lock.parent, prefix=f".{lock.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(holder, f, indent=1)
        os.link(temp, lock)
        return True
    except FileExistsError:
        return False
    finally:
        os.unlink(temp)


def _acquire(folder: Path, arg: str) -> dict:
    """Take ``folder/run.lock`` for this process; the holder it records."""
    lock = folder / RUN_LOCK
    holder = {
        "pid": os.getpid(),
        "host": _this_host(),
        "command": " ".join(sys.argv),
        "started": time.strftime("%Y-%m-%d %H:%M:%S %z"),
        "token": uuid.uuid4().hex,
    }
    for _ in range(5):
        if _try_create(lock, holder):
            return holder
        other = _read_holder(lock)
        if other is None:
            continue  # released meanwhile
        if other and _process_lives(other):
            raise ValueError(
                f"{arg}={folder} is in use by another run ({_holder_text(other)}; its lock {lock}): "
                f"wait for it to finish or give another {arg}; delete {lock} only if that process is not "
                "a run in this folder"
            )
        log.warning(
            "taking over the stale lock %s of a run that is gone (%s)",
            lock,
            _holder_text(other) if other else "unreadable",
        )
        stale = lock.with_name(f"{lock.name}.stale-{holder['token']}")
        with suppress(FileNotFoundError):  # another run took it over first: try again
            os.rename(lock, stale)
            os.unlink(stale)
    raise ValueError(f"{arg}={folder}: could not take its lock {lock} (other runs keep taking it)")


def _release(folder: Path, holder: dict) -> None:
    """Remove the lock if it still names this run."""
    lock = folder / RUN_LOCK
    if (_read_holder(lock) or {}).get("token") == holder["token"]:
        lock.unlink()


@contextmanager
def run_lock(folder: str | Path, arg: str = "--output_dir"):
    """Hold ``folder/run.lock`` (the folder is created) while the block runs: one run per folder at a
    time. A lock whose holder lives (or is on another host) raises a `ValueError` naming it (``arg``:
    the flag that gave the folder); one left by a dead process of this host is taken over with a
    warning. A process that holds the lock already enters again (a command and the trainer it runs)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    key = folder.resolve()
    if key in _HELD:
        _HELD[key] += 1
        try:
            yield folder / RUN_LOCK
        finally:
            _HELD[key] -= 1
        return
    holder = _acquire(folder, arg)
    _HELD[key] = 1
    try:
        yield folder / RUN_LOCK
    finally:
        del _HELD[key]
        _release(folder, holder)
