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


def require_image(image: np.ndarray, name: str = "image") -> np.ndarray:
    """``image`` unchanged: an H x W grey or H x W x 3 RGB uint8 array (H, W >= 8); else ``ValueError``."""
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 3:
        return require_rgb(a, name)
    if a.ndim == 2 and a.shape[0] >= 8 and a.shape[1] >= 8:
        if a.dtype != np.uint8:
            raise ValueError(f"{name} must be uint8 (grey or RGB), got dtype {a.dtype}")
        return a
    raise ValueError(f"{name} must be an H x W grey or H x W x 3 RGB uint8 image, got shape {a.shape}")


def require_gray_or_rgb(image: np.ndarray, name: str = "image") -> np.ndarray:
    """``image`` as a float32 H x W grey image in [0, 255] from uint8 RGB or grey input."""
    a = require_image(image, name)
    if a.ndim == 3:
        return a.astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
    return a.astype(np.float32)


def require_flow(
    flow: np.ndarray, name: str = "flow", size: tuple[int, int] | None = None, dtype: type | None = None
) -> np.ndarray:
    """``flow`` as a finite H x W x 2 float array (pixels; ``dtype`` if given, else float32 unless it is
    float64), H x W = ``size`` when given; ``ValueError`` for another shape, no pixel, a non-numeric
    dtype or NaN / inf."""
    f = np.asarray(flow)
    if f.ndim != 3 or f.shape[2] != 2 or 0 in f.shape or (size is not None and f.shape[:2] != tuple(size)):
        within = "" if size is None else f" for {tuple(size)} frames"
        raise ValueError(f"{name} has shape {f.shape}, must be H x W x 2{within} (pixels: dx, dy)")
    if not (np.issubdtype(f.dtype, np.number) and not np.iscomplexobj(f)):
        raise ValueError(f"{name} must be real numbers (pixels), got dtype {f.dtype}")
    if dtype is not None or f.dtype not in (np.float32, np.float64):
        f = f.astype(dtype or np.float32, copy=False)
    if not np.all(np.isfinite(f)):
        raise ValueError(f"{name} contains NaN or inf: the flow estimator failed on this pair")
    return f


def require_pixels(uv, width: int, height: int, name: str = "uv", integer: bool = False) -> np.ndarray:
    """``uv`` as N x 2 pixels (u, v) inside a ``width`` x ``height`` image: rounded to int, or with
    ``integer`` kept as the integers they must be; ``ValueError`` for another shape, NaN or a pixel outside
    the image."""
    a = np.asarray(uv)
    if not (np.issubdtype(a.dtype, np.number) and (a.ndim == 2 and a.shape[1] == 2 or a.shape == (2,))):
        raise ValueError(f"{name} must be pixels (u, v) [N, 2], got shape {a.shape}, dtype {a.dtype}")
    if integer and not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"{name} must be integer pixels (u, v), got dtype {a.dtype}")
    if not integer:
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} contains NaN or inf")
        a = a.round().astype(int)
    a = a.reshape(-1, 2)
    outside = (a[:, 0] < 0) | (a[:, 0] >= width) | (a[:, 1] < 0) | (a[:, 1] >= height)
    if outside.any():
        raise ValueError(
            f"{name}: {int(outside.sum())} of {len(a)} pixels lie outside the {width} x {height} image "
            f"(the first: {tuple(int(x) for x in a[outside][0])}): 0 <= u < {width}, 0 <= v < {height}"
        )
    return a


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
