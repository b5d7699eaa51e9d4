"""Dense optical flow between two frames: OpenCV DIS (default), Farneback, or a user-supplied network.

Flow is float32 H x W x 2 in pixels (dx right, dy down) mapping frame t−1 to frame t. The paper uses
FlowNet 2.0; no weights can be downloaded here, so ``method="torchscript"`` runs any TorchScript flow
network the user supplies (``weights`` = path of a scripted module taking two [1, 3, H, W] float
tensors in [0, 1] and returning [1, 2, H, W] flow in pixels).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from lerobot_fold.perception.images import require_flow, require_gray_or_rgb, require_image, require_rgb
from lerobot_fold.utils.validation import (
    require_choice,
    require_instance,
    require_non_negative,
    require_positive,
)

FLOW_METHODS = ("dis", "farneback", "torchscript")
DIS_PRESETS = {
    "ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
    "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
    "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM,
}


@dataclass(frozen=True)
class FlowConfig:
    """Args:
    method: dis, farneback or torchscript.
    dis_preset: ultrafast, fast or medium (DIS only).
    weights: TorchScript file (torchscript only).
    """

    method: str = "dis"
    dis_preset: str = "medium"
    weights: str | None = None

    def __post_init__(self):
        require_choice("FlowConfig.method", self.method, FLOW_METHODS)
        require_choice("FlowConfig.dis_preset", self.dis_preset, DIS_PRESETS)
        if self.method == "torchscript" and not (self.weights and Path(self.weights).is_file()):
            raise ValueError(
                f"method=torchscript needs weights= the path of a TorchScript flow network, got "
                f"{self.weights!r} (FlowNet 2.0 weights cannot be downloaded here; export your own)"
            )


@lru_cache(maxsize=8)
def _dis(preset: str):
    return cv2.DISOpticalFlow_create(DIS_PRESETS[preset])


@lru_cache(maxsize=2)
def _torchscript(path: str):
    import torch

    return torch.jit.load(path, map_location="cpu").eval()


def compute_flow(prev: np.ndarray, curr: np.ndarray, config: FlowConfig = FlowConfig()) -> np.ndarray:
    """Flow from ``prev`` to ``curr`` (uint8 RGB or grey, same size): float32 H x W x 2, pixels.

    F_t of Sec. III-B of the paper (which uses FlowNet 2.0; see the module docstring).
    """
    require_instance("compute_flow config", config, FlowConfig)
    frame = require_rgb if config.method == "torchscript" else require_image  # the network takes RGB
    prev, curr = frame(prev, "prev"), frame(curr, "curr")
    if prev.shape[:2] != curr.shape[:2]:
        raise ValueError(f"frames differ in size: prev {prev.shape} vs curr {curr.shape}")
    if config.method == "torchscript":
        import torch

        a, b = (torch.from_numpy(x.astype(np.float32) / 255).permute(2, 0, 1)[None] for x in (prev, curr))
        with torch.no_grad():
            out = _torchscript(config.weights)(a, b)
        return out[0].permute(1, 2, 0).numpy().astype(np.float32)
    g0 = require_gray_or_rgb(prev, "prev").astype(np.uint8)
    g1 = require_gray_or_rgb(curr, "curr").astype(np.uint8)
    if config.method == "dis":
        return _dis(config.dis_preset).calc(g0, g1, None)
    return cv2.calcOpticalFlowFarneback(
        g0, g1, None, pyr_scale=0.5, levels=3, winsize=15, iterations=3, poly_n=5, poly_sigma=1.2, flags=0
    )


def flow_to_hsv_image(flow: np.ndarray, max_magnitude: float | None = None) -> np.ndarray:
    """The HSV colour coding of flow (hue = direction, value = magnitude), as uint8 BGR H x W x 3;
    ``max_magnitude`` (px) is full brightness, None: the flow's largest."""
    if max_magnitude is not None:
        require_positive("flow_to_hsv_image", max_magnitude=max_magnitude)
    mag, deg = polar(require_flow(flow, "flow_to_hsv_image: flow"))
    return hsv_coded(mag, deg, max_magnitude if max_magnitude is not None else max(float(mag.max()), 1e-6))


def flow_polar(flow: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """‖F‖ (px) and direction (degrees) per pixel of an H x W x 2 flow."""
    return polar(require_flow(flow, "flow_polar: flow"))


def polar(flow: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`flow_polar` of a flow already checked (`require_flow`): perception's per-frame path."""
    return cv2.cartToPolar(
        np.ascontiguousarray(flow[..., 0]), np.ascontiguousarray(flow[..., 1]), angleInDegrees=True
    )


def hsv_coded(
    magnitude: np.ndarray, degrees: np.ndarray, max_magnitude: float, min_magnitude: float = 0.0
) -> np.ndarray:
    """`flow_to_hsv_image` from polar flow: ``max_magnitude`` is full brightness, below ``min_magnitude``
    dark."""
    require_positive("hsv_coded", max_magnitude=max_magnitude)
    require_non_negative("hsv_coded", min_magnitude=min_magnitude)
    for name, a in (("magnitude", magnitude), ("degrees", degrees)):
        if np.ndim(a) != 2 or np.shape(a) != np.shape(magnitude) or 0 in np.shape(a):
            raise ValueError(f"hsv_coded: {name} has shape {np.shape(a)}, must be H x W (as magnitude)")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"hsv_coded: {name} contains NaN or inf")
    # beta = -0.5 turns the saturating cast's rounding into truncation
    value = cv2.convertScaleAbs(magnitude, alpha=255.0 / max_magnitude, beta=-0.5)
    if min_magnitude > 0:
        value[magnitude < min_magnitude] = 0
    hue = cv2.convertScaleAbs(degrees, alpha=0.5, beta=-0.5)  # OpenCV hue is 0..179
    return cv2.cvtColor(cv2.merge([hue, np.full_like(hue, 255), value]), cv2.COLOR_HSV2BGR)
