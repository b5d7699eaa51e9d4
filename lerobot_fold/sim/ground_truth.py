"""Simulator ground truth for perception checks: segmentation, the projected motion field, moving parts.

`MotionFieldProbe` renders a camera before and after the world moves and returns what a perfect
optical-flow method would see: for every pixel of the first frame, the 3-D point it shows (depth
back-projection) carried by its rigid body (MuJoCo geom) or by the cloth (inverse-distance weights of
the nearest flex vertices), projected into the second frame. Pixels in pixels (u right, v down),
motion in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial import cKDTree

from lerobot_fold.geometry.camera import backproject, project
from lerobot_fold.geometry.tool import marker_corners_in_plate

OBJ_GEOM, OBJ_FLEX = int(mujoco.mjtObj.mjOBJ_GEOM), int(mujoco.mjtObj.mjOBJ_FLEX)


def render_segmentation(world, camera: str, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel object id and object type (H x W int32 each; -1 for the background)."""
    r = world._renderer(width, height)
    r.enable_segmentation_rendering()
    try:
        r.update_scene(world.data, camera=camera)
        seg = r.render().copy()
    finally:
        r.disable_segmentation_rendering()
    return seg[..., 0], seg[..., 1]


@dataclass
class MotionFrame:
    """rgb0, rgb1: the two frames; depth0 (m); flow (H x W x 2, px, frame 0 -> 1); motion_m: 3-D motion
    of each pixel's point (H x W, m); moving: pixels whose point moved at least ``min_motion_m``;
    valid: pixels with a rendered surface (not the far background)."""

    rgb0: np.ndarray
    rgb1: np.ndarray
    depth0: np.ndarray
    flow: np.ndarray
    motion_m: np.ndarray
    moving: np.ndarray
    valid: np.ndarray


class MotionFieldProbe:
    """Call `before()`, move the world, then `after()` to get the true motion between the two renders."""

    def __init__(
        self, world, camera: str, width: int, height: int, min_motion_m: float = 0.001, k_cloth: int = 4
    ):
        self.world, self.camera, self.width, self.height = world, camera, width, height
        self.min_motion_m, self.k_cloth = min_motion_m, k_cloth
        self._snap = None

    def before(self) -> None:
        w = self.world
        rgb, depth = w.render(self.camera, width=self.width, height=self.height)
        objid, objtype = render_segmentation(w, self.camera, self.width, self.height)
        K, T = w.intrinsics(self.width, self.height), w.extrinsics(self.camera)
        self._snap = dict(
            rgb=rgb,
            depth=depth,
            objid=objid,
            objtype=objtype,
            K=K,
            T=T,
            points=backproject(depth, K, T),
            xpos=w.data.xpos.copy(),
            xmat=w.data.xmat.copy(),
            flex=w.data.flexvert_xpos.copy(),
        )

    def after(self) -> MotionFrame:
        if self._snap is None:
            raise RuntimeError("call before() first")
        s, w = self._snap, self.world
        rgb1, _ = w.render(self.camera, depth=False, width=self.width, height=self.height)
        P = s["points"]
        moved = P.copy()
        geom = s["objtype"] == OBJ_GEOM
        bodies = w.model.geom_bodyid[np.where(geom, s["objid"], 0)]
        for b in np.unique(bodies[geom]):
            sel = geom & (bodies == b)
            R0, R1 = s["xmat"][b].reshape(3, 3), w.data.xmat[b].reshape(3, 3)
            moved[sel] = (P[sel] - s["xpos"][b]) @ (R1 @ R0.T).T + w.data.xpos[b]
        cloth = s["objtype"] == OBJ_FLEX
        if cloth.any():
            dist, idx = cKDTree(s["flex"]).query(P[cloth], k=self.k_cloth)
            weights = 1.0 / np.maximum(dist, 1e-6)
            weights /= weights.sum(1, keepdims=True)
            moved[cloth] = P[cloth] + np.einsum(
                "nk,nkd->nd", weights, w.data.flexvert_xpos[idx] - s["flex"][idx]
            )
        valid = s["objtype"] >= 0
        flow = project(moved, s["K"], s["T"]) - project(P, s["K"], s["T"])
        motion = np.linalg.norm(moved - P, axis=-1)
        flow[~valid], motion[~valid] = 0.0, 0.0
        return MotionFrame(
            s["rgb"],
            rgb1,
            s["depth"],
            flow.astype(np.float32),
            motion,
            valid & (motion >= self.min_motion_m),
            valid,
        )


def visible_marker_faces(
    world, camera: str, width: int, height: int, min_cos: float = 0.4, depth: np.ndarray | None = None
) -> list[int]:
    """ArUco markers on the tool's cube that ``camera`` sees: inside the image, facing it by at least
    ``min_cos``, and (with the frame's ``depth``) not hidden behind something at the marker's centre."""
    K, T = world.intrinsics(width, height), world.extrinsics(camera)
    plate = world.plate_pose()
    visible = []
    for mid, pose in world.tool.marker_poses().items():
        corners = plate.transform(marker_corners_in_plate(world.tool)[mid])
        centre, normal = plate.transform(pose.position), plate.rotation @ pose.rotation[:, 2]
        to_cam = T.position - centre
        if normal @ to_cam / np.linalg.norm(to_cam) < min_cos:
            continue
        uv = project(corners, K, T)
        if not np.all((uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)):
            continue
        if depth is not None:
            u, v = np.round(project(centre, K, T)).astype(int)
            z = T.inverse().transform(centre)[2]
            if depth[v, u] < z - 0.01:
                continue
        visible.append(mid)
    return visible
