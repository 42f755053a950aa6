"""The video recorder streams its frames, and result files are written atomically
(issue 14 part 2, items 3 and 6).

Before: the recorder kept every frame in memory until ``close()`` (~30 MB per simulated
second) and an interrupted recording left a 48-byte ``video.mp4``; ``log.npz`` was
written in place, so an interrupt left a truncated one.
"""

from __future__ import annotations

import gc
import json
import time
import tracemalloc
from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import mujoco
import numpy as np
import pytest

from stepstone.errors import ConfigError, OutputError
from stepstone.sim import log as sim_log
from stepstone.sim.files import is_partial, partial_path, write_atomic, write_text_atomic
from stepstone.sim.log import TrialLog, load_log
from stepstone.sim.video import VideoConfig, VideoRecorder
from stepstone.sim.world import World
from stepstone.terrain import TerrainConfig, make_terrain

FRAME = (64, 96, 3)


class FakeRenderer:
    """Stands in for mujoco.Renderer (no OpenGL needed): a fresh frame per render."""

    def __init__(self) -> None:
        self.closed = False
        self._k = 0

    def update_scene(self, data: mujoco.MjData, camera: Any) -> None:
        self._k += 1

    def render(self) -> np.ndarray:
        return np.full(FRAME, self._k % 255, dtype=np.uint8)

    def close(self) -> None:
        self.closed = True


class CountingWriter:
    def __init__(self, path: Path, config: VideoConfig) -> None:
        self.path, self.frames, self.closed = path, 0, False
        path.write_bytes(b"partial")

    def append_data(self, frame: np.ndarray) -> None:
        self.frames += 1

    def close(self) -> None:
        self.closed = True


@pytest.fixture(scope="module")
def world() -> World:
    return World(make_terrain(TerrainConfig(kind="flat")))


def _record(world: World, recorder: VideoRecorder, seconds: float) -> None:
    world.reset()
    recorder._next_t = world.t_s  # the recorder follows the world's clock
    for _ in range(round(seconds / 0.002)):
        world.step(np.zeros(12), n_substeps=2)
        recorder(world)


def test_frames_are_streamed_to_the_encoder_as_they_are_rendered(
    world: World, tmp_path: Path
) -> None:
    writers: list[CountingWriter] = []

    def open_writer(path: Path, config: VideoConfig) -> CountingWriter:
        writers.append(CountingWriter(path, config))
        return writers[-1]

    recorder = VideoRecorder(world, FakeRenderer(), tmp_path / "video.mp4", None, open_writer)
    _record(world, recorder, 0.5)
    assert recorder.n_frames >= 15 and recorder.frames_held == 0
    assert writers[0].frames == recorder.n_frames  # handed over before close(), not buffered
    assert writers[0].path == partial_path(tmp_path / "video.mp4")
    assert not (tmp_path / "video.mp4").exists()  # the final name appears only when complete
    assert recorder.close() == tmp_path / "video.mp4"
    assert writers[0].closed and (tmp_path / "video.mp4").read_bytes() == b"partial"


def test_memory_does_not_grow_with_the_duration(world: World, tmp_path: Path) -> None:
    def discard(path: Path, config: VideoConfig) -> CountingWriter:
        return CountingWriter(path, config)

    growth = []
    for seconds in (0.5, 5.0):
        recorder = VideoRecorder(world, FakeRenderer(), tmp_path / "v.mp4", None, discard)
        gc.collect()
        tracemalloc.start()
        _record(world, recorder, seconds)
        current, _ = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        growth.append(current)
        recorder.abort()
    # 150 frames of 18 kB held would be 2.7 MB; streamed, ten times the duration costs
    # about the same.
    frame_bytes = int(np.prod(FRAME))
    assert growth[1] < growth[0] + 10 * frame_bytes, growth


def _written(path: Path, timeout_s: float = 30.0) -> bool:
    """Whether ``path`` holds bytes within ``timeout_s``: ffmpeg encodes in its own process
    and writes when it gets to it (on a loaded machine, not yet when the last frame is
    handed over), so the test waits for it rather than racing it."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and path.stat().st_size > 0:
            return True
        time.sleep(0.02)
    return False


def test_a_real_mp4_is_complete_or_absent(world: World, tmp_path: Path) -> None:
    path = tmp_path / "video.mp4"
    recorder = VideoRecorder(world, FakeRenderer(), path, VideoConfig(width=96, height=64))
    _record(world, recorder, 0.4)
    assert _written(recorder.partial_path) and not path.exists()
    recorder.abort()  # an interrupt at once: nothing left, neither final nor partial
    assert not path.exists() and not recorder.partial_path.exists()

    recorder = VideoRecorder(world, FakeRenderer(), path, VideoConfig(width=96, height=64))
    _record(world, recorder, 0.4)
    n_frames = recorder.n_frames
    assert recorder.close() == path
    assert not recorder.partial_path.exists()
    reader: Any = imageio.get_reader(path)
    assert reader.count_frames() == n_frames >= 12  # a playable file with every frame
    reader.close()


def test_video_config_is_checked() -> None:
    bad_values: list[dict[str, Any]] = [
        {"fps": 0.0},
        {"width": 17},
        {"height": "432"},
        {"quality": float("nan")},
    ]
    for bad in bad_values:
        with pytest.raises(ConfigError):
            VideoConfig(**bad)


def test_atomic_writes_leave_the_old_file_or_nothing(tmp_path: Path) -> None:
    target = tmp_path / "summary.json"
    write_text_atomic(target, json.dumps({"old": True}))

    def fail_midway(tmp: Path) -> None:
        tmp.write_text('{"new": tr')
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomic(target, fail_midway)
    assert json.loads(target.read_text()) == {"old": True}
    assert not [p for p in tmp_path.iterdir() if is_partial(p)]


def test_the_log_is_saved_atomically_and_a_truncated_one_is_a_clear_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "log.npz"
    TrialLog().save(path)
    before = path.read_bytes()

    def interrupted(file: Any, *args: Any, **kwargs: Any) -> None:
        Path(file).write_bytes(b"PK\x03\x04 truncated")
        raise KeyboardInterrupt

    monkeypatch.setattr(sim_log.np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        TrialLog().save(path)
    assert path.read_bytes() == before and not partial_path(path).exists()
    monkeypatch.undo()
    path.write_bytes(before[: len(before) // 2])
    with pytest.raises(OutputError, match=r"log\.npz"):
        load_log(path)
    path.write_bytes(b"")
    with pytest.raises(OutputError, match="not a complete"):
        load_log(path)


def test_file_system_errors_name_the_path(tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match=r"a_file/log\.npz.*Not a directory"):
        TrialLog().save(blocker / "log.npz")
