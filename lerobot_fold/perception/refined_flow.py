"""The paper's refined optical flow (Sec. III-B): flow painted by saliency inside the motion contours.

1. F_t: dense flow from I_{t−1} to I_t (`lerobot_fold.perception.flow`).
2. C_t: Canny edges of the HSV-coded flow (on a fixed magnitude scale, so still regions stay dark),
   closed, and every region they enclose filled (what the image border cannot reach).
3. S_t: spectral residual saliency of I_t.
4. R_t(x) = S_t(x) F_t(x) for x in C_t, 0 outside (pixels).
5. Score ℜ(x) = 1 − exp(−λ ‖R_t(x)‖) in [0, 1) (Eq. (6) of the paper); segmentation
   ‖R_t(x)‖ ≥ −ln(1 − ε)/λ (Eq. (7)).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from numbers import Integral

import cv2
import numpy as np

from lerobot_fold.perception.flow import FlowConfig, compute_flow, hsv_coded, polar
from lerobot_fold.perception.images import require_flow, require_image, require_mask
from lerobot_fold.perception.saliency import spectral_residual_saliency
from lerobot_fold.utils.validation import (
    require_finite,
    require_instance,
    require_integer,
    require_non_negative,
    require_positive,
)


@dataclass(frozen=True)
class RefinedFlowConfig:
    """Args:
    lam: λ of the score (Eq. (6) of the paper), 1/pixel.
    eps: ε of the segmentation (Eq. (7); 0.5: ‖R‖ ≥ ln 2 / λ).
    min_flow_px: flow below this magnitude is treated as still before contouring (sensor noise).
    hsv_max_px: the flow magnitude coded as full brightness in the HSV flow image.
    canny_low, canny_high: Canny thresholds on the HSV flow image.
    close_px: edges are closed with a disc of this radius before the enclosed regions are filled.
    min_area_px: enclosed regions smaller than this are dropped.
    flow: the flow method.
    """

    lam: float = 8.0
    eps: float = 0.5
    min_flow_px: float = 0.35
    hsv_max_px: float = 2.0
    canny_low: int = 20
    canny_high: int = 60
    close_px: int = 10
    min_area_px: int = 20
    flow: FlowConfig = field(default_factory=FlowConfig)

    def __post_init__(self):
        owner = "RefinedFlowConfig"
        require_positive(owner, lam=self.lam, hsv_max_px=self.hsv_max_px)
        require_finite(owner, eps=self.eps)
        if not 0 < self.eps < 1:
            raise ValueError(f"{owner}.eps={self.eps!r} must be in (0, 1)")
        require_non_negative(
            owner,
            min_flow_px=self.min_flow_px,
            canny_low=self.canny_low,
            canny_high=self.canny_high,
            min_area_px=self.min_area_px,
        )
        require_integer(owner, 0, close_px=self.close_px)
        require_instance(f"{owner}.flow", self.flow, FlowConfig)

    @property
    def threshold(self) -> float:
        """‖R‖ in pixels above which a pixel is segmented as moving: −ln(1 − ε)/λ (Eq. (7) of the paper)."""
        return -np.log(1 - self.eps) / self.lam


@dataclass
class RefinedFlow:
    """flow F_t and refined flow R_t (H x W x 2, px), saliency S_t and score ℜ (H x W, [0, 1]),
    contours C_t and mask (H x W bool)."""

    flow: np.ndarray
    saliency: np.ndarray
    contours: np.ndarray
    refined: np.ndarray
    score: np.ndarray
    mask: np.ndarray


def motion_contours(flow: np.ndarray, config: RefinedFlowConfig) -> np.ndarray:
    """C_t (Sec. III-B of the paper): the regions enclosed by Canny edges of the HSV-coded flow, edges
    included, H x W bool."""
    require_instance("motion_contours config", config, RefinedFlowConfig)
    return _motion_contours(*polar(require_flow(flow, "motion_contours: flow")), config)


def _motion_contours(magnitude: np.ndarray, degrees: np.ndarray, config: RefinedFlowConfig) -> np.ndarray:
    hsv = hsv_coded(magnitude, degrees, config.hsv_max_px, config.min_flow_px)  # fixed scale, noise dark
    edges = cv2.Canny(hsv, config.canny_low, config.canny_high)
    if config.close_px > 0:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * config.close_px + 1,) * 2)
        edges = cv2.morphologyEx(edges, cv2.MORPH_CLOSE, k)
    # Enclosed: what the outer boundary of each edge component surrounds, the edges included. Its
    # pixel count is the boundary polygon's area + half its boundary pixels + 1 (Pick's theorem).
    outer, _ = cv2.findContours(edges, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    big = [c for c in outer if cv2.contourArea(c) + len(c) / 2 + 1 >= config.min_area_px]
    filled = np.zeros(edges.shape, np.uint8)
    cv2.drawContours(filled, big, -1, 1, thickness=cv2.FILLED)
    return filled.view(bool)


def refined_flow(
    prev_rgb: np.ndarray,
    rgb: np.ndarray,
    config: RefinedFlowConfig = RefinedFlowConfig(),
    flow: np.ndarray | None = None,
) -> RefinedFlow:
    """Refined flow of the frame pair (uint8 RGB, same size); ``flow`` reuses a flow already computed.

    Sec. III-B of the paper: the score ℜ by Eq. (6), the moving-pixel mask by Eq. (7).
    """
    require_instance("refined_flow config", config, RefinedFlowConfig)
    prev_rgb, rgb = require_image(prev_rgb, "prev_rgb"), require_image(rgb, "rgb")
    if prev_rgb.shape[:2] != rgb.shape[:2]:
        raise ValueError(
            f"refined_flow: prev_rgb has shape {prev_rgb.shape}, must be the size of rgb {rgb.shape}"
        )
    F = compute_flow(prev_rgb, rgb, config.flow) if flow is None else flow
    # checked once, given or computed (a flow network can fail on a pair)
    F = require_flow(F, "refined_flow: flow", rgb.shape[:2], dtype=np.float32)
    S = spectral_residual_saliency(rgb)
    magnitude, degrees = polar(F)
    C = _motion_contours(magnitude, degrees, config)
    weight = S * C  # S_t inside C_t, 0 outside
    norm = magnitude * weight  # ‖R_t‖ = S_t ‖F_t‖ inside C_t
    score = np.zeros(norm.shape, np.float32)
    score[C] = -np.expm1(-config.lam * norm[C])  # 1 − exp(−λ‖R_t‖); 0 outside C_t
    return RefinedFlow(
        F, S, C, (F * weight[..., None]).astype(np.float32), score, C & (norm >= config.threshold)
    )


def points_on_mask(mask: np.ndarray, points_px: np.ndarray, radius_px: int = 3) -> np.ndarray:
    """bool per point: its pixel (u, v) lies in ``mask`` dilated by ``radius_px`` (False outside the
    image)."""
    if isinstance(radius_px, bool) or not isinstance(radius_px, (int, np.integer)) or radius_px < 0:
        raise ValueError(f"radius_px={radius_px!r} must be an integer >= 0 (pixels)")
    m = require_mask(mask).astype(np.uint8)
    points_px = np.asarray(points_px, dtype=float)
    if points_px.ndim != 2 or points_px.shape[1] != 2 or not np.all(np.isfinite(points_px)):
        raise ValueError(
            f"points_px must be finite pixel coordinates [N, 2] (u, v), got shape {points_px.shape}"
            f"{' with NaN or inf' if points_px.ndim == 2 and points_px.shape[1] == 2 else ''}"
        )
    if radius_px > 0:
        m = cv2.dilate(m, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius_px + 1,) * 2))
    h, w = m.shape
    uv = np.round(np.asarray(points_px, dtype=float)).astype(int)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    on = np.zeros(len(uv), bool)
    on[inside] = m[uv[inside, 1], uv[inside, 0]] > 0
    return on


def edge_flags(
    mask: np.ndarray, vertices_px: np.ndarray, edges: list[tuple[int, int]], radius_px: int = 3
) -> np.ndarray:
    """F(e) of Eq. (1) of the paper per graph edge: True when either vertex (pixel (u, v)) lies in the mask
    dilated by ``radius_px``."""
    moving = points_on_mask(mask, vertices_px, radius_px)
    if isinstance(edges, (str, bytes)) or not isinstance(edges, Iterable):
        raise ValueError(f"edges must be (i, j) vertex index pairs, got {type(edges).__name__}")
    edges = list(edges)
    bad = [e for e in edges if not _vertex_pair(e, len(moving))]
    if bad:
        raise ValueError(
            f"edges {bad[:3]} are not pairs of vertex indices in 0..{len(moving) - 1} "
            f"(vertices_px has {len(moving)})"
        )
    return np.array([moving[i] or moving[j] for i, j in edges], dtype=bool)


def _vertex_pair(edge, n: int) -> bool:
    """``edge`` is two integer vertex indices in 0..n-1."""
    sequence = isinstance(edge, (tuple, list)) or isinstance(edge, np.ndarray) and edge.ndim == 1
    return (
        sequence
        and len(edge) == 2
        and all(isinstance(i, Integral) and not isinstance(i, bool) and 0 <= i < n for i in edge)
    )
