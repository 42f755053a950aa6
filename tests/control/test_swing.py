"""Swing legs: the Bézier foot path (exact end points, apex, derivatives by finite
differences), the frame change, and closed-loop tracking with the task-space PD in MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from stepstone.control.swing import (
    SwingConfig,
    SwingTrajectory,
    swing_torques,
    world_to_body_target,
)
from stepstone.errors import ConfigError
from stepstone.geometry import so3
from stepstone.robot import a1, mjcf
from stepstone.robot.kinematics import LegKinematics


def _random_traj(seed: int) -> SwingTrajectory:
    rng = np.random.default_rng(seed)
    p0 = rng.uniform(-0.5, 0.5, size=3)
    p1 = p0 + rng.uniform(-0.2, 0.2, size=3) * np.array([1.0, 1.0, 0.3])
    return SwingTrajectory(p0, p1, rng.uniform(0.02, 0.15), rng.uniform(0.1, 0.5))


@pytest.mark.parametrize("seed", range(6))
def test_end_points_are_exact_and_at_rest(seed: int) -> None:
    tr = _random_traj(seed)
    np.testing.assert_allclose(tr.position(0.0), tr.p_start, atol=1e-14)
    np.testing.assert_allclose(tr.position(1.0), tr.p_end, atol=1e-14)
    np.testing.assert_allclose(tr.velocity(0.0), 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.velocity(1.0), 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.acceleration(0.0)[:2], 0.0, atol=1e-12)  # xy: quintic
    np.testing.assert_allclose(tr.acceleration(1.0)[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.position(-0.3), tr.p_start)  # clamped outside the swing
    np.testing.assert_allclose(tr.position(1.4), tr.p_end)


@pytest.mark.parametrize("seed", range(6))
def test_apex_is_reached_at_mid_swing(seed: int) -> None:
    tr = _random_traj(seed)
    apex = max(tr.p_start[2], tr.p_end[2]) + tr.apex_height_m
    assert tr.position(0.5)[2] == pytest.approx(apex, abs=1e-12)
    assert tr.velocity(0.5)[2] == pytest.approx(0.0, abs=1e-12)
    z = np.array([tr.position(s)[2] for s in np.linspace(0.0, 1.0, 2001)])
    assert z.max() == pytest.approx(apex, abs=1e-9)  # the apex is the highest point
    np.testing.assert_allclose(tr.position(0.5)[:2], 0.5 * (tr.p_start + tr.p_end)[:2])


def test_level_swing_is_symmetric() -> None:
    tr = SwingTrajectory([0.1, 0.2, 0.0], [0.3, 0.1, 0.0], 0.08, 0.25)
    for s in np.linspace(0.0, 0.5, 11):
        assert tr.position(s)[2] == pytest.approx(tr.position(1.0 - s)[2], abs=1e-14)
    assert tr.position(0.5)[2] == pytest.approx(0.08)


@pytest.mark.parametrize("seed", range(6))
def test_derivatives_match_central_finite_differences(seed: int) -> None:
    tr = _random_traj(seed)
    T, h = tr.duration_s, 1e-5  # h: time step of the differences, s
    for t in np.linspace(0.02, 0.98, 13) * T:
        p, v, acc = tr.at_time(t)
        p_plus, v_plus, _ = tr.at_time(t + h)
        p_minus, v_minus, _ = tr.at_time(t - h)
        np.testing.assert_allclose(v, (p_plus - p_minus) / (2 * h), rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(acc, (v_plus - v_minus) / (2 * h), rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(acc, (p_plus - 2 * p + p_minus) / h**2, rtol=1e-3, atol=1e-2)


def test_bad_trajectory_inputs_raise() -> None:
    with pytest.raises(ConfigError, match="apex_height_m"):
        SwingTrajectory(np.zeros(3), np.ones(3), 0.31, 0.2)
    with pytest.raises(ConfigError, match="apex_height_m"):
        SwingTrajectory(np.zeros(3), np.ones(3), -0.01, 0.2)
    with pytest.raises(ConfigError, match="duration_s"):
        SwingTrajectory(np.zeros(3), np.ones(3), 0.08, 0.0)
    with pytest.raises(ConfigError, match="p_end_world"):
        SwingTrajectory(np.zeros(3), [0.0, np.nan, 0.0], 0.08, 0.2)
    with pytest.raises(ConfigError, match="kp"):
        SwingConfig(kp=(700.0, -1.0, 700.0))
    with pytest.raises(ConfigError, match="kd"):
        SwingConfig(kd=(20.0, 20.0))  # type: ignore[arg-type]


def test_pd_force_at_the_foot_points_at_the_target() -> None:
    rng = np.random.default_rng(10)
    J = rng.normal(size=(3, 3)) + 2 * np.eye(3)
    p, v = rng.normal(size=3), rng.normal(size=3)
    pd, vd = rng.normal(size=3), rng.normal(size=3)
    kp, kd = np.array([300.0, 500.0, 700.0]), np.array([10.0, 20.0, 30.0])
    tau = swing_torques(J, p, v, pd, vd, kp, kd)
    force = np.linalg.solve(J.T, tau)  # the foot force these torques exert
    np.testing.assert_allclose(force, kp * (pd - p) + kd * (vd - v))
    ff = rng.normal(size=3)
    tau_ff = swing_torques(J, p, v, pd, vd, kp, kd, f_ff_body=ff)
    np.testing.assert_allclose(np.linalg.solve(J.T, tau_ff), force + ff)


@pytest.mark.parametrize("seed", range(4))
def test_world_to_body_target_matches_finite_differences(seed: int) -> None:
    """p_body(t) = R(t)ᵀ (p_w(t) − p_base(t)) for a trunk spinning at constant ω_body."""
    rng = np.random.default_rng(seed)
    R0 = so3.exp(rng.normal(size=3))
    w_b, v_base, p_base0 = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    p_w0, v_w = rng.normal(size=3), rng.normal(size=3)

    def p_body(t: float) -> np.ndarray:
        R = R0 @ so3.exp(t * w_b)
        return R.T @ (p_w0 + t * v_w - (p_base0 + t * v_base))

    pb, vb = world_to_body_target(p_w0, v_w, p_base0, v_base, R0, w_b)
    np.testing.assert_allclose(pb, p_body(0.0), atol=1e-14)
    h = 1e-6
    np.testing.assert_allclose(vb, (p_body(h) - p_body(-h)) / (2 * h), atol=1e-8)


# --- closed loop in MuJoCo -------------------------------------------------------------
TRUNK_POS = np.array([0.0, 0.0, 0.5])
TRUNK_RPY = (0.08, -0.05, 0.6)


def _welded_model() -> mujoco.MjModel:
    """The A1 with its trunk fixed in the air at TRUNK_POS, rolled, pitched and yawed."""
    R = (
        so3.exp([0, 0, TRUNK_RPY[2]])
        @ so3.exp([0, TRUNK_RPY[1], 0])
        @ so3.exp([TRUNK_RPY[0], 0, 0])
    )
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.reshape(-1))
    body = mjcf.robot_body_xml(tuple(TRUNK_POS)).replace('<freejoint name="base"/>', "")
    body = body.replace(
        'childclass="a1">', f'childclass="a1" quat="{" ".join(map(str, quat))}">', 1
    )
    xml = mjcf.robot_xml().replace(mjcf.robot_body_xml(), body)
    assert "freejoint" not in xml
    return mujoco.MjModel.from_xml_string(xml)


@pytest.mark.parametrize(
    ("leg", "step", "control_dt_s"),
    [(1, (0.10, 0.0, 0.0), 0.002), (2, (0.08, -0.04, 0.03), 0.002), (0, (0.10, 0.03, 0.0), 0.001)],
)
def test_foot_tracks_the_bezier_in_closed_loop(
    leg: int, step: tuple[float, float, float], control_dt_s: float
) -> None:
    """Default SwingConfig gains, no feed-forward; the other legs hold their joints."""
    model = _welded_model()
    data = mujoco.MjData(model)
    data.qpos[:] = a1.NOMINAL_JOINT_ANGLES_RAD
    mujoco.mj_forward(model, data)
    trunk = model.body("trunk").id
    R, p_base = data.xmat[trunk].reshape(3, 3).copy(), data.xpos[trunk].copy()
    site = model.site(f"{a1.LEG_NAMES[leg]}_foot").id
    cfg, kin = SwingConfig(), LegKinematics()
    duration = 0.25
    p0 = data.site_xpos[site].copy()
    traj = SwingTrajectory(p0, p0 + np.array(step), cfg.apex_height_m, duration)
    n_sub = round(control_dt_s / model.opt.timestep)
    legs = slice(3 * leg, 3 * leg + 3)
    errors = []
    n_steps = round(duration / control_dt_s)
    for k in range(n_steps):
        q, dq = data.qpos.copy(), data.qvel.copy()
        J = kin.foot_jacobians_body(q)[leg]
        p_des, v_des, _ = traj.at_time(k * control_dt_s)
        pd_b, vd_b = world_to_body_target(p_des, v_des, p_base, np.zeros(3), R, np.zeros(3))
        tau = 60.0 * (a1.NOMINAL_JOINT_ANGLES_RAD - q) - 2.0 * dq
        tau[legs] = swing_torques(
            J, kin.foot_positions_body(q)[leg], J @ dq[legs], pd_b, vd_b, cfg.kp, cfg.kd
        )
        data.ctrl[:] = tau
        for _ in range(n_sub):
            mujoco.mj_step(model, data)
        errors.append(np.linalg.norm(data.site_xpos[site] - traj.position((k + 1) / n_steps)))
    err = np.array(errors)
    rms, landing = float(np.sqrt(np.mean(err**2))), float(err[-1])
    assert rms < 0.012, f"RMS tracking error {rms * 100:.2f} cm"  # measured 0.9-1.0 cm
    assert landing < 0.010, f"touchdown error {landing * 100:.2f} cm"  # measured 0.6-0.8 cm
    assert np.linalg.norm(data.site_xpos[site] - p0) > 0.05  # the foot really moved


def test_stacked_legs_equal_one_leg_at_a_time() -> None:
    rng = np.random.default_rng(11)
    n = 3
    J = rng.normal(size=(n, 3, 3))
    p, v, pd, vd = (rng.normal(size=(n, 3)) for _ in range(4))
    kp, kd = np.array([900.0, 1100.0, 1500.0]), np.array([30.0, 35.0, 40.0])
    stacked = swing_torques(J, p, v, pd, vd, kp, kd)
    for i in range(n):
        np.testing.assert_allclose(
            stacked[i], swing_torques(J[i], p[i], v[i], pd[i], vd[i], kp, kd)
        )
    R = so3.exp(rng.normal(size=3))
    pb, vb, w = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    P, V = world_to_body_target(pd, vd, pb, vb, R, w)
    for i in range(n):
        p1, v1 = world_to_body_target(pd[i], vd[i], pb, vb, R, w)
        np.testing.assert_allclose(P[i], p1, atol=1e-15)
        np.testing.assert_allclose(V[i], v1, atol=1e-15)


@pytest.mark.parametrize("s", [0.0, 0.13, 0.5, 0.77, 1.0])
def test_bezier_weights_evaluate_the_trajectory(s: float) -> None:
    from stepstone.control.swing import bezier_weights

    tr = _random_traj(3)
    points = np.concatenate([tr.control_points, tr.velocity_control_points])
    pv = bezier_weights(s, tr.duration_s) @ points
    p, v = tr.target_at_time(s * tr.duration_s)
    np.testing.assert_allclose(pv[0], p, atol=1e-14)
    np.testing.assert_allclose(pv[1], v, atol=1e-12)
