"""A CLI of draccus-configured subcommands (``prog train --flag=value``), as the lerobot-fold-* tools use."""

from __future__ import annotations

import logging
from typing import Callable

import draccus


def run_subcommand(prog: str, commands: dict[str, tuple[type, Callable]], argv: list[str]):
    """Parse ``argv[1:]`` into the config of subcommand ``argv[0]`` and run it; returns what it returns."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if not argv or argv[0] not in commands:
        raise SystemExit(
            f"usage: {prog} {{{'|'.join(commands)}}} [--flag=value ...]"
            " (--help after the command lists its flags)"
        )
    config_type, run = commands[argv[0]]
    return run(draccus.parse(config_type, args=argv[1:]))
