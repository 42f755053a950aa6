"""Import stepstone before anything imports mujoco, so it can pick the OpenGL backend."""

import stepstone  # noqa: F401
