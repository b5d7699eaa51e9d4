"""Whether a recorded demonstration completed its fold, checked before anything learns from it.

From what a bench records, in this order (`require_completed_demonstration`):

1. the dataset itself: its files, finite numbers, the controller's rate, the fold its task string names;
2. the sub-process flags, where the recording holds them (``next.phase.<name>``, Table I's four, as the
   rollouts datasets write them): each solved by the episode's last frame;
3. the clothing-state classifier (Sec. III-A-3) on the garment at the episode's last frame, as
   `sim.judge.ClassifierJudge` asks it but from the recording alone: the board's pose from the first
   RGB-D frame (`BoardVertexTracker.initialize`, the board flat, as the STG encoder finds it) and the
   recorded calibration, the garment's mask on the tracked board (`garment_mask` with depth) warped
   into the board's frame. The classifier was trained on the garment after a fold with every panel
   laid open and the tool away, so the last frame must show that (`panels_laid_open`): one that shows
   a panel still turned over the garment, or the tool over a panel, cannot be judged and is refused
   as such rather than scored.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_fold.geometry.tasks import PHASES


class UnjudgedDemonstrationError(ValueError):
    """A recording whose fold cannot be judged from what it holds (no depth stream, the last frame not
    showing every panel laid open): neither refused as failed nor accepted as folded."""


PHASE_PREFIX = "next.phase."
# The points of each hinged panel's flat top looked at in the last frame: a grid of fractions of its sides.
PANEL_GRID = np.linspace(0.1, 0.9, 9)
# A point of a flat panel is in view where the depth image puts the surface at most this much farther
# (a panel turned over shows the table 3.8 cm under it) or nearer (the cloth on it, 3-9 mm) than it.
FLAT_FARTHER_M, FLAT_NEARER_M = 0.01, 0.03
# The share of each hinged panel's points that must be in view, flat, for the garment to be judged.
MIN_PANEL_IN_VIEW = 0.8


def panels_laid_open(depth: np.ndarray, K, T_world_cam, board_pose, geometry=None) -> dict[str, float]:
    """The share of each hinged panel's flat top (`PANEL_GRID` points) that the ``depth`` image (metres,
    H x W, camera ``K`` at ``T_world_cam``) shows where the panel lies flat on the board at
    ``board_pose`` (T_world_board): 1 for a panel laid open and in view, near 0 for one turned over."""
    from lerobot_fold.geometry.board import HINGED, BoardGeometry, panel_corners
    from lerobot_fold.geometry.camera import camera_depth, project

    geometry = geometry or BoardGeometry()
    s, t = (g.reshape(-1, 1) for g in np.meshgrid(PANEL_GRID, PANEL_GRID))
    out = {}
    for panel in HINGED:
        c = panel_corners(geometry, panel, 0.0)  # hinge side, then the free edge
        world = board_pose.transform(c[0] + s * (c[1] - c[0]) + t * (c[3] - c[0]))
        z = camera_depth(world, T_world_cam)
        uv = np.round(project(world, K, T_world_cam)).astype(int)
        seen = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < K.width) & (uv[:, 1] >= 0) & (uv[:, 1] < K.height)
        measured = np.full(len(z), np.nan)
        measured[seen] = depth[uv[seen, 1], uv[seen, 0]]
        with np.errstate(invalid="ignore"):
            flat = (measured - z <= FLAT_FARTHER_M) & (z - measured <= FLAT_NEARER_M)
        out[panel] = float(flat.mean())
    return out


def require_completed_demonstration(
    repo_id: str,
    root: str | Path,
    episode: int = 0,
    task: str | None = None,
    model: str | Path | None = None,
    arg: str = "--demo.root",
    anyway: str = "--demo.check=false",
) -> dict:
    """ValueError unless episode ``episode`` of the recording at ``root`` completed its fold (``task``,
    default: the one its task string names), as the sub-process flags (if recorded) and the
    clothing-state classifier (``model``, None: the shipped one) see it. ``arg`` names the flag the
    root came from, ``anyway`` the one that learns from the demonstration unchecked.

    Returns what was seen: ``task``, ``last_frame``, ``phases`` (None: not recorded),
    ``panels_in_view`` (`panels_laid_open` at the last frame) and ``correct``.
    """
    from lerobot_fold.classify.board_frame import BoardView, mask_in_board_frame
    from lerobot_fold.classify.classifier import ClothingStateClassifier
    from lerobot_fold.perception.board_vertices import BoardVertexTracker
    from lerobot_fold.perception.garment_mask import garment_mask
    from lerobot_fold.stg.dataset_transform import find_stream, require_control_rate, task_of
    from lerobot_fold.utils.datasets import check_local_dataset, open_local_dataset, read_local_frames

    info = check_local_dataset(root, [episode], videos=True, arg=arg, finite=True)
    require_control_rate(info["fps"], root, arg)
    frames = read_local_frames(repo_id, root, episodes=[episode], arg=arg)
    where = f"episode {episode} of {arg}={root}"
    task = task_of(frames.task(), task, where=where)
    last = len(frames.columns["frame_index"]) - 1
    classifier = ClothingStateClassifier.load(model)
    redo = f"re-record it, or pass {anyway} to learn from it anyway"
    phases = None
    if any(k.startswith(PHASE_PREFIX) for k in info["features"]):
        phases = {
            p: bool(np.asarray(frames.columns[PHASE_PREFIX + p][last]).any())
            for p in PHASES
            if PHASE_PREFIX + p in frames.columns
        }
        unsolved = [p for p in PHASES if not phases.get(p, False)]
        if unsolved:
            raise ValueError(
                f"{where} did not complete the {task}: its sub-process flags ({PHASE_PREFIX}*) leave "
                f"{unsolved} unsolved at its last frame ({last}); {redo}"
            )
    try:
        stream = find_stream(info["features"])
    except ValueError as exc:
        raise UnjudgedDemonstrationError(
            f"{where} cannot be checked by the clothing-state classifier: {exc}"
        ) from None
    height, width = info["features"][stream.rgb_key]["shape"][:2]
    ds = open_local_dataset(
        repo_id, root, episodes=[episode], arg=arg, return_uint8=True, depth_output_unit="m"
    )

    def rgbd(item) -> tuple[np.ndarray, np.ndarray]:
        rgb = item[stream.rgb_key].permute(1, 2, 0).numpy()
        return rgb, item[stream.depth_key].numpy().reshape(height, width).astype(np.float32)

    first, final = ds[0], ds[len(ds) - 1]
    K, T_world_cam = stream.calibration(first, width, height)
    tracker = BoardVertexTracker(K, T_world_cam)
    try:
        board_pose = tracker.initialize(*rgbd(first)).board_pose
    except ValueError as exc:
        raise ValueError(
            f"{where}: the board is not found at its first frame ({exc}); the check (and the STG "
            "encoding) needs the board flat and in view there"
        ) from None
    rgb, depth = rgbd(final)
    K_last, T_last = stream.calibration(final, width, height)
    panels = panels_laid_open(depth, K_last, T_last, board_pose)
    hidden = sorted(p for p, share in panels.items() if share < MIN_PANEL_IN_VIEW)
    if hidden:
        raise UnjudgedDemonstrationError(
            f"{where} cannot be judged: its last frame ({last}) does not show the {hidden} panel(s) "
            f"laid open (in view and flat: {', '.join(f'{p} {panels[p]:.0%}' for p in hidden)}), a "
            "panel still turned over the garment or the tool in the way; the clothing-state classifier "
            "judges the garment after the fold with every panel laid open and the tool away: record "
            f"the demonstration until that is filmed, or pass {anyway} to learn from it unchecked"
        )
    mask = garment_mask(rgb, depth=depth, board=tracker.board_space())
    top = mask_in_board_frame(mask, BoardView.of_camera(K_last, T_last, board_pose), classifier.grid)
    correct = bool(top.any()) and classifier.is_correct(top, task)
    if not correct:
        seen = "no garment on the board" if not top.any() else "the garment in a wrong state after it"
        raise ValueError(
            f"{where} did not complete the {task}: the clothing-state classifier sees {seen} at its "
            f"last frame ({last}); {redo}"
        )
    return {
        "task": task,
        "last_frame": last,
        "phases": phases,
        "panels_in_view": panels,
        "correct": correct,
    }
