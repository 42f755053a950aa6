"""The MJCF geoms match the Terrain's own description: ray casts and a physics smoke test."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from stepstone.terrain import TERRAIN_KINDS, Terrain, TerrainConfig, make_terrain


def _model(terrain: Terrain, extra: str = "") -> tuple[mujoco.MjModel, mujoco.MjData]:
    xml = f"<mujoco><worldbody>{terrain.mjcf()}{extra}</worldbody></mujoco>"
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _edge_points(terrain: Terrain, eps: float = 1e-3) -> np.ndarray:
    """Points 1 mm inside and outside the middle of every edge of every face."""
    pts = []
    for b in terrain.boxes:
        hx, hy = 0.5 * b.size_xy[0], 0.5 * b.size_xy[1]
        for d in (-eps, eps):
            local = np.array([[hx + d, 0.0], [-hx - d, 0.0], [0.0, hy + d], [0.0, -hy - d]])
            c, s = np.cos(b.yaw_rad), np.sin(b.yaw_rad)
            pts.append(local @ np.array([[c, s], [-s, c]]) + np.asarray(b.center_xy))
    return np.concatenate(pts)


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
@pytest.mark.parametrize("seed", [0, 11])
def test_vertical_rays_agree_with_is_steppable_and_top_height(kind: str, seed: int) -> None:
    terrain = make_terrain(TerrainConfig(kind=kind, seed=seed))
    model, data = _model(terrain)
    x0, x1, y0, y1 = terrain.bounds_xy()
    rng = np.random.default_rng(1000 + seed)
    pts = rng.uniform([x0 + 1e-3, y0 + 1e-3], [x1 - 1e-3, y1 - 1e-3], size=(3000, 2))
    near = rng.uniform([-0.2, -0.6], [terrain.goal_x + 0.2, 0.6], size=(2000, 2))
    pts = np.concatenate([pts, near, _edge_points(terrain)])
    pts = pts[(pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)]

    steppable = terrain.is_steppable(pts)
    heights = terrain.top_height(pts)
    face_names = {b.name for b in terrain.boxes}
    geom_id = np.zeros(1, dtype=np.int32)
    for (x, y), on_face, h in zip(pts, steppable, heights, strict=True):
        dist = mujoco.mj_ray(
            model, data, np.array([x, y, 1.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom_id
        )
        assert dist >= 0.0, (x, y)
        hit_z = 1.0 - dist
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(geom_id[0]))
        if on_face:
            assert abs(hit_z) <= 1e-6, (x, y, hit_z, name)
            assert name in face_names
        else:
            assert abs(hit_z - terrain.floor_z) <= 1e-6, (x, y, hit_z, name)
            assert name == "floor"
        assert abs(hit_z - h) <= 1e-6

    if kind != "flat":  # the test saw both outcomes, so it could have failed either way
        assert 500 < steppable.sum() < len(pts) - 500
        assert terrain.floor_z == -0.2


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
def test_geoms_are_static_colliding_group0_with_config_friction(kind: str) -> None:
    terrain = make_terrain(TerrainConfig(kind=kind, seed=5, friction=1.3))
    root = ET.fromstring(f"<worldbody>{terrain.mjcf()}</worldbody>")
    geoms = root.findall("geom")
    names = [g.get("name") for g in geoms]
    expected = ["floor"] + [b.name for b in terrain.boxes if b.kind != "floor"]
    assert names == expected
    for g in geoms:
        assert g.get("type") == ("plane" if g.get("name") == "floor" else "box")
        assert (g.get("contype"), g.get("conaffinity"), g.get("group")) == ("1", "1", "0")
        assert float(g.get("friction", "0").split()[0]) == 1.3
        assert len(g.get("rgba", "").split()) == 4
    model, _ = _model(terrain)
    assert model.ngeom == len(geoms) and model.nbody == 1  # everything static in the world
    assert np.allclose(model.geom_friction[:, 0], 1.3)


def test_balls_rest_on_a_stone_and_fall_into_a_gap() -> None:
    """Smoke test: dynamics over the terrain, no NaNs, a foot-sized ball in a gap hits the pit."""
    terrain = make_terrain(TerrainConfig(kind="random", seed=3))
    stone = terrain.stones[0]
    g0, g1, _ = terrain.gaps_x()[1]
    r = 0.02
    balls = [(stone.center_xy[0], stone.center_xy[1]), (0.5 * (g0 + g1), 0.0), (0.0, 0.0)]
    extra = "".join(
        f'<body name="ball{i}" pos="{x} {y} 0.1"><freejoint/>'
        f'<geom type="sphere" size="{r}" mass="0.1"/></body>'
        for i, (x, y) in enumerate(balls)
    )
    model, data = _model(terrain, extra)
    for _ in range(1500):
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos))
    z = data.qpos.reshape(3, 7)[:, 2]
    assert z[0] == pytest.approx(r, abs=2e-3)
    assert z[1] == pytest.approx(terrain.floor_z + r, abs=2e-3)
    assert z[2] == pytest.approx(r, abs=2e-3)
