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
problem is set up per contact pattern (:class:`~stepstone.control.gvmpc_qp.PatternQp`,
cached, at most ``MAX_CACHED_PATTERNS``; a trot has about a dozen), and each cycle refills
only the values of the one that fits (OSQP ``update``, no re-setup). All patterns share
one diagonal scaling of the variables and rows (Ruiz equilibration, the same algorithm
OSQP runs, computed once from the first problem), so OSQP itself runs unscaled: an update
then costs only the numerical refactorisation, not OSQP's ten scaling passes. Each solve
is warm-started: from the previous cycle's solution if its pattern is unchanged, else from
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

from stepstone.control import so3_batch
from stepstone.control.gvmpc_qp import (
    RUIZ_ITERATIONS,
    PatternLayout,
    PatternQp,
    RuizScaling,
    ruiz_scaling,
)
from stepstone.control.linearization import rotation_blocks
from stepstone.control.mpc_types import BoolArray, FloatArray, MpcConfig, MpcProblem, MpcSolution
from stepstone.errors import ConfigError
from stepstone.robot.single_body import RigidBodyParams

IntArray = npt.NDArray[np.int64]
LAMBDA_REGULARIZATION = 1e-4  # alpha, per N^2: a unique force split, and faster OSQP convergence
MAX_CACHED_PATTERNS = 64  # OSQP problems kept, one per contact pattern (a trot needs ~12)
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


class Gvmpc:
    """GVMPC stance-force controller.  Satisfies :class:`~stepstone.control.mpc_types.StanceMpc`."""

    name = "gvmpc"

    def __init__(self, config: MpcConfig, params: RigidBodyParams) -> None:
        self.config = config
        self.params = params
        N = config.horizon
        self._N = N
        self._M = N if config.force_form == "all" else 1
        self._layout = L = PatternLayout(N, self._M)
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
        self._scaling: RuizScaling | None = None
        self._full: PatternQp | None = None
        self._patterns: OrderedDict[bytes, PatternQp] = OrderedDict()
        self._current: PatternQp | None = None  # the pattern of the last good solve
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
    def _pattern(self, contact: BoolArray) -> PatternQp:
        c = np.ascontiguousarray(contact[: self._M], dtype=bool)
        key = c.tobytes()
        qp = self._patterns.get(key)
        if qp is None:
            cfg = self.config
            qp = PatternQp(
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

    def _full_pattern(self) -> PatternQp:
        """The pattern with every foot in contact at every step (no OSQP problem): the
        structure the shared scaling is computed on."""
        if self._full is None:
            cfg = self.config
            self._full = PatternQp(
                np.ones((self._M, 4), dtype=bool),
                self._N,
                self._layout,
                cfg.friction_mu,
                cfg.max_normal_force_n,
                self._settings,
            )
        return self._full

    def _make_scaling(self, problem: MpcProblem) -> RuizScaling:
        """Ruiz scaling of the full problem (every foot in contact) with this cycle's values."""
        full = self._full_pattern()
        self._update(problem, full, scaled=False)
        P, A = full.matrices(self._a_src, self._p_src)
        s = ruiz_scaling(P, full.q_raw, A, RUIZ_ITERATIONS)
        d = np.ones(self._layout.n_full)
        e = np.ones(self._layout.m_full)
        d[full.var_full], e[full.row_full] = s.d, s.e
        return RuizScaling(d, e, s.c)

    def _mapped_warm_start(self, qp: PatternQp) -> tuple[FloatArray, FloatArray]:
        """(x, y) for a pattern without a recent solution of its own: the last good
        solution, in the shared scaled coordinates, restricted to its variables and rows."""
        return self._x_full[qp.var_full], self._y_full[qp.row_full]

    # --- one cycle -------------------------------------------------------------------
    def _update(self, problem: MpcProblem, qp: PatternQp, scaled: bool = True) -> FloatArray:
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
