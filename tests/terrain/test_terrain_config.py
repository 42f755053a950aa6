"""TerrainConfig: defaults are valid and each bad parameter names itself in the error."""

from __future__ import annotations

import math
from typing import Any

import pytest

from stepstone.errors import ConfigError, StepstoneError
from stepstone.terrain import BLOCK_LENGTH_M, BLOCK_WIDTH_M, TERRAIN_KINDS, TerrainConfig


def test_defaults_are_the_paper_blocks_and_gaps() -> None:
    cfg = TerrainConfig()
    assert cfg.kind == "aligned"
    assert (cfg.gap_min_m, cfg.gap_max_m) == (0.07, 0.18)
    assert (cfg.block_length_m, cfg.block_width_m) == (BLOCK_LENGTH_M, BLOCK_WIDTH_M)
    assert math.isclose(BLOCK_LENGTH_M, 6 * 0.0254) and math.isclose(BLOCK_WIDTH_M, 16 * 0.0254)
    assert cfg.n_stones == 8
    assert cfg.friction == 0.8
    assert cfg.pit_depth == cfg.block_height_m == 0.2
    assert cfg.start_back_x <= -0.6 and cfg.start_front_x_m >= 0.35


def test_pit_depth_override() -> None:
    assert TerrainConfig(pit_depth_m=0.5).pit_depth == 0.5
    assert TerrainConfig(block_height_m=0.3).pit_depth == 0.3


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
def test_every_kind_is_accepted(kind: str) -> None:
    assert TerrainConfig(kind=kind).kind == kind


BAD: list[tuple[str, dict[str, Any]]] = [
    ("kind", {"kind": "bumpy"}),
    ("seed", {"seed": -1}),
    ("seed", {"seed": 1.5}),
    ("seed", {"seed": True}),
    ("gap_min_m", {"gap_min_m": -0.01}),
    ("gap_max_m", {"gap_max_m": 0.6}),
    ("gap_max_m", {"gap_max_m": math.nan}),
    ("gap_min_m", {"gap_min_m": 0.2, "gap_max_m": 0.1}),
    ("n_stones", {"n_stones": 0}),
    ("n_stones", {"n_stones": 201}),
    ("n_stones", {"n_stones": 3.0}),
    ("block_length_m", {"block_length_m": 0.0}),
    ("block_width_m", {"block_width_m": 3.0}),
    ("block_height_m", {"block_height_m": 0.0}),
    ("pit_depth_m", {"pit_depth_m": 0.05}),
    ("start_front_x_m", {"start_front_x_m": 0.2}),
    ("start_length_m", {"start_length_m": 0.5}),
    ("start_length_m", {"start_front_x_m": 0.5, "start_length_m": 1.0}),
    ("goal_length_m", {"goal_length_m": 0.5}),
    ("platform_width_m", {"platform_width_m": 0.5}),
    ("lateral_offset_max_m", {"lateral_offset_max_m": 0.2}),
    ("lateral_offset_max_m", {"lateral_offset_max_m": -0.01}),
    ("random_along_prob", {"random_along_prob": 1.5}),
    ("flat_length_m", {"flat_length_m": 0.1}),
    ("friction", {"friction": 0.01}),
    ("friction", {"friction": 3.0}),
    ("friction", {"friction": math.inf}),
]


@pytest.mark.parametrize(("name", "kwargs"), BAD, ids=[f"{n}={v}" for n, v in BAD])
def test_bad_parameter_raises_config_error_naming_it(name: str, kwargs: dict[str, Any]) -> None:
    with pytest.raises(ConfigError) as info:
        TerrainConfig(**kwargs)
    message = str(info.value)
    assert name in message
    assert "allowed" in message or "choose one of" in message
    assert isinstance(info.value, StepstoneError) and isinstance(info.value, ValueError)


def test_edges_of_the_allowed_ranges_are_accepted() -> None:
    # Constructing must not raise at the edges; the values are kept as given.
    assert TerrainConfig(gap_min_m=0.0, gap_max_m=0.0).gap_max_m == 0.0
    cfg = TerrainConfig(gap_min_m=0.5, gap_max_m=0.5, n_stones=200, friction=2.0)
    assert (cfg.n_stones, cfg.friction) == (200, 2.0)
    cfg = TerrainConfig(n_stones=1, friction=0.05, pit_depth_m=0.1, lateral_offset_max_m=0.1)
    assert cfg.pit_depth == 0.1
    assert TerrainConfig(start_front_x_m=0.35, start_length_m=0.95).start_length_m == 0.95


def test_config_is_frozen() -> None:
    cfg = TerrainConfig()
    with pytest.raises(AttributeError):
        cfg.seed = 3  # type: ignore[misc]
