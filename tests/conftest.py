"""Shared test set-up.

* Import stepstone before anything imports mujoco, so it can pick the OpenGL backend.
* One BLAS thread: the tests do many small matrix operations, which multi-threaded
  OpenBLAS makes 2-100x slower on a loaded 2-core machine.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import stepstone  # noqa: F401
