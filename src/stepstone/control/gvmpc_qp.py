"""The per-contact-pattern OSQP problem of the GVMPC (:mod:`stepstone.control.gvmpc`).

:class:`PatternQp` holds one reduced QP — the sparsity of its matrices fixed by the contact
pattern over the horizon — set up once in OSQP and refilled in place each cycle;
:class:`SparseEntries` maps source vectors onto the structural entries of a sparse
matrix; :func:`ruiz_scaling` is the one-time diagonal equilibration all patterns share
(the algorithm OSQP runs, so OSQP itself can run unscaled and an update only
refactorises).  The problem's statement and the reduction are in the GVMPC module's
docstring.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import osqp
import scipy.sparse as sp

from stepstone.control.mpc_types import BoolArray, FloatArray
from stepstone.errors import ConfigError

IntArray = npt.NDArray[np.int64]
OSQP_INFTY = 1e30
RUIZ_ITERATIONS = 10  # as OSQP's default ``scaling``


class SparseEntries:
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


class PatternLayout:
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


class RuizScaling:
    """Diagonal scaling of the full variables (d), rows (e) and cost (c): OSQP solves for
    x̃ = x / d with rows e·(A x) and cost c·f(x)."""

    def __init__(self, d: FloatArray, e: FloatArray, c: float) -> None:
        self.d, self.e, self.c = d, e, c


def ruiz_scaling(
    P_upper: sp.csc_matrix, q: FloatArray, A: sp.csc_matrix, iters: int
) -> RuizScaling:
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
    return RuizScaling(d, e, c)


class PatternQp:
    """The OSQP problem of one contact pattern ``contact`` (M, 4) (module docstring).

    Variables: δξ_1..δξ_N (12 each), then per step k: λ_k,i (3 each) for the feet in
    contact if k < M, else δF_k (6).  Rows: dynamics (12 per step), then per (k, foot in
    contact): 4 friction-pyramid rows (≤ 0) and the bound 0 ≤ λz ≤ λ̄.
    """

    def __init__(
        self,
        contact: BoolArray,
        N: int,
        layout: PatternLayout,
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
        A, P = SparseEntries(), SparseEntries()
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
        self.scaling: RuizScaling | None = None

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

    def use_scaling(self, scaling: RuizScaling) -> None:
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
