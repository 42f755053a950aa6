"""Symbolic full-order dynamics against MuJoCo's own quantities at seeded random states.

References: ``mj_fullM`` (mass matrix incl. armature), ``qfrc_bias`` (Coriolis, centrifugal
and gravity), ``site_xpos`` and ``mj_jacSite`` (feet), ``qacc`` of ``mj_forward`` with
constraints disabled (forward dynamics with motor torques, foot forces and damping) and
``mj_inverse``; J̇ν against a central difference of J(q(t)) ν along ``mj_integratePos``.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from stepstone.robot import a1
from stepstone.trajopt import FOOT_SITES, a1_dynamics, build_dynamics
from stepstone.trajopt.dynamics import FullOrderDynamics
from tests.trajopt.mj_reference import (
    forward,
    full_mass_matrix,
    random_qpos,
    random_qvel,
    robot_model,
    site_jacobian,
)

N_STATES = 12


@pytest.fixture(scope="module")
def dyn() -> FullOrderDynamics:
    return a1_dynamics()


def _rel_err(ours: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(ours - ref)) / max(1.0, float(np.max(np.abs(ref)))))


def test_mass_matrix_matches_mj_fullM(dyn: FullOrderDynamics) -> None:
    model, rng = robot_model(), np.random.default_rng(1)
    worst = 0.0
    for _ in range(N_STATES):
        qpos = random_qpos(rng)
        D = np.array(dyn.mass_matrix(qpos))
        worst = max(worst, _rel_err(D, full_mass_matrix(model, forward(model, qpos))))
    assert worst < 1e-9, worst


def test_bias_forces_match_qfrc_bias(dyn: FullOrderDynamics) -> None:
    model, rng = robot_model(), np.random.default_rng(2)
    worst = 0.0
    for _ in range(N_STATES):
        qpos, qvel = random_qpos(rng), random_qvel(rng)
        bias = np.array(dyn.bias_forces(qpos, qvel)).ravel()
        worst = max(worst, _rel_err(bias, forward(model, qpos, qvel).qfrc_bias))
    assert worst < 1e-9, worst


def test_gravity_at_rest_supports_total_weight(dyn: FullOrderDynamics) -> None:
    qpos = random_qpos(np.random.default_rng(3))
    g = np.array(dyn.bias_forces(qpos, np.zeros(18))).ravel()
    np.testing.assert_allclose(g[:3], [0.0, 0.0, 9.81 * a1.total_mass_kg()], atol=1e-12)


def test_foot_positions_and_jacobians_match_sites(dyn: FullOrderDynamics) -> None:
    model, rng = robot_model(), np.random.default_rng(4)
    err_p = err_j = 0.0
    for _ in range(N_STATES):
        qpos = random_qpos(rng)
        data = forward(model, qpos)
        p = np.array(dyn.foot_positions(qpos))
        jacs = dyn.foot_jacobians(qpos)
        for leg, site in enumerate(FOOT_SITES):
            err_p = max(err_p, float(np.max(np.abs(p[:, leg] - data.site(site).xpos))))
            J_ref = site_jacobian(model, data, site)
            err_j = max(err_j, float(np.max(np.abs(np.array(jacs[leg]) - J_ref))))
    assert err_p < 1e-12 and err_j < 1e-12, (err_p, err_j)


def test_jacobian_dot_times_v_matches_finite_difference(dyn: FullOrderDynamics) -> None:
    model, rng, h = robot_model(), np.random.default_rng(5), 1e-5
    worst = 0.0
    for _ in range(6):
        qpos, qvel = random_qpos(rng), random_qvel(rng)
        ends = []
        for t in (h, -h):
            q_t = qpos.copy()
            mujoco.mj_integratePos(model, q_t, qvel, t)
            ends.append(np.hstack([np.array(J) @ qvel for J in dyn.foot_jacobians(q_t)]))
        fd = (ends[0] - ends[1]) / (2 * h)
        ours = np.array(dyn.foot_jacobian_dot_times_v(qpos, qvel)).T.ravel()
        worst = max(worst, _rel_err(ours, fd))
    assert worst < 1e-6, worst


def test_manipulator_equation_matches_mujoco_forward_dynamics(dyn: FullOrderDynamics) -> None:
    """D ν̇ = Bτ + Σ Jᵀλ − (Cν + G) − damping ⊙ ν against MuJoCo's qacc (no constraints)."""
    model, rng = robot_model(no_constraints=True), np.random.default_rng(6)
    feet = [model.site(s).bodyid[0] for s in FOOT_SITES]
    B = dyn.actuation
    worst = 0.0
    for _ in range(N_STATES):
        qpos, qvel = random_qpos(rng), random_qvel(rng)
        tau = rng.uniform(-0.9, 0.9, 12) * a1.MOTOR_TORQUE_LIMIT_NM
        lam = rng.normal(scale=40.0, size=(4, 3))
        data = mujoco.MjData(model)
        data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, tau
        data.xfrc_applied[feet, :3] = lam  # at the foot body's CoM = the foot site
        mujoco.mj_forward(model, data)
        rhs = B @ tau - np.array(dyn.bias_forces(qpos, qvel)).ravel() - dyn.damping * qvel
        rhs += sum(np.array(J).T @ lam[leg] for leg, J in enumerate(dyn.foot_jacobians(qpos)))
        qacc = np.linalg.solve(np.array(dyn.mass_matrix(qpos)), rhs)
        worst = max(worst, _rel_err(qacc, data.qacc))
    assert worst < 1e-8, worst


def test_inverse_dynamics_matches_mj_inverse(dyn: FullOrderDynamics) -> None:
    model, rng = robot_model(no_constraints=True), np.random.default_rng(7)
    worst = 0.0
    for _ in range(N_STATES):
        qpos, qvel, qacc = random_qpos(rng), random_qvel(rng), 20 * rng.normal(size=18)
        data = mujoco.MjData(model)
        data.qpos[:], data.qvel[:], data.qacc[:] = qpos, qvel, qacc
        mujoco.mj_inverse(model, data)
        ours = np.array(dyn.inverse_dynamics(qpos, qvel, qacc)).ravel() + dyn.damping * qvel
        worst = max(worst, _rel_err(ours, data.qfrc_inverse))
    assert worst < 1e-9, worst


def test_qpos_dot_matches_mj_integratePos(dyn: FullOrderDynamics) -> None:
    model, rng, h = robot_model(), np.random.default_rng(8), 1e-6
    qpos, qvel = random_qpos(rng), random_qvel(rng)
    q_plus, q_minus = qpos.copy(), qpos.copy()
    mujoco.mj_integratePos(model, q_plus, qvel, h)
    mujoco.mj_integratePos(model, q_minus, qvel, -h)
    ours = np.array(dyn.qpos_dot(qpos, qvel)).ravel()
    np.testing.assert_allclose(ours, (q_plus - q_minus) / (2 * h), atol=1e-7)


def test_cached_and_named_io() -> None:
    dyn = a1_dynamics()
    assert dyn is a1_dynamics()
    assert dyn.foot_jacobians.name_out() == ["J_FR", "J_FL", "J_RR", "J_RL"]
    assert dyn.mass_matrix.size_in(0) == (19, 1) and dyn.bias_forces.size_in(1) == (18, 1)
    np.testing.assert_array_equal(dyn.actuation, np.vstack([np.zeros((6, 12)), np.eye(12)]))
    np.testing.assert_array_equal(dyn.armature[6:], a1.JOINT_ARMATURE_KGM2)
    np.testing.assert_array_equal(dyn.damping[6:], a1.JOINT_DAMPING_NMS)


def test_unknown_foot_site_is_a_config_error() -> None:
    from stepstone.errors import ConfigError

    with pytest.raises(ConfigError, match="no site 'XX_foot'"):
        build_dynamics(robot_model(), feet=("XX_foot",))
