"""The descriptor's training views, made as the paper makes them: a camera on the UR5's wrist moving
along random trajectories over the workspace.

A scene is one world (seed: garment colour, board pose, lighting) in one state: the board bare, or the
garment flat, after the left fold, or after the left and right folds (panels laid open again). The
wrist camera's path passes through random viewpoints above the board (look-at keyframes, linearly
interpolated); each view's arm configuration comes from inverse kinematics of the camera frame and
its camera pose from forward kinematics (pinocchio), exactly as a real arm reports it. Views the arm
cannot reach are skipped. The wrist reaches only the robot's side of the board, while the workspace
and demonstrator cameras look from the far side; ``TrajectoryConfig.free_frames`` adds views from a
free camera on a path at any azimuth (a deviation from the paper, docs/deviations.md). Frames: RGB
(uint8), metric depth (float32, m), T_world_cam (OpenCV frame), intrinsics, and the board pose (so
points on the board can be matched across scenes).
"""

from __future__ import annotations

import logging
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from lerobot_fold.descriptor.dataset import CAMERA, features
from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.kinematics import UR5Kinematics
from lerobot_fold.geometry.tasks import GARMENTS
from lerobot_fold.geometry.transforms import Pose, quat_from_matrix
from lerobot_fold.sim.cameras import CV_FROM_MUJOCO
from lerobot_fold.sim.expert_steps import run_expert_fold
from lerobot_fold.sim.mid_fold_start import lay_open
from lerobot_fold.sim.world import WRIST_CAMERA_IN_TOOL0, FoldWorld, WorldConfig
from lerobot_fold.utils.scheduling import kept_scheduling
from lerobot_fold.utils.validation import (
    require_at_least,
    require_choice,
    require_in_range,
    require_non_negative,
    require_positive,
    require_range,
)

SCENE_STATES = ("bare", "flat", "after_left", "after_left_right")


@dataclass(frozen=True)
class SceneSpec:
    seed: int
    state: str = "flat"
    garment: str = "tshirt"

    def __post_init__(self):
        if self.state not in SCENE_STATES:
            raise ValueError(f"state={self.state!r}; choose one of {SCENE_STATES}")
        require_choice("SceneSpec.garment", self.garment, GARMENTS)
        require_non_negative("SceneSpec", seed=self.seed)

    @property
    def name(self) -> str:
        return f"{self.garment}_seed{self.seed}_{self.state}"


@dataclass(frozen=True)
class TrajectoryConfig:
    """Args:
    frames: views per scene; keyframes: random viewpoints the path passes through.
    distance_m, elevation_deg: range of the camera's distance to its target and its elevation.
    target_jitter_m: the look-at target's spread around the board centre.
    roll_deg: random roll about the optical axis.
    light_jitter: relative change of the lights' brightness per scene.
    free_frames: views per scene from a free camera on a second random path at any azimuth, the far
        side of the board included, which the wrist cannot reach but where the workspace and
        demonstrator cameras stand (0: wrist views only, as in the paper).
    """

    frames: int = 30
    keyframes: int = 5
    distance_m: tuple[float, float] = (0.45, 0.8)
    elevation_deg: tuple[float, float] = (45.0, 85.0)
    target_jitter_m: float = 0.12
    roll_deg: float = 25.0
    light_jitter: float = 0.3
    free_frames: int = 0

    def __post_init__(self):
        owner = "TrajectoryConfig"
        require_at_least(owner, 1, frames=self.frames)
        require_at_least(owner, 2, keyframes=self.keyframes)  # a path runs from one keyframe to the next
        require_range(owner, "distance_m", self.distance_m, low=0.0)
        require_positive(owner, **{"distance_m[0]": self.distance_m[0]})  # the camera is off its target
        require_range(owner, "elevation_deg", self.elevation_deg, 0.0, 90.0)
        require_non_negative(
            owner, target_jitter_m=self.target_jitter_m, roll_deg=self.roll_deg, free_frames=self.free_frames
        )
        require_in_range(owner, "light_jitter", self.light_jitter, 0.0, 1.0)


@dataclass
class View:
    rgb: np.ndarray
    depth: np.ndarray
    T_world_cam: Pose
    board_pose: Pose
    q: np.ndarray = field(repr=False)


def look_at(eye: np.ndarray, target: np.ndarray, roll: float) -> Pose:
    """Camera pose (OpenCV frame: z forward, y down) at ``eye`` looking at ``target``, rolled by ``roll``."""
    f = target - eye
    f = f / np.linalg.norm(f)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r = r / np.linalg.norm(r) if np.linalg.norm(r) > 1e-6 else np.array([1.0, 0.0, 0.0])
    d = np.cross(f, r)
    c, s = np.cos(roll), np.sin(roll)
    r, d = c * r + s * d, -s * r + c * d
    return Pose(eye, quat_from_matrix(np.column_stack([r, d, f])))


def random_keyframes(
    rng: np.random.Generator, cfg: TrajectoryConfig, azimuth_deg: tuple[float, float] = (-160.0, -20.0)
) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(eye, target, roll) in the board frame; by default azimuths on the robot's side of the board (it
    stands at -y)."""
    keys = []
    for _ in range(cfg.keyframes):
        dist = rng.uniform(*cfg.distance_m)
        el = np.deg2rad(rng.uniform(*cfg.elevation_deg))
        az = np.deg2rad(rng.uniform(*azimuth_deg))
        target = np.array([0.0, 0.07, 0.0]) + np.append(rng.uniform(-1, 1, 2) * cfg.target_jitter_m, 0.0)
        eye = target + dist * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        keys.append((eye, target, np.deg2rad(rng.uniform(-cfg.roll_deg, cfg.roll_deg))))
    return keys


def path(keys: list[tuple[np.ndarray, np.ndarray, float]], frames: int):
    """``frames`` (eye, target, roll) linearly interpolated through the keyframes."""
    for x in np.linspace(0, len(keys) - 1, frames):
        i = min(int(x), len(keys) - 2)
        a = x - i
        yield tuple((1 - a) * k0 + a * k1 for k0, k1 in zip(keys[i], keys[i + 1], strict=True))


def _free_view(world: FoldWorld, T_world_cam: Pose, camera: str = "workspace") -> View:
    """A view from ``camera`` moved to ``T_world_cam`` (OpenCV frame; the camera hangs on the world body)."""
    m, cid = world.model, world.model.camera(camera).id
    saved = m.cam_pos[cid].copy(), m.cam_quat[cid].copy()
    m.cam_pos[cid] = T_world_cam.position
    m.cam_quat[cid] = quat_from_matrix(T_world_cam.rotation @ CV_FROM_MUJOCO)  # the matrix is its own inverse
    try:
        world.forward()
        rgb, depth = world.render(camera)
        return View(rgb, depth, world.extrinsics(camera), world.board_pose, world.home_q.copy())
    finally:
        m.cam_pos[cid], m.cam_quat[cid] = saved
        world.forward()


def hide_garment(world: FoldWorld) -> None:
    """Move the cloth's vertices half a metre down, under the table (a bare board)."""
    m, d = world.model, world.data
    start, n = m.flex_vertadr[world.garment_flex], m.flex_vertnum[world.garment_flex]
    for body in m.flex_vertbodyid[start : start + n]:
        adr = m.jnt_qposadr[m.body_jntadr[body] + 2]  # the vertex's z slide joint
        d.qpos[adr] -= 0.5
    world.forward()


def prepare_scene(world: FoldWorld, spec: SceneSpec) -> None:
    """Bring ``world`` into the scene's state (runs the expert's folds where needed)."""
    world.step(100)
    if spec.state == "bare":
        hide_garment(world)
    folds = {"after_left": ("left_fold",), "after_left_right": ("left_fold", "right_fold")}.get(
        spec.state, ()
    )
    for task in folds:
        run_expert_fold(world, task)
        lay_open(world)


def vary_lights(world: FoldWorld, rng: np.random.Generator, amount: float) -> None:
    m = world.model
    m.light_diffuse[:] = np.clip(m.light_diffuse * rng.uniform(1 - amount, 1 + amount), 0, 1)
    m.vis.headlight.diffuse[:] = np.clip(
        np.asarray(m.vis.headlight.diffuse) * rng.uniform(1 - amount, 1 + amount), 0, 1
    )
    m.vis.headlight.ambient[:] = np.clip(
        np.asarray(m.vis.headlight.ambient) * rng.uniform(1 - amount, 1 + amount), 0, 1
    )


def render_scene(
    spec: SceneSpec, cfg: TrajectoryConfig = TrajectoryConfig(), width: int = 320, height: int = 240
) -> list[View]:
    """The wrist camera's views of one scene along a random trajectory, then ``cfg.free_frames`` from a
    free camera all round the board (see the module docstring)."""
    world = FoldWorld(
        WorldConfig(
            garment=spec.garment,
            seed=spec.seed,
            embodiment="robot",
            wrist_camera=True,
            image_width=width,
            image_height=height,
        )
    )
    rng = np.random.default_rng(10_000 + spec.seed * 7 + SCENE_STATES.index(spec.state))
    try:
        prepare_scene(world, spec)
        vary_lights(world, rng, cfg.light_jitter)
        kin = UR5Kinematics(WRIST_CAMERA_IN_TOOL0, world.robot_base_pose)
        views, q = [], world.home_q.copy()
        for eye, target, roll in path(random_keyframes(rng, cfg), cfg.frames):
            res = kin.ik(world.board_pose @ look_at(eye, target, roll), q, max_iterations=150)
            if not res.converged:
                continue
            q = res.q
            world.data.qpos[world.arm_qpos] = q
            world.forward()
            rgb, depth = world.render("wrist")
            views.append(View(rgb, depth, kin.fk(q), world.board_pose, q.copy()))
        if cfg.free_frames:
            world.data.qpos[world.arm_qpos] = world.home_q
            for eye, target, roll in path(random_keyframes(rng, cfg, (-180.0, 180.0)), cfg.free_frames):
                views.append(_free_view(world, world.board_pose @ look_at(eye, target, roll)))
        return views
    finally:
        world.close()


def _render(args):
    spec, traj, width, height = args
    return spec, render_scene(spec, traj, width, height)


def write_dataset(
    specs: list[SceneSpec],
    root: str | Path,
    repo_id: str = "local/fold_descriptor_views",
    trajectory: TrajectoryConfig = TrajectoryConfig(),
    width: int = 320,
    height: int = 240,
    num_workers: int = 2,
):
    """Render every scene (in ``num_workers`` processes) and write them as one LeRobot dataset at ``root``."""
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset.create(
        repo_id, fps=10, features=features(width, height), root=root, robot_type="ur5_sim", use_videos=True
    )
    jobs = [(s, trajectory, width, height) for s in specs]
    try:
        with ProcessPoolExecutor(num_workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            for spec, views in tqdm(
                pool.map(_render, jobs), total=len(jobs), desc="rendering descriptor scenes"
            ):
                if len(views) < 2:
                    logging.warning("scene %s: only %d reachable views, skipped", spec.name, len(views))
                    continue
                for view in views:
                    K = CameraIntrinsics.from_fovy(width, height)
                    ds.add_frame(
                        {
                            f"observation.images.{CAMERA}": view.rgb,
                            f"observation.depth.{CAMERA}": view.depth[..., None].astype(np.float32),
                            "observation.state": view.q.astype(np.float32),
                            f"observation.extrinsics.{CAMERA}": np.concatenate(
                                [view.T_world_cam.position, view.T_world_cam.quat]
                            ).astype(np.float32),
                            f"observation.intrinsics.{CAMERA}": np.array(
                                [K.fx, K.fy, K.cx, K.cy], np.float32
                            ),
                            "observation.board_pose": np.concatenate(
                                [view.board_pose.position, view.board_pose.quat]
                            ).astype(np.float32),
                            "task": spec.name,
                        }
                    )
                with kept_scheduling():  # SVT-AV1 leaves root on SCHED_FIFO
                    ds.save_episode()
    finally:
        ds.finalize()
    return ds
