"""Per-cell Kalman fusion against closed forms, and the gate against injected outliers."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.perception import BasePose, ElevationMap, ElevationMapConfig, PointCloud
from stepstone.perception.fusion import CellLayers, fuse_points


def _layers(n: int) -> CellLayers:
    i32 = np.int32
    return CellLayers(
        np.full(n, np.nan),
        np.full(n, np.inf),
        np.zeros(n, i32),
        np.zeros(n, i32),
        np.zeros(n, np.uint8),
        np.zeros(n, i32),
        np.zeros(n, i32),
    )


def _fuse(layers: CellLayers, cell: list[int], z: list[float], var: list[float]) -> tuple:
    c = np.asarray(cell, dtype=np.int64)
    return fuse_points(
        layers,
        c,
        np.asarray(z, float),
        np.asarray(var, float),
        np.zeros(c.size, np.uint8),
        gate=9.0,
        reinit_after_frames=3,
        min_variance_m2=0.0,
    )


def test_two_points_give_the_fankhauser_update() -> None:
    layers = _layers(1)
    _fuse(layers, [0], [0.10], [4e-4])
    h_p, var_p = layers.height[0], layers.variance[0]
    assert (h_p, var_p) == pytest.approx((0.10, 4e-4))
    z, var = 0.12, 1e-4
    _fuse(layers, [0], [z], [var])
    assert layers.height[0] == pytest.approx((var_p * z + var * h_p) / (var_p + var))
    assert layers.variance[0] == pytest.approx(var * var_p / (var + var_p))


@pytest.mark.parametrize("n", [1, 2, 7, 40])
def test_n_samples_give_the_mean_and_sigma2_over_n(n: int) -> None:
    rng = np.random.default_rng(n)
    sigma = 0.004
    z = 0.3 + sigma * rng.normal(size=n)
    # All in one frame (batch) ...
    batch = _layers(1)
    _fuse(batch, [0] * n, list(z), [sigma**2] * n)
    assert batch.height[0] == pytest.approx(z.mean(), abs=1e-12)
    assert batch.variance[0] == pytest.approx(sigma**2 / n, rel=1e-12)
    # ... or one per frame (sequential Kalman updates): the same answer.
    seq = _layers(1)
    for zi in z:
        _fuse(seq, [0], [zi], [sigma**2])
    assert seq.height[0] == pytest.approx(z.mean(), abs=1e-12)
    assert seq.variance[0] == pytest.approx(sigma**2 / n, rel=1e-12)


def test_unequal_variances_give_the_information_weighted_mean() -> None:
    z = np.array([0.0, 0.01, 0.004])
    var = np.array([1e-4, 4e-4, 2e-4])
    layers = _layers(1)
    _fuse(layers, [0, 0, 0], list(z), list(var))
    w = 1.0 / var
    assert layers.height[0] == pytest.approx((w * z).sum() / w.sum())
    assert layers.variance[0] == pytest.approx(1.0 / w.sum())


def test_gate_rejects_a_far_point_and_keeps_the_estimate() -> None:
    layers = _layers(1)
    _fuse(layers, [0] * 5, [0.0] * 5, [1e-6] * 5)
    before = (layers.height[0], layers.variance[0])
    n_acc, n_rej, _, _ = _fuse(layers, [0], [0.05], [1e-6])  # 35 sigma away
    assert (n_acc, n_rej) == (0, 1)
    assert (layers.height[0], layers.variance[0]) == before
    assert layers.n_below[0] == 0


def test_consistently_rejected_points_reinitialise_the_cell() -> None:
    layers = _layers(1)
    _fuse(layers, [0] * 5, [0.0] * 5, [1e-6] * 5)
    for frame in range(3):  # a lower surface now (the cell was wrong, or it changed)
        _, _, _, n_reinit = _fuse(layers, [0, 0], [-0.1, -0.1], [1e-6, 1e-6])
        assert n_reinit == (1 if frame == 2 else 0)
    assert layers.height[0] == pytest.approx(-0.1)


def test_a_higher_cluster_overrides_at_once_a_single_higher_point_does_not() -> None:
    layers = _layers(1)
    _fuse(layers, [0] * 5, [-0.2] * 5, [1e-6] * 5)
    _fuse(layers, [0], [0.0], [1e-6])  # one point above: an outlier, or sparse data
    assert layers.height[0] == pytest.approx(-0.2)
    _fuse(layers, [0] * 4, [0.0, 0.0005, -0.0005, -0.2], [1e-6] * 4)
    assert layers.height[0] == pytest.approx(0.0, abs=1e-3)


def test_a_new_cell_is_seeded_by_its_highest_cluster_not_by_an_outlier() -> None:
    layers = _layers(2)
    # Cell 0: top points, face points below, one outlier above.  Cell 1: pit only.
    z0 = [0.0, 0.0, 0.0, 0.0, -0.05, -0.1, -0.15, 0.25]
    _fuse(layers, [0] * 8 + [1] * 3, z0 + [-0.2] * 3, [1e-6] * 11)
    assert layers.height[0] == pytest.approx(0.0)
    assert layers.height[1] == pytest.approx(-0.2)
    assert layers.n_below[0] == 3


def test_outliers_on_a_floor_are_rejected_and_do_not_bias_the_map() -> None:
    rng = np.random.default_rng(3)
    cfg = ElevationMapConfig(length_x_m=1.0, length_y_m=1.0, center_offset_body_m=(0.0, 0.0))
    clean_map, dirty_map = ElevationMap(cfg), ElevationMap(cfg)
    pose = BasePose(np.eye(3), np.zeros(3), np.zeros((6, 6)))
    sigma, n_points, injected, rejected_clean, rejected_dirty = 0.003, 60_000, 0, 0, 0
    for _ in range(6):
        xy = rng.uniform(-0.45, 0.45, size=(n_points, 2))
        z = sigma * rng.normal(size=n_points)
        var = np.full(n_points, sigma**2)
        out = rng.random(n_points) < 0.05
        z_dirty = np.where(out, rng.uniform(-0.3, 0.3, n_points), z)
        injected += int(out.sum())
        rejected_clean += clean_map.update(PointCloud(np.c_[xy, z], var), pose).n_rejected
        rejected_dirty += dirty_map.update(PointCloud(np.c_[xy, z_dirty], var), pose).n_rejected
    # Outliers closer than the gate to the floor are (rightly) accepted: about 2 %.
    assert 0.95 * injected <= rejected_dirty - rejected_clean <= 1.01 * injected
    assert rejected_clean < 0.01 * 6 * n_points
    rmse = {
        name: float(np.sqrt(np.nanmean(m.snapshot().height ** 2)))
        for name, m in (("clean", clean_map), ("dirty", dirty_map))
    }
    assert rmse["clean"] < 0.002
    assert rmse["dirty"] < 1.2 * rmse["clean"]
