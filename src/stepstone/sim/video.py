"""Offscreen video of a trial, where an OpenGL backend exists.

``VideoRecorder`` is a run-loop hook: it renders a camera that follows the trunk at a
fixed frame rate of simulated time and streams each frame to an imageio-ffmpeg MP4
writer as it is rendered (no frame is kept: memory does not grow with the duration).
The writer writes a temporary file beside the final one (``.video.partial.mp4``);
:meth:`VideoRecorder.close` finishes it and renames it to its final name, while
:meth:`VideoRecorder.abort` (an error, a second Ctrl-C) deletes it: a video file is
complete or absent, never a truncated one.  If MuJoCo cannot create an offscreen
context, ``VideoRecorder.create`` returns ``None`` and a one-line reason, and the run
carries on without video.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import imageio.v2 as imageio
import mujoco
import numpy as np

from stepstone.errors import ConfigError, check_fields, check_int, check_range
from stepstone.sim.files import os_error, partial_path, remove_quietly
from stepstone.sim.world import World


@dataclass(frozen=True)
class VideoConfig:
    """fps: frames per simulated second, [1, 240]; width, height: pixels, [16, 4096]
    (even: H.264 needs it); quality: imageio-ffmpeg's 0-10 scale."""

    fps: float = 30.0
    width: int = 768
    height: int = 432
    quality: float = 7.0

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("fps", self.fps, 1.0, 240.0)
        for name in ("width", "height"):
            if check_int(name, getattr(self, name), 16, 4096) % 2:
                raise ConfigError(f"{name}={getattr(self, name)!r} must be even (H.264)")
        check_range("quality", self.quality, 0.0, 10.0)


class FrameWriter(Protocol):
    """What the recorder streams frames to (imageio's legacy writer)."""

    def append_data(self, frame: np.ndarray) -> None: ...

    def close(self) -> None: ...


class Renderer(Protocol):
    """What the recorder renders with (``mujoco.Renderer``)."""

    def update_scene(self, data: mujoco.MjData, camera: Any) -> None: ...

    def render(self) -> np.ndarray: ...

    def close(self) -> None: ...


def _ffmpeg_writer(path: Path, config: VideoConfig) -> FrameWriter:
    writer: FrameWriter = imageio.get_writer(
        path, format="FFMPEG", fps=config.fps, codec="libx264", quality=config.quality
    )
    return writer


class VideoRecorder:
    """Renders ``world`` every 1/fps seconds of simulated time and streams the frames to
    ``path``'s temporary file; ``close()`` finishes it (module docstring)."""

    def __init__(
        self,
        world: World,
        renderer: Renderer,
        path: Path,
        config: VideoConfig | None = None,
        open_writer: Any = _ffmpeg_writer,
    ) -> None:
        self.world = world
        self.path = Path(path)
        self.config = config or VideoConfig()
        self.fps = self.config.fps
        self._renderer = renderer
        self._open_writer = open_writer
        self._writer: FrameWriter | None = None
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.distance = 1.6
        self._camera.elevation = -20.0
        self._camera.azimuth = 120.0
        self._n_frames = 0
        self._next_t = world.t_s

    @classmethod
    def create(
        cls,
        world: World,
        path: str | Path,
        fps: float = 30.0,
        size: tuple[int, int] = (768, 432),
        config: VideoConfig | None = None,
    ) -> tuple[VideoRecorder | None, str]:
        """A recorder, or ``(None, reason)`` if no OpenGL backend is available.
        ``config`` (else ``fps`` and ``size`` = (width, height)) sets the frames."""
        if config is None:
            check_range("fps", fps, 1.0, 240.0)
            if not isinstance(size, tuple | list) or len(size) != 2:
                raise ConfigError(f"size={size!r} must be (width, height)")
            config = VideoConfig(fps=fps, width=size[0], height=size[1])
        try:
            renderer = mujoco.Renderer(world.model, height=config.height, width=config.width)
        except Exception as exc:  # MuJoCo raises several types when no GL context exists
            backend = os.environ.get("MUJOCO_GL", "unset")
            return None, f"no OpenGL backend (MUJOCO_GL={backend}): {type(exc).__name__}: {exc}"
        return cls(world, renderer, Path(path), config), ""

    @property
    def partial_path(self) -> Path:
        """Where the frames go until :meth:`close` renames the file to ``path``."""
        return partial_path(self.path)

    def __call__(self, world: World) -> None:
        if world.t_s + 1e-9 < self._next_t:
            return
        self._next_t += 1.0 / self.fps
        self._camera.lookat[:] = world.data.qpos[0:3]
        self._renderer.update_scene(world.data, self._camera)
        frame = self._renderer.render()
        if self._writer is None:
            try:
                self._writer = self._open_writer(self.partial_path, self.config)
            except OSError as exc:
                raise os_error(self.path, exc) from exc
        assert self._writer is not None
        self._writer.append_data(frame)
        self._n_frames += 1

    @property
    def n_frames(self) -> int:
        """Frames rendered and handed to the encoder so far."""
        return self._n_frames

    @property
    def frames_held(self) -> int:
        """Frames the recorder itself keeps in memory: none (each is streamed)."""
        return 0

    def close(self) -> Path | None:
        """Finish the MP4 and rename it to ``path`` (None if no frame was rendered); free
        the renderer.  An encoder failure deletes the temporary file and raises."""
        self._renderer.close()
        writer, self._writer = self._writer, None
        if writer is None:
            return None
        try:
            writer.close()
            os.replace(self.partial_path, self.path)
        except OSError as exc:
            remove_quietly(self.partial_path)
            raise os_error(self.path, exc) from exc
        except BaseException:
            remove_quietly(self.partial_path)
            raise
        return self.path

    def abort(self) -> None:
        """Stop recording and delete the unfinished file (nothing is left at ``path``)."""
        self._renderer.close()
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.close()
            except Exception:  # the file is deleted anyway
                pass
        remove_quietly(self.partial_path)
