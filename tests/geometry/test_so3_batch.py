"""The vectorised SO(3) maps against their scalar references (and the convex MPC's former
stack-built hat), including the series branch, its switch and the near-π branch."""

from __future__ import annotations

import numpy as np

from stepstone.geometry import so3, so3_batch


def _samples() -> np.ndarray:
    rng = np.random.default_rng(0)
    phi = rng.normal(size=(60, 3))
    phi[:10] *= 1e-7  # the series branch
    unit = phi[10:20] / np.linalg.norm(phi[10:20], axis=1, keepdims=True)
    phi[10:20] = unit * (np.pi - 1e-5)  # near pi
    phi[20:23] = unit[:3] * so3_batch.SERIES_BELOW_RAD * np.array([[0.999], [1.0], [1.001]])
    return phi


def test_exp_right_jacobian_and_log_match_the_scalar_maps() -> None:
    phi = _samples()
    R, J = so3_batch.exp_and_right_jacobian(phi)
    np.testing.assert_allclose(so3_batch.exp(phi), R, atol=1e-15)
    np.testing.assert_allclose(so3_batch.right_jacobian(phi), J, atol=1e-15)
    logs = so3_batch.log(R)
    for i in range(len(phi)):
        np.testing.assert_allclose(R[i], so3.exp(phi[i]), atol=1e-14)
        np.testing.assert_allclose(J[i], so3.right_jacobian(phi[i]), atol=1e-14)
        np.testing.assert_allclose(logs[i], so3.log(R[i]), atol=1e-9)
        np.testing.assert_allclose(so3_batch.hat(phi[i : i + 1])[0], so3.hat(phi[i]))


def test_the_fast_path_without_small_angles_agrees_with_the_mixed_path() -> None:
    """All angles ≥ the switch take the closed forms only; mixing in one small angle takes
    the np.where path: both must give the same matrices for the large ones."""
    phi = _samples()[20:]
    R_fast, J_fast = so3_batch.exp_and_right_jacobian(phi)
    mixed = np.vstack([np.full((1, 3), 1e-9), phi])
    R_mix, J_mix = so3_batch.exp_and_right_jacobian(mixed)
    np.testing.assert_array_equal(R_mix[1:], R_fast)
    np.testing.assert_array_equal(J_mix[1:], J_fast)


def test_hat_and_vee_on_stacks() -> None:
    rng = np.random.default_rng(2)
    v = rng.normal(size=(7, 4, 3))  # any leading shape, e.g. the MPC's (N, feet, 3) arms
    H = so3_batch.hat(v)
    assert H.shape == (7, 4, 3, 3)
    b = rng.normal(size=3)
    np.testing.assert_allclose(H @ b, np.cross(v, b), atol=1e-15, rtol=0)
    # exactly the convex MPC's former hat, built entry by entry with np.stack
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    zero = np.zeros_like(x)
    stacked = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(*v.shape, 3)
    np.testing.assert_array_equal(H, stacked)
    np.testing.assert_array_equal(so3_batch.vee(H), v)
    cols = rng.normal(size=(3, 5))  # the InEKF's hat(v), hat(p), hat(d_i) of X's columns
    for j, H_j in enumerate(so3_batch.hat(cols.T)):
        np.testing.assert_array_equal(H_j, so3.hat(cols[:, j]))
    M = rng.normal(size=(5, 3, 3))
    for i in range(5):
        np.testing.assert_array_equal(so3_batch.vee(M)[i], so3.vee(M[i]))
