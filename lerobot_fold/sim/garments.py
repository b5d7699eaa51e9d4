"""Garments as triangulated outlines for MuJoCo flex cloth.

Outlines are polygons in the board frame (metres), laid flat and centred on the middle panel with
the collar (T-shirt) or waistband (shorts) towards the back (+y). A garment is meshed by keeping the
cells of a square grid whose centre lies inside the outline, snapping the outer vertices onto the
outline, and splitting each cell into two triangles.

Sizes (child size, scaled to the board in `lerobot_fold.geometry.board`):
- T-shirt: body 0.36 m wide, 0.43 m from hem to shoulder; short sleeves to a 0.51 m span (the
  sleeve tips stay 2.5 cm inside the board: cloth draped over a free edge is drawn under the panel).
- Shorts: 0.40 m wide at the waist, 0.44 m at the hem, 0.36 m long, legs split 0.12 m up from
  the hem.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from matplotlib.path import Path

from lerobot_fold.geometry.tasks import GARMENTS
from lerobot_fold.utils.validation import require_choice

# Colours a garment may be given under randomisation (RGB in [0, 1]).
GARMENT_COLOURS = {
    "navy": (0.12, 0.18, 0.45),
    "red": (0.75, 0.12, 0.12),
    "green": (0.15, 0.5, 0.2),
    "mustard": (0.85, 0.65, 0.15),
    "purple": (0.45, 0.2, 0.55),
    "teal": (0.1, 0.5, 0.55),
}


def tshirt_outline() -> np.ndarray:
    """T-shirt outline (N x 2, metres, board frame), counter-clockwise."""
    return np.array(
        [
            [-0.18, -0.13],
            [0.18, -0.13],
            [0.18, 0.20],
            [0.255, 0.19],
            [0.255, 0.26],
            [0.17, 0.30],
            [0.06, 0.30],
            [0.0, 0.26],
            [-0.06, 0.30],
            [-0.17, 0.30],
            [-0.255, 0.26],
            [-0.255, 0.19],
            [-0.18, 0.20],
        ]
    )


def shorts_outline() -> np.ndarray:
    """Shorts outline (N x 2, metres, board frame), counter-clockwise."""
    return np.array(
        [
            [-0.22, -0.14],
            [-0.025, -0.14],
            [0.0, -0.02],
            [0.025, -0.14],
            [0.22, -0.14],
            [0.20, 0.22],
            [-0.20, 0.22],
        ]
    )


OUTLINES = {"tshirt": tshirt_outline, "shorts": shorts_outline}


@dataclass
class GarmentMesh:
    """A flat triangulated garment: vertices (V x 3, board frame, metres) and triangles (F x 3)."""

    name: str
    vertices: np.ndarray
    triangles: np.ndarray
    outline: np.ndarray = field(repr=False)

    @property
    def edges(self) -> np.ndarray:
        """Unique undirected mesh edges (E x 2)."""
        e = np.concatenate([self.triangles[:, [0, 1]], self.triangles[:, [1, 2]], self.triangles[:, [2, 0]]])
        return np.unique(np.sort(e, axis=1), axis=0)


def mesh_garment(name: str, spacing: float = 0.025, height: float = 0.004) -> GarmentMesh:
    """Triangulate garment ``name`` with grid ``spacing`` (metres), lying ``height`` above the board."""
    require_choice("garment", name, GARMENTS)
    outline = OUTLINES[name]()
    path = Path(outline)
    lo, hi = outline.min(0), outline.max(0)
    nx = int(np.ceil((hi[0] - lo[0]) / spacing))
    ny = int(np.ceil((hi[1] - lo[1]) / spacing))
    # Centre the grid on the outline's bounding box.
    origin = (lo + hi) / 2 - np.array([nx, ny]) * spacing / 2
    xs = origin[0] + spacing * np.arange(nx + 1)
    ys = origin[1] + spacing * np.arange(ny + 1)
    centres = np.stack(np.meshgrid(xs[:-1] + spacing / 2, ys[:-1] + spacing / 2, indexing="ij"), -1)
    inside = path.contains_points(centres.reshape(-1, 2)).reshape(nx, ny)

    index = -np.ones((nx + 1, ny + 1), dtype=int)
    triangles = []
    for i, j in zip(*np.nonzero(inside), strict=True):
        corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
        for c in corners:
            if index[c] < 0:
                index[c] = index.max() + 1
        a, b, c, d = (index[k] for k in corners)
        triangles += [(a, b, c), (a, c, d)] if (i + j) % 2 == 0 else [(a, b, d), (b, c, d)]
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1)
    used = index >= 0
    xy = np.zeros((index.max() + 1, 2))
    xy[index[used]] = grid[used]
    xy = _snap_to_outline(xy, outline, path)
    vertices = np.column_stack([xy, np.full(len(xy), height)])
    return GarmentMesh(name, vertices, np.asarray(triangles, dtype=int), outline)


def _snap_to_outline(xy: np.ndarray, outline: np.ndarray, path: Path) -> np.ndarray:
    """Move vertices that lie outside the outline onto its nearest boundary point."""
    out = ~path.contains_points(xy, radius=1e-9)
    if not out.any():
        return xy
    a, b = outline, np.roll(outline, -1, axis=0)
    p = xy[out][:, None, :]
    ab = (b - a)[None]
    s = np.clip(((p - a[None]) * ab).sum(-1) / (ab**2).sum(-1), 0.0, 1.0)
    proj = a[None] + s[..., None] * ab
    nearest = np.argmin(((proj - p) ** 2).sum(-1), axis=1)
    snapped = xy.copy()
    snapped[out] = proj[np.arange(len(nearest)), nearest]
    return snapped


def garment_flexcomp_xml(mesh: GarmentMesh, rgba, mass: float = 0.15, radius: float = 0.003) -> str:
    """MJCF for the garment as a ``flexcomp type="direct"`` cloth with self-collision.

    The elastic and contact constants are those found to fold whole at a 4-5 ms step (docs/world.md):
    Young 5e4 Pa, Poisson 0.2, 1 mm thick, friction 1.
    """
    points = " ".join(f"{v:.5f}" for v in mesh.vertices.ravel())
    elements = " ".join(str(i) for i in mesh.triangles.ravel())
    colour = " ".join(f"{c:.3f}" for c in rgba)
    return f"""<mujoco>
  <worldbody>
    <flexcomp name="garment" type="direct" dim="2" radius="{radius}" mass="{mass}" rgba="{colour}"
              point="{points}" element="{elements}">
      <elasticity young="5e4" poisson="0.2" thickness="1e-3" elastic2d="both" damping="1e-4"/>
      <contact condim="3" friction="1" selfcollide="auto" solref="0.01 1" solimp=".95 .99 .0001"/>
      <edge equality="false"/>
    </flexcomp>
  </worldbody>
</mujoco>"""
