"""Checks of the images that perception functions accept, with errors that say what was wrong."""

from __future__ import annotations

import numpy as np


def require_rgb(image: np.ndarray, name: str = "image") -> np.ndarray:
    """``image`` as an H x W x 3 uint8 array; ``ValueError`` for another shape, dtype or an empty frame."""
    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] < 8 or a.shape[1] < 8:
        raise ValueError(f"{name} must be an H x W x 3 RGB image (H, W >= 8), got shape {a.shape}")
    if a.dtype != np.uint8:
        raise ValueError(f"{name} must be uint8 RGB (0-255), got dtype {a.dtype}; convert with "
                         "(img * 255).clip(0, 255).astype(np.uint8) if it is float in [0, 1]")
    return a


def require_gray_or_rgb(image: np.ndarray, name: str = "image") -> np.ndarray:
    """``image`` as a float32 H x W grey image in [0, 255] from uint8 RGB or grey input."""
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 3:
        a = require_rgb(a, name)
        return (a.astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32))
    if a.ndim == 2 and a.shape[0] >= 8 and a.shape[1] >= 8:
        if a.dtype != np.uint8:
            raise ValueError(f"{name} must be uint8 (grey or RGB), got dtype {a.dtype}")
        return a.astype(np.float32)
    raise ValueError(f"{name} must be an H x W grey or H x W x 3 RGB uint8 image, got shape {a.shape}")
