"""The folding tool in MuJoCo: plate, strip and the ArUco cube with its printed markers.

The tool's dimensions, frames and marker calibration are data in `lerobot_fold.geometry.tool`.
"""

from __future__ import annotations

import cv2
import mujoco
import numpy as np

from lerobot_fold.geometry.tool import ToolGeometry, plate_mesh_vertices
from lerobot_fold.geometry.transforms import Pose, quat_from_matrix


def marker_image(marker_id: int, pixels: int = 240, border_fraction: float = 0.1) -> np.ndarray:
    """A DICT_4X4_50 marker on a white margin, as an RGB uint8 image (pixels x pixels x 3).

    The black square covers ``1 - 2 * border_fraction`` of the image side.
    """
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    inner = int(round(pixels * (1 - 2 * border_fraction)))
    tag = cv2.aruco.generateImageMarker(dictionary, marker_id, inner)
    canvas = np.full((pixels, pixels), 255, np.uint8)
    off = (pixels - inner) // 2
    canvas[off : off + inner, off : off + inner] = tag
    return np.repeat(canvas[..., None], 3, axis=2)


def add_tool(
    spec, body, geom: ToolGeometry, pose_in_body: Pose, prefix: str = "tool", collide: bool = True
) -> None:
    """Add the tool's geoms, marker faces and plate site to ``body``.

    ``pose_in_body`` is the plate frame in ``body``'s frame. Marker textures are generated here with
    ``cv2.aruco`` and embedded in the model.
    """
    frame = body.add_frame(pos=list(pose_in_body.position), quat=list(pose_in_body.quat))
    mesh_name = f"{prefix}_plate_mesh"
    if spec.mesh(mesh_name) is None:
        spec.add_mesh(name=mesh_name, uservert=plate_mesh_vertices(geom).ravel().tolist())
    contact = dict(contype=1, conaffinity=1) if collide else dict(contype=0, conaffinity=0)
    grey = [0.35, 0.35, 0.38, 1.0]
    per_part = geom.mass / 3
    frame.add_geom(
        name=f"{prefix}_plate",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=mesh_name,
        rgba=[0.2, 0.55, 0.85, 1.0],
        mass=per_part,
        friction=[0.6, 0.005, 0.0001],
        **contact,
    )
    d = geom.strip_direction
    centre = geom.strip_start + d * geom.strip_length / 2
    strip_R = np.column_stack([np.cross([0, 1, 0], d), [0, 1, 0], d])
    frame.add_geom(
        name=f"{prefix}_strip",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[geom.strip_thickness / 2, geom.strip_width / 2, geom.strip_length / 2],
        pos=list(centre),
        quat=list(quat_from_matrix(strip_R)),
        rgba=grey,
        mass=per_part,
        **contact,
    )
    cube = geom.cube_pose()
    frame.add_geom(
        name=f"{prefix}_cube",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[geom.cube_size / 2] * 3,
        pos=list(cube.position),
        quat=list(cube.quat),
        rgba=[0.95, 0.95, 0.95, 1.0],
        mass=per_part,
        **contact,
    )
    margin = geom.marker_size / (1 - 2 * 0.1)  # printed square incl. white margin
    for marker_id, mpose in geom.marker_poses().items():
        tex_name = f"aruco_{marker_id}"
        if spec.texture(tex_name) is None:
            img = marker_image(marker_id)
            tex = spec.add_texture(
                name=tex_name,
                type=mujoco.mjtTexture.mjTEXTURE_2D,
                width=img.shape[1],
                height=img.shape[0],
                nchannel=3,
            )
            tex.data = np.ascontiguousarray(img).tobytes()
            mat = spec.add_material(name=f"{tex_name}_mat", rgba=[1, 1, 1, 1])
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex_name
        # A thin textured box proud of each face (a box texture would repeat on every face).
        frame.add_geom(
            name=f"{prefix}_marker_{marker_id}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[margin / 2, margin / 2, 0.0005],
            pos=list(mpose.position + mpose.rotation[:, 2] * 0.0005),
            quat=list(mpose.quat),
            material=f"{tex_name}_mat",
            contype=0,
            conaffinity=0,
            mass=0.001,
        )
    frame.add_site(name=f"{prefix}_plate_site", size=[0.005, 0.005, 0.005], rgba=[1, 0, 0, 0])
