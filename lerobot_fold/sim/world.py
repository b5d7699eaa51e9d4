"""The folding world at run time: one compiled MuJoCo model (`lerobot_fold.sim.scene`) of a
`WorldConfig` (`lerobot_fold.sim.world_config`), stepped, driven by the plate's target, read (plate,
hinges, panel corners, garment vertices, physics state) and rendered.

Everything an expert or a check needs (hinges, panel corners) is expressed in the board frame and
mapped to the world.
"""

from __future__ import annotations

import copy
import os

import mujoco
import numpy as np

from lerobot_fold.geometry.board import BoardGeometry, Hinge, hinges, panel_corners
from lerobot_fold.geometry.camera import IMAGE_HEIGHT_RANGE, IMAGE_WIDTH_RANGE, CameraIntrinsics
from lerobot_fold.geometry.kinematics import UR5Kinematics
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose, quat_from_matrix
from lerobot_fold.geometry.ur5 import JOINT_NAMES
from lerobot_fold.sim.cameras import camera_extrinsics
from lerobot_fold.sim.gl import rendering_help
from lerobot_fold.sim.scene import WRIST_CAMERA_IN_TOOL0, build_spec, placed_garment
from lerobot_fold.sim.variations import apply_variation
from lerobot_fold.sim.world_config import (
    EMBODIMENTS,
    HOME_IN_BOARD,
    ROBOT_BASE_IN_WORLD,
    Randomization,
    WorldConfig,
    sample_randomization,
)

# The world's public names, those of its configuration and layout among them.
__all__ = [
    "EMBODIMENTS",
    "HOME_IN_BOARD",
    "IMAGE_HEIGHT_RANGE",
    "IMAGE_WIDTH_RANGE",
    "ROBOT_BASE_IN_WORLD",
    "WRIST_CAMERA_IN_TOOL0",
    "FoldWorld",
    "Randomization",
    "WorldConfig",
    "sample_randomization",
]

# An elbow configuration from which every fold path stays clear of singularities.
HOME_Q_GUESS = np.array([3.79, -1.84, -0.54, -2.8, 1.03, 0.78])
# Inverse kinematics: iterations for the home pose; a target whose IK did not converge is still
# commanded when its position error is below IK_ACCEPT_ERROR_M (metres).
HOME_IK_ITERATIONS = 200
IK_ACCEPT_ERROR_M = 1e-3


class FoldWorld:
    """One compiled folding world: model, data, kinematics, cameras and handles into them."""

    def __init__(
        self,
        config: WorldConfig | None = None,
        board: BoardGeometry | None = None,
        tool: ToolGeometry | None = None,
    ):
        self.config = config or WorldConfig()
        self.board = board or BoardGeometry()
        self.tool = tool or ToolGeometry()
        self.randomization = apply_variation(
            sample_randomization(self.config.seed, self.config.randomize, self.config.embodiment),
            self.config.variation,
            self.config.seed,
        )
        r = self.randomization
        self.board_pose = Pose(
            [r.board_offset[0], r.board_offset[1], self.board.base_height + r.table_height],
            [np.cos(r.board_yaw / 2), 0.0, 0.0, np.sin(r.board_yaw / 2)],
        )
        # Where the board would lie unmoved: the robot's workspace (cameras, home) is laid out round it.
        self.nominal_board_pose = Pose([0.0, 0.0, self.board.base_height], [1.0, 0.0, 0.0, 0.0])
        self.robot_base_pose = ROBOT_BASE_IN_WORLD  # the UR5's base_link stands on the table
        self.garment_mesh = placed_garment(self.config.garment, self.config.cloth_spacing, r)
        self.spec = build_spec(
            self.config,
            r,
            self.board,
            self.tool,
            board_pose=self.board_pose,
            nominal_board_pose=self.nominal_board_pose,
            robot_base_pose=self.robot_base_pose,
            garment_mesh=self.garment_mesh,
        )
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self._ids()
        self.kinematics = UR5Kinematics(self.tool.flange_pose().inverse(), self.robot_base_pose)
        self.home_pose = self.nominal_board_pose @ HOME_IN_BOARD
        self.home_q = self._solve_home()
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self.reset()

    # ------------------------------------------------------------------ handles
    def _ids(self) -> None:
        m = self.model
        self.plate_site = m.site("tool_plate_site").id
        self.hinge_qpos = {p: m.jnt_qposadr[m.joint(f"hinge_{p}").id] for p in ("left", "right", "bottom")}
        self.hinge_dof = {p: m.jnt_dofadr[m.joint(f"hinge_{p}").id] for p in ("left", "right", "bottom")}
        self.hinge_motor = {p: m.actuator(f"reopen_{p}").id for p in ("left", "right", "bottom")}
        self.garment_flex = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_FLEX, "cloth/garment")
        self.camera_names = tuple(m.camera(i).name for i in range(m.ncam))
        if self.config.embodiment == "robot":
            self.arm_qpos = np.array([m.jnt_qposadr[m.joint(f"ur5/{n}").id] for n in JOINT_NAMES])
            self.arm_dof = np.array([m.jnt_dofadr[m.joint(f"ur5/{n}").id] for n in JOINT_NAMES])
            self.arm_actuators = np.array([m.actuator(f"act_{n}").id for n in JOINT_NAMES])
        else:
            self.hand_mocap = m.body_mocapid[m.body("demonstrator_hand").id]

    @property
    def home_in_board(self) -> Pose:
        """The home pose in this world's board frame (where the expert's plans start)."""
        return self.board_pose.inverse() @ self.home_pose

    def _solve_home(self) -> np.ndarray:
        res = self.kinematics.ik(self.home_pose, HOME_Q_GUESS, max_iterations=HOME_IK_ITERATIONS)
        if not res.converged:
            raise RuntimeError(f"home pose unreachable (error {res.position_error_m:.4f} m)")
        return res.q

    # ------------------------------------------------------------------ running
    def reset(self) -> None:
        """Back to the initial state: flat garment, open board, tool at home."""
        mujoco.mj_resetData(self.model, self.data)
        if self.config.embodiment == "robot":
            self.data.qpos[self.arm_qpos] = self.home_q
            self.data.ctrl[self.arm_actuators] = self.home_q
            self.joint_target = self.home_q.copy()
        else:
            free = self.model.jnt_qposadr[self.model.joint("tool_free").id]
            self.data.qpos[free : free + 3] = self.home_pose.position
            self.data.qpos[free + 3 : free + 7] = self.home_pose.quat
            self.data.mocap_pos[self.hand_mocap] = self.home_pose.position
            self.data.mocap_quat[self.hand_mocap] = self.home_pose.quat
        self.plate_target = self.home_pose
        mujoco.mj_forward(self.model, self.data)

    def forward(self) -> None:
        """Recompute positions, cameras and contacts after ``model`` or ``data`` were edited (no time
        passes)."""
        mujoco.mj_forward(self.model, self.data)

    def step(self, n: int = 1) -> None:
        """Advance n physics steps; ``RuntimeError`` if MuJoCo flagged a diverged state (it resets
        silently)."""
        bad = [
            mujoco.mjtWarning.mjWARN_BADQPOS,
            mujoco.mjtWarning.mjWARN_BADQVEL,
            mujoco.mjtWarning.mjWARN_BADQACC,
        ]
        before = [int(self.data.warning[w].number) for w in bad]
        mujoco.mj_step(self.model, self.data, nstep=n)
        if any(int(self.data.warning[w].number) > b for w, b in zip(bad, before, strict=True)):
            raise RuntimeError(
                f"the simulation diverged (NaN or huge state at t = {self.data.time:.3f} s; MuJoCo "
                "reset its state): reset the env"
            )

    def set_plate_target(self, target: Pose) -> tuple[bool, float]:
        """Drive the plate towards ``target`` (world frame).

        Robot: IK to joint position targets. Human: the hand (mocap) moves there and drags the tool
        through the weld. Returns (IK converged, IK position error in metres).
        """
        self.plate_target = target
        if self.config.embodiment == "human":
            self.data.mocap_pos[self.hand_mocap] = target.position
            self.data.mocap_quat[self.hand_mocap] = target.quat
            return True, 0.0
        res = self.kinematics.ik(target, self.joint_target)
        if res.converged or res.position_error_m < IK_ACCEPT_ERROR_M:
            self.joint_target = res.q
            self.data.ctrl[self.arm_actuators] = res.q
        return res.converged, res.position_error_m

    def set_joint_target(self, q: np.ndarray) -> None:
        """Drive the arm's joints towards ``q`` (rad; the robot embodiment): its position actuators'
        targets, and the plate target where those joints put it."""
        if self.config.embodiment != "robot":
            raise ValueError("joint targets drive the UR5; the demonstrator's tool has no joints")
        self.joint_target = np.asarray(q, dtype=float).copy()
        self.data.ctrl[self.arm_actuators] = self.joint_target
        self.plate_target = self.kinematics.fk(self.joint_target)

    def in_base(self, pose: Pose) -> Pose:
        """A world-frame pose in the robot's base frame (actions, plate pose and calibration are given
        there)."""
        return self.robot_base_pose.inverse() @ pose

    def plate_pose(self) -> Pose:
        """Current world pose of the plate frame (from the simulator)."""
        R = self.data.site_xmat[self.plate_site].reshape(3, 3)
        return Pose(self.data.site_xpos[self.plate_site].copy(), quat_from_matrix(R))

    def joint_angles(self) -> np.ndarray:
        if self.config.embodiment == "robot":
            return self.data.qpos[self.arm_qpos].copy()
        return np.zeros(6)

    def panel_angle(self, panel: str) -> float:
        return float(self.data.qpos[self.hinge_qpos[panel]])

    def hinge_world(self, panel: str) -> Hinge:
        h = hinges(self.board)[panel]
        R = self.board_pose.rotation
        return Hinge(panel, self.board_pose.transform(h.point), R @ h.axis, R @ h.outward, h.width, h.length)

    def panel_corners_world(self, panel: str) -> np.ndarray:
        angle = 0.0 if panel == "middle" else self.panel_angle(panel)
        return self.board_pose.transform(panel_corners(self.board, panel, angle))

    def garment_vertices(self) -> np.ndarray:
        """World positions of the garment's flex vertices (V x 3, metres)."""
        m = self.model
        start, n = m.flex_vertadr[self.garment_flex], m.flex_vertnum[self.garment_flex]
        return self.data.flexvert_xpos[start : start + n].copy()

    def garment_vertices_board(self) -> np.ndarray:
        return self.board_pose.inverse().transform(self.garment_vertices())

    # ------------------------------------------------------------------ state cache
    def get_state(self) -> dict:
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.zeros(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        extra = {"joint_target": copy.copy(getattr(self, "joint_target", None))}
        return {"physics": state, "plate_target": self.plate_target, **extra}

    def set_state(self, state: dict) -> None:
        mujoco.mj_setState(self.model, self.data, state["physics"], mujoco.mjtState.mjSTATE_INTEGRATION)
        self.plate_target = state["plate_target"]
        if state.get("joint_target") is not None:
            self.joint_target = state["joint_target"].copy()
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ cameras
    def intrinsics(self, width: int | None = None, height: int | None = None) -> CameraIntrinsics:
        return CameraIntrinsics.from_fovy(
            width or self.config.image_width, height or self.config.image_height
        )

    def extrinsics(self, camera: str) -> Pose:
        """``T_world_cam`` of ``camera`` in the OpenCV convention (x right, y down, z forward)."""
        cid = self.model.camera(camera).id
        return camera_extrinsics(self.data.cam_xpos[cid], self.data.cam_xmat[cid])

    def camera_in_base(self, camera: str) -> Pose:
        """``T_base_cam``: ``camera``'s calibration to the robot's base, as observations report it."""
        return self.in_base(self.extrinsics(camera))

    def _renderer(self, width: int, height: int) -> mujoco.Renderer:
        # Created lazily, so a world built in one process and used in another (async envs) works.
        key = (width, height)
        if key not in self._renderers:
            try:
                self._renderers[key] = mujoco.Renderer(self.model, height=height, width=width)
            except (mujoco.FatalError, ImportError) as e:
                raise RuntimeError(
                    f"MuJoCo could not create an OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): "
                    f"{rendering_help()}. If mujoco was imported before lerobot_fold.sim, "
                    "set MUJOCO_GL yourself."
                ) from e
        return self._renderers[key]

    def render(
        self, camera: str, depth: bool = True, width: int | None = None, height: int | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """RGB (H x W x 3 uint8) and metric depth (H x W float32, metres) from ``camera``."""
        if camera not in self.camera_names:
            raise ValueError(f"camera={camera!r} is unknown; choose one of {self.camera_names}")
        r = self._renderer(width or self.config.image_width, height or self.config.image_height)
        r.update_scene(self.data, camera=camera)
        rgb = r.render().copy()
        d = None
        if depth:
            r.enable_depth_rendering()
            r.update_scene(self.data, camera=camera)
            d = r.render().astype(np.float32)
            r.disable_depth_rendering()
        return rgb, d

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def __getstate__(self):  # renderers hold GL contexts: never pickle them
        raise TypeError("FoldWorld holds a MuJoCo model and GL contexts; build one per process instead")
