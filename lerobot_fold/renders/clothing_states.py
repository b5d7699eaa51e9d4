"""Garment masks rendered in simulation after correct and deliberately wrong folds: the classifier's data.

For one world (garment, seed) the demonstrator folds left, right, then mid, laying each panel open
again before the next fold as a person does; after every fold the garment is photographed
(`garment_mask` on the render, the same perception as at run time) from the named cameras and from
random viewpoints around the board, with the panels drawn flat over the cloth as it lies
(`panels_drawn_flat`). Wrong outcomes are made on purpose from the state before each fold:

- ``not_folded``: the fold was never done (the state before it);
- ``dropped``: the panel is lifted half-way over and let fall (the tool is pulled away mid-rotation);
- ``wrong_panel``: another panel was folded instead (left <-> right; for the mid fold, the left again).

Labels come from the simulator, not from what was attempted: a state is correct after fold k when
the garment part that lay on fold k's panel lies folded over the middle (`sim.phases.garment_folded`
with the env's success thresholds: >= 80% of it across the hinge, mirror error <= 0.5 of unfolded).
A dropped attempt that still turned the cloth over is thus correct, as it would be on the bench.

Each sample: the mask, how its camera saw the board (``T_cam_board``; the intrinsics are the world's),
the fold it was taken after (``left_fold``/``right_fold``/``mid_fold``), its label (True: the correct
state after that fold), the outcome name, garment, colour, seed and view. A session whose garment
ends off the board after a reopening (`lay_open` could not keep it there) stops at that fold: the
states after it would not be a folding board's.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from lerobot_fold.geometry.tasks import FOLDS, TASK_PANEL, TASKS
from lerobot_fold.perception.garment_mask import garment_mask
from lerobot_fold.sim.cameras import look_at_quat
from lerobot_fold.sim.expert import expert_params, plan_fold
from lerobot_fold.sim.expert_steps import expert_fold_steps, run_expert_fold
from lerobot_fold.sim.judge import panels_drawn_flat
from lerobot_fold.sim.mid_fold_start import lay_open, send_tool_home
from lerobot_fold.sim.phases import PhaseThresholds, garment_folded
from lerobot_fold.sim.world import FoldWorld, WorldConfig

NAMED_VIEWS = ("workspace", "demonstrator")


@dataclass
class StateSample:
    mask: np.ndarray
    fold: str
    correct: bool
    outcome: str
    garment: str
    colour: str
    seed: int
    view: str
    T_cam_board: np.ndarray  # 4 x 4, board frame -> OpenCV camera frame


def dropped_fold(world: FoldWorld, task: str, fraction: float = 0.5, control_dt: float = 0.1) -> None:
    """Run ``task`` until ``fraction`` of its rotating phase, then pull the tool away: the panel falls
    back."""
    plan = plan_fold(
        task, world.home_in_board, world.board, world.tool, expert_params(world.config.embodiment)
    )
    steps = np.arange(1, int(np.ceil(plan.duration / control_dt)) + 1)
    rotating = [k for k in steps if plan.phase_at(k * control_dt) == "rotating"]
    last = rotating[int(fraction * (len(rotating) - 1))] if rotating else steps[len(steps) // 2]
    for k, _ in expert_fold_steps(world, task, control_dt):
        if k >= last:
            break
    send_tool_home(world)
    world.step(int(round(1.0 / world.model.opt.timestep)))


def random_views(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` (eye, target) pairs in the board frame: 0.65-0.95 m from the board, 40-75° elevation, any
    azimuth."""
    views = []
    for _ in range(n):
        r, el, az = rng.uniform(0.65, 0.95), np.deg2rad(rng.uniform(40, 75)), rng.uniform(0, 2 * np.pi)
        target = np.array([rng.uniform(-0.05, 0.05), rng.uniform(0.0, 0.1), 0.0])
        eye = target + r * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        views.append((eye, target))
    return views


class StatePhotographer:
    """Garment masks of the current world state from the named cameras and from moved virtual cameras."""

    def __init__(self, world: FoldWorld, views: list[tuple[np.ndarray, np.ndarray]], named: tuple[str, ...]):
        self.world, self.views, self.named = world, views, named
        self.cam = world.model.camera("demonstrator").id

    def masks(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """(view name, garment mask, ``T_cam_board`` 4 x 4) per view."""
        w, m = self.world, self.world.model
        out = [(name, self._mask(name), self._camera_from_board(name)) for name in self.named]
        pos, quat = m.cam_pos[self.cam].copy(), m.cam_quat[self.cam].copy()
        body_pose = (
            w.board_pose
        )  # cameras hang on the world body: board-frame views map through the board pose
        try:
            for k, (eye, target) in enumerate(self.views):
                e, t = body_pose.transform(eye), body_pose.transform(target)
                m.cam_pos[self.cam], m.cam_quat[self.cam] = e, look_at_quat(e, t)
                w.forward()
                out.append(
                    (f"random{k}", self._mask("demonstrator"), self._camera_from_board("demonstrator"))
                )
        finally:
            m.cam_pos[self.cam], m.cam_quat[self.cam] = pos, quat
            w.forward()
        return out

    def _camera_from_board(self, camera: str) -> np.ndarray:
        return (self.world.extrinsics(camera).inverse() @ self.world.board_pose).matrix()

    def _mask(self, camera: str) -> np.ndarray:
        rgb, _ = self.world.render(camera, depth=False)
        try:
            return garment_mask(rgb)
        except ValueError:  # the board is out of this view
            return np.zeros(rgb.shape[:2], bool)


def render_fold_states(
    garment: str,
    seed: int,
    n_random_views: int = 4,
    named_views: tuple[str, ...] = NAMED_VIEWS,
    width: int = 320,
    height: int = 240,
) -> list[StateSample]:
    """Every correct and wrong state of one folding session (see the module docstring), photographed."""
    world = FoldWorld(
        WorldConfig(garment=garment, seed=seed, embodiment="human", image_width=width, image_height=height)
    )
    colour = world.randomization.colour
    rng = np.random.default_rng(seed + 7919)
    photo = StatePhotographer(world, random_views(rng, n_random_views), named_views)
    samples: list[StateSample] = []

    thresholds = PhaseThresholds()

    def folded(fold: str, before_board: np.ndarray) -> bool:
        return garment_folded(
            before_board, world.garment_vertices_board(), world.board, TASK_PANEL[fold], thresholds
        )[0]

    def shoot(fold: str, correct: bool, outcome: str) -> None:
        for view, mask, T_cam_board in photo.masks():
            if mask.sum() >= 50:
                samples.append(
                    StateSample(mask, fold, correct, outcome, garment, colour, seed, view, T_cam_board)
                )

    try:
        world.step(100)  # the cloth settles on the board
        for fold in TASKS:
            before = world.get_state()
            before_board = world.garment_vertices_board()
            shoot(fold, False, "not_folded")
            for outcome, run, task in (
                ("dropped", dropped_fold, fold),
                ("wrong_panel", run_expert_fold, FOLDS[fold].wrong_fold),
                ("correct", run_expert_fold, fold),
            ):
                run(world, task)
                send_tool_home(world)
                with panels_drawn_flat(world):
                    shoot(fold, folded(fold, before_board), outcome)
                if outcome != "correct":
                    world.set_state(before)
            if fold != TASKS[-1] and not lay_open(world):  # for the next fold
                logging.warning(
                    "%s seed %d: the garment left the board when the panels were laid open after %s;"
                    " the session stops there",
                    garment,
                    seed,
                    fold,
                )
                break
    finally:
        world.close()
    return samples
