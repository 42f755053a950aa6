"""GVMPC's reduced QP (wrenches and swing-leg forces eliminated, one OSQP problem per
contact pattern, shared scaling) against a direct assembly of the full QP of the module
docstring, built here from the scalar linearisation (tested against finite differences)
and the friction helpers, and solved tightly with OSQP's own defaults."""

from __future__ import annotations

import copy

import numpy as np
import osqp
import pytest
import scipy.sparse as sp

from stepstone.control import qp_common
from stepstone.control.gvmpc import Gvmpc
from stepstone.control.gvmpc_values import LAMBDA_REGULARIZATION
from stepstone.control.linearization import (
    error_state,
    error_state_log,
    linearize,
    reference_residual,
)
from stepstone.control.mpc_types import MpcConfig, MpcProblem, MpcSolution
from stepstone.geometry import so3
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.robot.single_body import RigidBodyParams, RigidBodyState, a1_single_body
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.world import World, WorldConfig
from stepstone.stack.trot import TrotController, TrotControllerConfig
from stepstone.terrain import TerrainConfig, make_terrain
from tests.control.mpc_problems import DT, N, random_problem


def full_qp_forces(cfg: MpcConfig, params: RigidBodyParams, problem: MpcProblem) -> np.ndarray:
    """Step-0 forces of the full QP: variables δξ_0..δξ_N, δF_0..δF_{N-1}, λ_0..λ_{M-1}
    (all four feet, swing feet pinned to zero), solved to 1e-10."""
    M = N if cfg.force_form == "all" else 1
    ref, st = problem.reference, problem.state
    nx, nu, nl = 12 * (N + 1), 6 * N, 12 * M
    n = nx + nu + nl
    m_kg, g = params.mass_kg, params.gravity_world
    rows: list[np.ndarray] = []
    lo: list[float] = []
    hi: list[float] = []

    def row(entries: dict[int, float], lower: float, upper: float) -> None:
        r = np.zeros(n)
        for j, val in entries.items():
            r[j] += val
        rows.append(r)
        lo.append(lower)
        hi.append(upper)

    err = error_state_log if cfg.linearization == "exact" else error_state
    e0 = err(st, ref[0])
    for i in range(12):
        row({i: 1.0}, e0[i], e0[i])
    f_d, tau_d = [], []
    for k in range(N):
        A, B = linearize(params, ref[k], DT, cfg.linearization)
        # F^d inverts the discrete model: v and ω of the next reference state exactly.
        f = m_kg * ((ref[k + 1].v_world - ref[k].v_world) / DT - g)
        dR = so3.exp(DT * ref[k].omega_body)
        inertia = params.inertia_body
        tau = (inertia @ ref[k + 1].omega_body - dR.T @ inertia @ ref[k].omega_body) / DT
        f_d.append(f)
        tau_d.append(tau)
        c = reference_residual(params, ref[k], ref[k + 1], f, tau, DT)
        for i in range(12):  # δξ_{k+1} − A δξ_k − B δF_k = c_k
            entries = {12 * (k + 1) + i: 1.0}
            for j in range(12):
                if A[i, j] != 0.0:
                    entries[12 * k + j] = -A[i, j]
            for j in range(6):
                if B[i, j] != 0.0:
                    entries[nx + 6 * k + j] = -B[i, j]
            row(entries, c[i], c[i])
    C = qp_common.friction_pyramid_rows(cfg.friction_mu)
    for k in range(M):
        R_k = st.R_world_body if k == 0 else ref[k].R_world_body
        p_k = st.p_world if k == 0 else ref[k].p_world
        G = np.zeros((6, 12))
        for i in range(4):
            G[0:3, 3 * i : 3 * i + 3] = np.eye(3)
            G[3:6, 3 * i : 3 * i + 3] = R_k.T @ so3.hat(problem.p_feet_world[k, i] - p_k)
        wrench = np.concatenate([f_d[k], tau_d[k]])
        for i in range(6):  # G λ − δF = F^d
            entries = {nx + nu + 12 * k + j: G[i, j] for j in range(12)}
            entries[nx + 6 * k + i] = -1.0
            row(entries, wrench[i], wrench[i])
        lo5, hi5 = qp_common.friction_pyramid_bounds(problem.contact[k], cfg.max_normal_force_n)
        for i in range(4):
            for r in range(5):
                entries = {nx + nu + 12 * k + 3 * i + j: C[r, j] for j in range(3)}
                row(entries, max(lo5[i, r], -1e30), hi5[i, r])
    q_w = np.asarray(cfg.q_weights)
    p_w = np.asarray(cfg.p_weights or cfg.q_weights)
    diag = np.concatenate(
        [np.tile(q_w, N), p_w, np.tile(cfg.r_weights, N), np.full(nl, LAMBDA_REGULARIZATION)]
    )
    lin = np.zeros(n)
    for k in range(M):  # α‖λ − λ̄‖², λ̄ = F^d's force split evenly over the feet in contact
        c = problem.contact[k]
        lam_bar = np.outer(c / max(int(c.sum()), 1), f_d[k]).ravel()
        lin[nx + nu + 12 * k : nx + nu + 12 * k + 12] = -2.0 * LAMBDA_REGULARIZATION * lam_bar
    solver = osqp.OSQP()
    solver.setup(
        P=sp.diags(2.0 * diag, format="csc"),
        q=lin,
        A=sp.csc_matrix(np.array(rows)),
        l=np.array(lo),
        u=np.array(hi),
        verbose=False,
        eps_abs=1e-10,
        eps_rel=1e-10,
        max_iter=200_000,
        polishing=True,
    )
    res = solver.solve(raise_error=False)
    assert str(res.info.status) == "solved", res.info.status
    return np.asarray(res.x[nx + nu : nx + nu + 12]).reshape(4, 3)


@pytest.fixture(scope="module")
def params() -> RigidBodyParams:
    return a1_single_body().params


@pytest.fixture(scope="module")
def recorded() -> list[MpcProblem]:
    """MPC problems of a short closed-loop 0.5 m/s GVMPC trot (every 5th of ~40)."""
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)), WorldConfig(oracle=True))
    ctrl = TrotController(TrotControllerConfig(command=VelocityCommand(vx_mps=0.5)))
    problems: list[MpcProblem] = []
    inner = ctrl.mpc.solve

    def record(problem: MpcProblem) -> MpcSolution:
        problems.append(copy.deepcopy(problem))
        return inner(problem)

    setattr(ctrl.mpc, "solve", record)  # noqa: B010
    run_trial(world, ctrl, RunConfig(duration_s=0.8, record=False))
    return problems[::5]


@pytest.mark.parametrize("form", ["all", "first"])
@pytest.mark.parametrize("linearization", ["exact", "paper"])
def test_reduced_qp_equals_the_full_qp_on_random_problems(
    params: RigidBodyParams, form: str, linearization: str
) -> None:
    cfg = MpcConfig(force_form=form, linearization=linearization, solver_eps=1e-9)
    mpc = Gvmpc(cfg, params)
    rng = np.random.default_rng(11)
    for _ in range(12):
        problem = random_problem(rng)
        sol = mpc.solve(problem)
        assert sol.fallback is None, sol.status
        np.testing.assert_allclose(
            sol.forces_world, full_qp_forces(cfg, params, problem), atol=2e-3
        )
    assert mpc.pattern_count > 1  # several contact patterns, each its own OSQP problem


def test_reduced_qp_equals_the_full_qp_on_recorded_trot_problems(
    params: RigidBodyParams, recorded: list[MpcProblem]
) -> None:
    assert len(recorded) >= 6
    cfg = MpcConfig(solver_eps=1e-9)
    tight = Gvmpc(cfg, params)
    default = Gvmpc(MpcConfig(), params)  # the closed-loop settings, in recorded order
    for problem in recorded:
        reference = full_qp_forces(cfg, params, problem)
        np.testing.assert_allclose(tight.solve(problem).forces_world, reference, atol=2e-3)
        # At the default tolerance the forces stay within 0.5 N of the exact solution
        # (benchmarks/mpc_speed.py: max 0.03 N over 250 recorded problems).
        np.testing.assert_allclose(default.solve(problem).forces_world, reference, atol=0.5)


def test_prepared_patterns_give_the_same_solution(params: RigidBodyParams) -> None:
    rng = np.random.default_rng(5)
    problems = [random_problem(rng) for _ in range(8)]
    cold, prepared = Gvmpc(MpcConfig(), params), Gvmpc(MpcConfig(), params)
    prepared.prepare(p.contact for p in problems)
    assert prepared.pattern_count == len({p.contact.tobytes() for p in problems})
    for p in problems:
        np.testing.assert_allclose(
            prepared.solve(p).forces_world, cold.solve(p).forces_world, atol=1e-9
        )


def test_non_finite_data_falls_back_instead_of_reaching_osqp(params: RigidBodyParams) -> None:
    rng = np.random.default_rng(6)
    problem = random_problem(rng)
    mpc = Gvmpc(MpcConfig(), params)
    good = mpc.solve(problem)
    feet = problem.p_feet_world.copy()
    bad_ref = list(problem.reference)
    bad_ref[3] = RigidBodyState(
        bad_ref[3].p_world, np.array([1e308, 0.0, 0.0]), bad_ref[3].R_world_body, np.zeros(3)
    )
    with np.errstate(all="ignore"):
        sol = mpc.solve(MpcProblem(problem.state, bad_ref, problem.contact, feet))
    assert sol.fallback == "last_good" and mpc.fallback_count == 1
    np.testing.assert_array_equal(sol.forces_world, good.forces_world)


def test_a_non_finite_first_problem_does_not_spoil_the_scaling(params: RigidBodyParams) -> None:
    rng = np.random.default_rng(8)
    problem = random_problem(rng)
    bad_ref = list(problem.reference)
    bad_ref[2] = RigidBodyState(
        bad_ref[2].p_world, np.array([1e308, 0.0, 0.0]), bad_ref[2].R_world_body, np.zeros(3)
    )
    mpc = Gvmpc(MpcConfig(solver_eps=1e-9), params)
    bad = MpcProblem(problem.state, bad_ref, problem.contact, problem.p_feet_world)
    assert mpc.solve(bad).fallback == "static"
    sol = mpc.solve(problem)
    assert sol.fallback is None
    cfg = MpcConfig(solver_eps=1e-9)
    np.testing.assert_allclose(sol.forces_world, full_qp_forces(cfg, params, problem), atol=2e-3)
