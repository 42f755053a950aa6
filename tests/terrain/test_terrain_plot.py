"""plot_terrain writes a PNG for every kind."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stepstone.terrain import TERRAIN_KINDS, TerrainConfig, make_terrain, plot_terrain


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
def test_plot_writes_a_png(kind: str, tmp_path: Path) -> None:
    terrain = make_terrain(TerrainConfig(kind=kind, seed=2))
    feet = np.random.default_rng(0).uniform([0.0, -0.3], [terrain.goal_x, 0.3], size=(20, 2))
    path = tmp_path / f"{kind}.png"
    plot_terrain(terrain, path, footholds_xy=feet, margin_m=0.05)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 10_000


def test_plot_without_options(tmp_path: Path) -> None:
    path = tmp_path / "plain.png"
    plot_terrain(make_terrain(TerrainConfig(kind="staggered", n_stones=3)), str(path))
    assert path.stat().st_size > 5_000
