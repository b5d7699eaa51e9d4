"""How well the descriptor finds the same board point in another view, against the simulator's truth.

- `match_errors`: for view pairs of held-out scenes, pixels on the bare board in view A with a true
  correspondence in B (`correspondences`); the prediction is the pixel of B's board region (the board
  and what lies on it, `workspace_mask`) with the nearest descriptor. Reported: pixel error per query.
  The classical reference on the same pairs and pixels: SIFT descriptors at the query pixels matched to
  SIFT descriptors on a stride-2 grid of B's board region.
- `transfer_board_corners`: the board's outline key points found in the demonstrator's view (Harris +
  structure prior, `BoardVertexTracker`) are carried to the robot's view by descriptor matching,
  snapped to the nearest Harris corner there, and cast onto the board plane: the 3-D error against the
  robot world's true key points.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from lerobot_fold.descriptor.correspondence import board_surface_mask, correspondences, workspace_mask
from lerobot_fold.descriptor.dataset import SceneViews
from lerobot_fold.geometry.camera import camera_depth, intersect_plane, project
from lerobot_fold.perception.board_transfer import View, transfer_board_pose
from lerobot_fold.perception.board_vertices import BoardVertexTracker, harris_corners, outline_key_points
from lerobot_fold.perception.descriptor import DenseDescriptor


@dataclass
class MatchErrors:
    descriptor_px: np.ndarray
    sift_px: np.ndarray
    pairs: int

    def summary(self) -> dict:
        def stats(e: np.ndarray) -> dict:
            return {
                "median_px": float(np.median(e)),
                "mean_px": float(np.mean(e)),
                "under_5px": float(np.mean(e < 5)),
                "under_10px": float(np.mean(e < 10)),
                "n": int(len(e)),
            }

        return {"pairs": self.pairs, "descriptor": stats(self.descriptor_px), "sift": stats(self.sift_px)}


def dense_sift(grey: np.ndarray, uv: np.ndarray, size: float = 12.0) -> np.ndarray:
    """SIFT descriptors (N x 128) at pixels ``uv`` (keypoints of diameter ``size``, upright)."""
    kps = [cv2.KeyPoint(float(u), float(v), size) for u, v in uv]
    kept, desc = cv2.SIFT_create().compute(grey, kps)
    if len(kept) != len(kps):
        raise RuntimeError(
            f"SIFT dropped {len(kps) - len(kept)} of {len(kps)} keypoints; keep queries off the border"
        )
    return desc


def match_errors(
    descriptor: DenseDescriptor,
    scenes: list[SceneViews],
    pairs_per_scene: int = 4,
    queries: int = 100,
    seed: int = 0,
) -> MatchErrors:
    rng = np.random.default_rng(seed)
    d_err, s_err, n_pairs = [], [], 0
    for scene in scenes:
        for _ in range(pairs_per_scene):
            i, j = rng.choice(len(scene.rgb), size=2, replace=False)
            mask = board_surface_mask(scene.depth[i], scene.K, scene.T_world_cam[i], scene.board_pose)
            pool = np.argwhere(mask)[:, ::-1]
            if len(pool) < queries:
                continue
            uv = pool[rng.choice(len(pool), size=queries * 3, replace=len(pool) < queries * 3)]
            ua, ub = correspondences(
                uv, scene.depth[i], scene.T_world_cam[i], scene.depth[j], scene.T_world_cam[j], scene.K
            )
            ua, ub = ua[:queries], ub[:queries]
            if len(ua) < 10:
                continue
            n_pairs += 1
            region_b = workspace_mask(scene.depth[j], scene.K, scene.T_world_cam[j], scene.board_pose)
            da, db = descriptor.compute(scene.rgb[i]), descriptor.compute(scene.rgb[j])
            pred = DenseDescriptor.match(da, ua, db, region_b)
            d_err.append(np.linalg.norm(pred - ub, axis=1))
            ga, gb = (cv2.cvtColor(scene.rgb[k], cv2.COLOR_RGB2GRAY) for k in (i, j))
            v, u = np.mgrid[0 : scene.K.height : 2, 0 : scene.K.width : 2]
            grid = np.stack([u.ravel(), v.ravel()], -1)
            grid = grid[region_b[grid[:, 1], grid[:, 0]]]
            sa, sb = dense_sift(ga, ua), dense_sift(gb, grid)
            nn = cv2.BFMatcher(cv2.NORM_L2).match(sa, sb)
            s_pred = grid[[m.trainIdx for m in sorted(nn, key=lambda m: m.queryIdx)]]
            s_err.append(np.linalg.norm(s_pred - ub, axis=1))
    if not d_err:
        raise ValueError("no view pair with enough board correspondences among the evaluation scenes")
    return MatchErrors(np.concatenate(d_err), np.concatenate(s_err), n_pairs)


def plot_cdf(
    errors: MatchErrors, path, title: str = "pixel match error on held-out views (320 x 240)"
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4))
    for e, label in ((errors.descriptor_px, "dense descriptor"), (errors.sift_px, "dense SIFT (reference)")):
        x = np.sort(e)
        ax.plot(x, np.arange(1, len(x) + 1) / len(x), label=f"{label}: median {np.median(e):.1f} px")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlim(0, 300)
    ax.axvline(5, color="grey", lw=0.6, ls=":")
    ax.axvline(10, color="grey", lw=0.6, ls=":")
    ax.set_xlabel("pixel error (px)")
    ax.set_ylabel("fraction of queries")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def visible_key_points(world, camera: str, tracker_state, tolerance_m: float = 0.006) -> np.ndarray:
    """Indices of the outline key points the camera sees (depth agrees at their pixel)."""
    K, T = world.intrinsics(), world.extrinsics(camera)
    _, depth = world.render(camera)
    pts = tracker_state.board_pose.transform(outline_key_points(world.board))
    uv = np.round(project(pts, K, T)).astype(int)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < K.width) & (uv[:, 1] >= 0) & (uv[:, 1] < K.height)
    keep = np.zeros(len(pts), bool)
    z = camera_depth(pts, T)
    keep[inside] = np.abs(depth[uv[inside, 1], uv[inside, 0]] - z[inside]) < tolerance_m
    return np.flatnonzero(keep)


def transfer_board_corners(
    descriptor: DenseDescriptor, demo_world, robot_world, snap_px: float = 4.0
) -> dict:
    """3-D errors (m) of the demonstrator view's board key points transferred to the robot's view.

    Each key point matched on its own (``descriptor_only_m``; ``with_harris_m`` snaps it to the
    nearest Harris corner), and the board frame that dense board matches vote for (``pose_m``), refined
    on Harris corners by the structure prior (``transferred_m``: `board_transfer.transfer_board_pose`,
    what perception uses; ``transfer_error`` instead where the votes do not decide).
    """
    demo_rgb, demo_depth = demo_world.render("demonstrator")
    demo = BoardVertexTracker(
        demo_world.intrinsics(), demo_world.extrinsics("demonstrator"), demo_world.board
    )
    demo_state = demo.initialize(demo_rgb, demo_depth)
    idx = visible_key_points(demo_world, "demonstrator", demo_state)
    key_board = outline_key_points(demo_world.board)[idx]
    uv_demo = project(
        demo_state.board_pose.transform(key_board),
        demo_world.intrinsics(),
        demo_world.extrinsics("demonstrator"),
    )

    rgb, depth = robot_world.render("workspace")
    K, T = robot_world.intrinsics(), robot_world.extrinsics("workspace")
    robot = BoardVertexTracker(K, T, robot_world.board)
    plane = robot.initialize(rgb, depth).board_pose  # the board plane from the robot's depth
    uv = DenseDescriptor.match(descriptor.compute(demo_rgb), uv_demo, descriptor.compute(rgb)).astype(float)
    harris = harris_corners(rgb)
    snapped = uv.copy()
    if len(harris):
        d = np.linalg.norm(uv[:, None] - harris[None], axis=-1)
        near = d.min(1) <= snap_px
        snapped[near] = harris[d.argmin(1)[near]]
    truth = robot_world.board_pose.transform(key_board)
    normal = plane.rotation[:, 2]
    raw = intersect_plane(uv, K, T, plane.position, normal)
    final = intersect_plane(snapped, K, T, plane.position, normal)

    out = {
        "key_points": int(len(idx)),
        "descriptor_only_m": np.linalg.norm(raw - truth, axis=1).tolist(),
        "with_harris_m": np.linalg.norm(final - truth, axis=1).tolist(),
    }
    reference = View(demo_rgb, demo_world.intrinsics(), demo_world.extrinsics("demonstrator"))
    try:
        moved = transfer_board_pose(
            descriptor,
            reference,
            demo_state.board_pose,
            View(rgb, K, T, depth),
            BoardVertexTracker(K, T, robot_world.board),
        )
    except ValueError as e:  # the votes did not decide: a failed transfer, counted as such
        return {**out, "transfer_error": str(e)}
    return {
        **out,
        "pose_m": np.linalg.norm(moved.descriptor_pose.transform(key_board) - truth, axis=1).tolist(),
        "transferred_m": np.linalg.norm(
            moved.vertices.board_pose.transform(key_board) - truth, axis=1
        ).tolist(),
        "votes": list(moved.votes),
        "matches": moved.matches,
    }
