"""The garment's contour vertices and average surface normal from its mask and depth (paper Sec. III-A-2).

Contour vertices: the outer contour of the mask simplified by Douglas-Peucker (`cv2.approxPolyDP`)
to a polygon in pixels, back-projected with depth (the median over a small window inside the mask, so
a vertex on the silhouette does not take the board's depth behind it). Average surface normal: the
least-squares plane of the mask's back-projected pixels (SVD), oriented towards the camera. World
frame, metres; pixels (u right, v down).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from lerobot_fold.geometry.camera import (
    CameraIntrinsics,
    backproject_pixels,
    require_depth,
    require_extrinsics,
)
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.perception.images import require_mask
from lerobot_fold.utils.validation import require_instance, require_integer, require_non_negative


@dataclass(frozen=True)
class GarmentGeometryConfig:
    """Args:
    epsilon_fraction: Douglas-Peucker tolerance as a share of the contour's perimeter.
    depth_window_px: half-size of the window whose in-mask median depth a vertex takes.
    max_plane_points: pixels subsampled for the plane fit.
    min_pixels: a smaller mask is reported as not detected.
    """

    epsilon_fraction: float = 0.01
    depth_window_px: int = 3
    max_plane_points: int = 1500
    min_pixels: int = 50

    def __post_init__(self):
        require_non_negative("GarmentGeometryConfig", epsilon_fraction=self.epsilon_fraction)
        require_integer("GarmentGeometryConfig", 0, depth_window_px=self.depth_window_px)
        # a plane needs three points
        require_integer(
            "GarmentGeometryConfig", 3, max_plane_points=self.max_plane_points, min_pixels=self.min_pixels
        )


@dataclass
class GarmentGeometry:
    """detected: the mask was large enough; vertices_px (N x 2) and vertices_world (N x 3, NaN where no
    depth) of the contour polygon, in order; centroid_world (3,); normal_world (3,), unit, towards the
    camera; planarity_rms_m: RMS distance of the garment's points to that plane."""

    detected: bool
    vertices_px: np.ndarray
    vertices_world: np.ndarray
    centroid_world: np.ndarray
    normal_world: np.ndarray
    planarity_rms_m: float


def _not_detected() -> GarmentGeometry:
    nan3 = np.full(3, np.nan)
    return GarmentGeometry(False, np.zeros((0, 2)), np.zeros((0, 3)), nan3, nan3, float("nan"))


def garment_geometry(
    mask: np.ndarray,
    depth: np.ndarray,
    K: CameraIntrinsics,
    T_world_cam: Pose,
    config: GarmentGeometryConfig = GarmentGeometryConfig(),
) -> GarmentGeometry:
    """Contour polygon and average normal of the garment in ``mask`` (H x W bool) with metric ``depth``."""
    require_instance("garment_geometry K", K, CameraIntrinsics)
    require_instance("garment_geometry T_world_cam", T_world_cam, Pose)
    require_instance("garment_geometry config", config, GarmentGeometryConfig)
    m = require_mask(mask, "mask")
    if m.shape != (K.height, K.width):
        raise ValueError(f"mask has shape {m.shape}, the camera intrinsics expect {(K.height, K.width)}")
    d = require_depth(depth, K)
    require_extrinsics(T_world_cam)
    valid = m.astype(bool) & np.isfinite(d) & (d > 0)
    if valid.sum() < config.min_pixels:
        return _not_detected()
    contours, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outer = max(contours, key=cv2.contourArea)
    poly = cv2.approxPolyDP(outer, config.epsilon_fraction * cv2.arcLength(outer, True), True).reshape(-1, 2)
    z = np.array([_window_depth(d, valid, u, v, config.depth_window_px) for u, v in poly])
    vertices_world = backproject_pixels(poly, z, K, T_world_cam)

    v, u = np.nonzero(valid)
    if len(u) > config.max_plane_points:
        pick = np.linspace(0, len(u) - 1, config.max_plane_points).astype(int)
        u, v = u[pick], v[pick]
    pts = backproject_pixels(np.stack([u, v], -1), d[v, u], K, T_world_cam)
    centroid = pts.mean(0)
    _, sing, Vt = np.linalg.svd(pts - centroid, full_matrices=False)
    normal = Vt[2]
    if normal @ (T_world_cam.position - centroid) < 0:
        normal = -normal
    return GarmentGeometry(
        True, poly.astype(np.float64), vertices_world, centroid, normal, float(sing[2] / np.sqrt(len(pts)))
    )


def _window_depth(depth: np.ndarray, valid: np.ndarray, u: int, v: int, r: int) -> float:
    win = (slice(max(v - r, 0), v + r + 1), slice(max(u - r, 0), u + r + 1))
    values = depth[win][valid[win]]
    return float(np.median(values)) if len(values) else float("nan")
