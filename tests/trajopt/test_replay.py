"""Replay of optimised gaits in MuJoCo: conventions, reference, schedule, and the tolerances.

The replayed gaits are the coarse ones of :mod:`tests.trajopt.conftest` (solved once per
session).  Measured at default settings (MuJoCo 3, 1 ms): contact-point slide 1.4–3.2 mm,
sphere-centre drift 2.2–7.8 mm, base position error 3–22 mm (in place … Δ = 0.2 m),
attitude ≤ 0.025 rad, joint tracking ≤ 0.025 rad.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import mujoco
import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.library import PHASES, cycle_displacement
from stepstone.robot import a1
from stepstone.sim.world import World
from stepstone.terrain import TerrainConfig, make_terrain
from stepstone.trajopt import euler_rate_matrix, euler_zyx_to_quat
from stepstone.trajopt.replay import (
    ReplayConfig,
    ReplayResult,
    ReplayTolerance,
    mujoco_state,
    replay_gait,
    stance_intervals,
)
from stepstone.trajopt.replay_reference import GaitReference
from tests.trajopt.conftest import SolvedGaits

SAMPLE = ("in_place", "stepping", "neighbour")


def _rot(axis: int, a: float) -> np.ndarray:
    """Right-handed rotation by a about world axis x (0), y (1) or z (2)."""
    c, s = np.cos(a), np.sin(a)
    if axis == 0:
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if axis == 1:
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_mujoco_state_conventions() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = np.concatenate([rng.normal(size=3), rng.uniform(-1.2, 1.2, 3), rng.normal(size=12)])
        dq = rng.normal(size=18)
        qpos, qvel = mujoco_state(q, dq)
        # The quaternion is R = Rz(yaw) Ry(pitch) Rx(roll), by MuJoCo's own conversion ...
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, qpos[3:7])
        expected = _rot(2, q[5]) @ _rot(1, q[4]) @ _rot(0, q[3])
        np.testing.assert_allclose(R.reshape(3, 3), expected, atol=1e-12)
        # ... and the library's CasADi one; ω_body = E(Θ) Θ̇ as in stepstone.trajopt.euler.
        np.testing.assert_allclose(qpos[3:7], np.array(euler_zyx_to_quat(q[3:6])).ravel())
        E = np.array(ca.DM(euler_rate_matrix(ca.DM(q[3:6]))))
        np.testing.assert_allclose(qvel[3:6], E @ dq[3:6], atol=1e-12)
        # ω_body also from the finite-difference rotation: R(t)ᵀ Ṙ(t) = [ω]×.
        h = 1e-6
        Rp = _rot(2, q[5] + h * dq[5]) @ _rot(1, q[4] + h * dq[4]) @ _rot(0, q[3] + h * dq[3])
        W = expected.T @ (Rp - expected) / h
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], qvel[3:6], atol=1e-4)
        np.testing.assert_array_equal(qpos[[0, 1, 2, *range(7, 19)]], q[[0, 1, 2, *range(6, 18)]])
        np.testing.assert_array_equal(qvel[[0, 1, 2, *range(6, 18)]], dq[[0, 1, 2, *range(6, 18)]])


def test_ground_and_foot_height_match_the_nlp(solved: SolvedGaits) -> None:
    """The flat world's ground is z = 0 and the initial node's feet rest at z = r on it."""
    world = World(make_terrain(TerrainConfig(kind="flat")))
    m, d = world.model, world.data
    floor = m.geom("floor")
    assert floor.type[0] == mujoco.mjtGeom.mjGEOM_PLANE and floor.pos[2] == 0.0
    phases, _ = solved.nlp.trajectory(solved["stepping"].x)
    d.qpos[:] = mujoco_state(phases[0].q[0], phases[0].dq[0])[0]
    mujoco.mj_forward(m, d)
    feet_z = np.array([d.site(f"{n}_foot").xpos[2] for n in a1.LEG_NAMES])
    np.testing.assert_allclose(feet_z, a1.FOOT_RADIUS_M, atol=1e-6)
    d.qpos[2] -= 1e-4  # 0.1 mm lower: the four feet touch the ground, nothing else does
    mujoco.mj_forward(m, d)
    assert sorted(world.robot_geoms_in_contact()) == sorted(world.foot_geom_ids)


def test_reference_interpolation(solved: SolvedGaits) -> None:
    phases, _ = solved.nlp.trajectory(solved["stepping"].x)
    ref = GaitReference(phases)
    for ph in phases[1:3]:
        for k in range(len(ph.t_s) - 1):
            q, dq, tau = ref(float(ph.t_s[k]))  # a node: exactly its values
            np.testing.assert_allclose(q, ph.q[k], atol=1e-12)
            np.testing.assert_allclose(dq, ph.dq[k], atol=1e-12)
            np.testing.assert_allclose(tau, ph.tau[k], atol=1e-12)
        # Between nodes: q̇ is q's derivative; τ is the midpoint of its neighbours.
        t, h = 0.5 * float(ph.t_s[0] + ph.t_s[1]), 1e-7
        q, dq, tau = ref(t)
        num = (ref(t + h)[0] - ref(t - h)[0]) / (2 * h)
        np.testing.assert_allclose(dq, num, atol=1e-5)
        np.testing.assert_allclose(tau, 0.5 * (ph.tau[0] + ph.tau[1]), atol=1e-12)
    # The DS → QS impact stays a jump: the end of DS0 has q̇⁻, QS1 starts with q̇⁺.
    _, dq_minus, _ = ref(float(phases[1].t_s[-1]) - 1e-12)
    np.testing.assert_allclose(dq_minus, phases[1].dq[-1], atol=1e-6)
    np.testing.assert_allclose(ref(float(phases[2].t_s[0]))[1], phases[2].dq[0], atol=1e-12)


def test_stance_intervals_of_the_trot_schedule() -> None:
    spans = [(float(i), float(i + 1), ph.contacts) for i, ph in enumerate(PHASES)]
    spans.append((8.0, 9.0, PHASES[0].contacts))  # the next cycle's QS0
    got = sorted(stance_intervals(spans))
    # FR, RL stand in DS0, DS2 (phases 1, 5) and swing in DS1, DS3; FL, RR the other way.
    expected = sorted(
        [(leg, 0.0, 3.0) for leg in (0, 3)]
        + [(leg, 4.0, 7.0) for leg in (0, 3)]
        + [(leg, 8.0, 9.0) for leg in (0, 3)]
        + [(leg, 0.0, 1.0) for leg in (1, 2)]
        + [(leg, 2.0, 5.0) for leg in (1, 2)]
        + [(leg, 6.0, 9.0) for leg in (1, 2)]
    )
    assert got == expected


def _replay(solved: SolvedGaits, name: str, config: ReplayConfig | None = None) -> ReplayResult:
    phases, _ = solved.nlp.trajectory(solved[name].x)
    return replay_gait(phases, config)


@pytest.mark.parametrize("name", SAMPLE)
def test_replay_within_tolerance(solved: SolvedGaits, name: str) -> None:
    r = _replay(solved, name)
    tol = ReplayTolerance()
    assert r.failures(tol) == []
    # The tolerance's main figures, visibly (SI units).
    assert r.slip_m.max() <= tol.slip_m == 0.01
    assert r.foot_drift_xy_m.max() <= 0.025 and r.foot_drift_z_m.max() <= 0.015
    assert r.position_error_m <= 0.02 + 0.1 * abs(r.displacement_m)
    assert r.orientation_error_rad <= 0.08 and r.joint_error_rad <= 0.05
    assert r.linear_velocity_error_mps <= 0.15 and r.angular_velocity_error_radps <= 0.75
    assert r.max_joint_tracking_rad <= 0.08
    assert r.non_foot_contacts == ()
    # Δ is the gait's own: every foot's displacement per cycle.
    assert r.displacement_m == pytest.approx(cycle_displacement(solved[name].steps), abs=1e-6)
    assert r.max_torque_nm <= a1.MOTOR_TORQUE_LIMIT_NM


def test_replay_fails_without_the_optimised_torques(solved: SolvedGaits) -> None:
    """PD alone sags: the replay detects that the feed-forward torques are missing."""
    good = _replay(solved, "stepping")
    bad = _replay(solved, "stepping", ReplayConfig(torque_scale=0.0))
    assert bad.max_joint_tracking_rad > 0.12 > 4 * good.max_joint_tracking_rad
    failed = {f.split(" ")[0] for f in bad.failures()}
    assert {"max_joint_tracking_rad", "joint_error_rad"} <= failed


def test_replay_fails_on_a_perturbed_trajectory(solved: SolvedGaits) -> None:
    """The whole trajectory 3 cm higher: the robot starts in the air and drops; feet sink
    and bounce by more than the limits, and the joints are thrown off their reference."""
    phases, _ = solved.nlp.trajectory(solved["stepping"].x)
    lift = 0.03 * np.eye(18)[2]
    high = tuple(replace(ph, q=ph.q + lift) for ph in phases)
    good, bad = replay_gait(phases), replay_gait(high)
    tol = ReplayTolerance()
    assert good.passed(tol) and not bad.passed(tol)
    assert bad.foot_drift_z_m.max() > 2 * tol.foot_drift_z_m > 2 * good.foot_drift_z_m.max()
    assert bad.max_joint_tracking_rad > tol.joint_tracking_rad


def test_noslip_separates_friction_creep(solved: SolvedGaits) -> None:
    """MuJoCo's soft friction creeps under load; the slip measure sees it, noslip removes
    it, and in both the rolling sphere's centre drifts about as far as it slides plus rolls."""
    creep = _replay(solved, "in_place", ReplayConfig(noslip_iterations=0))
    stick = _replay(solved, "in_place")
    assert creep.slip_m.max() > 0.005 > 2 * stick.slip_m.max()
    for r in (creep, stick):
        assert np.all(r.foot_drift_xy_m <= r.slip_m + 0.01)


def test_bad_input_raises_config_error(solved: SolvedGaits) -> None:
    phases, _ = solved.nlp.trajectory(solved["in_place"].x)
    with pytest.raises(ConfigError):
        replay_gait(())
    with pytest.raises(ConfigError):
        replay_gait(phases[1:])  # does not start at t = 0
    with pytest.raises(ConfigError):
        replay_gait((replace(phases[0], tau=phases[0].tau[:, :6]), *phases[1:]))
    with pytest.raises(ConfigError):
        replay_gait((phases[0], phases[2]))  # a gap in time
    with pytest.raises(ConfigError):
        ReplayConfig(kp_nm_per_rad=-1.0)
    with pytest.raises(ConfigError):
        ReplayConfig(physics_dt_s=0.01)
