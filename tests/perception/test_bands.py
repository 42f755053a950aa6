"""Band scores of a foothold map against the ground truth, in the world's frame and in a
drifted estimator's frame."""

from __future__ import annotations

import numpy as np

from stepstone.perception.bands import BANDS_M, band_scores
from stepstone.perception.footholds import FootholdMap
from stepstone.perception.grid import GridGeometry
from stepstone.perception.oracle import oracle_foothold_map
from stepstone.terrain import TerrainConfig, make_terrain

TERRAIN = make_terrain(TerrainConfig(kind="aligned", seed=3))
GRID = GridGeometry((-0.5, -1.0), 0.0125, (320, 160))
BASE_XY = (0.6, 0.0)


def _scores(fmap: FootholdMap, **kw: object) -> dict[str, float]:
    region = np.ones(fmap.geometry.shape, dtype=bool)
    return band_scores(
        fmap,
        TERRAIN,
        BASE_XY,
        0.0,
        region,
        np.random.default_rng(0),
        **kw,  # type: ignore[arg-type]
    )


def test_the_true_mask_scores_perfectly() -> None:
    """Mask scores 1; answers never in a gap. A few answers (a nominal inside a steppable
    cell is kept where the map's clearance, measured on its cells, is the margin) lie up
    to a millimetre inside it: counted, strictly, as inside the margin."""
    fmap = oracle_foothold_map(TERRAIN, GRID, 0.05)
    s = _scores(fmap)
    for lo, hi in BANDS_M:
        key = f"{lo:.1f}-{hi:.1f}"
        assert s[f"{key}_precision"] == 1.0 and s[f"{key}_recall"] == 1.0, key
        assert s[f"{key}_inside_margin"] <= 0.03 and s[f"{key}_in_gap"] == 0.0, s
        assert s[f"{key}_answers"] > 0 and s[f"{key}_usable_stones"] == s[f"{key}_stones"] > 0
    rng = np.random.default_rng(1)
    q = np.column_stack([rng.uniform(0.8, 1.8, 2000), rng.uniform(-0.25, 0.25, 2000)])
    ans = fmap.nearest_steppable(q, 0.1)
    assert TERRAIN.is_steppable(ans.xy_world[ans.found], margin_m=0.049).all()


def test_a_map_in_a_drifted_frame_is_scored_where_it_really_lies() -> None:
    """The true mask as a robot whose estimate is 4 cm ahead of the truth holds it (every
    cell 4 cm further along x): scored in its own frame as if it were the world's, a 4 cm
    shift of every edge shows as false cells; mapped back with ``to_world`` it is perfect."""
    shift = 0.04
    ox, oy = GRID.origin_xy
    drifted_grid = GridGeometry((ox + shift, oy), GRID.resolution_m, GRID.shape)
    truth = oracle_foothold_map(TERRAIN, GRID, 0.05)
    drifted = FootholdMap(drifted_grid, truth.steppable, truth.height)
    naive = _scores(drifted)
    fixed = _scores(drifted, to_world=lambda xy: xy - np.array([shift, 0.0]))
    key = "0.2-0.5"
    assert naive[f"{key}_precision"] < 0.9, naive
    assert fixed[f"{key}_precision"] == 1.0 and fixed[f"{key}_recall"] == 1.0, fixed
    assert fixed[f"{key}_inside_margin"] == 0.0
