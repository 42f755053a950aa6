"""The vectorised SO(3) maps and MPC rotation blocks against their scalar references."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.control import so3, so3_batch
from stepstone.control.linearization import linearize, rotation_blocks
from stepstone.robot.single_body import RigidBodyState, a1_single_body


def _samples() -> np.ndarray:
    rng = np.random.default_rng(0)
    phi = rng.normal(size=(60, 3))
    phi[:10] *= 1e-7  # the series branch
    unit = phi[10:20] / np.linalg.norm(phi[10:20], axis=1, keepdims=True)
    phi[10:20] = unit * (np.pi - 1e-5)  # near pi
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


@pytest.mark.parametrize("form", ["exact", "paper"])
def test_rotation_blocks_equal_the_linearization(form: str) -> None:
    params = a1_single_body().params
    omega = np.random.default_rng(1).normal(scale=2.0, size=(8, 3))
    blocks, dR = rotation_blocks(params, omega, 0.05, form)
    for k, w in enumerate(omega):
        A, _ = linearize(params, RigidBodyState(np.zeros(3), np.zeros(3), np.eye(3), w), 0.05, form)
        np.testing.assert_allclose(blocks[k], A[6:12, 6:12], atol=1e-14)
        np.testing.assert_allclose(dR[k], so3.exp(0.05 * w), atol=1e-15)
