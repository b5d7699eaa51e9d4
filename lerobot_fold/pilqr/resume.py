"""What a resumed PILQR run reads back and checks: its recorded settings and its checkpoint files.

A resume may change only `RESUME_MAY_CHANGE`'s settings (`check_resume_settings`); a checkpoint file
that is missing or damaged is named, with the folder to delete to resume from the one before it
(`read_checkpoint_file`).
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
from safetensors import SafetensorError
from safetensors.numpy import load_file

from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.files import read_json

# The settings a resumed run may give other values than the run it resumes: how long it trains, which
# of its controllers it saves, where and how its rollouts are stepped and recorded, and its logs; none of
# them changes what an iteration learns.
RESUME_MAY_CHANGE = (
    "iterations",
    "patience",
    "keep",
    "resume",
    "output_dir",
    "logger",
    "parallel",
    "backend",
    "ray_address",
    "ray_workers",
    "rollouts.*",
)
# What is read from a checkpoint that cannot be (a truncated or overwritten file).
DAMAGED = (SafetensorError, pickle.UnpicklingError, EOFError, ValueError, KeyError, TypeError)


def flat_settings(settings: dict, prefix: str = "") -> dict:
    """A config's settings (``asdict``, or as its JSON file records them) as ``{"pilqr.damping": 10.0}``,
    each value as JSON writes it."""
    out = {}
    for key, value in json.loads(json.dumps(settings, default=str)).items():
        if isinstance(value, dict):
            out |= flat_settings(value, f"{prefix}{key}.")
        else:
            out[f"{prefix}{key}"] = value
    return out


def resume_differences(recorded: dict, given: dict, may_change=RESUME_MAY_CHANGE) -> list[str]:
    """``--name recorded R, given G`` for each setting both name with different values, but those of
    ``may_change`` (a name, or ``group.*``: every setting of a nested config)."""
    recorded, given = flat_settings(recorded), flat_settings(given)

    def free(name: str) -> bool:
        return any(name == m or (m.endswith(".*") and name.startswith(m[:-1])) for m in may_change)

    return [
        f"--{name} recorded {recorded[name]!r}, given {value!r}"
        for name, value in given.items()
        if name in recorded and recorded[name] != value and not free(name)
    ]


def check_resume_settings(record: Path, given: dict, may_change=RESUME_MAY_CHANGE) -> None:
    """Refuse to resume with settings ``given`` (``asdict`` of the config) that differ from those recorded
    in ``record`` (the run's config file; none: nothing to compare) but for ``may_change``'s: a
    `ValueError` naming each, with its recorded and given values."""
    if not record.exists():
        return
    recorded = read_json(record, "restore it, or delete it to resume without comparing the settings")
    if not isinstance(recorded, dict):
        raise ValueError(f"{record} holds no run settings: restore it, or delete it to resume without them")
    differ = resume_differences(recorded, given, may_change)
    if differ:
        allowed = ", ".join(f"--{m}" for m in may_change if m not in ("resume", "output_dir"))
        raise ValueError(
            f"--resume=true with other settings than the run recorded in {record}: {'; '.join(differ)}. "
            f"Resume with the recorded values, or train into another --output_dir (a resume may change "
            f"only {allowed})"
        )


def read_checkpoint_file(d: Path, name: str, read):
    """``read(d / name)``; a file that is missing or cannot be read raises an error naming it, which asks to
    delete the checkpoint folder (a resume then starts from the one before it)."""
    path, todo = d / name, f"delete the checkpoint folder {d} to resume from the one before it"
    try:
        return read(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"checkpoint {d} has no {name}: {todo}") from None
    except DAMAGED as exc:
        raise ValueError(f"checkpoint file {path} is damaged ({type(exc).__name__}: {exc}): {todo}") from exc


def read_progress(path: Path) -> dict:
    progress = json.loads(path.read_text())
    return {**progress, "history": list(progress["history"]), "rollouts_used": int(progress["rollouts_used"])}


def read_tvlg(path: Path) -> tuple[TVLG, np.ndarray]:
    arrays = load_file(str(path))
    return TVLG(arrays["K"], arrays["k"], arrays["cov"]), arrays["step_mult"]


def read_learner_state(path: Path) -> dict:
    state = pickle.loads(path.read_bytes())
    return {"prior": state["prior"], "iteration": int(state["iteration"])}
