"""Pixel correspondences between two RGB-D views by reprojection with a depth occlusion test.

The correspondence model M of the paper's Sec. III-A-2 (pixels that map to the same 3-D point match), as
Dense Object Nets (Florence et al., arXiv 1806.08756) generates its training pairs.

A pixel u_a of view A with depth z_a is the point p = T_world_a · z_a K⁻¹ [u_a, 1]; it is seen at
u_b = π(K, T_world_b⁻¹ p) in view B when u_b falls inside B and B's depth there agrees with p's
depth in B (within ``depth_tolerance_m``; otherwise something hides p). Views of two different scenes
of the same board are matched through the board frame: p is carried by T_board_b T_board_a⁻¹, and
only pixels on the board's bare top surface take part (`board_surface_mask`).
"""

from __future__ import annotations

import numpy as np

from lerobot_fold.geometry.board import BoardGeometry, panel_corners
from lerobot_fold.geometry.camera import CameraIntrinsics, backproject_pixels, camera_depth, project
from lerobot_fold.geometry.transforms import Pose


def correspondences(
    uv_a: np.ndarray,
    depth_a: np.ndarray,
    T_a: Pose,
    depth_b: np.ndarray,
    T_b: Pose,
    K: CameraIntrinsics,
    depth_tolerance_m: float = 0.01,
    board_a: Pose | None = None,
    board_b: Pose | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The pixels of ``uv_a`` (N x 2, integer u v) visible in B, and where (M x 2 each; float u_b)."""
    uv_a = np.asarray(uv_a).reshape(-1, 2)
    z_a = depth_a[uv_a[:, 1].astype(int), uv_a[:, 0].astype(int)]
    ok = np.isfinite(z_a) & (z_a > 0)
    uv_a, z_a = uv_a[ok], z_a[ok]
    p = backproject_pixels(uv_a, z_a, K, T_a)
    if board_a is not None and board_b is not None:
        p = board_b.transform(board_a.inverse().transform(p))
    uv_b = project(p, K, T_b)
    z_b = camera_depth(p, T_b)
    ub, vb = np.round(uv_b[:, 0]).astype(int), np.round(uv_b[:, 1]).astype(int)
    inside = (z_b > 0) & (ub >= 0) & (ub < K.width) & (vb >= 0) & (vb < K.height)
    seen = np.zeros(len(uv_a), bool)
    measured = depth_b[np.clip(vb, 0, K.height - 1), np.clip(ub, 0, K.width - 1)]
    seen[inside] = np.abs(measured[inside] - z_b[inside]) < depth_tolerance_m
    return uv_a[seen], uv_b[seen]


def board_frame_points(
    depth: np.ndarray, K: CameraIntrinsics, T_world_cam: Pose, board_pose: Pose
) -> np.ndarray:
    """Every pixel's point in the board frame (H x W x 3; NaN without depth)."""
    v, u = np.mgrid[0 : K.height, 0 : K.width]
    d = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan)
    p = backproject_pixels(np.stack([u.ravel(), v.ravel()], -1), d.ravel(), K, T_world_cam)
    return board_pose.inverse().transform(p).reshape(K.height, K.width, 3)


def _inside_outline(p: np.ndarray, geometry: BoardGeometry, grow_m: float) -> np.ndarray:
    """Board-frame points (H x W x 3) within the flat board's outline grown by ``grow_m`` (negative:
    shrunk)."""
    corners = np.concatenate(
        [panel_corners(geometry, name) for name in ("middle", "left", "right", "bottom")]
    )
    lo, hi = corners[:, :2].min(0) - grow_m, corners[:, :2].max(0) + grow_m
    with np.errstate(invalid="ignore"):
        return (p[..., 0] > lo[0]) & (p[..., 0] < hi[0]) & (p[..., 1] > lo[1]) & (p[..., 1] < hi[1])


def board_surface_mask(
    depth: np.ndarray,
    K: CameraIntrinsics,
    T_world_cam: Pose,
    board_pose: Pose,
    geometry: BoardGeometry = BoardGeometry(),
    height_tolerance_m: float = 0.002,
    margin_m: float = 0.004,
) -> np.ndarray:
    """Pixels showing the flat board's bare top surface (inside its outline, at its height: no cloth)."""
    p = board_frame_points(depth, K, T_world_cam, board_pose)
    with np.errstate(invalid="ignore"):
        return _inside_outline(p, geometry, -margin_m) & (np.abs(p[..., 2]) < height_tolerance_m)


def workspace_mask(
    depth: np.ndarray,
    K: CameraIntrinsics,
    T_world_cam: Pose,
    board_pose: Pose,
    geometry: BoardGeometry = BoardGeometry(),
    margin_m: float = 0.03,
) -> np.ndarray:
    """Pixels on the board or on what lies on it (the garment): the descriptor's training region."""
    p = board_frame_points(depth, K, T_world_cam, board_pose)
    with np.errstate(invalid="ignore"):
        return _inside_outline(p, geometry, margin_m) & (p[..., 2] > -0.004) & (p[..., 2] < 0.05)
