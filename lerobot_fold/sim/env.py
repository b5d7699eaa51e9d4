"""`lerobot_fold/Fold-v0`: one fold of a garment on the folding board, as a gymnasium env.

Observations:
- ``pixels``: {camera: H x W x 3 uint8}; ``depth``: {camera: H x W x 1 float32, metres};
- ``agent_pos``: float32 (13,) = 6 UR5 joint angles (rad; zeros for the demonstrator's arm-less
  tool) + plate position (m) + plate quaternion (w, x, y, z), in the robot's base frame; with
  ``robot_state=True`` then each camera's calibration (fx, fy, cx, cy, T_base_cam), as the fold robots
  send ``observation.state``.
- ``environment_state`` (only with ``oracle_state=True``): float32 (13,) = the graph's end-effector and
  anchor vertices in the board frame from simulator ground truth: plate position (m) + plate
  quaternion (w, x, y, z; w >= 0) + the two free-edge corners of the panel this task folds (2 x 3, m).
  This is the explicit ``oracle`` ablation; perception from pixels replaces it.
``pixels=False`` skips rendering (``pixels``/``depth`` are then absent), for fast training rollouts.
With ``flat_keys=True`` (the LeRobot env plugin's layout) each camera's depth is a top-level
``depth.<camera>`` instead of an entry of ``depth``, beside ``intrinsics.<camera>`` (fx, fy, cx, cy)
and ``extrinsics.<camera>`` (T_base_cam: position + quaternion, OpenCV frame) and ``frame_index``
(the step within the episode, (1,) int64): LeRobot's ``preprocess_observation`` passes such arrays
through as ``observation.<key>``, the names our datasets use.
Action: the paper's 7-D delta pose in the robot's base frame (`lerobot_fold.geometry.action`), one
per ``control_dt`` seconds. Every episode starts at the home pose, 50 cm above the board's nominal
place; the board lies where the seed put it (`lerobot_fold.sim.world`).
Success is Table I's: the four sub-processes solved in order and then the clothing-state classifier
accepting the garment (`lerobot_fold.sim.judge`; ``success_classifier=False`` drops the second part).
The reward of a step is the share of the four sub-processes solved so far (0, 0.25, ... 1), so
``lerobot-eval``'s per-episode ``max_reward`` times 4 is the number the run solved in order.
``info``: ``is_success``, ``phases`` {approaching, lifting, rotating, pushing: bool},
``sub_processes`` (how many, in order), ``classifier_accepted`` (None until the four are solved; then
the verdict, asked again each step until it accepts), ``fold_fraction``, ``fold_error_m``,
``clipped`` (why the action was limited, empty if it was not).
The episode terminates on success and is truncated after ``max_episode_steps``.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_fold.geometry.action import (
    ACTION_NAMES,
    apply_delta_pose,
    delta_between,
    validate_action,
)
from lerobot_fold.geometry.board import panel_corners
from lerobot_fold.geometry.layout import AGENT_POS_DIM, CALIBRATION_DIM, GRAPH_STATE_DIM, N_ANCHORS
from lerobot_fold.geometry.tasks import FOLDS, TASK_PANEL, task_description
from lerobot_fold.sim.env_options import DEFAULT_CAMERA, FoldEnvOptions
from lerobot_fold.sim.expert import expert_params, plan_fold
from lerobot_fold.sim.expert_steps import run_expert_fold
from lerobot_fold.sim.judge import ClassifierJudge
from lerobot_fold.sim.mid_fold_start import mid_fold_start
from lerobot_fold.sim.phases import PhaseTracker
from lerobot_fold.sim.variations import variation_limits
from lerobot_fold.sim.world import FoldWorld, WorldConfig


class FoldEnv(gym.Env):
    """One fold task in the MuJoCo folding world. See the module docstring for spaces and info."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, config: FoldEnvOptions | None = None, **fields):
        """``config``, with any of its fields overridden by keyword (as ``gymnasium.make`` passes them)."""
        unknown = sorted(set(fields) - {f.name for f in dataclasses.fields(FoldEnvOptions)})
        if unknown:
            raise TypeError(f"FoldEnv got unknown options {unknown}; the options are FoldEnvOptions's fields")
        config = dataclasses.replace(config or FoldEnvOptions(), **fields)
        self.config = config
        self.task, self.garment, self.embodiment = config.task, config.garment, config.embodiment
        self.task_description = task_description(config.task, config.garment)
        self.cameras = tuple(config.cameras) if config.cameras else (DEFAULT_CAMERA[config.embodiment],)
        self.pixels_enabled = config.pixels
        self.depth_enabled = config.depth and config.pixels
        self.oracle_state = config.oracle_state
        self.flat_keys = config.flat_keys
        self.control_dt = config.control_dt
        self.render_mode = config.render_mode
        self._max_episode_steps = config.max_episode_steps
        self.limits = variation_limits(config.limits, config.variation)
        self.thresholds = config.thresholds
        self.judge = (
            ClassifierJudge(DEFAULT_CAMERA[config.embodiment], config.classifier_model)
            if config.success_classifier
            else None
        )
        self._world_kwargs = dict(
            garment=config.garment,
            embodiment=config.embodiment,
            randomize=config.randomize,
            image_width=config.image_width,
            image_height=config.image_height,
            timestep=config.timestep,
            cloth_spacing=config.cloth_spacing,
            variation=config.variation,
        )
        self._seed = config.seed
        self.world: FoldWorld | None = None
        self.metadata = dict(self.metadata, render_fps=int(round(1 / config.control_dt)))
        h, w = config.image_height, config.image_width
        self.robot_state = config.robot_state
        state_dim = AGENT_POS_DIM + (CALIBRATION_DIM * len(self.cameras) if config.robot_state else 0)
        obs = {"agent_pos": spaces.Box(-np.inf, np.inf, (state_dim,), np.float32)}
        if config.pixels:
            obs["pixels"] = spaces.Dict({c: spaces.Box(0, 255, (h, w, 3), np.uint8) for c in self.cameras})
        if config.oracle_state:
            obs["environment_state"] = spaces.Box(-np.inf, np.inf, (GRAPH_STATE_DIM,), np.float32)
        if self.depth_enabled and not config.flat_keys:
            obs["depth"] = spaces.Dict(
                {c: spaces.Box(0, np.inf, (h, w, 1), np.float32) for c in self.cameras}
            )
        if config.flat_keys:
            obs["frame_index"] = spaces.Box(0, np.iinfo(np.int64).max, (1,), np.int64)
            for c in self.cameras:
                if self.depth_enabled:
                    obs[f"depth.{c}"] = spaces.Box(0, np.inf, (h, w, 1), np.float32)
                obs[f"intrinsics.{c}"] = spaces.Box(0, np.inf, (4,), np.float32)
                obs[f"extrinsics.{c}"] = spaces.Box(-np.inf, np.inf, (7,), np.float32)
        self.observation_space = spaces.Dict(obs)
        lim = np.array([self.limits.max_linear_step] * 3 + [1.0] * 4, dtype=np.float32)
        self.action_space = spaces.Box(-lim, lim, dtype=np.float32)
        self.action_names = ACTION_NAMES

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0
        ):
            raise ValueError(
                f"FoldEnv.reset(seed={seed!r}): the seed must be an integer >= 0 (lerobot-eval "
                "--seed, gymnasium reset(seed=...))"
            )
        super().reset(seed=seed)
        world_seed = (
            self._seed
            if seed is None and self.world is None
            else (int(seed) if seed is not None else int(self.np_random.integers(2**31 - 1)))
        )
        if self.world is None or self.world.config.seed != world_seed:
            if self.world is not None:
                self.world.close()
            self.world = FoldWorld(WorldConfig(seed=world_seed, **self._world_kwargs))
        world = self.world
        world.reset()
        if FOLDS[self.task].after:  # the garment the folds before it left
            world.set_state(
                {
                    "physics": mid_fold_start(world, run_expert_fold),
                    "plate_target": world.home_pose,
                    "joint_target": world.home_q.copy() if self.embodiment == "robot" else None,
                }
            )
        self._steps = 0
        self._tracker = PhaseTracker(
            self.task, world.board, world.tool, world.garment_vertices_board(), self.thresholds
        )
        self._accepted: bool | None = None  # the classifier's verdict, once the four sub-processes are solved
        self._phases = self._update_phases()
        return self._observation(), self._info([], 0.0)

    def step(self, action):
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        world = self.world
        a = validate_action(action)  # raises before anything moves
        target, clipped = apply_delta_pose(world.in_base(world.plate_target), a, self.limits)
        converged, ik_error = world.set_plate_target(world.robot_base_pose @ target)
        if not converged and ik_error >= 1e-3:
            clipped.append(f"target unreachable by inverse kinematics (error {ik_error:.4f} m): joints held")
        world.step(int(round(self.control_dt / world.model.opt.timestep)))
        self._steps += 1
        self._phases = self._update_phases()
        if self._tracker.success and self.judge is not None and self._accepted is not True:
            # judged on every step until it accepts: the tool retreating clears the camera's view
            self._accepted = self.judge.accepts(world, self.task)
        success = self.success
        obs = self._observation()
        if not np.all(np.isfinite(obs["agent_pos"])) or not np.all(np.isfinite(world.garment_vertices())):
            raise RuntimeError("the simulation diverged (NaN state); reset the env")
        truncated = self._steps >= self._max_episode_steps and not success
        return obs, self.sub_processes / 4, success, truncated, self._info(clipped, ik_error)

    @property
    def steps(self) -> int:
        """Actions taken since the last reset."""
        return self._steps

    def observe(self) -> dict:
        """The observation of the world as it is now (no time passes), as ``step`` returns it."""
        if self.world is None:
            raise RuntimeError("call reset() before observe()")
        return self._observation()

    @property
    def sub_processes(self) -> int:
        """How many of the four sub-processes the episode solved, in order."""
        return sum(self._phases.values())

    @property
    def success(self) -> bool:
        """Table I's success: all four sub-processes, and the classifier's acceptance where it judges."""
        return self._tracker.success and (self.judge is None or self._accepted is True)

    def render(self):
        rgb, _ = self.world.render(self.cameras[0], depth=False)
        return rgb

    def close(self):
        if self.world is not None:
            self.world.close()
            self.world = None

    # ------------------------------------------------------------------ helpers
    def _update_phases(self) -> dict[str, bool]:
        w = self.world
        plate_board = w.board_pose.inverse() @ w.plate_pose()
        return self._tracker.update(
            plate_board, w.panel_angle(TASK_PANEL[self.task]), w.garment_vertices_board()
        )

    def _observation(self) -> dict:
        w = self.world
        p = w.in_base(w.plate_pose())
        state = [w.joint_angles(), p.position, p.quat]
        if self.robot_state:
            K = w.intrinsics()
            for cam in self.cameras:
                T = w.camera_in_base(cam)
                state += [[K.fx, K.fy, K.cx, K.cy], T.position, T.quat]
        obs = {"agent_pos": np.concatenate(state).astype(np.float32)}
        if self.pixels_enabled:
            obs["pixels"], depth = {}, {}
            for cam in self.cameras:
                rgb, d = w.render(cam, depth=self.depth_enabled)
                obs["pixels"][cam] = rgb
                if self.depth_enabled:
                    depth[cam] = d[..., None]
            if self.depth_enabled and not self.flat_keys:
                obs["depth"] = depth
        if self.flat_keys:
            obs["frame_index"] = np.array([self._steps], np.int64)
            K = w.intrinsics()
            for cam in self.cameras:
                if self.depth_enabled:
                    obs[f"depth.{cam}"] = depth[cam]
                T = w.camera_in_base(cam)
                obs[f"intrinsics.{cam}"] = np.array([K.fx, K.fy, K.cx, K.cy], np.float32)
                obs[f"extrinsics.{cam}"] = np.concatenate([T.position, T.quat]).astype(np.float32)
        if self.oracle_state:
            obs["environment_state"] = self.oracle_graph_state()
        return obs

    def oracle_graph_state(self) -> np.ndarray:
        """Plate position + quaternion (w >= 0) and the task panel's two free-edge corners, board frame,
        (13,) float32."""
        w = self.world
        plate = w.board_pose.inverse() @ w.plate_pose()
        q = plate.quat if plate.quat[0] >= 0 else -plate.quat
        panel = TASK_PANEL[self.task]
        anchors = panel_corners(w.board, panel, w.panel_angle(panel))[2 : 2 + N_ANCHORS]  # the free edge
        return np.concatenate([plate.position, q, anchors.ravel()]).astype(np.float32)

    def _info(self, clipped: list[str], ik_error: float) -> dict:
        m = self._tracker.metrics
        return {
            "is_success": self.success,
            "phases": dict(self._phases),
            "sub_processes": self.sub_processes,
            "classifier_accepted": self._accepted,
            "fold_fraction": m.fraction_folded,
            "fold_error_m": m.fold_error_m,
            "clipped": list(clipped),
            "ik_error_m": float(ik_error),
            "task": self.task,
        }


class FoldExpert:
    """The scripted expert as a policy over a `FoldEnv`: the delta pose to the plan's next waypoint.

    ``planner(task, start, board, tool, params) -> FoldPlan`` makes the plan (default `plan_fold`;
    e.g. a mistaken one, `lerobot_fold.sim.imitations`) with the embodiment's `expert_params`."""

    def __init__(self, env: FoldEnv, planner=plan_fold):
        self.env = env.unwrapped if hasattr(env, "unwrapped") else env
        self.planner = planner
        self.reset()

    def reset(self) -> None:
        w = self.env.world
        self.plan = self.planner(
            self.env.task, w.home_in_board, w.board, w.tool, expert_params(self.env.embodiment)
        )
        self.t = 0.0

    @property
    def duration(self) -> float:
        return self.plan.duration

    def done(self) -> bool:
        return self.t >= self.plan.duration - 1e-9

    def act(self) -> np.ndarray:
        w = self.env.world
        self.t += self.env.control_dt
        target = w.board_pose @ self.plan.pose_at(self.t)
        return delta_between(w.in_base(w.plate_target), w.in_base(target)).astype(np.float32)
