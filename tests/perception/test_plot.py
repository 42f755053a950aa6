"""The map picture is a PNG with the mask, footholds and robot drawn."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stepstone.perception import (
    FootholdMap,
    GridGeometry,
    oracle_snapshot,
    plot_foothold_map,
    segment_steppable,
)
from stepstone.terrain import TerrainConfig, make_terrain


def test_plot_writes_a_png(tmp_path: Path) -> None:
    terrain = make_terrain(TerrainConfig(kind="staggered", seed=0))
    g = GridGeometry.around((0.8, 0.0), (2.4, 1.2), 0.0125)
    snap = oracle_snapshot(terrain, g)
    fm = FootholdMap.from_segmentation(segment_steppable(snap))
    feet = np.array([[0.55, 0.13], [0.6, -0.13], [0.45, 0.0]])
    path = tmp_path / "map.png"
    data = plot_foothold_map(snap, fm, path, feet, robot_xy=(0.2, 0.0), title="staggered")
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.read_bytes() == data
    assert len(data) > 20_000
    bare = plot_foothold_map(snap)  # heights only
    assert bare[:8] == b"\x89PNG\r\n\x1a\n" and bare != data
