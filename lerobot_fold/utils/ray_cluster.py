"""Joining a Ray cluster with a clear error: the address checked at once (Ray itself retries for
minutes), or a local instance started and owned by the caller."""

from __future__ import annotations

import socket

START_HINT = "start one with `ray start --head` or leave --ray_address out for a local one"


def require_listening(address: str, timeout_s: float = 5.0) -> None:
    """A clear `ConnectionError` at once when nothing listens at ``address`` (host:port, or ray://host:port)."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(
            f"--ray_address={address} must be host:port (e.g. 127.0.0.1:6379), ray://host:port or auto"
        )
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise ConnectionError(
            f"no Ray cluster at --ray_address={address} ({exc.strerror or exc}); " + START_HINT
        ) from None


def connect(address: str | None, num_cpus: int | None = None) -> bool:
    """Join the cluster at ``address`` (``auto``, host:port), or start a local one (``address=None``, with
    ``num_cpus``) unless Ray is already initialised; True when this call started the connection (the
    caller shuts it down)."""
    import ray

    if ray.is_initialized():
        return False
    if address not in (None, "auto"):
        require_listening(address)
    kwargs = {"num_cpus": num_cpus} if address is None and num_cpus else {}
    try:
        ray.init(address=address, include_dashboard=False, log_to_driver=False, **kwargs)
    except ConnectionError as exc:
        raise ConnectionError(f"no Ray cluster at --ray_address={address} ({exc}); " + START_HINT) from None
    return True
