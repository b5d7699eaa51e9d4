"""Checks of the images that perception functions accept, with errors that say what was wrong."""

from __future__ import annotations

import numpy as np


def require_rgb(image: np.ndarray, name: str = "image") -> np.ndarray:
    """``image`` as an H x W x 3 uint8 array; ``ValueError`` for another shape, dtype or an empty frame."""
    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] < 8 or a.shape[1] < 8:
        raise ValueError(f"{name} must be an H x W x 3 RGB image (H, W >= 8), got shape {a.shape}")
    if a.dtype != np.uint8:
        raise ValueError(
            f"{name} must be uint8 RGB (0-255), got dtype {a.dtype}; convert with "
            "(img * 255).clip(0, 255).astype(np.uint8) if it is float in [0, 1]"
        )
    return a


def require_gray_or_rgb(image: np.ndarray, name: str = "image") -> np.ndarray:
    """``image`` as a float32 H x W grey image in [0, 255] from uint8 RGB or grey input."""
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 3:
        a = require_rgb(a, name)
        return a.astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
    if a.ndim == 2 and a.shape[0] >= 8 and a.shape[1] >= 8:
        if a.dtype != np.uint8:
            raise ValueError(f"{name} must be uint8 (grey or RGB), got dtype {a.dtype}")
        return a.astype(np.float32)
    raise ValueError(f"{name} must be an H x W grey or H x W x 3 RGB uint8 image, got shape {a.shape}")


def require_mask(mask: np.ndarray, name: str = "mask", nonempty: bool = False) -> np.ndarray:
    """``mask`` as an H x W bool array. Accepted: bool, or numbers that are only 0 and 1 (or 0 and 255,
    as OpenCV writes masks); ``ValueError`` for another shape, for NaN, for any other value (a grey
    image is not a mask) and, with ``nonempty``, for a mask with no pixel set."""
    m = np.asarray(mask)
    if m.ndim != 2 or min(m.shape) < 1:
        raise ValueError(f"{name} must be an H x W mask, got shape {m.shape}")
    if m.dtype != np.bool_:
        if not np.issubdtype(m.dtype, np.number):
            raise ValueError(f"{name} must be boolean (or 0/1 numbers), got dtype {m.dtype}")
        values = np.unique(m)
        if not (set(values.tolist()) <= {0, 1} or set(values.tolist()) <= {0, 255}):
            raise ValueError(
                f"{name} is not a mask: it holds {len(values)} distinct values "
                f"({', '.join(f'{v:g}' for v in values[:4])}{', ...' if len(values) > 4 else ''}); "
                "threshold it first (mask = image > t)"
            )
        m = m != 0
    if nonempty and not m.any():
        raise ValueError(
            f"{name} is empty: no pixel is set (is the object in view, and the thresholds right?)"
        )
    return m


def require_size(image: np.ndarray, width: int, height: int, name: str = "rgb") -> np.ndarray:
    """``image`` unchanged if it is ``height`` x ``width`` (the camera's intrinsics), else ``ValueError``."""
    shape = np.shape(image)
    if tuple(shape[:2]) != (height, width):
        raise ValueError(
            f"{name} has shape {shape}, the camera intrinsics describe {height} x {width} images: "
            "pass frames of the calibrated size (or CameraIntrinsics.scaled to the frames' size)"
        )
    return image
