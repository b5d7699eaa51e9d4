"""Checks of user-supplied names, with messages that name the field and what it accepts."""

from collections.abc import Iterable


def require_choice(field: str, value, allowed: Iterable) -> None:
    """``ValueError`` unless ``value`` is one of ``allowed``; the message starts with ``field=value``."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise ValueError(f"{field}={value!r} is not one of {', '.join(map(str, allowed))}")
