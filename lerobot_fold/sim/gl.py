"""Choose MuJoCo's off-screen OpenGL backend before `mujoco` is imported.

MuJoCo reads ``MUJOCO_GL`` when it is imported, and every module that imports MuJoCo lives in
`lerobot_fold.sim`, whose ``__init__`` calls `configure_gl`. On a machine without a display we pick EGL
(Mesa ``libEGL``) when it is present, else OSMesa. With neither, nothing is set and the simulator
still loads (physics runs, nothing renders): `rendering_help` says what to install, and the world's
renderer raises with it when a frame is asked for. Where mujoco was imported first (torchrl and
lerobot import it), the off-screen context class is bound to it late (`_bind_late`).
"""

from __future__ import annotations

import ctypes.util
import os
import sys

_BACKEND_LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}
_DEBIAN_PACKAGES = {
    "egl": "libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1",
    "osmesa": "libosmesa6",
}


def available_backends() -> list[str]:
    """Off-screen backends whose shared library the dynamic loader can find, preferred first."""
    return [name for name, lib in _BACKEND_LIBRARIES.items() if ctypes.util.find_library(lib)]


def rendering_help() -> str:
    """What to install or set so that MuJoCo can render off-screen."""
    return (
        f"install EGL (`apt-get install {_DEBIAN_PACKAGES['egl']}`, then MUJOCO_GL=egl) or OSMesa "
        f"(`apt-get install {_DEBIAN_PACKAGES['osmesa']}`, then MUJOCO_GL=osmesa), or run with a display"
    )


def configure_gl() -> str:
    """Set ``MUJOCO_GL`` (unless the user set it) and return the backend in force ("" for none).

    Never raises: a machine without EGL or OSMesa gets no backend, and rendering fails later with
    `rendering_help`.
    """
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen
    if "mujoco" in sys.modules:
        # mujoco picked its context class at import (torchrl and lerobot import it before us)
        return _bind_late()
    if os.environ.get("DISPLAY"):
        return "glfw"
    backends = available_backends()
    if not backends:
        return ""
    os.environ["MUJOCO_GL"] = backends[0]
    # PyOpenGL reads its own variable; keep the two in step.
    os.environ.setdefault("PYOPENGL_PLATFORM", backends[0])
    return backends[0]


def _bind_late() -> str:
    """Give an already imported mujoco the off-screen context it would have picked with ``MUJOCO_GL``
    set: its renderer reads ``gl_context.GLContext`` when it is created. Only while PyOpenGL has not
    chosen its platform yet, and without a display; returns the backend ("" when none could be bound)."""
    if os.environ.get("DISPLAY") or "OpenGL" in sys.modules:
        return ""
    gl_context = sys.modules.get("mujoco.rendering.classic.gl_context") or sys.modules.get(
        "mujoco.gl_context"
    )
    backends = available_backends()
    if gl_context is None or not backends:
        return ""
    os.environ["MUJOCO_GL"] = backends[0]
    os.environ.setdefault("PYOPENGL_PLATFORM", backends[0])
    if backends[0] == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    gl_context.GLContext = GLContext
    return backends[0]
