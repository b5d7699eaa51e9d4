"""The simulator's projected motion field: a known rigid motion of the tool, and a still scene."""

import mujoco
import numpy as np

from lerobot_fold.geometry.camera import project
from lerobot_fold.sim.ground_truth import OBJ_GEOM, MotionFieldProbe, render_segmentation
from lerobot_fold.sim.world import FoldWorld, WorldConfig


def test_translated_tool_moves_by_its_projection():
    world = FoldWorld(WorldConfig(seed=48, embodiment="human"))
    world.step(50)
    m, d = world.model, world.data
    adr = m.jnt_qposadr[m.joint("tool_free").id]
    d.qpos[adr : adr + 3] = world.board_pose.transform([0.0, 0.15, 0.2])  # into the camera's view
    mujoco.mj_forward(m, d)
    objid, objtype = render_segmentation(world, "demonstrator", 320, 240)  # what frame 0 shows
    probe = MotionFieldProbe(world, "demonstrator", 320, 240)
    probe.before()
    # Move the demonstrator's tool 2 cm along x by its free joint, nothing else.
    plate0 = world.plate_pose().position
    d.qpos[adr] += 0.02
    mujoco.mj_forward(m, d)
    frame = probe.after()
    K, T = world.intrinsics(320, 240), world.extrinsics("demonstrator")
    expected = project(plate0 + [0.02, 0, 0], K, T) - project(plate0, K, T)
    tool_body = m.body("tool").id
    tool_geoms = np.nonzero(m.body_rootid[m.geom_bodyid] == m.body_rootid[tool_body])[0]
    on_tool = (objtype == OBJ_GEOM) & np.isin(objid, tool_geoms)
    assert on_tool.sum() > 50
    # A translation moves every tool point by 2 cm, and their image motion is near the plate's.
    assert np.allclose(frame.motion_m[on_tool], 0.02, atol=1e-6)
    assert np.linalg.norm(np.median(frame.flow[on_tool], axis=0) - expected) < 0.25 * np.linalg.norm(expected)
    assert frame.moving[on_tool].all()
    # The board did not move.
    board = (objtype == OBJ_GEOM) & np.isin(objid, [m.geom("board_middle").id])
    assert board.sum() > 100 and np.abs(frame.flow[board]).max() < 1e-6
    world.close()


def test_still_scene_has_zero_motion():
    world = FoldWorld(WorldConfig(seed=49, embodiment="human", randomize=False))
    world.step(300)
    probe = MotionFieldProbe(world, "demonstrator", 160, 120, min_motion_m=0.002)
    probe.before()
    world.step(1)
    frame = probe.after()
    assert frame.moving.sum() == 0 and np.abs(frame.flow).max() < 0.2
    world.close()
