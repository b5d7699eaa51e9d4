"""LeRobot's torchcodec fallback warning, once per process and in one line.

Where torchcodec is installed but its FFmpeg libraries are not (this machine, and most pip installs
without a system FFmpeg 4-7), LeRobot logs the whole library-loading traceback, about 50 lines,
each time it picks a video backend; it then decodes with pyAV, as every project reader asks anyway.
"""

from __future__ import annotations

import logging

IMPORT_UTILS_LOGGER = "lerobot.utils.import_utils"
ONE_LINE = (
    "torchcodec is installed but cannot load its FFmpeg libraries: LeRobot decodes videos with "
    "pyav (install FFmpeg 4-7 for torchcodec)"
)


class TorchcodecFallbackFilter(logging.Filter):
    """Turns LeRobot's "torchcodec ... cannot be loaded ... Falling back to 'pyav'" warning into
    `ONE_LINE`, the first time only; every other record passes unchanged."""

    def __init__(self):
        super().__init__()
        self.said = False

    def filter(self, record: logging.LogRecord) -> bool:
        message = record.getMessage()
        if "torchcodec" not in message or "pyav" not in message:
            return True
        if self.said:
            return False
        self.said = True
        record.msg, record.args = ONE_LINE, ()
        return True


def quiet_torchcodec_fallback() -> None:
    """Install `TorchcodecFallbackFilter` on LeRobot's import-utils logger (idempotent)."""
    logger = logging.getLogger(IMPORT_UTILS_LOGGER)
    if not any(isinstance(f, TorchcodecFallbackFilter) for f in logger.filters):
        logger.addFilter(TorchcodecFallbackFilter())
