"""The paper's folding end-effector: sloped circular plate, connecting strip, ArUco cube.

Plate frame P (the end-effector vertex of the graph): origin at the centre of the plate disc,
z along the plate normal on the strip side, x towards the sloped leading edge that slides under a
panel. The strip leaves the plate's rear edge backwards and upwards (``strip_elevation`` above the
plate plane), so the whole tool stays outside a panel's sweep while it pushes the panel over. The
cube at the strip's end carries DICT_4X4_50 markers on its four sides; the UR5 flange (``tool0``)
is bolted to the cube's far face, its z axis pointing down the strip towards the plate.

Lengths in metres, angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from lerobot_fold.transforms import Pose, quat_from_matrix


@dataclass(frozen=True)
class ToolGeometry:
    plate_radius: float = 0.04
    plate_thickness: float = 0.008
    slope_start: float = 0.012  # distance from the centre at which the leading-edge slope starts
    slope_angle: float = np.deg2rad(25.0)
    strip_length: float = 0.12
    strip_width: float = 0.025
    strip_thickness: float = 0.006
    strip_elevation: float = np.deg2rad(50.0)
    cube_size: float = 0.06
    marker_size: float = 0.048  # black square side, metres
    marker_ids: tuple[int, int, int, int] = (0, 1, 2, 3)  # on the cube's +x, +y, -x, -y faces
    mass: float = 0.35

    @property
    def strip_direction(self) -> np.ndarray:
        """Unit vector in the plate frame from the plate's rear edge along the strip."""
        b = self.strip_elevation
        return np.array([-np.cos(b), 0.0, np.sin(b)])

    @property
    def strip_start(self) -> np.ndarray:
        return np.array([-self.plate_radius, 0.0, self.plate_thickness / 2])

    def cube_pose(self) -> Pose:
        """Pose of the cube frame C in the plate frame: z_C along the strip, x_C along -y_P x z_C."""
        z = self.strip_direction
        y = np.array([0.0, 1.0, 0.0])
        x = np.cross(y, z)
        centre = self.strip_start + z * (self.strip_length + self.cube_size / 2)
        return Pose(centre, quat_from_matrix(np.column_stack([x, y, z])))

    def flange_pose(self) -> Pose:
        """Pose of the UR5 ``tool0`` flange in the plate frame (its z axis points down the strip)."""
        c = self.cube_pose()
        R = c.rotation
        # tool0 z points from the flange towards the plate: -z_C; keep x_tool0 = x_C.
        R_flange = np.column_stack([R[:, 0], -R[:, 1], -R[:, 2]])
        return Pose(c.position + R[:, 2] * self.cube_size / 2, quat_from_matrix(R_flange))

    def marker_poses(self) -> dict[int, Pose]:
        """Calibration: pose of each marker's frame in the plate frame.

        Marker frame as OpenCV's ArUco: origin at the marker centre, z out of the face, x to the
        right and y up in the printed image (corner 0 top-left).
        """
        cube = self.cube_pose()
        Rc = cube.rotation
        poses = {}
        for k, marker_id in enumerate(self.marker_ids):
            yaw = k * np.pi / 2  # faces +x, +y, -x, -y of the cube
            normal = Rc @ np.array([np.cos(yaw), np.sin(yaw), 0.0])
            up = Rc[:, 2]  # printed "up" points along the strip, away from the plate
            right = np.cross(up, normal)
            R = np.column_stack([right, up, normal])
            poses[marker_id] = Pose(cube.position + normal * self.cube_size / 2, quat_from_matrix(R))
        return poses


def marker_image(marker_id: int, pixels: int = 240, border_fraction: float = 0.1) -> np.ndarray:
    """A DICT_4X4_50 marker on a white margin, as an RGB uint8 image (pixels x pixels x 3).

    The black square covers ``1 - 2 * border_fraction`` of the image side.
    """
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    inner = int(round(pixels * (1 - 2 * border_fraction)))
    tag = cv2.aruco.generateImageMarker(dictionary, marker_id, inner)
    canvas = np.full((pixels, pixels), 255, np.uint8)
    off = (pixels - inner) // 2
    canvas[off:off + inner, off:off + inner] = tag
    return np.repeat(canvas[..., None], 3, axis=2)


def plate_mesh_vertices(geom: ToolGeometry, segments: int = 32) -> np.ndarray:
    """Vertices of the plate's convex hull: a disc whose top surface slopes down at the front."""
    a = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    x, y = geom.plate_radius * np.cos(a), geom.plate_radius * np.sin(a)
    h = geom.plate_thickness / 2
    top = h - np.clip(x - geom.slope_start, 0, None) * np.tan(geom.slope_angle)
    top = np.maximum(top, -h + 0.0015)
    return np.concatenate([np.column_stack([x, y, np.full_like(x, -h)]), np.column_stack([x, y, top])])


def add_tool(spec, body, geom: ToolGeometry, pose_in_body: Pose, prefix: str = "tool",
             collide: bool = True) -> None:
    """Add the tool's geoms, marker faces and plate site to ``body``.

    ``pose_in_body`` is the plate frame in ``body``'s frame. Marker textures are generated here with
    ``cv2.aruco`` and embedded in the model.
    """
    import mujoco

    frame = body.add_frame(pos=list(pose_in_body.position), quat=list(pose_in_body.quat))
    mesh_name = f"{prefix}_plate_mesh"
    if spec.mesh(mesh_name) is None:
        spec.add_mesh(name=mesh_name, uservert=plate_mesh_vertices(geom).ravel().tolist())
    contact = dict(contype=1, conaffinity=1) if collide else dict(contype=0, conaffinity=0)
    grey = [0.35, 0.35, 0.38, 1.0]
    per_part = geom.mass / 3
    frame.add_geom(name=f"{prefix}_plate", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name,
                   rgba=[0.2, 0.55, 0.85, 1.0], mass=per_part, friction=[0.6, 0.005, 0.0001], **contact)
    d = geom.strip_direction
    centre = geom.strip_start + d * geom.strip_length / 2
    strip_R = np.column_stack([np.cross([0, 1, 0], d), [0, 1, 0], d])
    frame.add_geom(name=f"{prefix}_strip", type=mujoco.mjtGeom.mjGEOM_BOX,
                   size=[geom.strip_thickness / 2, geom.strip_width / 2, geom.strip_length / 2],
                   pos=list(centre), quat=list(quat_from_matrix(strip_R)), rgba=grey,
                   mass=per_part, **contact)
    cube = geom.cube_pose()
    frame.add_geom(name=f"{prefix}_cube", type=mujoco.mjtGeom.mjGEOM_BOX, size=[geom.cube_size / 2] * 3,
                   pos=list(cube.position), quat=list(cube.quat), rgba=[0.95, 0.95, 0.95, 1.0],
                   mass=per_part, **contact)
    margin = geom.marker_size / (1 - 2 * 0.1)  # printed square incl. white margin
    for marker_id, mpose in geom.marker_poses().items():
        tex_name = f"aruco_{marker_id}"
        if spec.texture(tex_name) is None:
            img = marker_image(marker_id)
            tex = spec.add_texture(name=tex_name, type=mujoco.mjtTexture.mjTEXTURE_2D,
                                   width=img.shape[1], height=img.shape[0], nchannel=3)
            tex.data = np.ascontiguousarray(img).tobytes()
            mat = spec.add_material(name=f"{tex_name}_mat", rgba=[1, 1, 1, 1])
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex_name
        # A thin textured box proud of each face (a box texture would repeat on every face).
        frame.add_geom(name=f"{prefix}_marker_{marker_id}", type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=[margin / 2, margin / 2, 0.0005],
                       pos=list(mpose.position + mpose.rotation[:, 2] * 0.0005), quat=list(mpose.quat),
                       material=f"{tex_name}_mat", contype=0, conaffinity=0, mass=0.001)
    frame.add_site(name=f"{prefix}_plate_site", size=[0.005, 0.005, 0.005], rgba=[1, 0, 0, 0])
