"""The MuJoCo folding world: UR5, folding tool, hinged board, cloth garments, RGB-D cameras."""

from lerobot_fold.sim.gl import configure_gl

configure_gl()
