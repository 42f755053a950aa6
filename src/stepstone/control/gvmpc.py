"""Geometric Variational MPC (GVMPC) of Agrawal et al. (ICRA 2022), as one sparse OSQP QP.

Decision variables, stacked: error states δξ_0..δξ_N (12 each, log coordinates about
the reference, see :mod:`stepstone.control.linearization`), wrench deviations
δF_0..δF_{N-1} (6 each: world force, body moment), and contact forces λ_j (12 each,
ground reaction ON the feet, world frame) for j in 0..M-1, where M = 1 for the paper's
form (``force_form="first"``: forces tied to the first wrench only) and M = N for
``force_form="all"`` (forces and their constraints at every horizon step, from the gait's
contact schedule).

    min  ‖δξ_N‖²_P + Σ_k ‖δξ_k‖²_Q + ‖δF_k‖²_R  + α Σ_j ‖λ_j − λ̄_j‖²
    s.t. δξ_0 = δξ(0)                             measured error
         δξ_{k+1} = A_k δξ_k + B_k δF_k + c_k      variation-based linearisation
         G_j λ_j = F^d_j + δF_j                    grasp map (wrench relation)
         |λx|, |λy| ≤ μ λz,  0 ≤ λz ≤ c_ij λ̄      friction pyramid, unilateral/swing

The small α term (toward λ̄_j, the reference force split evenly over the feet in
contact) only makes the force split unique where the wrench leaves it free; it pulls
toward a split that already produces F^d_j, so it biases nothing else.
F^d_k is the reference trajectory's own wrench (``reference_wrench``: for a hovering
reference it is the paper's [m|g|; 0], gravity g = (0, 0, -9.81) pointing down), and c_k
is the reference's dynamic residual (zero for a consistent reference).  The grasp map
maps forces to the body wrench: f = Σ λ_i (world), τ = Rᵀ Σ (p_i − p) × λ_i (body frame,
because the discrete angular dynamics are written in the body frame); step 0 uses the
measured R and CoM, later steps the reference's.

The sparse problem is built once; each cycle only its values are refilled (OSQP
``update``, no re-setup) and the solver is warm-started.  A failed solve falls back to
the last good forces (if their contact pattern still fits), then to a static split of
the weight, and is counted.
"""

from __future__ import annotations

import time

import numpy as np
import osqp
import scipy.sparse as sp

from stepstone.control import so3_batch
from stepstone.control.linearization import error_state, error_state_log, rotation_blocks
from stepstone.control.mpc_types import FloatArray, MpcConfig, MpcProblem, MpcSolution
from stepstone.control.qp_common import CscPattern, SparseBuilder
from stepstone.control.rigid_body import RigidBodyParams
from stepstone.errors import ConfigError

LAMBDA_REGULARIZATION = 1e-4  # alpha, per N^2: a unique force split, and faster OSQP convergence
_ACCEPTED = ("solved",)


def static_forces(params: RigidBodyParams, contact: np.ndarray) -> FloatArray:
    """Weight split evenly over the feet in contact (the last-resort fallback)."""
    forces = np.zeros((4, 3))
    n = int(np.count_nonzero(contact))
    if n:
        forces[contact, 2] = -params.mass_kg * params.gravity_world[2] / n
    return forces


def _structural_masks() -> dict[str, np.ndarray]:
    """Which entries of each constraint block can be nonzero (the rest are left out)."""
    top = np.eye(6, dtype=bool)
    top[0:3, 3:6] = np.eye(3, dtype=bool)
    rot = np.zeros((6, 6), dtype=bool)
    rot[0:3, :] = True  # η row: ΔRᵀ and the η-ω block
    rot[3:6, 3:6] = True  # ω row: a_ω
    grasp = np.zeros((6, 12), dtype=bool)
    fric = np.zeros((16, 12), dtype=bool)
    uni = np.zeros((4, 12), dtype=bool)
    for i in range(4):
        grasp[0:3, 3 * i : 3 * i + 3] = np.eye(3, dtype=bool)  # force rows
        grasp[3:6, 3 * i : 3 * i + 3] = True  # moment rows: Rᵀ (p_i − p)^
        fric[4 * i : 4 * i + 2, [3 * i, 3 * i + 2]] = True  # ±λx − μ λz
        fric[4 * i + 2 : 4 * i + 4, [3 * i + 1, 3 * i + 2]] = True  # ±λy − μ λz
        uni[i, 3 * i + 2] = True
    eye12 = np.eye(12, dtype=bool)
    return {"top": top, "rot": rot, "grasp": grasp, "fric": fric, "uni": uni, "eye12": eye12}


_MASKS = _structural_masks()


class Gvmpc:
    """GVMPC stance-force controller.  Satisfies :class:`~stepstone.control.mpc_types.StanceMpc`."""

    name = "gvmpc"

    def __init__(self, config: MpcConfig, params: RigidBodyParams) -> None:
        self.config = config
        self.params = params
        N = config.horizon
        self._N = N
        self._M = N if config.force_form == "all" else 1
        self._nx, self._nu = 12 * (N + 1), 6 * N
        n_var = self._nx + self._nu + 12 * self._M
        n_rows = 12 + 12 * N + self._M * (6 + 16 + 4)
        self._rows_dyn = 12 + 12 * np.arange(N)[:, None] + np.arange(12)
        self._rows_wrench = 12 + 12 * N + 6 * np.arange(self._M)[:, None] + np.arange(6)
        self._row_fric = 12 + 12 * N + 6 * self._M
        self._rows_uni = self._row_fric + 16 * self._M + 4 * np.arange(self._M)[:, None]
        self._rows_uni = self._rows_uni + np.arange(4)
        self._pattern = self._build_pattern((n_rows, n_var))
        self._values = np.zeros(self._pattern.nnz)
        self._fill_constant_values()
        self._q = np.zeros(n_var)
        self._l = np.zeros(n_rows)
        self._u = np.zeros(n_rows)
        self._l[self._row_fric : self._row_fric + 16 * self._M] = -np.inf
        self._solver = osqp.OSQP()
        self._solver.setup(
            P=self._cost_matrix(),
            q=self._q,
            A=self._pattern.matrix(self._values),
            l=self._l,
            u=self._u,
            verbose=False,
            warm_starting=True,
            polishing=False,
            eps_abs=config.solver_eps,
            eps_rel=config.solver_eps,
            max_iter=int(config.solver_max_iter),
            check_termination=10,
        )
        self._last_good: tuple[FloatArray, np.ndarray] | None = None
        self._fallbacks = 0
        self.solves = 0

    # --- the fixed sparsity pattern ----------------------------------------------------
    def _x(self, k: int) -> int:
        return 12 * k

    def _dF(self, k: int) -> int:
        return self._nx + 6 * k

    def _lam(self, j: int) -> int:
        return self._nx + self._nu + 12 * j

    def _build_pattern(self, shape: tuple[int, int]) -> CscPattern:
        b, N, M, m = SparseBuilder(), self._N, self._M, _MASKS
        init = b.masked(0, 0, m["eye12"])
        row = 12
        top, rot, bf, bt, nxt = [], [], [], [], []
        for k in range(N):
            top.append(b.masked(row, self._x(k), m["top"]))  # A[0:6, 0:6]: p, v rows
            rot.append(b.masked(row + 6, self._x(k) + 6, m["rot"]))  # A[6:12, 6:12]
            bf.append(b.diag(row + 3, self._dF(k), 3))  # B[3:6, 0:3] = dt/m I
            bt.append(b.dense(row + 9, self._dF(k) + 3, 3, 3))  # B[9:12, 3:6] = dt I^-1
            nxt.append(b.diag(row, self._x(k + 1), 12))  # -I
            row += 12
        grasp = [b.masked(row + 6 * j, self._lam(j), m["grasp"]) for j in range(M)]
        minus_dF = [b.diag(row + 6 * j, self._dF(j), 6) for j in range(M)]
        row += 6 * M
        fric = [b.masked(row + 16 * j, self._lam(j), m["fric"]) for j in range(M)]
        row += 16 * M
        uni = [b.masked(row + 4 * j, self._lam(j), m["uni"]) for j in range(M)]

        def idx(slices: list[slice]) -> np.ndarray:
            return np.stack([np.arange(s.start, s.stop) for s in slices])

        self._i_init, self._i_top, self._i_rot = idx([init]), idx(top), idx(rot)
        self._i_bf, self._i_bt, self._i_next = idx(bf), idx(bt), idx(nxt)
        self._i_grasp, self._i_minus_dF = idx(grasp), idx(minus_dF)
        self._i_fric, self._i_uni = idx(fric), idx(uni)
        return b.finalize(shape)

    def _fill_constant_values(self) -> None:
        cfg, params, v, m = self.config, self.params, self._values, _MASKS
        dt, mu = cfg.dt_s, cfg.friction_mu
        top = np.eye(6)
        top[0:3, 3:6] = dt * np.eye(3)
        v[self._i_init] = np.eye(12)[m["eye12"]]
        v[self._i_top] = top[m["top"]]
        v[self._i_bf] = dt / params.mass_kg
        v[self._i_bt] = (dt * params.inertia_inv_body).ravel()
        v[self._i_next] = -1.0
        v[self._i_minus_dF] = -1.0
        fric = np.zeros((16, 12))
        uni = np.zeros((4, 12))
        for i in range(4):
            fric[4 * i : 4 * i + 4, 3 * i : 3 * i + 3] = [
                [1, 0, -mu],
                [-1, 0, -mu],
                [0, 1, -mu],
                [0, -1, -mu],
            ]
            uni[i, 3 * i + 2] = 1.0
        v[self._i_fric] = fric[m["fric"]]
        v[self._i_uni] = uni[m["uni"]]

    def _cost_matrix(self) -> sp.csc_matrix:
        cfg = self.config
        q = np.asarray(cfg.q_weights, dtype=np.float64)
        p = np.asarray(cfg.p_weights or cfg.q_weights, dtype=np.float64)
        r = np.asarray(cfg.r_weights, dtype=np.float64)
        lam = np.full(12 * self._M, LAMBDA_REGULARIZATION)
        diag = np.concatenate([np.tile(q, self._N), p, np.tile(r, self._N), lam])
        return sp.diags(2.0 * diag, format="csc")  # OSQP minimises ½ xᵀPx

    @property
    def fallback_count(self) -> int:
        return self._fallbacks

    # --- one cycle -----------------------------------------------------------------
    def _update(self, problem: MpcProblem) -> None:
        cfg, params, N, M = self.config, self.params, self._N, self._M
        dt = cfg.dt_s
        ref = problem.reference
        p = np.array([r.p_world for r in ref])
        v = np.array([r.v_world for r in ref])
        R = np.array([r.R_world_body for r in ref])
        w = np.array([r.omega_body for r in ref])
        err = error_state_log if cfg.linearization == "exact" else error_state
        self._l[0:12] = self._u[0:12] = err(problem.state, ref[0])
        rot, dR = rotation_blocks(params, w[:N], dt, cfg.linearization)
        self._values[self._i_rot] = rot[:, _MASKS["rot"]]
        # Reference wrench F^d_k (inverts the discrete velocity updates) and residual c_k.
        inertia = params.inertia_body
        f_d = params.mass_kg * ((v[1:] - v[:N]) / dt - params.gravity_world)
        momentum = np.einsum("nji,jk,nk->ni", dR, inertia, w[:N])  # ΔRᵀ I ω
        tau_d = (w[1:] @ inertia.T - momentum) / dt
        # The wrench reproduces v and ω exactly; p and R may be inconsistent in the reference.
        c = np.zeros((N, 12))
        c[:, 0:3] = p[:N] + dt * v[:N] - p[1:]
        c[:, 6:9] = so3_batch.log(np.swapaxes(R[1:], -1, -2) @ R[:N] @ dR)
        self._l[self._rows_dyn] = self._u[self._rows_dyn] = -c
        # Grasp maps: force rows [I I I I]; moment rows Rᵀ (p_i − p)^ (body frame).
        R_g, p_g = R[:M].copy(), p[:M].copy()
        R_g[0], p_g[0] = problem.state.R_world_body, problem.state.p_world
        arms = problem.p_feet_world[:M] - p_g[:, None, :]  # (M, 4, 3)
        G = np.zeros((M, 6, 4, 3))
        G[:, 0:3] = np.eye(3)[None, :, None, :]
        G[:, 3:6] = np.einsum("mji,mfjk->mifk", R_g, so3_batch.hat(arms))
        self._values[self._i_grasp] = G.reshape(M, 6, 12)[:, _MASKS["grasp"]]
        wrench = np.concatenate([f_d[:M], tau_d[:M]], axis=1)
        self._l[self._rows_wrench] = self._u[self._rows_wrench] = wrench
        self._u[self._rows_uni] = problem.contact[:M] * cfg.max_normal_force_n
        # Linear cost term of α‖λ − λ̄‖²: λ̄ = reference force split over the feet in contact.
        c_m = problem.contact[:M]
        n_contact = np.maximum(c_m.sum(axis=1, keepdims=True), 1)
        lam_bar = (c_m / n_contact)[:, :, None] * f_d[:M, None, :]
        self._q[self._nx + self._nu :] = -2.0 * LAMBDA_REGULARIZATION * lam_bar.ravel()

    def solve(self, problem: MpcProblem) -> MpcSolution:
        if problem.horizon != self._N:
            raise ConfigError(f"problem horizon {problem.horizon} != MPC horizon {self._N}")
        t0 = time.perf_counter()
        self._update(problem)
        self._solver.update(q=self._q, Ax=self._pattern.data(self._values), l=self._l, u=self._u)
        t1 = time.perf_counter()
        result = self._solver.solve(raise_error=False)
        t2 = time.perf_counter()
        self.solves += 1
        status = str(result.info.status)
        contact = problem.contact[0]
        if status in _ACCEPTED and result.x is not None and np.isfinite(result.x).all():
            lam = result.x[self._lam(0) : self._lam(0) + 12].reshape(4, 3).copy()
            lam[~contact] = 0.0
            self._last_good = (lam, contact.copy())
            predicted = result.x[: self._nx].reshape(self._N + 1, 12)
            return MpcSolution(lam, status, t2 - t1, t2 - t0, None, predicted)
        self._fallbacks += 1
        if self._last_good is not None and np.array_equal(self._last_good[1], contact):
            return MpcSolution(self._last_good[0].copy(), status, t2 - t1, t2 - t0, "last_good")
        return MpcSolution(static_forces(self.params, contact), status, t2 - t1, t2 - t0, "static")
