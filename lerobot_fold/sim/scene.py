"""The folding world's MuJoCo model, assembled with the model-editing API (`mujoco.MjSpec`): table, board,
garment, the UR5 with the tool (or the demonstrator's hand-held tool) and the cameras, placed as one
seed's `Randomization` says."""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_fold.geometry.board import BoardGeometry
from lerobot_fold.geometry.camera import L515_FOVY_DEG
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, quat_from_matrix
from lerobot_fold.geometry.ur5 import JOINT_NAMES, T_WRIST3_TOOL0, ur5_urdf_path
from lerobot_fold.sim.board import add_board
from lerobot_fold.sim.cameras import (
    CV_FROM_MUJOCO,
    DEMONSTRATOR_CAMERA,
    ROBOT_CAMERA,
    CameraPlacement,
    look_at_quat,
)
from lerobot_fold.sim.garments import GarmentMesh, garment_flexcomp_xml, mesh_garment
from lerobot_fold.sim.tool import add_tool
from lerobot_fold.sim.variations import garment_rgb
from lerobot_fold.sim.world_config import HOME_IN_BOARD, Randomization, WorldConfig

ARM_KP = np.array([3000.0, 3000.0, 3000.0, 800.0, 800.0, 800.0])  # N m / rad
ARM_DAMPING = np.array([30.0, 30.0, 20.0, 6.0, 6.0, 6.0])  # N m s / rad
# N m, each actuator's force range is ±this
ARM_TORQUE_LIMIT = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
# The wrist camera (OpenCV frame) in the flange frame: 13 cm beside the flange, looking along the
# flange's z (where the tool points), so the tool stays at the edge of its view.
WRIST_CAMERA_IN_TOOL0 = Pose([0.0, -0.13, 0.02], [1.0, 0.0, 0.0, 0.0])


def placed_garment(garment: str, spacing: float, r: Randomization) -> GarmentMesh:
    """The garment's mesh on the board (board frame), turned and moved as ``r`` says."""
    mesh = mesh_garment(garment, spacing=spacing)
    R = axis_angle_matrix([0, 0, 1], r.garment_yaw)
    v = mesh.vertices @ R.T + np.array([r.garment_offset[0], r.garment_offset[1], 0.0])
    return GarmentMesh(mesh.name, v, mesh.triangles, mesh.outline)


def build_spec(
    cfg: WorldConfig,
    r: Randomization,
    board: BoardGeometry,
    tool: ToolGeometry,
    *,
    board_pose: Pose,
    nominal_board_pose: Pose,
    robot_base_pose: Pose,
    garment_mesh: GarmentMesh,
) -> mujoco.MjSpec:
    """The world's model: the board at ``board_pose``, ``garment_mesh`` on it, the cameras and the
    demonstrator's home laid out round ``nominal_board_pose``, the UR5's base at ``robot_base_pose``."""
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
    wb.add_light(
        name="key", pos=[0.3, -0.3, 1.6], dir=[-0.2, 0.2, -1.0], castshadow=True, diffuse=[0.6, 0.6, 0.6]
    )
    wb.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.8, 0.8, 0.05],
        pos=[0.0, -0.1, -0.05 + r.table_height],
        rgba=list(r.table_rgb) + [1.0],
        friction=[0.8, 0.005, 0.0001],
    )
    add_board(spec, board, board_pose.position, r.board_yaw)

    garment = mujoco.MjSpec.from_string(
        garment_flexcomp_xml(garment_mesh, garment_rgb(r.colour) + (1.0,), radius=cfg.cloth_radius)
    )
    spec.attach(
        garment,
        frame=wb.add_frame(pos=list(board_pose.position), quat=list(board_pose.quat)),
        prefix="cloth/",
    )
    if cfg.embodiment == "robot":
        _add_robot(spec, tool, robot_base_pose, cfg.wrist_camera)
    else:
        _add_demonstrator_tool(spec, tool, nominal_board_pose @ HOME_IN_BOARD, cfg.render_forearm)
    for placement in (ROBOT_CAMERA, DEMONSTRATOR_CAMERA):
        jitter = np.asarray(r.camera_jitter.get(placement.name, (0, 0, 0)))
        _add_camera(spec, placement, jitter, nominal_board_pose)
    return spec


def _add_robot(spec: mujoco.MjSpec, tool: ToolGeometry, base: Pose, wrist_camera: bool) -> None:
    arm = mujoco.MjSpec.from_file(str(ur5_urdf_path()))
    for g in arm.geoms:  # arm links do not collide (only the tool does)
        g.contype, g.conaffinity = 0, 0
        g.rgba = [0.62, 0.66, 0.7, 1.0]
    frame = spec.worldbody.add_frame(pos=list(base.position), quat=list(base.quat))
    spec.attach(arm, frame=frame, prefix="ur5/")
    spec.worldbody.add_geom(
        name="ur5_pedestal",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.075, 0.005, 0],
        pos=list(base.position + [0, 0, 0.005]),
        rgba=[0.3, 0.3, 0.3, 1],
        contype=0,
        conaffinity=0,
    )
    for name in JOINT_NAMES:
        j = spec.joint(f"ur5/{name}")
        j.armature = 0.1
        k = JOINT_NAMES.index(name)
        j.damping = [ARM_DAMPING[k], 0, 0]
        act = spec.add_actuator(name=f"act_{name}", target=f"ur5/{name}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=float(ARM_KP[k]))
        act.forcerange = [-float(ARM_TORQUE_LIMIT[k]), float(ARM_TORQUE_LIMIT[k])]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for name in (
        "shoulder_link",
        "upper_arm_link",
        "forearm_link",
        "wrist_1_link",
        "wrist_2_link",
        "wrist_3_link",
    ):
        spec.body(f"ur5/{name}").gravcomp = 1.0
    add_tool(spec, spec.body("ur5/wrist_3_link"), tool, T_WRIST3_TOOL0 @ tool.flange_pose().inverse())
    if wrist_camera:
        mount = T_WRIST3_TOOL0 @ WRIST_CAMERA_IN_TOOL0
        R_mujoco = mount.rotation @ CV_FROM_MUJOCO
        spec.body("ur5/wrist_3_link").add_camera(
            name="wrist", pos=list(mount.position), quat=list(quat_from_matrix(R_mujoco)), fovy=L515_FOVY_DEG
        )


def _add_demonstrator_tool(spec: mujoco.MjSpec, tool: ToolGeometry, home: Pose, render_forearm: bool) -> None:
    hand = spec.worldbody.add_body(
        name="demonstrator_hand", mocap=True, pos=list(home.position), quat=list(home.quat)
    )
    if render_forearm:
        # A forearm continuing the strip past the cube: seen, never touched.
        d = tool.strip_direction
        start = tool.cube_pose().position + d * tool.cube_size * 0.4
        hand.add_geom(
            name="forearm",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=list(start) + list(start + d * 0.3),
            size=[0.03, 0, 0],
            rgba=[0.87, 0.68, 0.55, 1.0],
            contype=0,
            conaffinity=0,
            group=1,
        )
    body = spec.worldbody.add_body(name="tool", pos=list(home.position), quat=list(home.quat))
    body.add_freejoint(name="tool_free")
    add_tool(spec, body, tool, Pose(np.zeros(3), [1, 0, 0, 0]))
    weld = spec.add_equality(
        name="hand_grip",
        type=mujoco.mjtEq.mjEQ_WELD,
        name1="demonstrator_hand",
        name2="tool",
        objtype=mujoco.mjtObj.mjOBJ_BODY,
    )
    weld.solref = [0.005, 1.0]
    # anchor (3), relative pose (pos 3, quat 4), torque scale: the tool sits exactly at the hand.
    weld.data = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0], dtype=float)


def _add_camera(
    spec: mujoco.MjSpec, placement: CameraPlacement, jitter: np.ndarray, nominal_board_pose: Pose
) -> None:
    # Mounted in the workspace (not on the board): a moved board moves in the image.
    eye = nominal_board_pose.transform(np.asarray(placement.eye) + jitter)
    target = nominal_board_pose.transform(np.asarray(placement.target))
    spec.worldbody.add_camera(
        name=placement.name, pos=list(eye), quat=list(look_at_quat(eye, target)), fovy=L515_FOVY_DEG
    )
