"""The ``slope`` kind: an inclined plane whose MJCF geom matches its own description."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.robot import a1
from stepstone.terrain import TERRAIN_KINDS, Terrain, TerrainConfig, make_terrain
from stepstone.terrain.config import ALL_TERRAIN_KINDS


def _model(terrain: Terrain, extra: str = "") -> tuple[mujoco.MjModel, mujoco.MjData]:
    xml = f"<mujoco><worldbody>{terrain.mjcf()}{extra}</worldbody></mujoco>"
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_slope_is_an_extra_kind_beside_the_papers_four() -> None:
    assert TERRAIN_KINDS == ("aligned", "staggered", "random", "flat")
    assert ALL_TERRAIN_KINDS == (*TERRAIN_KINDS, "slope")
    assert TerrainConfig(kind="slope").slope_deg == 15.0
    for kind in TERRAIN_KINDS:  # the paper's kinds stay level
        assert make_terrain(TerrainConfig(kind=kind, seed=2)).slope_rad == 0.0


@pytest.mark.parametrize("slope_deg", [0.0, 7.5, 15.0, 30.0])
def test_vertical_rays_agree_with_top_height_on_the_slope(slope_deg: float) -> None:
    terrain = make_terrain(TerrainConfig(kind="slope", slope_deg=slope_deg, flat_length_m=2.0))
    model, data = _model(terrain)
    x0, x1, y0, y1 = terrain.bounds_xy()
    rng = np.random.default_rng(int(10 * slope_deg))
    inner = rng.uniform([x0 + 1e-3, y0 + 1e-3], [x1 - 1e-3, y1 - 1e-3], size=(1500, 2))
    edges = np.array([[x0 + 1e-4, 0.0], [x1 - 1e-4, 0.0], [0.0, y0 + 1e-4], [0.0, y1 - 1e-4]])
    pts = np.concatenate([inner, edges, [[0.0, 0.0]]])

    assert terrain.is_steppable(pts).all()
    heights = terrain.top_height(pts)
    np.testing.assert_allclose(heights, pts[:, 0] * math.tan(math.radians(slope_deg)), atol=1e-12)
    geom_id = np.zeros(1, dtype=np.int32)
    z_start = float(heights.max()) + 1.0
    for (x, y), h in zip(pts, heights, strict=True):
        dist = mujoco.mj_ray(
            model, data, np.array([x, y, z_start]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom_id
        )
        assert dist >= 0.0, (x, y)
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(geom_id[0]))
        assert name == "slope", (x, y, name)
        assert abs(z_start - dist - h) <= 1e-6, (x, y, z_start - dist, h)
    # The spawn point is on the slope at z = 0, the goal region a horizontal distance up it.
    assert terrain.top_height(np.zeros(2)) == 0.0
    assert terrain.goal_x == 2.0 and terrain.length_x == pytest.approx(2.0 + 1.5)


def test_off_the_slope_is_not_steppable_and_is_the_ground_at_its_foot() -> None:
    terrain = make_terrain(TerrainConfig(kind="slope", slope_deg=20.0))
    x0, x1, y0, y1 = terrain.bounds_xy()
    outside = np.array([[0.0, y1 + 0.01], [1.0, y0 - 0.01], [x0 - 0.01, 0.0], [x1 + 0.01, 0.0]])
    assert not terrain.is_steppable(outside).any()
    np.testing.assert_array_equal(terrain.top_height(outside), terrain.floor_z)
    assert terrain.floor_z == pytest.approx(x0 * math.tan(math.radians(20.0)) - 0.2)
    assert terrain.gaps_x() == []
    assert [b.name for b in terrain.boxes] == ["slope"]


@pytest.mark.parametrize("slope_deg", [0.0, 15.0, 30.0])
def test_contact_normal_is_the_slope_normal(slope_deg: float) -> None:
    """A ball resting into the face sees MuJoCo's contact normal tilted by the slope."""
    terrain = make_terrain(TerrainConfig(kind="slope", slope_deg=slope_deg))
    th = math.radians(slope_deg)
    x, r = 1.0, 0.05
    # Centre 1 mm closer to the face than the radius, along the face normal (-sin, 0, cos).
    c = np.array([x, 0.0, x * math.tan(th)]) + (r - 1e-3) * np.array(
        [-math.sin(th), 0, math.cos(th)]
    )
    pos = " ".join(repr(float(v)) for v in c)
    ball = (
        f'<body pos="{pos}"><freejoint/>'
        f'<geom name="ball" type="sphere" size="{r}" mass="0.1"/></body>'
    )
    model, data = _model(terrain, ball)
    slope_id = model.geom("slope").id
    hits = [data.contact[i] for i in range(data.ncon) if slope_id in data.contact[i].geom]
    assert len(hits) == 1
    normal = hits[0].frame[:3] * (1.0 if hits[0].geom[0] == slope_id else -1.0)
    np.testing.assert_allclose(normal, [-math.sin(th), 0.0, math.cos(th)], atol=1e-9)
    assert hits[0].dist == pytest.approx(-1e-3, abs=1e-9)


@pytest.mark.parametrize("bad", [-1.0, 30.5, 45.0, math.nan, math.inf])
def test_bad_slope_raises_config_error_naming_it(bad: float) -> None:
    with pytest.raises(ConfigError, match="slope_deg") as info:
        TerrainConfig(kind="slope", slope_deg=bad)
    assert "allowed" in str(info.value)


def test_slope_rad_is_only_for_the_slope_kind() -> None:
    flat = make_terrain(TerrainConfig(kind="flat"))
    with pytest.raises(ConfigError, match="slope_rad"):
        Terrain(flat.config, flat.boxes, flat.floor_z, flat.goal_x, flat.length_x, 0.1)
    slope = make_terrain(TerrainConfig(kind="slope"))
    with pytest.raises(ConfigError, match="slope_rad"):
        Terrain(slope.config, slope.boxes, slope.floor_z, slope.goal_x, slope.length_x, 2.0)


def test_same_config_gives_an_identical_slope() -> None:
    a = make_terrain(TerrainConfig(kind="slope", seed=1, slope_deg=12.0))
    b = make_terrain(TerrainConfig(kind="slope", seed=1, slope_deg=12.0))
    assert a == b and a.mjcf() == b.mjcf()
    assert make_terrain(TerrainConfig(kind="slope", seed=2, slope_deg=12.0)).boxes == a.boxes


def test_world_builds_and_steps_on_the_slope() -> None:
    """Smoke test: the A1 on the slope, reset and run 0.2 s with zero torques, no NaNs."""
    from stepstone.sim.world import World

    world = World(make_terrain(TerrainConfig(kind="slope")))
    assert world.data.qpos[2] == pytest.approx(a1.NOMINAL_STANDING_HEIGHT_M)  # z = 0 at spawn
    for _ in range(100):
        world.step(np.zeros(a1.N_JOINTS), n_substeps=2)
    assert world.t_s == pytest.approx(0.2)
    assert np.all(np.isfinite(world.data.qpos)) and np.all(np.isfinite(world.data.qvel))
    assert world.foot_contact_truth().any()  # it is standing on (or sliding down) the slope
