"""Offscreen video of a trial, where an OpenGL backend exists.

``VideoRecorder`` is a run-loop hook: it renders a camera that follows the trunk at a
fixed frame rate of simulated time and writes an MP4 with imageio-ffmpeg.  If MuJoCo
cannot create an offscreen context, ``VideoRecorder.create`` returns ``None`` and a
one-line reason, and the run carries on without video.
"""

from __future__ import annotations

import os
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np

from stepstone.errors import check_range
from stepstone.sim.world import World


class VideoRecorder:
    """Renders ``world`` every 1/fps seconds of simulated time; ``close()`` writes the file."""

    def __init__(self, world: World, renderer: mujoco.Renderer, path: Path, fps: float) -> None:
        self.world = world
        self.path = path
        self.fps = fps
        self._renderer = renderer
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.distance = 1.6
        self._camera.elevation = -20.0
        self._camera.azimuth = 120.0
        self._frames: list[np.ndarray] = []
        self._next_t = world.t_s

    @classmethod
    def create(
        cls, world: World, path: str | Path, fps: float = 30.0, size: tuple[int, int] = (768, 432)
    ) -> tuple[VideoRecorder | None, str]:
        """A recorder, or ``(None, reason)`` if no OpenGL backend is available."""
        check_range("fps", fps, 1.0, 240.0)
        width, height = size
        try:
            renderer = mujoco.Renderer(world.model, height=height, width=width)
        except Exception as exc:  # MuJoCo raises several types when no GL context exists
            backend = os.environ.get("MUJOCO_GL", "unset")
            return None, f"no OpenGL backend (MUJOCO_GL={backend}): {type(exc).__name__}: {exc}"
        return cls(world, renderer, Path(path), fps), ""

    def __call__(self, world: World) -> None:
        if world.t_s + 1e-9 < self._next_t:
            return
        self._next_t += 1.0 / self.fps
        self._camera.lookat[:] = world.data.qpos[0:3]
        self._renderer.update_scene(world.data, self._camera)
        self._frames.append(self._renderer.render().copy())

    @property
    def n_frames(self) -> int:
        return len(self._frames)

    def close(self) -> Path | None:
        """Write the MP4 (if any frames were rendered) and free the renderer."""
        self._renderer.close()
        if not self._frames:
            return None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with imageio.get_writer(self.path, fps=self.fps, codec="libx264", quality=7) as writer:
            for frame in self._frames:
                writer.append_data(frame)  # type: ignore[attr-defined]  # legacy-plugin API
        self._frames = []
        return self.path
