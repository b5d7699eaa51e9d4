"""Build and run the folding world with MuJoCo's model-editing API (`mujoco.MjSpec`).

World frame: z up, origin on the table top under the board's nominal reference point. The robot's
workspace is fixed in it: the UR5's base (`ROBOT_BASE_IN_WORLD`), the cameras and the home pose,
50 cm above the board's nominal place. The board (`lerobot_fold.geometry.board`'s frame) is put down
on the table with a seeded offset and yaw (the paper's protocol: nothing but perception can find it),
the garment on the board with its own; everything an expert or a check needs (hinges, panel corners)
is expressed in the board frame and mapped to the world.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field

import mujoco
import numpy as np

from lerobot_fold.geometry.board import BoardGeometry, Hinge, hinges, panel_corners
from lerobot_fold.geometry.camera import (
    IMAGE_HEIGHT_RANGE,
    IMAGE_WIDTH_RANGE,
    L515_FOVY_DEG,
    CameraIntrinsics,
)
from lerobot_fold.geometry.kinematics import UR5Kinematics
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, quat_from_matrix
from lerobot_fold.geometry.ur5 import JOINT_NAMES, T_WRIST3_TOOL0, ur5_urdf_path
from lerobot_fold.sim.board import add_board
from lerobot_fold.sim.cameras import (
    CV_FROM_MUJOCO,
    DEMONSTRATOR_CAMERA,
    ROBOT_CAMERA,
    CameraPlacement,
    camera_extrinsics,
    look_at_quat,
)
from lerobot_fold.sim.garments import (
    GARMENT_COLOURS,
    GARMENTS,
    GarmentMesh,
    garment_flexcomp_xml,
    mesh_garment,
)
from lerobot_fold.sim.gl import rendering_help
from lerobot_fold.sim.tool import add_tool
from lerobot_fold.sim.variations import VARIATIONS, apply_variation, garment_rgb
from lerobot_fold.utils.validation import require_at_least, require_choice, require_positive

EMBODIMENTS = ("robot", "human")
# UR5 base_link on the table in front of the board's nominal place (world frame, metres; yaw 90°:
# the base's x axis points at the board). The demonstrator's rig has no arm: this frame is still
# the one its actions and plate pose are reported in, so both embodiments speak the same frame.
ROBOT_BASE_IN_WORLD = Pose([0.0, -0.40, 0.0], [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
# Home: plate horizontal, 50 cm above the board (the paper's home position), leading edge to +y;
# in the board's frame at its nominal place (`HOME_IN_BOARD`), fixed in the world (`FoldWorld.home_pose`).
HOME_IN_BOARD = Pose([0.0, 0.0, 0.50], [1.0, 0.0, 0.0, 0.0])
# An elbow configuration from which every fold path stays clear of singularities.
HOME_Q_GUESS = np.array([3.79, -1.84, -0.54, -2.8, 1.03, 0.78])
ARM_KP = np.array([3000.0, 3000.0, 3000.0, 800.0, 800.0, 800.0])  # N m / rad
# The wrist camera (OpenCV frame) in the flange frame: 13 cm beside the flange, looking along the
# flange's z (where the tool points), so the tool stays at the edge of its view.
WRIST_CAMERA_IN_TOOL0 = Pose([0.0, -0.13, 0.02], [1.0, 0.0, 0.0, 0.0])
ARM_DAMPING = np.array([30.0, 30.0, 20.0, 6.0, 6.0, 6.0])  # N m s / rad
# N m, each actuator's force range is ±this
ARM_TORQUE_LIMIT = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
# Inverse kinematics: iterations for the home pose; a target whose IK did not converge is still
# commanded when its position error is below IK_ACCEPT_ERROR_M (metres).
HOME_IK_ITERATIONS = 200
IK_ACCEPT_ERROR_M = 1e-3
# Seeded randomisation (`sample_randomization`): each is the half-width of a uniform draw. In the
# robot's workspace the board moves on the table relative to the robot and its camera (the paper's
# protocol: ±5 cm and ±10°; every fold of the scripted expert stays within the UR5's reach there,
# docs/world.md). The demonstrator's workspace is another table: its board moves less, as a person
# lays it out in front of a camera that frames it.
BOARD_OFFSET_M = 0.05  # board position on the table, per axis
BOARD_YAW_DEG = 10.0
DEMONSTRATOR_BOARD_OFFSET_M = 0.02
DEMONSTRATOR_BOARD_YAW_DEG = 4.0
GARMENT_OFFSET_M = 0.02  # garment position on the board, per axis
GARMENT_YAW_DEG = 5.0
CAMERA_JITTER_M = 0.03  # camera eye position, per axis
TABLE_RGB_JITTER = 0.08  # table colour, per channel (0..1), around TABLE_RGB
TABLE_RGB = (0.55, 0.42, 0.3)  # the nominal table colour
# The longest physics step cloth stays stable at (s); the rendered sizes WorldConfig accepts are
# IMAGE_WIDTH_RANGE / IMAGE_HEIGHT_RANGE (geometry.camera).
MAX_CLOTH_TIMESTEP_S = 0.005


@dataclass(frozen=True)
class Randomization:
    """What a seed changes in the world (all sampled in `sample_randomization`)."""

    colour: str = "navy"
    board_offset: tuple[float, float] = (0.0, 0.0)  # metres, table plane
    board_yaw: float = 0.0  # radians
    table_height: float = 0.0  # metres, the table top (the board on it) above its nominal height (`variations`)
    garment_offset: tuple[float, float] = (0.0, 0.0)  # metres, board plane
    garment_yaw: float = 0.0  # radians
    camera_jitter: dict = field(default_factory=dict)  # camera name -> eye offset (3,) metres
    table_rgb: tuple[float, float, float] = TABLE_RGB


def sample_randomization(seed: int, enabled: bool = True, embodiment: str = "robot") -> Randomization:
    """Seeded randomisation of colour, board pose, garment pose, camera pose and table colour; the
    board's placement ranges are the ``embodiment``'s workspace's."""
    if not enabled:
        return Randomization()
    require_choice("embodiment", embodiment, EMBODIMENTS)
    offset, yaw = ((BOARD_OFFSET_M, BOARD_YAW_DEG) if embodiment == "robot"
                   else (DEMONSTRATOR_BOARD_OFFSET_M, DEMONSTRATOR_BOARD_YAW_DEG))
    rng = np.random.default_rng(seed)
    colour = list(GARMENT_COLOURS)[rng.integers(len(GARMENT_COLOURS))]
    return Randomization(
        colour=colour,
        board_offset=tuple(rng.uniform(-offset, offset, 2)),
        board_yaw=float(rng.uniform(-np.deg2rad(yaw), np.deg2rad(yaw))),
        garment_offset=tuple(rng.uniform(-GARMENT_OFFSET_M, GARMENT_OFFSET_M, 2)),
        garment_yaw=float(rng.uniform(-np.deg2rad(GARMENT_YAW_DEG), np.deg2rad(GARMENT_YAW_DEG))),
        camera_jitter={c.name: tuple(rng.uniform(-CAMERA_JITTER_M, CAMERA_JITTER_M, 3))
                       for c in (ROBOT_CAMERA, DEMONSTRATOR_CAMERA)},
        table_rgb=tuple(np.clip(np.array(TABLE_RGB) + rng.uniform(-TABLE_RGB_JITTER, TABLE_RGB_JITTER, 3),
                                0, 1)),
    )


@dataclass
class WorldConfig:
    """What world to build.

    Args:
        garment: ``tshirt`` or ``shorts``.
        embodiment: ``robot`` (UR5 with the tool) or ``human`` (the tool alone, welded to a moving
            hand target, as held by the demonstrator).
        seed: seeds the randomisation.
        randomize: if False, the nominal world (navy garment, board square on the table).
        image_width, image_height: rendered size in pixels (the L515's native size is 640x480).
        timestep: physics step in seconds (cloth needs <= 5 ms).
        solver_iterations, solver_tolerance: CG solver budget (20 iterations keep a three-layer stack
            of folded cloth stable, 10 do not; see docs/benchmarks.md).
        cloth_spacing: garment mesh spacing in metres (3 cm: 244 T-shirt vertices; 2.5 cm stretches
            edges by up to 23% in a fold against 10% at 3 cm).
        cloth_radius: collision radius of each cloth vertex in metres (4 mm: at 3 mm, vertices of
            a three-layer stack slip through each other and the board).
        render_forearm: draw the demonstrator's forearm behind the tool.
        wrist_camera: mount an RGB-D camera ``wrist`` on the UR5's wrist (`WRIST_CAMERA_IN_TOOL0`), as
            the paper does to collect the descriptor's training views.
        variation: a generalisation condition on top of the seed's randomisation (`sim.variations`):
            none, viewpoint, colours, placement or table.
    """

    garment: str = "tshirt"
    embodiment: str = "robot"
    seed: int = 0
    randomize: bool = True
    image_width: int = 320
    image_height: int = 240
    timestep: float = 0.005
    solver_iterations: int = 20
    solver_tolerance: float = 1e-6
    cloth_spacing: float = 0.03
    cloth_radius: float = 0.004
    render_forearm: bool = True
    wrist_camera: bool = False
    variation: str = "none"

    def __post_init__(self):
        require_choice("garment", self.garment, GARMENTS)
        require_choice("embodiment", self.embodiment, EMBODIMENTS)
        require_choice("variation", self.variation, VARIATIONS)
        (w_lo, w_hi), (h_lo, h_hi) = IMAGE_WIDTH_RANGE, IMAGE_HEIGHT_RANGE
        if not (w_lo <= self.image_width <= w_hi and h_lo <= self.image_height <= h_hi):
            raise ValueError(f"image size {self.image_width}x{self.image_height} is outside "
                             f"{w_lo}..{w_hi} x {h_lo}..{h_hi}")
        if not (0 < self.timestep <= MAX_CLOTH_TIMESTEP_S):
            raise ValueError(f"timestep={self.timestep} s: "
                             f"cloth needs 0 < timestep <= {MAX_CLOTH_TIMESTEP_S}")
        require_at_least("WorldConfig", 1, solver_iterations=self.solver_iterations)
        require_positive("WorldConfig", solver_tolerance=self.solver_tolerance,
                         cloth_spacing=self.cloth_spacing, cloth_radius=self.cloth_radius)


class FoldWorld:
    """One compiled folding world: model, data, kinematics, cameras and handles into them."""

    def __init__(self, config: WorldConfig | None = None, board: BoardGeometry | None = None,
                 tool: ToolGeometry | None = None):
        self.config = config or WorldConfig()
        self.board = board or BoardGeometry()
        self.tool = tool or ToolGeometry()
        self.randomization = apply_variation(
            sample_randomization(self.config.seed, self.config.randomize, self.config.embodiment),
            self.config.variation, self.config.seed)
        r = self.randomization
        self.board_pose = Pose(
            [r.board_offset[0], r.board_offset[1], self.board.base_height + r.table_height],
            [np.cos(r.board_yaw / 2), 0.0, 0.0, np.sin(r.board_yaw / 2)],
        )
        # Where the board would lie unmoved: the robot's workspace (cameras, home) is laid out round it.
        self.nominal_board_pose = Pose([0.0, 0.0, self.board.base_height], [1.0, 0.0, 0.0, 0.0])
        self.robot_base_pose = ROBOT_BASE_IN_WORLD  # the UR5's base_link stands on the table
        self.garment_mesh = self._placed_garment()
        self.spec = self._build_spec()
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self._ids()
        self.kinematics = UR5Kinematics(self.tool.flange_pose().inverse(), self.robot_base_pose)
        self.home_pose = self.nominal_board_pose @ HOME_IN_BOARD
        self.home_q = self._solve_home()
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self.reset()

    # ------------------------------------------------------------------ building
    def _placed_garment(self) -> GarmentMesh:
        mesh = mesh_garment(self.config.garment, spacing=self.config.cloth_spacing)
        r = self.randomization
        R = axis_angle_matrix([0, 0, 1], r.garment_yaw)
        v = mesh.vertices @ R.T + np.array([r.garment_offset[0], r.garment_offset[1], 0.0])
        return GarmentMesh(mesh.name, v, mesh.triangles, mesh.outline)

    def _build_spec(self) -> mujoco.MjSpec:
        cfg, r = self.config, self.randomization
        spec = mujoco.MjSpec()
        spec.modelname = "lerobot_fold"
        spec.compiler.degree = False
        spec.option.timestep = cfg.timestep
        # Flex elasticity is refused by MuJoCo 4's implicit integrators; discrete is stable at 5 ms.
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE
        spec.option.solver = mujoco.mjtSolver.mjSOL_CG
        spec.option.iterations = cfg.solver_iterations
        spec.option.ls_iterations = cfg.solver_iterations
        spec.option.tolerance = cfg.solver_tolerance
        spec.visual.quality.shadowsize = 1024
        spec.visual.quality.offsamples = 0
        spec.visual.global_.offwidth = max(1280, cfg.image_width)
        spec.visual.global_.offheight = max(960, cfg.image_height)
        spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
        spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]

        wb = spec.worldbody
        wb.add_light(name="key", pos=[0.3, -0.3, 1.6], dir=[-0.2, 0.2, -1.0], castshadow=True,
                     diffuse=[0.6, 0.6, 0.6])
        wb.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.8, 0.8, 0.05],
                    pos=[0.0, -0.1, -0.05 + r.table_height], rgba=list(r.table_rgb) + [1.0], friction=[0.8, 0.005, 0.0001])
        add_board(spec, self.board, self.board_pose.position, r.board_yaw)

        garment = mujoco.MjSpec.from_string(
            garment_flexcomp_xml(self.garment_mesh, garment_rgb(r.colour) + (1.0,), radius=cfg.cloth_radius))
        spec.attach(garment, frame=wb.add_frame(pos=list(self.board_pose.position),
                                                quat=list(self.board_pose.quat)), prefix="cloth/")
        if cfg.embodiment == "robot":
            self._add_robot(spec)
        else:
            self._add_demonstrator_tool(spec)
        for placement in (ROBOT_CAMERA, DEMONSTRATOR_CAMERA):
            self._add_camera(spec, placement)
        return spec

    def _add_robot(self, spec: mujoco.MjSpec) -> None:
        arm = mujoco.MjSpec.from_file(str(ur5_urdf_path()))
        for g in arm.geoms:  # arm links do not collide (only the tool does)
            g.contype, g.conaffinity = 0, 0
            g.rgba = [0.62, 0.66, 0.7, 1.0]
        base = self.robot_base_pose
        frame = spec.worldbody.add_frame(pos=list(base.position), quat=list(base.quat))
        spec.attach(arm, frame=frame, prefix="ur5/")
        spec.worldbody.add_geom(name="ur5_pedestal", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.075, 0.005, 0],
                                pos=list(base.position + [0, 0, 0.005]), rgba=[0.3, 0.3, 0.3, 1],
                                contype=0, conaffinity=0)
        for name in JOINT_NAMES:
            j = spec.joint(f"ur5/{name}")
            j.armature = 0.1
            k = JOINT_NAMES.index(name)
            j.damping = [ARM_DAMPING[k], 0, 0]
            act = spec.add_actuator(name=f"act_{name}", target=f"ur5/{name}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=float(ARM_KP[k]))
            act.forcerange = [-float(ARM_TORQUE_LIMIT[k]), float(ARM_TORQUE_LIMIT[k])]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        for name in ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"):
            spec.body(f"ur5/{name}").gravcomp = 1.0
        add_tool(spec, spec.body("ur5/wrist_3_link"), self.tool, T_WRIST3_TOOL0 @ self.tool.flange_pose().inverse())
        if self.config.wrist_camera:
            mount = T_WRIST3_TOOL0 @ WRIST_CAMERA_IN_TOOL0
            R_mujoco = mount.rotation @ CV_FROM_MUJOCO
            spec.body("ur5/wrist_3_link").add_camera(name="wrist", pos=list(mount.position),
                                                     quat=list(quat_from_matrix(R_mujoco)), fovy=L515_FOVY_DEG)

    def _add_demonstrator_tool(self, spec: mujoco.MjSpec) -> None:
        home = self.nominal_board_pose @ HOME_IN_BOARD
        hand = spec.worldbody.add_body(name="demonstrator_hand", mocap=True, pos=list(home.position),
                                       quat=list(home.quat))
        if self.config.render_forearm:
            # A forearm continuing the strip past the cube: seen, never touched.
            d = self.tool.strip_direction
            start = self.tool.cube_pose().position + d * self.tool.cube_size * 0.4
            hand.add_geom(name="forearm", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                          fromto=list(start) + list(start + d * 0.3), size=[0.03, 0, 0],
                          rgba=[0.87, 0.68, 0.55, 1.0], contype=0, conaffinity=0, group=1)
        tool = spec.worldbody.add_body(name="tool", pos=list(home.position), quat=list(home.quat))
        tool.add_freejoint(name="tool_free")
        add_tool(spec, tool, self.tool, Pose(np.zeros(3), [1, 0, 0, 0]))
        weld = spec.add_equality(name="hand_grip", type=mujoco.mjtEq.mjEQ_WELD, name1="demonstrator_hand",
                                 name2="tool", objtype=mujoco.mjtObj.mjOBJ_BODY)
        weld.solref = [0.005, 1.0]
        # anchor (3), relative pose (pos 3, quat 4), torque scale: the tool sits exactly at the hand.
        weld.data = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0], dtype=float)

    def _add_camera(self, spec: mujoco.MjSpec, placement: CameraPlacement) -> None:
        # Mounted in the workspace (not on the board): a moved board moves in the image.
        jitter = np.asarray(self.randomization.camera_jitter.get(placement.name, (0, 0, 0)))
        eye = self.nominal_board_pose.transform(np.asarray(placement.eye) + jitter)
        target = self.nominal_board_pose.transform(np.asarray(placement.target))
        spec.worldbody.add_camera(name=placement.name, pos=list(eye), quat=list(look_at_quat(eye, target)),
                                  fovy=L515_FOVY_DEG)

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
            self.data.qpos[free:free + 3] = self.home_pose.position
            self.data.qpos[free + 3:free + 7] = self.home_pose.quat
            self.data.mocap_pos[self.hand_mocap] = self.home_pose.position
            self.data.mocap_quat[self.hand_mocap] = self.home_pose.quat
        self.plate_target = self.home_pose
        mujoco.mj_forward(self.model, self.data)

    def forward(self) -> None:
        """Recompute positions, cameras and contacts after ``model`` or ``data`` were edited (no time
        passes)."""
        mujoco.mj_forward(self.model, self.data)

    def step(self, n: int = 1) -> None:
        """Advance n physics steps; ``RuntimeError`` if MuJoCo flagged a diverged state (it resets silently)."""
        bad = [mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC]
        before = [int(self.data.warning[w].number) for w in bad]
        mujoco.mj_step(self.model, self.data, nstep=n)
        if any(int(self.data.warning[w].number) > b for w, b in zip(bad, before, strict=True)):
            raise RuntimeError(f"the simulation diverged (NaN or huge state at t = {self.data.time:.3f} s; MuJoCo "
                               "reset its state): reset the env")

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

    def in_base(self, pose: Pose) -> Pose:
        """A world-frame pose in the robot's base frame (actions, plate pose and calibration are given there)."""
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
        return self.data.flexvert_xpos[start:start + n].copy()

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
        return CameraIntrinsics.from_fovy(width or self.config.image_width, height or self.config.image_height)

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

    def render(self, camera: str, depth: bool = True, width: int | None = None,
               height: int | None = None) -> tuple[np.ndarray, np.ndarray | None]:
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
