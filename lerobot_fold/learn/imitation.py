"""A fold's imitation of its demonstration video, whatever the cost: the timeline, the start, the env.

`fold_imitation` puts the demonstration's graph on the controller's horizon (the lead-in from the
robot's start, the lead-out back to it, the quaternion hemisphere), finds the video frame each
controller step imitates, the board the robot sees at its start (`robot_start`), the env's options and
the initial controller (hold, or the video's plate motion, `video_actions`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from lerobot_fold.geometry.action import ACTION_DIM, ACTION_FRAMES, delta_between
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.sim.env import FoldEnv, FoldEnvOptions
from lerobot_fold.stg.encoder import STG_PREFIX, StgEncoder, StgEncoderConfig
from lerobot_fold.stg.graph import resample_index
from lerobot_fold.stg.sources import GraphSourceConfig
from lerobot_fold.stg.state import FOLD_STATE_DIM
from lerobot_fold.utils.validation import require_choice

# Initial controllers: hold the pose, or follow the demonstration video's plate motion.
GRAPH_INITS = ("hold", "video")
# A board-frame controller's quaternion step changes sign with the plate's board-frame w
# (`frame_to_base`): refused for a demonstration whose plate comes this near w = 0 in the board frame.
BOARD_FRAME_MIN_W = 0.2


def video_actions(demo: DemoGraph, board_pose: Pose | None) -> np.ndarray:
    """k_t from the video: the delta poses [T, 7] that move the plate along the demonstration's plate
    trajectory, mapped into the robot's base frame through the board it perceives, ``board_pose``
    (the last step holds). Base-frame deltas are fixed: in a rollout whose board lies elsewhere (seeds
    move it by up to 5 cm / 10 degrees) they are off by as much, which the learned feedback K_t has to
    take up. ``board_pose=None``: the deltas in the board frame itself (a board-frame controller, which
    each rollout maps through the board it perceives)."""
    frame = Pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])) if board_pose is None else board_pose
    poses = [frame @ Pose(p, q) for p, q in zip(demo.ee, demo.quat, strict=True)]
    deltas = [delta_between(a, b) for a, b in zip(poses[:-1], poses[1:], strict=True)]
    return np.array(deltas + [np.zeros(ACTION_DIM)])


def robot_start(
    task: str, garment: str, seed: int, camera: str = "workspace", variation: str = "none"
) -> tuple[Pose, Pose]:
    """What the robot knows at the first frame of a reset with ``seed`` (its world under ``variation``): the
    board pose its camera sees (T_base_board) and its plate in that board frame (from its kinematics)."""
    env = FoldEnv(
        task=task, garment=garment, seed=seed, cameras=(camera,), flat_keys=True, variation=variation
    )
    return start_seen_in(env, task, seed, camera)


def start_seen_in(env: gym.Env, task: str, seed: int, camera: str = "workspace") -> tuple[Pose, Pose]:
    """`robot_start` in any env with `FoldEnv`'s flat observation (a robot's: `RobotFoldEnv`); closes it."""
    try:
        obs, _ = env.reset(seed=seed)
        rgb = obs["pixels"][camera]
        encoder = StgEncoder.from_calibration(
            obs[f"intrinsics.{camera}"],
            obs[f"extrinsics.{camera}"],
            rgb.shape[1],
            rgb.shape[0],
            StgEncoderConfig(graph=GraphSourceConfig(task=task), ee_source="kinematics"),
        )
        (frame,) = encoder.update(rgb, obs[f"depth.{camera}"][..., 0], obs["agent_pos"])
        ee = frame[f"{STG_PREFIX}.ee"].astype(np.float64)
        return encoder.board_pose, Pose(ee[:3], ee[3:])
    finally:
        env.close()


@dataclass
class FoldImitation:
    """What a task that imitates a fold's demonstration video shares, whatever its cost: the
    demonstration graph on the controller's horizon (lead-in, lead-out, quaternion hemisphere), the
    video frame each controller step imitates, the steps of the lead-out's return to the start
    (``lead_out`` [T]), the board the robot sees at its start, the env and the initial controller."""

    demo: DemoGraph
    video_frame: np.ndarray
    board_pose: Pose
    quat_reference: tuple
    options: FoldEnvOptions
    camera: str
    init: str
    init_std: np.ndarray
    lead_out: np.ndarray
    action_frame: str = "base"
    make_env: Callable[[], gym.Env] | None = None  # a robot's env (`RobotFoldEnv`); None: `FoldEnv`

    def env(self) -> gym.Env:
        """The env the rollouts run in: the robot's, or the simulated workspace with ``options``."""
        return self.make_env() if self.make_env is not None else FoldEnv(self.options)

    @property
    def horizon(self) -> int:
        return len(self.demo)

    @property
    def fps(self) -> float:
        return 1.0 / self.options.control_dt

    @property
    def name_suffix(self) -> str:
        """What a training task's name adds for the action frame and the worlds' variation (a checkpoint of
        one frame or variation is not resumed in another)."""
        frame = "" if self.action_frame == "base" else f"_{self.action_frame}"
        return frame + ("" if self.options.variation == "none" else f"_{self.options.variation}")

    def initial(self) -> TVLG:
        """The initial controller: hold (K = 0, k = 0), or video (`video_actions`, in the action frame)."""
        board = self.board_pose if self.action_frame == "base" else None
        k = video_actions(self.demo, board) if self.init == "video" else None
        return TVLG.initial(self.horizon, FOLD_STATE_DIM, ACTION_DIM, std=self.init_std, k=k)


def fold_imitation(
    demo: DemoGraph,
    init_std: np.ndarray,
    horizon: int | None = None,
    garment: str = "tshirt",
    init: str = "video",
    camera: str = "workspace",
    seed: int = 0,
    lead_out: bool = True,
    quat_reference=None,
    approach_anchors: bool = False,
    action_frame: str = "base",
    variation: str = "none",
    make_env: Callable[[], gym.Env] | None = None,
) -> FoldImitation:
    """The `FoldImitation` of ``demo``: the frames before the demonstration's first sighting of the
    marker become the lead-in from the robot's start (`DemoGraph.with_lead_in`); with ``lead_out``
    those after its last sighting become the return to that start (`DemoGraph.with_lead_out`, whose
    steps imitate the video's remaining frames spread over them); with ``approach_anchors`` the anchor
    edges are kept until the folded panel moves (`DemoGraph.with_approach_anchors`). ``horizon``: T
    (default: that graph's length). ``quat_reference``: the plate quaternion's hemisphere in the state
    and the cost (default: `DemoGraph.quat_reference`); a policy of this task must encode with the
    same. ``action_frame``: where the controller's actions are (`ACTION_FRAMES`). ``variation``: the
    training worlds' generalisation condition (`lerobot_fold.sim.variations`). ``make_env``: a robot's
    env (`lerobot_fold.learn.bench_env.RobotFoldEnv`): the start is what its camera sees, and the
    rollouts run there."""
    require_choice("init", init, GRAPH_INITS)
    require_choice("action_frame", action_frame, ACTION_FRAMES)
    if action_frame == "board":
        require_board_frame(demo)
    reference = demo.quat_reference() if quat_reference is None else quat_reference
    if make_env is None:
        board_pose, start = robot_start(demo.task, garment, seed, camera, variation)
    else:
        board_pose, start = start_seen_in(make_env(), demo.task, seed, camera)
    if approach_anchors:
        demo = demo.with_approach_anchors()
    led = demo.with_lead_in(start)
    if lead_out:
        led = led.with_lead_out(start)
    frames = imitated_frames(demo.measured, len(led))
    T = horizon or len(led)
    steps = resample_index(len(led), T)
    options = FoldEnvOptions(
        task=demo.task,
        garment=garment,
        cameras=(camera,),
        flat_keys=True,
        max_episode_steps=T + 10,
        variation=variation,
    )
    last = len(demo) - 1 - int(np.argmax(demo.measured[::-1]))  # the video's last sighting
    returning = steps > last if lead_out else np.zeros(T, bool)
    return FoldImitation(
        led.resample(T).in_hemisphere(reference),
        frames[steps],
        board_pose,
        tuple(reference),
        options,
        camera,
        init,
        np.asarray(init_std, np.float64),
        returning,
        action_frame,
        make_env,
    )


def plate_min_w(demo: DemoGraph) -> float:
    """The smallest |w| of the plate's board-frame quaternion where the marker is seen (1 if never)."""
    w = np.abs(demo.quat[demo.measured, 0])
    return float(w.min()) if w.size else 1.0


def board_frame_fits(demo: DemoGraph) -> bool:
    """A board-frame controller can imitate ``demo``: |w| stays at least `BOARD_FRAME_MIN_W`
    (`require_board_frame` says why it must)."""
    return plate_min_w(demo) >= BOARD_FRAME_MIN_W


def chosen_action_frame(demo: DemoGraph) -> str:
    """``board`` (the path turns with each episode's perceived board) where the demonstration allows it,
    else ``base``: the action frame `--action_frame=auto` derives from the demonstration."""
    return "board" if board_frame_fits(demo) else "base"


def require_board_frame(demo: DemoGraph) -> None:
    """``ValueError`` if a board-frame controller cannot imitate ``demo``: where the plate's board-frame
    quaternion nears w = 0 (a half turn against the board, the right fold's), the sign that
    `frame_to_base` takes from the plate flips with noise, and each flip reverses a quaternion step."""
    if not board_frame_fits(demo):
        raise ValueError(
            f"--action_frame=board: the demonstration's plate turns to |w| = {plate_min_w(demo):.2f} in the "
            f"board frame (below {BOARD_FRAME_MIN_W}), where a board-frame quaternion step changes "
            "sign with noise; train this fold with --action_frame=base"
        )


def imitated_frames(measured: np.ndarray, length: int) -> np.ndarray:
    """The video frame [length] that each frame of a graph with its lead-out (`DemoGraph.with_lead_out`)
    stands for, the video's marker sightings ``measured`` [N]: itself up to the last sighting, then the
    video's remaining frames spread over the lead-out (``length == N``: the video's own frames)."""
    n = len(measured)
    if length == n:
        return np.arange(n)
    last = n - 1 - int(np.argmax(measured[::-1]))
    if length <= last:
        raise ValueError(
            f"a lead-out graph of {length} frames ends before the video's last sighting (frame {last})"
        )
    spread = np.linspace(last, n - 1, length - last)[1:]
    return np.concatenate([np.arange(last + 1), np.round(spread).astype(int)])
