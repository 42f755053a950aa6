"""Shared QP helpers against direct predicates and dense assembly."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stepstone.control import qp_common as qc
from stepstone.errors import ConfigError


def _inside(f_contact: np.ndarray, mu: float, f_max: float, margin: float) -> np.ndarray:
    """Independent predicate in contact coordinates, shrunk (margin > 0) or grown (< 0)."""
    fx, fy, fz = f_contact[:, 0], f_contact[:, 1], f_contact[:, 2]
    return (
        (np.abs(fx) <= mu * fz - margin)
        & (np.abs(fy) <= mu * fz - margin)
        & (fz >= margin)
        & (fz <= f_max - margin)
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("rotated", [False, True])
def test_pyramid_accepts_inside_and_rejects_outside(seed: int, rotated: bool) -> None:
    rng = np.random.default_rng(seed)
    mu, f_max = rng.uniform(0.1, 1.2), rng.uniform(50.0, 200.0)
    R = Rotation.random(random_state=rng).as_matrix() if rotated else np.eye(3)
    f_contact = rng.uniform(-1.0, 1.0, size=(4000, 3)) * np.array([mu * f_max, mu * f_max, 0.0])
    f_contact[:, 2] = rng.uniform(-0.2 * f_max, 1.2 * f_max, size=4000)
    f_world = f_contact @ R.T
    C = qc.friction_pyramid_rows(mu, R if rotated else None)
    lo, hi = qc.friction_pyramid_bounds(np.ones(4000, bool), f_max)
    rows = f_world @ C.T
    ok = np.all((rows >= lo - 1e-9) & (rows <= hi + 1e-9), axis=1)
    inside, outside = _inside(f_contact, mu, f_max, 1e-6), ~_inside(f_contact, mu, f_max, -1e-6)
    assert inside.sum() > 300 and outside.sum() > 300  # both sides are sampled
    assert np.all(ok[inside]) and not np.any(ok[outside])
    viol = qc.friction_violation(f_world, np.ones(4000, bool), mu, f_max, R if rotated else None)
    assert np.all(viol[inside] == 0.0) and np.all(viol[outside] > 0.0)


def test_swing_bounds_force_zero() -> None:
    rng = np.random.default_rng(3)
    f = rng.normal(scale=5.0, size=(500, 3))
    viol = qc.friction_violation(f, np.zeros(500, bool), 0.6, 100.0)
    # Zero bounds on five rank-3 rows: the violation is at least of the force's size.
    assert np.all(viol >= 0.1 * np.max(np.abs(f), axis=1))
    assert qc.friction_violation(np.zeros(3), False, 0.6, 100.0) == 0.0


def test_bounds_shape_and_infinity() -> None:
    contact = np.array([[True, False, True, True], [False, False, True, False]])
    lo, hi = qc.friction_pyramid_bounds(contact, 80.0)
    assert lo.shape == hi.shape == (2, 4, qc.PYRAMID_ROWS)
    assert np.all(lo[contact][:, :4] == -qc.OSQP_INF) and np.all(hi[contact][:, 4] == 80.0)
    assert np.all(lo[~contact] == 0.0) and np.all(hi[~contact] == 0.0)


def test_static_distribution_holds_the_weight() -> None:
    g = np.array([0.0, 0.0, -9.81])
    for contact in ([1, 1, 1, 1], [1, 0, 0, 1], [0, 1, 1, 1]):
        c = np.array(contact, bool)
        f = qc.static_force_distribution(12.0, g, c, 150.0)
        np.testing.assert_allclose(f.sum(axis=0), [0.0, 0.0, 12.0 * 9.81])
        assert np.all(f[~c] == 0.0) and np.allclose(f[c], f[c][0])
    assert np.all(qc.static_force_distribution(12.0, g, np.zeros(4, bool), 150.0) == 0.0)
    clipped = qc.static_force_distribution(12.0, g, np.array([1, 0, 0, 0], bool), 50.0)
    np.testing.assert_allclose(clipped[0], [0.0, 0.0, 50.0])


def test_sparse_builder_matches_dense_assembly() -> None:
    rng = np.random.default_rng(4)
    shape = (9, 7)
    b = qc.SparseBuilder()
    blocks = [(b.dense(0, 0, 3, 2), (0, 0, 3, 2)), (b.dense(5, 3, 4, 4), (5, 3, 4, 4))]
    s_diag = b.diag(3, 0, 2)
    pattern = b.finalize(shape)
    vals = rng.normal(size=b.nnz)
    vals[blocks[0][0].start] = 0.0  # an explicit zero must stay in the pattern
    dense = np.zeros(shape)
    for s, (r0, c0, nr, nc) in blocks:
        dense[r0 : r0 + nr, c0 : c0 + nc] = vals[s].reshape(nr, nc)
    dense[3, 0], dense[4, 1] = vals[s_diag]
    M = pattern.matrix(vals)
    np.testing.assert_array_equal(M.toarray(), dense)
    assert M.nnz == pattern.nnz == b.nnz == 3 * 2 + 16 + 2
    assert np.all(np.diff(M.indices[M.indptr[0] : M.indptr[1]]) > 0)


def test_sparse_builder_rejects_duplicates_and_out_of_range() -> None:
    b = qc.SparseBuilder()
    b.dense(0, 0, 2, 2)
    b.diag(1, 1, 1)
    with pytest.raises(ConfigError, match="duplicate"):
        b.finalize((3, 3))
    b2 = qc.SparseBuilder()
    b2.diag(2, 2, 2)
    with pytest.raises(ConfigError, match="outside"):
        b2.finalize((3, 3))


@pytest.mark.parametrize("mu", [0.0, -0.5, float("nan"), float("inf")])
def test_bad_mu_raises(mu: float) -> None:
    with pytest.raises(ConfigError):
        qc.friction_pyramid_rows(mu)


def test_bad_contact_frame_and_force_bound_raise() -> None:
    with pytest.raises(ConfigError):
        qc.friction_pyramid_rows(0.5, 2.0 * np.eye(3))
    with pytest.raises(ConfigError):
        qc.friction_pyramid_rows(0.5, np.eye(2))
    with pytest.raises(ConfigError):
        qc.friction_pyramid_bounds(np.ones(4, bool), -1.0)
