"""The D435 noise model against Intel's datasheet formula, computed here independently."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stepstone.errors import ConfigError, SensorError
from stepstone.sim.depth_noise import DepthNoiseConfig, DepthNoiseModel

W, H, FOVY_DEG = 424, 240, 58.0


def datasheet_focal_px() -> float:
    """Intel: focal length [px] = 0.5 * Xres / tan(HFOV / 2); HFOV from fovy and aspect."""
    hfov = 2.0 * math.atan(W / H * math.tan(math.radians(FOVY_DEG) / 2.0))
    return 0.5 * W / math.tan(hfov / 2.0)


def datasheet_sigma_m(z_m: float) -> float:
    """Intel: RMS error = z^2 * subpixel / (f * baseline), D435 subpixel 0.08, baseline 50 mm."""
    return z_m**2 * 0.08 / (datasheet_focal_px() * 0.050)


def model(**kwargs: float) -> DepthNoiseModel:
    return DepthNoiseModel(DepthNoiseConfig(**kwargs), camera_focal_px=datasheet_focal_px())


def constant(z_m: float, n: int = 200_000) -> np.ndarray:
    return np.full((400, n // 400), z_m)


@pytest.mark.parametrize("z_m", [0.3, 0.5, 1.0, 2.0, 3.0])
def test_empirical_sigma_matches_intel_formula(z_m: float) -> None:
    m = model(quantization_m=0.0, dropout_fraction=0.0)
    assert float(m.sigma_m(z_m)) == pytest.approx(datasheet_sigma_m(z_m), rel=1e-12)
    err = m.apply(constant(z_m), np.random.default_rng(1)) - z_m
    assert np.std(err) == pytest.approx(datasheet_sigma_m(z_m), rel=0.01)
    assert abs(np.mean(err)) < 4 * datasheet_sigma_m(z_m) / math.sqrt(err.size)
    assert np.mean(np.abs(err) < datasheet_sigma_m(z_m)) == pytest.approx(0.6827, abs=0.005)


def test_d435_numbers_and_sigma0() -> None:
    assert datasheet_focal_px() == pytest.approx(216.5, abs=0.5)
    assert datasheet_sigma_m(2.0) / 2.0 < 0.02  # the datasheet's "< 2 % at 2 m"
    m = model(sigma0_m=0.002, quantization_m=0.0, dropout_fraction=0.0)
    assert float(m.sigma_m(1.5)) == pytest.approx(0.002 + datasheet_sigma_m(1.5), rel=1e-12)
    half = DepthNoiseModel(DepthNoiseConfig(focal_px=2 * datasheet_focal_px()), 1.0)
    assert float(half.sigma_m(1.0)) == pytest.approx(0.5 * datasheet_sigma_m(1.0), rel=1e-12)


@pytest.mark.parametrize("z_m", [0.5, 1.0, 2.0])
def test_per_pixel_variance_includes_quantization(z_m: float) -> None:
    m = model(dropout_fraction=0.0)  # 1 mm quantization on
    err = m.apply(constant(z_m), np.random.default_rng(2)) - z_m
    expected = datasheet_sigma_m(z_m) ** 2 + 0.001**2 / 12.0
    assert float(m.per_pixel_variance(z_m)) == pytest.approx(expected, rel=1e-12)
    assert np.var(err) == pytest.approx(expected, rel=0.03)
    assert np.isnan(m.per_pixel_variance(np.array([np.nan, 1.0]))[0])


def test_quantization_step_is_one_millimetre() -> None:
    z = np.random.default_rng(3).uniform(0.3, 2.5, size=(100, 100))
    out = model(dropout_fraction=0.0).apply(z, np.random.default_rng(4))
    mm = out / 0.001
    np.testing.assert_allclose(mm, np.round(mm), atol=1e-6)
    steps = np.diff(np.unique(np.round(mm)))
    assert steps.min() == 1.0  # consecutive levels are 1 mm apart


@pytest.mark.parametrize("fraction", [0.01, 0.1])
def test_dropout_fraction_as_configured(fraction: float) -> None:
    out = model(dropout_fraction=fraction).apply(constant(1.0), np.random.default_rng(5))
    n = out.size
    dropped = np.isnan(out).mean()
    assert abs(dropped - fraction) < 5 * math.sqrt(fraction * (1 - fraction) / n)


def test_out_of_range_and_invalid_pixels_are_nan() -> None:
    z = np.array([[0.05, 0.09, 0.5, 1.0], [2.9, 3.5, 10.0, np.nan]])
    out = model(dropout_fraction=0.0).apply(z, np.random.default_rng(6), 0.1, 3.0)
    expect_valid = np.array([[False, False, True, True], [True, False, False, False]])
    np.testing.assert_array_equal(np.isfinite(out), expect_valid)
    free = DepthNoiseModel(DepthNoiseConfig.noise_free(), 200.0)
    out = free.apply(z, np.random.default_rng(6), 0.1, 3.0)
    np.testing.assert_array_equal(out[expect_valid], z[expect_valid])  # exact when noise-free


def test_same_seed_same_noise_other_seed_other_noise() -> None:
    m, z = model(), constant(1.2, 10_000)
    a = m.apply(z, np.random.default_rng(7))
    b = m.apply(z, np.random.default_rng(7))
    c = m.apply(z, np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c, equal_nan=True)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"sigma0_m": -0.001},
        {"sigma0_m": math.nan},
        {"subpixel_px": -0.1},
        {"baseline_m": 0.0},
        {"focal_px": 0.0},
        {"quantization_m": -0.001},
        {"dropout_fraction": 1.5},
        {"dropout_fraction": math.nan},
    ],
)
def test_bad_config_raises(kwargs: dict[str, float]) -> None:
    with pytest.raises(ConfigError, match=next(iter(kwargs))):
        DepthNoiseConfig(**kwargs)


def test_bad_inputs_raise() -> None:
    m, rng = model(), np.random.default_rng(9)
    with pytest.raises(SensorError, match="inf"):
        m.apply(np.array([[1.0, np.inf]]), rng)
    with pytest.raises(SensorError, match="<= 0"):
        m.apply(np.array([[1.0, -0.5]]), rng)
    with pytest.raises(SensorError, match="2-D"):
        m.apply(np.ones(5), rng)
    with pytest.raises(ConfigError, match="min_range_m"):
        m.apply(np.ones((2, 2)), rng, 3.0, 1.0)
    with pytest.raises(SensorError, match="inf"):
        m.per_pixel_variance(np.inf)
