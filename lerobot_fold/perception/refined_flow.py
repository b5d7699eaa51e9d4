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

from dataclasses import dataclass, field

import cv2
import numpy as np

from lerobot_fold.perception.flow import FlowConfig, compute_flow, flow_polar, hsv_coded
from lerobot_fold.perception.images import require_mask
from lerobot_fold.perception.saliency import spectral_residual_saliency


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
        if self.lam <= 0 or not 0 < self.eps < 1:
            raise ValueError(f"lam={self.lam} must be > 0 and eps={self.eps} in (0, 1)")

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
    return _motion_contours(*flow_polar(flow), config)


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
    F = compute_flow(prev_rgb, rgb, config.flow) if flow is None else np.asarray(flow, np.float32)
    if F.shape != (*np.shape(rgb)[:2], 2):
        raise ValueError(f"flow must be H x W x 2 for {np.shape(rgb)[:2]} frames, got {F.shape}")
    if not np.all(np.isfinite(F)):
        raise ValueError("flow contains NaN or inf: the flow estimator failed on this pair")
    S = spectral_residual_saliency(rgb)
    magnitude, degrees = flow_polar(F)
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
    bad = [e for e in edges if not all(0 <= int(i) < len(moving) for i in e)]
    if bad:
        raise ValueError(
            f"edges {bad[:3]} name vertices outside 0..{len(moving) - 1} (vertices_px has {len(moving)})"
        )
    return np.array([moving[i] or moving[j] for i, j in edges], dtype=bool)
