"""Choose MuJoCo's off-screen OpenGL backend before `mujoco` is imported.

MuJoCo reads ``MUJOCO_GL`` when it is imported. On a machine without a display we pick EGL (Mesa
``libEGL``) when it is present, else OSMesa, and fail with the Debian packages to install otherwise.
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


def configure_gl() -> str:
    """Set ``MUJOCO_GL`` (unless the user set it) and return the backend in force.

    Raises:
        RuntimeError: no display and neither EGL nor OSMesa can be loaded; the message names the
            Debian packages that provide them.
    """
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen
    if "mujoco" in sys.modules:
        # Too late to choose: mujoco already picked its backend at import.
        return os.environ.get("MUJOCO_GL", "")
    if os.environ.get("DISPLAY"):
        return "glfw"
    backends = available_backends()
    if not backends:
        raise RuntimeError(
            "No off-screen OpenGL for MuJoCo rendering: neither libEGL nor libOSMesa was found. "
            f"Install one of them, e.g. `apt-get install {_DEBIAN_PACKAGES['egl']}` (EGL) or "
            f"`apt-get install {_DEBIAN_PACKAGES['osmesa']}` (OSMesa), or set MUJOCO_GL yourself."
        )
    os.environ["MUJOCO_GL"] = backends[0]
    # PyOpenGL reads its own variable; keep the two in step.
    os.environ.setdefault("PYOPENGL_PLATFORM", backends[0])
    return backends[0]
