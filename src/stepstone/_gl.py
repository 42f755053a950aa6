"""Choosing MuJoCo's offscreen OpenGL backend before ``mujoco`` is imported.

MuJoCo reads ``MUJOCO_GL`` once, at import.  If the user has not set it, pick EGL
when its library is present (GPU or Mesa), else OSMesa (CPU), else leave it unset
(then rendering reports that no backend exists and runs carry on without video).
"""

from __future__ import annotations

import ctypes.util
import os
import sys


def select_default_backend() -> str | None:
    """Set ``MUJOCO_GL`` if it is unset and mujoco is not imported yet; return the value."""
    if "MUJOCO_GL" in os.environ or "mujoco" in sys.modules:
        return os.environ.get("MUJOCO_GL")
    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(lib):
            os.environ["MUJOCO_GL"] = backend
            return backend
    return None
