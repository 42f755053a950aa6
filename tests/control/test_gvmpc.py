"""GVMPC: constraints hold, the static case is exact, it stabilises its own model."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.control.gvmpc import Gvmpc
from stepstone.control.mpc_types import MpcConfig, MpcProblem
from stepstone.control.rigid_body import RigidBodyParams, RigidBodyState, step_variational
from stepstone.errors import ConfigError
from stepstone.geometry import so3
from stepstone.robot.single_body import a1_single_body
from tests.control.mpc_problems import FEET, N, hover, random_problem


@pytest.fixture(scope="module")
def params() -> RigidBodyParams:
    return a1_single_body().params


@pytest.mark.parametrize("form", ["first", "all"])
@pytest.mark.parametrize("linearization", ["exact", "paper"])
def test_every_solution_satisfies_its_constraints(
    params: RigidBodyParams, form: str, linearization: str
) -> None:
    cfg = MpcConfig(force_form=form, linearization=linearization, solver_eps=1e-5)
    mpc = Gvmpc(cfg, params)
    rng = np.random.default_rng(7)
    tol = 1e-3 * cfg.max_normal_force_n  # OSQP's eps is relative to the problem's scale
    for _ in range(60):
        problem = random_problem(rng)
        sol = mpc.solve(problem)
        assert sol.fallback is None, sol.status
        lam = sol.forces_world
        fz = lam[:, 2]
        assert np.all(np.abs(lam[:, 0]) <= cfg.friction_mu * fz + tol)
        assert np.all(np.abs(lam[:, 1]) <= cfg.friction_mu * fz + tol)
        assert np.all(fz >= -tol) and np.all(fz <= cfg.max_normal_force_n + tol)
        np.testing.assert_allclose(lam[~problem.contact[0]], 0.0, atol=tol)
    assert mpc.fallback_count == 0


@pytest.mark.parametrize("form", ["first", "all"])
def test_static_hover_splits_the_weight(params: RigidBodyParams, form: str) -> None:
    mpc = Gvmpc(MpcConfig(force_form=form, solver_eps=1e-6), params)
    com = np.array([0.0, 0.0, 0.27])
    ref = hover(com)
    feet = np.broadcast_to(FEET, (N, 4, 3)).copy()
    sol = mpc.solve(MpcProblem(ref[0], ref, np.ones((N, 4), bool), feet))
    weight = params.mass_kg * 9.81
    np.testing.assert_allclose(sol.forces_world.sum(axis=0), [0.0, 0.0, weight], atol=0.05)
    moment = np.cross(FEET - com, sol.forces_world).sum(axis=0)
    np.testing.assert_allclose(moment, 0.0, atol=0.02)
    np.testing.assert_allclose(sol.forces_world[:, 2], weight / 4, atol=0.1)  # symmetric feet


@pytest.mark.parametrize("form", ["first", "all"])
def test_it_stabilises_its_own_rigid_body_model(params: RigidBodyParams, form: str) -> None:
    # Closed loop on the nonlinear discrete model: start 15 deg off in roll and pitch,
    # 3 cm low, four feet planted; the MPC must bring the body back to the hover.
    mpc = Gvmpc(MpcConfig(force_form=form), params)
    com = np.array([0.0, 0.0, 0.27])
    ref = hover(com)
    feet = np.broadcast_to(FEET, (N, 4, 3)).copy()
    tilt = np.deg2rad(15.0) * np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    state = RigidBodyState(com - [0, 0, 0.03], np.zeros(3), so3.exp(tilt), np.zeros(3))
    dt_sim = 0.01
    for _ in range(300):
        sol = mpc.solve(MpcProblem(state, ref, np.ones((N, 4), bool), feet))
        f = sol.forces_world.sum(axis=0)
        tau = state.R_world_body.T @ np.cross(FEET - state.p_world, sol.forces_world).sum(axis=0)
        state = step_variational(params, state, f, tau, dt_sim)
    assert np.linalg.norm(so3.log(state.R_world_body)) < np.deg2rad(0.5)
    np.testing.assert_allclose(state.p_world, com, atol=5e-3)
    assert mpc.fallback_count == 0


def test_failed_solve_falls_back_and_counts(params: RigidBodyParams) -> None:
    rng = np.random.default_rng(3)
    problem = random_problem(rng)
    starved = Gvmpc(MpcConfig(solver_max_iter=1), params)
    sol = starved.solve(problem)
    assert sol.fallback == "static" and starved.fallback_count == 1
    contact = problem.contact[0]
    np.testing.assert_allclose(
        sol.forces_world[contact, 2].sum(), params.mass_kg * 9.81, rtol=1e-12
    )
    assert np.all(sol.forces_world[~contact] == 0.0)


def test_last_good_solution_is_reused_when_the_contacts_match(params: RigidBodyParams) -> None:
    rng = np.random.default_rng(4)
    problem = random_problem(rng)
    mpc = Gvmpc(MpcConfig(), params)
    good = mpc.solve(problem)
    solver = mpc._solver  # the OSQP problem of this contact pattern
    assert solver is not None
    solver.update_settings(max_iter=1)  # starve the next solve
    moved = RigidBodyState(
        problem.state.p_world + 0.05, problem.state.v_world, np.eye(3), np.zeros(3)
    )
    again = mpc.solve(MpcProblem(moved, problem.reference, problem.contact, problem.p_feet_world))
    assert again.fallback == "last_good" and mpc.fallback_count == 1
    np.testing.assert_array_equal(again.forces_world, good.forces_world)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"horizon": 0}, "horizon"),
        ({"dt_s": 0.0}, "dt_s"),
        ({"friction_mu": 0.0}, "friction_mu"),
        ({"q_weights": (1.0,) * 11}, "q_weights"),
        ({"r_weights": (-1.0,) * 6}, "r_weights"),
        ({"force_form": "some"}, "force_form"),
        ({"linearization": "euler"}, "linearization"),
        ({"solver_eps": 0.0}, "solver_eps"),
    ],
)
def test_bad_config_names_the_parameter(kwargs: dict, name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        MpcConfig(**kwargs)


def test_wrong_horizon_is_rejected(params: RigidBodyParams) -> None:
    mpc = Gvmpc(MpcConfig(horizon=5), params)
    with pytest.raises(ConfigError, match="horizon"):
        mpc.solve(random_problem(np.random.default_rng(0)))
