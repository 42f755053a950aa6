"""Geometric Variational MPC (GVMPC) of Agrawal et al. (ICRA 2022), as one sparse OSQP QP.

The problem (error states δξ_k in log coordinates about the reference, see
:mod:`stepstone.control.linearization`; wrench deviations δF_k = (world force, body moment);
contact forces λ_k,i, the ground reaction ON foot i, world frame)::

    min  ‖δξ_N‖²_P + Σ_k ‖δξ_k‖²_Q + ‖δF_k‖²_R  + α Σ_{k<M} ‖λ_k − λ̄_k‖²
    s.t. δξ_0 = δξ(0)                             measured error
         δξ_{k+1} = A_k δξ_k + B_k δF_k + c_k      variation-based linearisation
         G_k λ_k = F^d_k + δF_k       (k < M)      grasp map (wrench relation)
         |λx|, |λy| ≤ μ λz,  0 ≤ λz ≤ c_ki λ̄      friction pyramid, unilateral/swing

with M = 1 for the paper's form (``force_form="first"``: contact forces tied to the first
wrench only; δF_k for k ≥ 1 are free) and M = N for ``force_form="all"`` (forces and their
constraints at every horizon step, from the gait's contact schedule).

The QP handed to OSQP is this problem with what is fixed or implied taken out, so that
each solve works on fewer variables and constraints (192 × 240 instead of 312 × 392 for a
trot's typical horizon):

* δξ_0 is the measured error, not a variable (its part of the first dynamics row moves
  to the right-hand side).
* For k < M the wrench deviation is eliminated, δF_k = G_k λ_k − F^d_k: the dynamics
  read δξ_{k+1} − A_k δξ_k − B G_k λ_k = c_k − B F^d_k and the cost ‖δF_k‖²_R becomes
  λᵀ GᵀRG λ − 2 F^dᵀ R G λ (+ const), a dense block per step in P.
* A foot out of contact at step k (c_ki = 0) has no force variable at all (its
  constraints would pin it to zero); friction rows exist only for feet in contact.  λz ≥ 0
  is implied by the pyramid, so each foot has one bound row 0 ≤ λz ≤ λ̄.

The contact schedule over the horizon therefore fixes the sparsity pattern: one OSQP
problem is set up per contact pattern (:class:`_PatternQp`, cached, at most
``MAX_CACHED_PATTERNS``; a trot has about a dozen), and each cycle refills only the values
of the one that fits (OSQP ``update``, no re-setup).  All patterns share one diagonal
scaling of the variables and rows (Ruiz equilibration, the same algorithm OSQP runs,
computed once from the first problem), so OSQP itself runs unscaled: an update then costs
only the numerical refactorisation, not OSQP's ten scaling passes.  Each solve is
warm-started: from the previous cycle's solution if its pattern is unchanged, else from
the pattern's own last solution if that is recent (in a periodic gait, the same phase one
period earlier), else from the previous cycle's primal and dual solution mapped onto the
pattern's variables (in the shared scaled coordinates, no conversion needed).

This is exactly the QP above (tested against a direct assembly of it); the small α term
(toward λ̄_k, the reference force split evenly over the feet in contact) only makes the
force split unique where the wrench leaves it free.  F^d_k is the reference trajectory's
own wrench (for a hovering reference the paper's [m|g|; 0], gravity g = (0, 0, −9.81)
pointing down), and c_k the reference's dynamic residual (zero for a consistent
reference).  The grasp map maps forces to the body wrench: f = Σ λ_i (world),
τ = Rᵀ Σ (p_i − p) × λ_i (body frame, because the discrete angular dynamics are written in
the body frame); step 0 uses the measured R and CoM, later steps the reference's.

A failed solve falls back to the last good forces (if their contact pattern still fits),
then to a static split of the weight, and is counted.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt
import osqp
import scipy.sparse as sp

from stepstone.control import so3_batch
from stepstone.control.linearization import rotation_blocks
from stepstone.control.mpc_types import BoolArray, FloatArray, MpcConfig, MpcProblem, MpcSolution
from stepstone.control.rigid_body import RigidBodyParams
from stepstone.errors import ConfigError

IntArray = npt.NDArray[np.int64]
LAMBDA_REGULARIZATION = 1e-4  # alpha, per N^2: a unique force split, and faster OSQP convergence
MAX_CACHED_PATTERNS = 64  # OSQP problems kept, one per contact pattern (a trot needs ~12)
OSQP_INFTY = 1e30
RUIZ_ITERATIONS = 10  # as OSQP's default ``scaling``
_ACCEPTED = ("solved",)
# OSQP settings (eps and max_iter come from MpcConfig), chosen on recorded trot problems
# (benchmarks/mpc_speed.py): rho = 0.01 is near OSQP's own estimate for this scaled
# problem, and the relaxation alpha = 1.4 needs ~13 iterations where the default 1.6 needs
# ~21, for force errors (against a 1e-9 solve) well below what OSQP's defaults gave.
# Warm-started as below, nearly every solve converges within 14 iterations, so
# convergence is tested every 14 (a test costs about one iteration; a solve that needs
# more goes on to 28).  rho adapts only in the rare solves that need more than 50
# iterations, at a fixed interval (OSQP's default ties it to timing, which makes the
# iterations non-deterministic).
OSQP_SETTINGS: dict[str, Any] = {
    "verbose": False,
    "warm_starting": True,
    "polishing": False,
    "scaling": 0,  # the problem arrives scaled (shared Ruiz scaling, see the module docstring)
    "rho": 0.01,
    "alpha": 1.4,
    "check_termination": 14,
    "adaptive_rho_interval": 50,
}
# A pattern solved at most this many cycles ago warm-starts from its own last solution
# (in a periodic gait: the same phase, one period earlier, which is closer than the last
# cycle's solution of a different pattern: ~13 iterations instead of ~22); older or
# never-solved patterns start from the last cycle's solution mapped onto their variables.
OWN_WARM_START_MAX_AGE = 64


def static_forces(params: RigidBodyParams, contact: np.ndarray) -> FloatArray:
    """Weight split evenly over the feet in contact (the last-resort fallback)."""
    forces = np.zeros((4, 3))
    n = int(np.count_nonzero(contact))
    if n:
        forces[contact, 2] = -params.mass_kg * params.gravity_world[2] / n
    return forces


class _Entries:
    """Structural entries of a sparse matrix, each tied to a position of a source vector
    that is recomputed every cycle (so the CSC data is one gather: ``src[gather]``)."""

    def __init__(self) -> None:
        self.rows: list[IntArray] = []
        self.cols: list[IntArray] = []
        self.src: list[IntArray] = []

    def add(self, rows: Any, cols: Any, src: Any) -> None:
        r, c, s = np.broadcast_arrays(np.asarray(rows), np.asarray(cols), np.asarray(src))
        self.rows.append(r.ravel())
        self.cols.append(c.ravel())
        self.src.append(s.ravel())

    def pattern(self, shape: tuple[int, int]) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        """(indptr, row indices, column indices, gather) of the CSC matrix, entries sorted;
        raises on duplicates (a bug in the pattern)."""
        rows, cols = np.concatenate(self.rows), np.concatenate(self.cols)
        order = np.lexsort((rows, cols))
        rows, cols = rows[order], cols[order]
        if np.any(np.diff(cols * shape[0] + rows) == 0):
            raise ConfigError("GVMPC sparse pattern has duplicate entries")
        indptr = np.searchsorted(cols, np.arange(shape[1] + 1)).astype(np.int64)
        gather = np.concatenate(self.src)[order].astype(np.int64)
        return indptr, rows.astype(np.int64), cols.astype(np.int64), gather


class _Layout:
    """Where each per-cycle quantity lives in the source vectors of A and P, and the
    'full' variable and row spaces (every foot at every step) that all patterns of one
    GVMPC map into."""

    def __init__(self, N: int, M: int) -> None:
        # A sources: constants, then −A_k[6:12, 6:12] (N, 6, 6), then −Δt I⁻¹ R_kᵀ r̂_ki
        # (M, 4, 3, 3): the angular-velocity rows of −B G_k for each foot.
        self.a_one, self.a_minus_one, self.a_minus_dt, self.a_minus_dt_m = 0, 1, 2, 3
        self.a_minus_mu = 4
        self.a_minus_dt_iinv = 5  # 9 entries, row-major
        self.a_rot = 14
        self.a_arm = self.a_rot + 36 * N
        self.a_size = self.a_arm + 36 * M
        # P sources (OSQP's P = 2 × the Hessian): constants 2Q (12), 2P (12), 2R (6), then
        # 2(G_iᵀ R G_j + α δ_ij I) for each step and pair of feet (M, 4, 4, 3, 3).
        self.p_q, self.p_p, self.p_r = 0, 12, 24
        self.p_lam = 30
        self.p_size = self.p_lam + 144 * M
        # Full variables: δξ_1..δξ_N (12N), λ (M, 4, 3), δF (N, 6; steps k >= M only).
        # Full rows: dynamics (12N), friction pyramid and bound (M, 4, 5).
        self.x_lam = 12 * N
        self.x_wrench = self.x_lam + 12 * M
        self.n_full = self.x_wrench + 6 * N
        self.m_full = 12 * N + 20 * M


class _Scaling:
    """Diagonal scaling of the full variables (d), rows (e) and cost (c): OSQP solves for
    x̃ = x / d with rows e·(A x) and cost c·f(x)."""

    def __init__(self, d: FloatArray, e: FloatArray, c: float) -> None:
        self.d, self.e, self.c = d, e, c


def _ruiz(P_upper: sp.csc_matrix, q: FloatArray, A: sp.csc_matrix, iters: int) -> _Scaling:
    """OSQP's modified Ruiz equilibration of the KKT matrix [P Aᵀ; A 0] with cost scaling
    (osqp/src/scaling.c), done here once so that every cycle can reuse it."""
    n, m = P_upper.shape[0], A.shape[0]
    Pw = (P_upper + sp.triu(P_upper, 1).T).tocsc()
    Aw, qw = A.tocsc(copy=True), q.copy()
    d, e, c = np.ones(n), np.ones(m), 1.0

    def limit(v: FloatArray) -> FloatArray:  # OSQP's MIN_SCALING / MAX_SCALING
        return np.where(v < 1e-4, 1.0, np.minimum(v, 1e4))

    def col_norms(M_: sp.csc_matrix) -> FloatArray:
        return np.asarray(abs(M_).max(axis=0).todense()).ravel()

    for _ in range(iters):
        d_t = 1.0 / np.sqrt(limit(np.maximum(col_norms(Pw), col_norms(Aw))))
        e_t = 1.0 / np.sqrt(limit(np.asarray(abs(Aw).max(axis=1).todense()).ravel()))
        Dm, Em = sp.diags(d_t), sp.diags(e_t)
        Pw, Aw, qw = (Dm @ Pw @ Dm).tocsc(), (Em @ Aw @ Dm).tocsc(), d_t * qw
        d, e = d * d_t, e * e_t
        cost = max(float(np.mean(col_norms(Pw))), float(np.abs(qw).max()))
        c_t = 1.0 / float(limit(np.array([cost]))[0])
        Pw, qw, c = Pw * c_t, qw * c_t, c * c_t
    return _Scaling(d, e, c)


class _PatternQp:
    """The OSQP problem of one contact pattern ``contact`` (M, 4) (module docstring).

    Variables: δξ_1..δξ_N (12 each), then per step k: λ_k,i (3 each) for the feet in
    contact if k < M, else δF_k (6).  Rows: dynamics (12 per step), then per (k, foot in
    contact): 4 friction-pyramid rows (≤ 0) and the bound 0 ≤ λz ≤ λ̄.
    """

    def __init__(
        self,
        contact: BoolArray,
        N: int,
        layout: _Layout,
        mu: float,
        max_normal_force_n: float,
        settings: dict[str, Any],
    ) -> None:
        M = contact.shape[0]
        L = layout
        self.contact = contact.copy()
        nx = 12 * N
        col = nx
        lam_cols: list[tuple[int, int, int]] = []  # (k, leg, first column)
        wrench_cols: list[tuple[int, int]] = []  # (k, first column)
        for k in range(N):
            if k < M:
                for foot in np.flatnonzero(contact[k]):
                    lam_cols.append((k, int(foot), col))
                    col += 3
            else:
                wrench_cols.append((k, col))
                col += 6
        n_var = col
        n_fric = len(lam_cols)
        n_rows = nx + 5 * n_fric
        self.n_var, self.n_rows, self.nx = n_var, n_rows, nx
        A, P = _Entries(), _Entries()
        a3, a6, a12 = np.arange(3), np.arange(6), np.arange(12)
        s3, t3 = a3[:, None], a3[None, :]
        var_full = np.empty(n_var, dtype=np.int64)
        row_full = np.empty(n_rows, dtype=np.int64)
        var_full[:nx] = np.arange(nx)
        row_full[:nx] = np.arange(nx)
        # Dynamics rows 12k..12k+11: δξ_{k+1} − A_k δξ_k − (input) = rhs_k.
        for k in range(N):
            r0 = 12 * k
            A.add(r0 + a12, 12 * k + a12, L.a_one)  # δξ_{k+1}
            if k >= 1:
                cp = 12 * (k - 1)  # δξ_k
                rot = L.a_rot + 36 * k
                A.add(r0 + a6, cp + a6, L.a_minus_one)
                A.add(r0 + a3, cp + 3 + a3, L.a_minus_dt)
                A.add(r0 + 6 + s3, cp + 6 + a6[None], rot + 6 * s3 + a6[None])  # η rows
                A.add(r0 + 9 + s3, cp + 9 + t3, rot + 6 * (3 + s3) + 3 + t3)  # ω rows
        # Contact forces (k < M): dynamics columns, friction rows, cost blocks.
        by_step: dict[int, list[tuple[int, int]]] = {}
        for k, leg, c0 in lam_cols:
            by_step.setdefault(k, []).append((leg, c0))
        rows3, cols3 = np.repeat(a3, 3), np.tile(a3, 3)
        for j, (k, leg, c0) in enumerate(lam_cols):
            r0 = 12 * k
            A.add(r0 + 3 + a3, c0 + a3, L.a_minus_dt_m)
            A.add(r0 + 9 + s3, c0 + t3, L.a_arm + 9 * (4 * k + leg) + 3 * s3 + t3)
            fr = nx + 5 * j  # friction rows: ±λx − μλz, ±λy − μλz, then λz
            signs = np.array([L.a_one, L.a_minus_one, L.a_one, L.a_minus_one])
            A.add(fr + np.arange(4), c0 + np.array([0, 0, 1, 1]), signs)
            A.add(fr + np.arange(4), c0 + 2, L.a_minus_mu)
            A.add(fr + 4, c0 + 2, L.a_one)
            # Cost block of step k: 2(G_iᵀRG_j + αδ_ij) for the feet i ≤ j in contact.
            for leg2, c2 in by_step[k]:
                if c2 >= c0:
                    blk = L.p_lam + 9 * (16 * k + 4 * leg + leg2)
                    keep = (c0 + s3 <= c2 + t3).ravel()  # upper triangle
                    P.add(rows3[keep] + c0, cols3[keep] + c2, (blk + 3 * s3 + t3).ravel()[keep])
            var_full[c0 : c0 + 3] = L.x_lam + 3 * (4 * k + leg) + a3
            row_full[fr : fr + 5] = nx + 5 * (4 * k + leg) + np.arange(5)
        # Free wrench deviations (k >= M, the paper's form).
        for k, c0 in wrench_cols:
            r0 = 12 * k
            A.add(r0 + 3 + a3, c0 + a3, L.a_minus_dt_m)
            A.add(r0 + 9 + s3, c0 + 3 + t3, L.a_minus_dt_iinv + 3 * s3 + t3)
            P.add(c0 + a6, c0 + a6, L.p_r + a6)
            var_full[c0 : c0 + 6] = L.x_wrench + 6 * k + a6
        for j in range(N):  # state weights of δξ_1..δξ_N
            P.add(12 * j + a12, 12 * j + a12, (L.p_p if j == N - 1 else L.p_q) + a12)
        self._a_ptr, self._a_rows, self._a_cols, self.a_gather = A.pattern((n_rows, n_var))
        self._p_ptr, self._p_rows, self._p_cols, self.p_gather = P.pattern((n_var, n_var))
        self.var_full, self.row_full = var_full, row_full
        lam_var = np.concatenate([c0 + a3 for _, _, c0 in lam_cols] or [np.zeros(0, int)])
        self.lam_var = lam_var.astype(np.int64)  # columns of the λ variables
        self.lam_full = var_full[self.lam_var] - L.x_lam  # their index in (M, 4, 3)
        self.l_raw = np.zeros(n_rows)
        self.u_raw = np.zeros(n_rows)
        self.l_raw[nx:] = np.tile([-OSQP_INFTY] * 4 + [0.0], n_fric)
        self.u_raw[nx:] = np.tile([0.0] * 4 + [max_normal_force_n], n_fric)
        self.q_raw = np.zeros(n_var)
        self.settings = settings
        self.solver: osqp.OSQP | None = None
        self.solved_at: int | None = None  # Gvmpc.solves at this pattern's last good solve
        self._raw: Any = None  # the compiled solver behind osqp.OSQP, if it has the calls
        self.scaling: _Scaling | None = None

    def matrices(self, a_src: FloatArray, p_src: FloatArray) -> tuple[sp.csc_matrix, sp.csc_matrix]:
        """(P upper triangle, A) unscaled, with these source values."""
        A = sp.csc_matrix(
            (a_src[self.a_gather], self._a_rows, self._a_ptr), shape=(self.n_rows, self.n_var)
        )
        P = sp.csc_matrix(
            (p_src[self.p_gather], self._p_rows, self._p_ptr), shape=(self.n_var, self.n_var)
        )
        A.has_sorted_indices = P.has_sorted_indices = True
        return P, A

    def use_scaling(self, scaling: _Scaling) -> None:
        """Take the pattern's part of the shared scaling: per-entry factors of A and P and
        the scaled constant bounds (infinite bounds stay infinite)."""
        d = scaling.d[self.var_full]
        e = scaling.e[self.row_full]
        self.d, self.e, self.c = d, e, scaling.c
        self.a_fac = e[self._a_rows] * d[self._a_cols]
        self.p_fac = scaling.c * d[self._p_rows] * d[self._p_cols]
        self.q_lam_fac = scaling.c * d[self.lam_var]
        self.e_dyn = e[: self.nx]
        inf = np.abs(self.l_raw) >= OSQP_INFTY
        self.l = np.where(inf, self.l_raw, e * self.l_raw)
        self.u = e * self.u_raw
        self.q = np.zeros(self.n_var)
        self.scaling = scaling

    def setup(self) -> None:
        """Build the OSQP problem (once, any values: the pattern is what matters);
        later cycles only ``update``."""
        n, m = self.n_var, self.n_rows
        A = sp.csc_matrix((np.ones(self._a_rows.size), self._a_rows, self._a_ptr), shape=(m, n))
        eye = (self._p_rows == self._p_cols).astype(np.float64)
        P = sp.csc_matrix((eye, self._p_rows, self._p_ptr), shape=(n, n))
        A.has_sorted_indices = P.has_sorted_indices = True
        self.solver = osqp.OSQP()
        self.solver.setup(P=P, q=np.zeros(n), A=A, l=self.l_raw, u=self.u_raw, **self.settings)
        raw = getattr(self.solver, "_solver", None)
        calls = ("solve", "update_data_vec", "update_data_mat", "warm_start", "info", "solution")
        self._raw = raw if raw is not None and all(hasattr(raw, c) for c in calls) else None

    def update(self, ax: FloatArray, px: FloatArray) -> None:
        """New values: A and P data (scaled, CSC order) and this pattern's q, l, u."""
        if self._raw is not None:  # the same calls osqp.OSQP.update makes, minus its copies
            self._raw.update_data_vec(q=self.q, l=self.l, u=self.u)
            self._raw.update_data_mat(P_x=px, P_i=None, A_x=ax, A_i=None)
        else:
            assert self.solver is not None
            self.solver.update(q=self.q, l=self.l, u=self.u, Ax=ax, Px=px)

    def warm_start(self, x: FloatArray, y: FloatArray) -> None:
        assert self.solver is not None
        if self._raw is not None:
            self._raw.warm_start(x, y)
        else:
            self.solver.warm_start(x=x, y=y)

    def solve(self) -> tuple[str, int, FloatArray | None, FloatArray | None]:
        """(status, iterations, x, y) of one OSQP solve, in the scaled coordinates."""
        assert self.solver is not None
        if self._raw is not None:  # osqp.OSQP.solve without building its result namespace
            self._raw.solve()
            info, sol = self._raw.info, self._raw.solution
            return str(info.status), int(info.iter), sol.x, sol.y
        res = self.solver.solve(raise_error=False)
        return str(res.info.status), int(res.info.iter), res.x, res.y


class Gvmpc:
    """GVMPC stance-force controller.  Satisfies :class:`~stepstone.control.mpc_types.StanceMpc`."""

    name = "gvmpc"

    def __init__(self, config: MpcConfig, params: RigidBodyParams) -> None:
        self.config = config
        self.params = params
        N = config.horizon
        self._N = N
        self._M = N if config.force_form == "all" else 1
        self._layout = L = _Layout(N, self._M)
        self._settings: dict[str, Any] = dict(
            OSQP_SETTINGS,
            eps_abs=config.solver_eps,
            eps_rel=config.solver_eps,
            max_iter=int(config.solver_max_iter),
        )
        dt, m = config.dt_s, params.mass_kg
        self._a_src = np.zeros(L.a_size)
        self._a_src[[L.a_one, L.a_minus_one, L.a_minus_dt, L.a_minus_dt_m, L.a_minus_mu]] = (
            1.0, -1.0, -dt, -dt / m, -config.friction_mu,
        )  # fmt: skip
        self._a_src[L.a_minus_dt_iinv : L.a_minus_dt_iinv + 9] = (
            -dt * params.inertia_inv_body.ravel()
        )
        q = np.asarray(config.q_weights, dtype=np.float64)
        p = np.asarray(config.p_weights or config.q_weights, dtype=np.float64)
        r = np.asarray(config.r_weights, dtype=np.float64)
        self._r_force, self._r_moment = r[0:3], r[3:6]
        self._two_r_moment = 2.0 * self._r_moment
        self._p_src = np.zeros(L.p_size)
        self._p_src[L.p_q : L.p_q + 12] = 2.0 * q  # OSQP minimises ½ xᵀPx
        self._p_src[L.p_p : L.p_p + 12] = 2.0 * p
        self._p_src[L.p_r : L.p_r + 6] = 2.0 * r
        # 2(diag(r_f) + α I) on every (i, i) block and 2 diag(r_f) on every (i, j): the force
        # rows of G are [I I I I]; the moment part is added per cycle.
        p_const = np.zeros((self._M, 4, 4, 3, 3))
        p_const[...] = 2.0 * np.diag(self._r_force)
        p_const[:, np.arange(4), np.arange(4)] += 2.0 * LAMBDA_REGULARIZATION * np.eye(3)
        self._p_const = p_const
        self._p_lam_view = self._p_src[L.p_lam :].reshape(self._M, 4, 4, 3, 3)
        self._a_rot_view = self._a_src[L.a_rot : L.a_arm].reshape(N, 6, 6)
        self._a_arm_view = self._a_src[L.a_arm :].reshape(self._M, 4, 3, 3)
        self._minus_dt_iinv = -dt * params.inertia_inv_body
        # Warm-start vectors in the full (scaled) space, shared by all patterns.
        self._x_full = np.zeros(L.n_full)
        self._y_full = np.zeros(L.m_full)
        self._scaling: _Scaling | None = None
        self._full: _PatternQp | None = None
        self._patterns: OrderedDict[bytes, _PatternQp] = OrderedDict()
        self._current: _PatternQp | None = None  # the pattern of the last good solve
        self._last_good: tuple[FloatArray, np.ndarray] | None = None
        self._fallbacks = 0
        self.solves = 0

    @property
    def fallback_count(self) -> int:
        return self._fallbacks

    @property
    def pattern_count(self) -> int:
        """How many contact patterns have an OSQP problem set up (cached)."""
        return len(self._patterns)

    @property
    def _solver(self) -> osqp.OSQP | None:
        """The OSQP problem of the last solve (for tests and benchmarks that peek)."""
        return None if self._current is None else self._current.solver

    # --- contact patterns ----------------------------------------------------------
    def _pattern(self, contact: BoolArray) -> _PatternQp:
        c = np.ascontiguousarray(contact[: self._M], dtype=bool)
        key = c.tobytes()
        qp = self._patterns.get(key)
        if qp is None:
            cfg = self.config
            qp = _PatternQp(
                c, self._N, self._layout, cfg.friction_mu, cfg.max_normal_force_n, self._settings
            )
            qp.setup()
            self._patterns[key] = qp
            if len(self._patterns) > MAX_CACHED_PATTERNS:
                self._patterns.popitem(last=False)
        else:
            self._patterns.move_to_end(key)
        return qp

    def prepare(self, contact_patterns: Iterable[BoolArray]) -> None:
        """Set up the OSQP problems of these (N, 4) contact schedules ahead of time (the
        controller knows its gait), so the first cycle of each does not pay the setup."""
        for contact in contact_patterns:
            self._pattern(np.asarray(contact, dtype=bool))
        self._full_pattern()

    def _full_pattern(self) -> _PatternQp:
        """The pattern with every foot in contact at every step (no OSQP problem): the
        structure the shared scaling is computed on."""
        if self._full is None:
            cfg = self.config
            self._full = _PatternQp(
                np.ones((self._M, 4), dtype=bool),
                self._N,
                self._layout,
                cfg.friction_mu,
                cfg.max_normal_force_n,
                self._settings,
            )
        return self._full

    def _make_scaling(self, problem: MpcProblem) -> _Scaling:
        """Ruiz scaling of the full problem (every foot in contact) with this cycle's values."""
        full = self._full_pattern()
        self._update(problem, full, scaled=False)
        P, A = full.matrices(self._a_src, self._p_src)
        s = _ruiz(P, full.q_raw, A, RUIZ_ITERATIONS)
        d = np.ones(self._layout.n_full)
        e = np.ones(self._layout.m_full)
        d[full.var_full], e[full.row_full] = s.d, s.e
        return _Scaling(d, e, s.c)

    def _mapped_warm_start(self, qp: _PatternQp) -> tuple[FloatArray, FloatArray]:
        """(x, y) for a pattern without a recent solution of its own: the last good
        solution, in the shared scaled coordinates, restricted to its variables and rows."""
        return self._x_full[qp.var_full], self._y_full[qp.row_full]

    # --- one cycle -------------------------------------------------------------------
    def _update(self, problem: MpcProblem, qp: _PatternQp, scaled: bool = True) -> FloatArray:
        """Write this cycle's values into the source vectors and ``qp``'s q, l, u (scaled,
        or raw into q_raw, l_raw, u_raw); return the measured error δξ_0."""
        cfg, params, N, M = self.config, self.params, self._N, self._M
        dt, m = cfg.dt_s, params.mass_kg
        inertia, inertia_inv = params.inertia_body, params.inertia_inv_body
        ref = problem.reference
        state = problem.state
        p = np.array([r.p_world for r in ref])
        v = np.array([r.v_world for r in ref])
        R = np.array([r.R_world_body for r in ref])
        w = np.array([r.omega_body for r in ref])
        rot, dR = rotation_blocks(params, w[:N], dt, cfg.linearization)
        np.negative(rot, out=self._a_rot_view)
        # Reference wrench F^d_k (inverts the discrete velocity updates) and residual c_k.
        f_d = (m / dt) * (v[1:] - v[:N]) - m * params.gravity_world
        Iw = w @ inertia.T
        momentum = (dR.transpose(0, 2, 1) @ Iw[:N, :, None])[:, :, 0]  # ΔRᵀ I ω
        tau_d = (Iw[1:] - momentum) / dt
        # Rotation residuals log(R_{k+1}ᵀ R_k ΔR_k) and, in the same call, the measured
        # orientation error log(R_dᵀ R) (exact form).
        rel = np.empty((N + 1, 3, 3))
        rel[:N] = R[1:].transpose(0, 2, 1) @ R[:N] @ dR
        R_meas = state.R_world_body
        rel[N] = R[0].T @ R_meas
        logs = so3_batch.log(rel)
        err0 = np.empty(12)
        err0[0:3] = state.p_world - p[0]
        err0[3:6] = state.v_world - v[0]
        if cfg.linearization == "exact":
            err0[6:9] = logs[N]
            err0[9:12] = state.omega_body - w[0]
        else:  # the paper's error approximation
            S = rel[N] - rel[N].T
            err0[6:9] = 0.5 * S[[2, 0, 1], [1, 2, 0]]
            err0[9:12] = state.omega_body - rel[N].T @ w[0]
        # The wrench reproduces v and ω exactly; p and R may be inconsistent in the reference.
        rhs = np.zeros((N, 12))
        rhs[:, 0:3] = p[:N] + dt * v[:N] - p[1:]
        rhs[:, 6:9] = logs[:N]
        # Steps with contact forces: δF = Gλ − F^d moves −B F^d to the right-hand side.
        rhs[:M, 3:6] -= (dt / m) * f_d[:M]
        rhs[:M, 9:12] -= tau_d[:M] @ (dt * inertia_inv.T)
        # δξ_0 is known: A_0 δξ_0 joins the first row.
        rhs[0, 0:3] += err0[0:3] + dt * err0[3:6]
        rhs[0, 3:6] += err0[3:6]
        rhs[0, 6:12] += rot[0] @ err0[6:12]
        # Contact-force columns of −B G_k: −Δt I⁻¹ T_k,i with T = Rᵀ (p_i − p)^ (body moment
        # of a world force); step 0 uses the measured pose.
        R_g, p_g = R[:M].copy(), p[:M].copy()
        R_g[0], p_g[0] = R_meas, state.p_world
        arms = problem.p_feet_world[:M] - p_g[:, None, :]  # (M, 4, 3)
        T = R_g.transpose(0, 2, 1)[:, None] @ so3_batch.hat(arms)  # (M, 4, 3, 3)
        np.matmul(self._minus_dt_iinv, T, out=self._a_arm_view)
        # Wrench cost ‖G_k λ_k − F^d_k‖²_R = λᵀ GᵀRG λ − 2 F^dᵀ R G λ + const, with
        # G_iᵀRG_j = R_f + T_iᵀ R_τ T_j, and α‖λ − λ̄‖² (λ̄: the reference force split
        # evenly over the feet in contact).
        T_t = T.transpose(0, 1, 3, 2).reshape(M, 12, 3)  # rows (i, s): T_i[:, s]
        gtrg = (T_t * self._two_r_moment) @ T_t.transpose(0, 2, 1)  # 2 [(i, s), (j, t)]
        p_lam = self._p_lam_view  # (M, 4, 4, 3, 3) view of the P sources
        np.add(self._p_const, gtrg.reshape(M, 4, 3, 4, 3).transpose(0, 1, 3, 2, 4), out=p_lam)
        c_m = problem.contact[:M]
        lam_bar = (c_m / np.maximum(c_m.sum(axis=1, keepdims=True), 1))[:, :, None] * f_d[:M, None]
        g_rt = (T_t @ (self._r_moment * tau_d[:M])[:, :, None]).reshape(M, 4, 3)  # T_iᵀ R_τ τ_d
        q_full = g_rt + (self._r_force * f_d[:M])[:, None, :] + LAMBDA_REGULARIZATION * lam_bar
        q_lam = -2.0 * q_full.ravel()[qp.lam_full]
        rhs_flat = rhs.ravel()
        if scaled:
            qp.q[qp.lam_var] = qp.q_lam_fac * q_lam
            dyn = qp.e_dyn * rhs_flat
            qp.l[: qp.nx] = dyn
            qp.u[: qp.nx] = dyn
        else:
            qp.q_raw[qp.lam_var] = q_lam
            qp.l_raw[: qp.nx] = rhs_flat
            qp.u_raw[: qp.nx] = rhs_flat
        return err0

    def solve(self, problem: MpcProblem) -> MpcSolution:
        if problem.horizon != self._N:
            raise ConfigError(f"problem horizon {problem.horizon} != MPC horizon {self._N}")
        t0 = time.perf_counter()
        qp = self._pattern(problem.contact)
        status, iters, x, y = "non-finite QP data", 0, None, None
        err0 = np.zeros(12)
        with np.errstate(all="ignore"):  # non-finite data is caught here, not warned about
            scaling = self._scaling
            if scaling is None:  # the first cycle: equilibrate once, from its values
                candidate = self._make_scaling(problem)
                if np.isfinite(candidate.d.sum() + candidate.e.sum() + candidate.c):
                    self._scaling = scaling = candidate
            ok_data = False
            if scaling is not None:
                if qp.scaling is not scaling:
                    qp.use_scaling(scaling)
                err0 = self._update(problem, qp)
                ax = self._a_src[qp.a_gather] * qp.a_fac
                px = self._p_src[qp.p_gather] * qp.p_fac
                ok_data = bool(np.isfinite(ax.sum() + px.sum() + qp.l[: qp.nx].sum() + qp.q.sum()))
        t1 = time.perf_counter()
        if ok_data:
            qp.update(ax, px)
            if qp is not self._current and (
                qp.solved_at is None or self.solves - qp.solved_at > OWN_WARM_START_MAX_AGE
            ):  # no recent solution of its own: map the last cycle's over
                qp.warm_start(*self._mapped_warm_start(qp))
            t1 = time.perf_counter()
            status, iters, x, y = qp.solve()
        t2 = time.perf_counter()
        self.solves += 1
        contact = problem.contact[0]
        ok = status in _ACCEPTED and x is not None and y is not None and np.isfinite(x.sum())
        if ok and scaling is not None:
            assert x is not None and y is not None
            self._current = qp
            qp.solved_at = self.solves
            L = self._layout
            self._x_full[L.x_lam : L.x_wrench] = 0.0
            self._x_full[qp.var_full] = x
            self._y_full[qp.row_full] = y
            unscaled = self._x_full * scaling.d
            lam = unscaled[L.x_lam : L.x_lam + 12].reshape(4, 3)
            lam[~contact] = 0.0
            self._last_good = (lam.copy(), contact.copy())
            predicted = np.concatenate([err0[None], unscaled[: L.x_lam].reshape(self._N, 12)])
            return MpcSolution(lam, status, t2 - t1, t2 - t0, None, predicted, iters)
        self._fallbacks += 1
        self._current = None  # warm-start the next solve from the last good solution
        qp.solved_at = None  # and never from this pattern's failed iterate
        if self._last_good is not None and np.array_equal(self._last_good[1], contact):
            forces = self._last_good[0].copy()
            return MpcSolution(forces, status, t2 - t1, t2 - t0, "last_good", None, iters)
        forces = static_forces(self.params, contact)
        return MpcSolution(forces, status, t2 - t1, t2 - t0, "static", None, iters)
