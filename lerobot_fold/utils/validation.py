"""Checks of user-supplied values, with messages that name the field, its value and what it accepts.

Config dataclasses call these in ``__post_init__``, so a bad value is refused when the config is built.
Numeric checks take the owner's name (``"BoardTrackerConfig"``) and the fields as keywords; their
messages read ``BoardTrackerConfig.harris_k=-1.0 must be finite and > 0``.
"""

import math
from collections.abc import Iterable
from numbers import Integral

import numpy as np


def require_choice(field: str, value, allowed: Iterable) -> None:
    """``ValueError`` unless ``value`` is one of ``allowed``; the message starts with ``field=value``."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise ValueError(f"{field}={value!r} is not one of {', '.join(map(str, allowed))}")


def _finite(value) -> bool:
    try:
        return math.isfinite(value)
    except TypeError:
        return False


def require_finite(owner: str, **fields: float) -> None:
    """``ValueError`` unless every field is a finite number."""
    for name, value in fields.items():
        if not _finite(value):
            raise ValueError(f"{owner}.{name}={value!r} must be finite")


def require_positive(owner: str, **fields: float) -> None:
    """``ValueError`` unless every field is finite and > 0."""
    for name, value in fields.items():
        if not (_finite(value) and value > 0):
            raise ValueError(f"{owner}.{name}={value!r} must be finite and > 0")


def require_non_negative(owner: str, **fields: float) -> None:
    """``ValueError`` unless every field is finite and >= 0."""
    for name, value in fields.items():
        if not (_finite(value) and value >= 0):
            raise ValueError(f"{owner}.{name}={value!r} must be finite and >= 0")


def require_at_least(owner: str, low: float, **fields: float) -> None:
    """``ValueError`` unless every field is finite and >= ``low`` (counts: ``low=1``)."""
    for name, value in fields.items():
        if not (_finite(value) and value >= low):
            raise ValueError(f"{owner}.{name}={value!r} must be finite and >= {low}")


def require_in_range(owner: str, field: str, value: float, low: float, high: float) -> None:
    """``ValueError`` unless ``value`` is finite and in the closed range [``low``, ``high``]."""
    if not (_finite(value) and low <= value <= high):
        raise ValueError(f"{owner}.{field}={value!r} must be finite and in [{low}, {high}]")


def require_range(owner: str, field: str, value, low: float = -math.inf, high: float = math.inf) -> None:
    """``ValueError`` unless ``value`` is a (min, max) pair of finite numbers
    with ``low`` <= min <= max <= ``high``."""
    pair = tuple(value)
    if len(pair) != 2 or not all(_finite(v) for v in pair) or not low <= pair[0] <= pair[1] <= high:
        floor = "" if low == -math.inf else f"{low} <= "
        ceiling = "" if high == math.inf else f" <= {high}"
        raise ValueError(
            f"{owner}.{field}={value!r} must be a finite (min, max) pair with {floor}min <= max{ceiling}"
        )


def require_vector(owner: str, field: str, value, size: int) -> None:
    """``ValueError`` unless ``value`` holds exactly ``size`` finite numbers."""
    entries = tuple(value)
    if len(entries) != size or not all(_finite(v) for v in entries):
        raise ValueError(f"{owner}.{field}={value!r} must be {size} finite numbers")


def require_nonempty(owner: str, **fields) -> None:
    """``ValueError`` unless every field holds at least one item (a seed list, a list of garments)."""
    for name, value in fields.items():
        if len(value) == 0:
            raise ValueError(f"{owner}.{name}={value!r} must not be empty")


def require_integer(owner: str, low: int, **fields: int) -> None:
    """``ValueError`` unless every field is an integer (not a bool) >= ``low`` (a horizon, a count)."""
    for name, value in fields.items():
        if isinstance(value, bool) or not isinstance(value, Integral) or value < low:
            raise ValueError(f"{owner}.{name}={value!r} must be an integer >= {low}")


def require_array(name: str, value, axes: str, hint: str = "") -> np.ndarray:
    """``value`` as a float64 array with one axis per name in ``axes`` (``"[N, T, dX]"``), none of them
    empty, and no NaN or inf; ``ValueError`` naming ``name`` otherwise (``hint``, added to the NaN
    message, says what to do)."""
    ndim = len(axes.strip("[]").split(","))
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array {axes}, got {type(value).__name__}") from None
    if array.ndim != ndim or 0 in array.shape:
        raise ValueError(f"{name} must be a non-empty array {axes}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contains NaN or inf{hint}")
    return array


def require_instance(name: str, value, kind: type | tuple[type, ...]) -> None:
    """``ValueError`` unless ``value`` is a ``kind`` (a config, a pose, a camera), naming ``name``."""
    if not isinstance(value, kind):
        kinds = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
        raise ValueError(f"{name} must be a {kinds}, got {type(value).__name__}")


def require_points(name: str, value, dim: int, allow_empty: bool = False) -> np.ndarray:
    """``value`` as a float64 N x ``dim`` array of finite numbers (N >= 1 unless ``allow_empty``, when an
    empty input gives 0 x ``dim``); ``ValueError`` naming ``name`` otherwise (`require_array`)."""
    if allow_empty and np.size(value) == 0:
        return np.zeros((0, dim))
    a = require_array(name, value, f"[N, {dim}]")
    if a.shape[1] != dim:
        raise ValueError(f"{name} must be a non-empty array [N, {dim}], got shape {a.shape}")
    return a
