"""Convex (Jacobian-linearised) MPC baseline: model against independent integration and
matrix exponentials, QP solutions against their constraints, statics, fallbacks, configs."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import numpy.typing as npt
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from stepstone.control.convex_model import a1_rigid_body_params, discrete_model, state_vector
from stepstone.control.convex_mpc import ConvexMpc
from stepstone.control.mpc_types import MpcConfig, MpcProblem
from stepstone.errors import ConfigError
from stepstone.robot import a1, mjcf
from stepstone.robot.single_body import RigidBodyParams, RigidBodyState

FloatArray = npt.NDArray[np.float64]
PARAMS = a1_rigid_body_params()
G = 9.81
DIAGONAL_PAIRS = (np.array([1, 0, 0, 1], bool), np.array([0, 1, 1, 0], bool))
# Stance feet under the hips, relative to the CoM, in the body frame [m].
FEET_BODY = np.array([[0.18, -0.13, -0.28], [0.18, 0.13, -0.28], [-0.18, -0.13, -0.28],
                      [-0.18, 0.13, -0.28]])  # fmt: skip


def _rz(yaw: float) -> FloatArray:
    return Rotation.from_euler("z", yaw).as_matrix()


def _problem(
    state: RigidBodyState,
    contact: npt.ArrayLike,
    feet_world: FloatArray,
    reference: list[RigidBodyState] | None = None,
    horizon: int = 10,
) -> MpcProblem:
    ref = reference if reference is not None else [state] * (horizon + 1)
    c = np.broadcast_to(np.asarray(contact, bool), (horizon, 4))
    return MpcProblem(state, ref, c.copy(), np.broadcast_to(feet_world, (horizon, 4, 3)).copy())


def _standing(
    yaw: float = 0.0, p: tuple[float, float, float] = (0.0, 0.0, 0.28)
) -> tuple[RigidBodyState, FloatArray]:
    R = _rz(yaw)
    s = RigidBodyState(np.array(p), np.zeros(3), R, np.zeros(3))
    return s, np.array(p) + FEET_BODY @ R.T


def test_a1_params_match_mujoco_mass_matrix() -> None:
    model = mujoco.MjModel.from_xml_string(mjcf.robot_xml())
    data = mujoco.MjData(model)
    data.qpos[3:7] = Rotation.from_euler("z", 0.7).as_quat(scalar_first=True)
    data.qpos[7:19] = a1.NOMINAL_JOINT_ANGLES_RAD
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    trunk = model.body("trunk").id
    R = data.xmat[trunk].reshape(3, 3)
    c = R.T @ (data.subtree_com[trunk] - data.xpos[trunk])  # CoM offset, trunk frame
    m = PARAMS.mass_kg
    assert m == pytest.approx(a1.total_mass_kg(), rel=1e-12)
    assert M[0, 0] == pytest.approx(m, rel=1e-12)
    # Free-joint rotational block: inertia about the trunk origin, trunk frame.
    expected_origin = PARAMS.inertia_body + m * (float(c @ c) * np.eye(3) - np.outer(c, c))
    np.testing.assert_allclose(M[3:6, 3:6], expected_origin, atol=1e-10)


def _continuous_rhs(
    yaw: float, r: FloatArray, forces: FloatArray, params: RigidBodyParams
) -> tuple[FloatArray, FloatArray]:
    """Independent statement of the small-angle model: (A_c, affine term c) with ẋ = A_c x + c."""
    Rz = _rz(yaw)
    Iw = Rz @ params.inertia_body @ Rz.T
    A = np.zeros((12, 12))
    A[0:3, 6:9] = Rz.T
    A[3:6, 9:12] = np.eye(3)
    c = np.zeros(12)
    c[6:9] = np.linalg.solve(Iw, np.cross(r, forces).sum(axis=0))
    c[9:12] = forces.sum(axis=0) / params.mass_kg + params.gravity_world
    return A, c


@pytest.mark.parametrize("seed", range(5))
def test_discrete_model_matches_solve_ivp_and_expm(seed: int) -> None:
    rng = np.random.default_rng(seed)
    dt, yaw = rng.uniform(0.01, 0.1), rng.uniform(-math.pi, math.pi)
    r = FEET_BODY @ _rz(yaw).T + rng.normal(scale=0.03, size=(4, 3))
    forces = np.column_stack([rng.normal(scale=10.0, size=(4, 2)), rng.uniform(0, 60, 4)])
    x0 = rng.normal(scale=0.3, size=12)
    A_c, c = _continuous_rhs(yaw, r, forces, PARAMS)
    sol = solve_ivp(lambda t, x: A_c @ x + c, (0.0, dt), x0, rtol=1e-12, atol=1e-13)
    Ad, Bd, d = discrete_model(yaw, r, PARAMS, dt)
    x1 = Ad @ x0 + Bd @ forces.ravel() + d
    np.testing.assert_allclose(x1, sol.y[:, -1], rtol=1e-9, atol=1e-10)
    aug = np.zeros((13, 13))
    aug[:12, :12], aug[:12, 12] = A_c, c
    np.testing.assert_allclose(x1, (scipy.linalg.expm(aug * dt) @ np.append(x0, 1.0))[:12],
                               rtol=1e-11, atol=1e-12)  # fmt: skip


def _random_problem(rng: np.random.Generator, horizon: int = 10) -> MpcProblem:
    yaw = rng.uniform(-math.pi, math.pi)
    rpy = np.array([rng.normal(scale=0.1), rng.normal(scale=0.1), yaw])
    R = Rotation.from_euler("xyz", rpy).as_matrix()
    p = np.array([rng.normal(scale=0.5), rng.normal(scale=0.5), rng.uniform(0.22, 0.32)])
    state = RigidBodyState(p, rng.normal(scale=0.3, size=3), R, rng.normal(scale=0.5, size=3))
    v_ref = np.array([rng.uniform(-0.5, 1.0), rng.normal(scale=0.2), 0.0])
    yaw_rate = rng.normal(scale=0.5)
    ref = [
        RigidBodyState(np.array([p[0], p[1], 0.28]) + k * 0.05 * v_ref, v_ref,
                       _rz(yaw + k * 0.05 * yaw_rate), np.array([0.0, 0.0, yaw_rate]))
        for k in range(horizon + 1)
    ]  # fmt: skip
    kind = rng.integers(4)
    if kind == 0:
        contact = np.ones((horizon, 4), bool)
    elif kind == 1:  # trot: diagonal pairs alternating every few steps
        phase = (np.arange(horizon) + rng.integers(5)) // 3 % 2
        contact = np.stack([DIAGONAL_PAIRS[ph] for ph in phase])
    elif kind == 2:
        contact = np.tile(rng.random(4) > 0.3, (horizon, 1))
    else:
        contact = rng.random((horizon, 4)) > 0.4
    feet = p + FEET_BODY @ _rz(yaw).T + rng.normal(scale=0.03, size=(horizon, 4, 3))
    feet[..., 2] = rng.normal(scale=0.02, size=(horizon, 4))
    return MpcProblem(state, ref, contact, feet)


def _states_from_prediction(sol_predicted: FloatArray, problem: MpcProblem) -> FloatArray:
    """Undo the GVMPC-order error: x_k = e_k + x_ref,k in the convex order [Θ, p, ω, v]."""
    e = sol_predicted
    e_conv = np.concatenate([e[:, 6:9], e[:, 0:3], e[:, 9:12], e[:, 3:6]], axis=1)
    x0 = state_vector(problem.state)
    x_ref = np.stack([state_vector(s, x0[2]) for s in problem.reference])
    return e_conv + x_ref


@pytest.mark.parametrize("mu", [0.1, 0.6, 1.0])
def test_qp_solutions_satisfy_constraints_and_model(mu: float) -> None:
    rng = np.random.default_rng(int(mu * 100))
    cfg = MpcConfig(friction_mu=mu, max_normal_force_n=120.0)
    mpc = ConvexMpc(cfg, PARAMS)
    tol = 1e-4 * cfg.max_normal_force_n
    for _ in range(40):
        prob = _random_problem(rng)
        sol = mpc.solve(prob)
        assert sol.status == "solved" and sol.fallback is None
        plan = mpc.last_force_plan
        assert plan is not None
        fx, fy, fz = plan[..., 0], plan[..., 1], plan[..., 2]
        on = prob.contact
        assert np.all(np.abs(fx[on]) <= mu * fz[on] + tol)
        assert np.all(np.abs(fy[on]) <= mu * fz[on] + tol)
        assert np.all((fz[on] >= -tol) & (fz[on] <= cfg.max_normal_force_n + tol))
        assert np.all(np.abs(plan[~on]) <= tol)
        assert np.all(sol.forces_world[~on[0]] == 0.0)
        assert sol.predicted is not None and sol.predicted.shape == (11, 12)
        x = _states_from_prediction(sol.predicted, prob)
        np.testing.assert_allclose(x[0], state_vector(prob.state), atol=1e-12)
        for k in range(cfg.horizon):  # the QP's trajectory obeys the one-step model
            # Linearisation point: the measured state at k = 0, the reference after.
            p_lin = x[0, 3:6] if k == 0 else x[k, 3:6] - sol.predicted[k, 0:3]
            yaw = x[0, 2] if k == 0 else x[k, 2] - sol.predicted[k, 8]
            Ad, Bd, d = discrete_model(yaw, prob.p_feet_world[k] - p_lin, PARAMS, cfg.dt_s)
            # To OSQP's primal tolerance, eps_abs + eps_rel·(max row norm) ≈ 1e-5·(1 + a few).
            step = Ad @ x[k] + Bd @ plan[k].ravel() + d
            np.testing.assert_allclose(x[k + 1], step, atol=1e-4)


# The ‖f‖²_R cost biases the plan (the body sags slightly over the horizon and the first
# force makes up for it): ~0.1-0.3 % with the default R, vanishing as R → 0.
R_CASES = [((1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3), 5e-3), ((1e-9,) * 6, 1e-5)]


@pytest.mark.parametrize(("r_weights", "rtol"), R_CASES)
@pytest.mark.parametrize(("yaw", "p"), [(0.0, (0.0, 0.0, 0.28)), (2.5, (1.3, -0.7, 0.3))])
def test_at_rest_forces_hold_weight_without_moment(
    yaw: float, p: tuple[float, float, float], r_weights: tuple[float, ...], rtol: float
) -> None:
    state, feet = _standing(yaw, p)
    mpc = ConvexMpc(MpcConfig(r_weights=r_weights), PARAMS)
    sol = mpc.solve(_problem(state, np.ones(4, bool), feet))
    f = sol.forces_world
    weight = PARAMS.mass_kg * G
    assert sol.status == "solved" and 0.0 < sol.solve_time_s <= sol.update_time_s
    np.testing.assert_allclose(f.sum(axis=0), [0.0, 0.0, weight], rtol=rtol, atol=1e-3)
    moment = np.cross(feet - state.p_world, f).sum(axis=0)
    np.testing.assert_allclose(moment, 0.0, atol=1e-3)
    if r_weights[0] > 1e-6:  # with R → 0 the split over the four feet is not unique
        np.testing.assert_allclose(f[:, 2], weight / 4, rtol=rtol)


@pytest.mark.parametrize(("r_weights", "rtol"), R_CASES)
def test_two_foot_diagonal_support_at_rest(r_weights: tuple[float, ...], rtol: float) -> None:
    state, feet = _standing()
    mpc = ConvexMpc(MpcConfig(r_weights=r_weights), PARAMS)
    for pair in DIAGONAL_PAIRS:
        sol = mpc.solve(_problem(state, pair, feet))
        f = sol.forces_world
        assert np.all(f[~pair] == 0.0)
        np.testing.assert_allclose(f.sum(axis=0), [0, 0, PARAMS.mass_kg * G], rtol=rtol, atol=1e-3)
        np.testing.assert_allclose(np.cross(feet - state.p_world, f).sum(axis=0), 0.0, atol=1e-3)


def test_corrective_forces_have_the_right_sign() -> None:
    state, feet = _standing()
    mpc = ConvexMpc(MpcConfig(), PARAMS)
    R_roll = Rotation.from_euler("x", 0.1).as_matrix()
    rolled = RigidBodyState(state.p_world, state.v_world, R_roll, state.omega_body)
    sol = mpc.solve(_problem(rolled, np.ones(4, bool), feet, [state] * 11))
    assert np.cross(feet - state.p_world, sol.forces_world).sum(axis=0)[0] < -0.5
    v = np.array([0.5, 0.0, 0.0])
    ref = [RigidBodyState(state.p_world + k * 0.05 * v, v, np.eye(3), np.zeros(3))
           for k in range(11)]  # fmt: skip
    assert mpc.solve(_problem(state, np.ones(4, bool), feet, ref)).forces_world.sum(axis=0)[0] > 1


def _only(block: int) -> tuple[float, ...]:
    """q_weights with only one GVMPC block (0 p, 1 v, 2 orientation, 3 ω) switched on."""
    return tuple(100.0 if j // 3 == block else 0.0 for j in range(12))


@pytest.mark.parametrize(("block", "responds"), [(2, True), (3, False), (0, False)])
def test_orientation_weights_act_on_the_euler_angles(block: int, responds: bool) -> None:
    state, feet = _standing()
    rolled = RigidBodyState(
        state.p_world, state.v_world, Rotation.from_euler("x", 0.1).as_matrix(), state.omega_body
    )
    mpc = ConvexMpc(MpcConfig(q_weights=_only(block)), PARAMS)
    sol = mpc.solve(_problem(rolled, np.ones(4, bool), feet, [state] * 11))
    moment_x = np.cross(feet - state.p_world, sol.forces_world).sum(axis=0)[0]
    assert (moment_x < -0.5) if responds else (abs(moment_x) < 1e-3)


@pytest.mark.parametrize(("block", "responds"), [(1, True), (2, False), (3, False)])
def test_velocity_weights_act_on_the_velocity(block: int, responds: bool) -> None:
    state, feet = _standing()
    v = np.array([0.0, 0.4, 0.0])
    ref = [RigidBodyState(state.p_world, v, np.eye(3), np.zeros(3)) for _ in range(11)]
    mpc = ConvexMpc(MpcConfig(q_weights=_only(block)), PARAMS)
    f_y = mpc.solve(_problem(state, np.ones(4, bool), feet, ref)).forces_world.sum(axis=0)[1]
    assert (f_y > 1.0) if responds else (abs(f_y) < 1e-3)


def test_reference_yaw_is_unwrapped_near_the_current_yaw() -> None:
    def yaw_moment(yaw: float, yaw_ref: float) -> float:
        state, feet = _standing(yaw)
        ref = RigidBodyState(state.p_world, state.v_world, _rz(yaw_ref), state.omega_body)
        sol = ConvexMpc(MpcConfig(), PARAMS).solve(
            _problem(state, np.ones(4, bool), feet, [ref] * 11)
        )
        return float(np.cross(feet - state.p_world, sol.forces_world).sum(axis=0)[2])

    across = yaw_moment(math.pi - 0.01, -math.pi + 0.01)  # 0.02 rad ahead, across ±π
    plain = yaw_moment(-0.01, 0.01)
    assert plain > 0.1
    assert across == pytest.approx(plain, rel=1e-3)


def test_in_place_update_equals_fresh_setup() -> None:
    rng = np.random.default_rng(7)
    reused = ConvexMpc(MpcConfig(), PARAMS)
    for _ in range(5):
        prob = _random_problem(rng)
        a = reused.solve(prob).forces_world
        b = ConvexMpc(MpcConfig(), PARAMS).solve(prob).forces_world
        np.testing.assert_allclose(a, b, atol=2e-3)


def test_horizon_one_and_no_contact() -> None:
    state, feet = _standing()
    mpc = ConvexMpc(MpcConfig(horizon=1), PARAMS)
    assert mpc.solve(_problem(state, np.ones(4, bool), feet, horizon=1)).status == "solved"
    mpc10 = ConvexMpc(MpcConfig(), PARAMS)
    sol = mpc10.solve(_problem(state, np.zeros(4, bool), feet))
    assert sol.status == "solved" and np.all(sol.forces_world == 0.0)
    assert mpc10.fallback_count == 0


def test_solver_failure_falls_back_to_static() -> None:
    state, feet = _standing()
    mpc = ConvexMpc(MpcConfig(), PARAMS, osqp_settings={"max_iter": 1, "polishing": False})
    contact = np.array([1, 1, 0, 1], bool)
    sol = mpc.solve(_problem(state, contact, feet))
    assert sol.status == "static" and sol.fallback == "static" and mpc.fallback_count == 1
    assert mpc.last_failure is not None and "maximum iterations" in mpc.last_failure
    np.testing.assert_allclose(sol.forces_world.sum(axis=0), [0, 0, PARAMS.mass_kg * G])
    assert np.all(sol.forces_world[2] == 0.0)


def test_nonfinite_data_falls_back_to_last_good_then_static_and_recovers() -> None:
    state, feet = _standing()
    mpc = ConvexMpc(MpcConfig(), PARAMS, last_good_max_age=2)
    good = _problem(state, np.ones(4, bool), feet)
    first = mpc.solve(good)
    far = RigidBodyState(np.array([1e308, 0.0, 0.28]), np.zeros(3), np.eye(3), np.zeros(3))
    bad = _problem(state, np.ones(4, bool), feet, [far] * 11)  # Q x_ref overflows to inf
    for count in (1, 2):
        sol = mpc.solve(bad)
        assert sol.status == "last_good" and mpc.fallback_count == count
        np.testing.assert_array_equal(sol.forces_world, first.forces_world)
    assert mpc.solve(bad).status == "static"  # too old now
    assert mpc.fallback_count == 3
    other = np.array([1, 0, 0, 1], bool)
    mpc.solve(good)
    assert mpc.solve(_problem(state, other, feet, [far] * 11)).status == "static"
    again = mpc.solve(good)
    assert again.status == "solved" and mpc.fallback_count == 4
    np.testing.assert_allclose(again.forces_world, first.forces_world, atol=1e-3)


def test_solver_exception_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    state, feet = _standing()
    mpc = ConvexMpc(MpcConfig(), PARAMS)

    def boom(**_: object) -> None:
        raise ValueError("injected")

    monkeypatch.setattr(mpc._solver, "solve", boom)
    sol = mpc.solve(_problem(state, np.ones(4, bool), feet))
    assert (
        sol.status == "static" and mpc.fallback_count == 1 and np.all(np.isfinite(sol.forces_world))
    )


def test_bad_configs_raise() -> None:
    with pytest.raises(ConfigError):
        MpcConfig(horizon=0)
    with pytest.raises(ConfigError):
        MpcConfig(q_weights=(1.0,) * 11)
    with pytest.raises(ConfigError):
        MpcConfig(friction_mu=-0.1)
    with pytest.raises(ConfigError):
        ConvexMpc(MpcConfig(), PARAMS, osqp_settings={"no_such_setting": 1})
    with pytest.raises(ConfigError):
        ConvexMpc(MpcConfig(), PARAMS, last_good_max_age=-1)
    with pytest.raises(ConfigError):
        ConvexMpc(MpcConfig(), "params")  # type: ignore[arg-type]
    state, feet = _standing()
    with pytest.raises(ConfigError, match="horizon"):
        ConvexMpc(MpcConfig(horizon=5), PARAMS).solve(_problem(state, np.ones(4, bool), feet))
