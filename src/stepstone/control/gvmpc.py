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

The QP handed to OSQP is exactly this problem (tested against a direct assembly of it)
with δξ_0, the wrench deviations of the steps with forces and the force variables of feet
out of contact eliminated: :mod:`~stepstone.control.gvmpc_values`, which also states F^d_k,
c_k, the grasp map and the α term, fills its numbers each cycle.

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

from stepstone.control.gvmpc_qp import (
    RUIZ_ITERATIONS,
    PatternLayout,
    PatternQp,
    RuizScaling,
    ruiz_scaling,
)
from stepstone.control.gvmpc_values import QpValues
from stepstone.control.mpc_types import BoolArray, FloatArray, MpcConfig, MpcProblem, MpcSolution
from stepstone.errors import ConfigError
from stepstone.robot.single_body import RigidBodyParams

IntArray = npt.NDArray[np.int64]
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
        self._values = QpValues(config, params, L)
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
        self._values.fill(problem, full, scaled=False)
        P, A = full.matrices(self._values.a_src, self._values.p_src)
        s = ruiz_scaling(P, full.q_raw, A, RUIZ_ITERATIONS)
        d = np.ones(self._layout.n_full)
        e = np.ones(self._layout.m_full)
        d[full.var_full], e[full.row_full] = s.d, s.e
        return RuizScaling(d, e, s.c)

    def _mapped_warm_start(self, qp: PatternQp) -> tuple[FloatArray, FloatArray]:
        """(x, y) for a pattern without a recent solution of its own: the last good
        solution, in the shared scaled coordinates, restricted to its variables and rows."""
        return self._x_full[qp.var_full], self._y_full[qp.row_full]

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
                err0 = self._values.fill(problem, qp)
                ax = self._values.a_src[qp.a_gather] * qp.a_fac
                px = self._values.p_src[qp.p_gather] * qp.p_fac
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
