"""Two-step-periodic trotting gaits of the A1 by direct collocation (IPOPT through CasADi).

Phases QS0 DS0 QS1 DS1 QS2 DS2 QS3 DS3 (:data:`stepstone.trajopt.hybrid.PHASES`); DS0 and
DS2 stand on FR + RL, DS1 and DS3 on FL + RR.  World frame: flat ground z = 0, x forward;
a foot in contact has its sphere centre at z = r = FOOT_RADIUS_M.  State q in the paper's
coordinates (p_world m; ZYX Euler rad; joints rad); blocks of x: :mod:`trot_layout`.

**Step lengths** (:mod:`stepstone.library.step_lengths`).  Step j is DS_j.  s_j = (s_j(0),
s_j(1)) are the world-x displacements [m] (touchdown minus lift-off foothold, positive
forward) of the left and the right foot that swing in step j: step 0 moves FL by s_0(0)
and RR by s_0(1), step 1 moves RL by s_1(0) and FR by s_1(1), step 2 moves FL, RR by
s_2, step 3 moves RL, FR by s_3; no step changes a foothold's y (= ±foot_y_m).  The gait
γ(l0, l1) has s_0 = l0, s_1 = l1 and s_2 = Δ − l0, s_3 = Δ − l1 with Δ = min + max of the
four entries of l0, l1, so that every foot and the base move Δ per cycle.  The NLP takes
all four steps as its parameter p = vec(s) (8,), so it is built once and also solves other
consistent step sequences (:meth:`TrotNlp.solve_steps`), e.g. mirrored ones.

**Collocation**: trapezoidal on (q, q̇) with q̈ a variable, in each phase of N nodes and
duration T (a variable), h = T / (N − 1).  At every node: the manipulator equation with the
contact forces of the phase's contact set C; for every foot in C the acceleration
constraint J q̈ + J̇ q̇ = 0 and, from the second node on, position = foothold and J q̇ = 0.
To make position, velocity and acceleration constraints at all nodes consistent with the
trapezoidal rule, the collocation equations carry the projection terms of Posa,
Kuindersma & Tedrake (ICRA 2016)::

    q_{k+1} − q_k = h/2 (q̇_k + q̇_{k+1}) + J_C(q_{k+1})ᵀ γ_k
    q̇_{k+1} − q̇_k = h/2 (q̈_k + q̈_{k+1}) + J_C(q_{k+1})ᵀ η_k

(γ, η free; they vanish as h → 0).  Objective (trapezoid rule over every phase)::

    Σ_phases ∫ ‖τ‖² + w_Θ ‖Θ‖² + w_a ‖q̈‖² dt,   w_Θ = 1000 N² m²/rad², w_a = 1e-6

— the paper's torque-squared energy plus a posture term (see ``posture_weight`` in
:class:`TrotNlpConfig`: without it the optimum leans the trunk to its bounds) and a tiny
acceleration regulariser.

**Constraints**: |τ| ≤ 33.5 N m; joint ranges; |q̇_joint| ≤ 21 rad/s; λ_z ≥ 0 and the
friction pyramid |λ_x|, |λ_y| ≤ μ/√2 λ_z (inscribed in the cone μ = 0.6); swing feet z ≥ r
at interior DS nodes and ≥ r + clearance (4 s (1 − s))² (s = normalised DS time), touchdown
at the last DS node on the new foothold with ṗ_z ∈ [−0.3, −0.05] m/s; impact at each DS → QS
switch (:mod:`stepstone.trajopt.hybrid`: D (q̇⁺ − q̇⁻) = J_cᵀ Λ, J_c q̇⁺ = 0 for all four
feet; Λ_z ≥ 0 and Λ in the pyramid for the landing pair, see below); lift-off at the end of
each QS phase with the lifting pair's force zero (the QS → DS switch happens at a free time,
the end of the variable-length QS phase); identity reset QS → DS; two-step periodicity q(QS0
start) = q⁺(after DS3) − Δ e_x, q̇(QS0 start) = q̇⁺ (yaw and lateral position periodic);
gauge base x(QS0 start) = 0; box bounds of :mod:`trot_bounds` (base height 0.22–0.30 m,
|roll|, |pitch|, |yaw| ≤ 0.2 rad).

The impact's unilateral and friction conditions (Λ_z ≥ 0, Λ in the pyramid) are imposed
on the *landing* pair only.  The already-standing pair's impulses are left free: in the
rigid four-contact impact the landing impulse lifts the body, so the standing feet need a
small downward (pulling) impulse to stay put; with Λ_z ≥ 0 imposed there too, IPOPT
drove those impulses to the bound and found no feasible touchdown with ṗ_z < 0.  In the
solved gaits the standing feet's impulses are 5–20 % of the landing pair's.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.errors import ConfigError
from stepstone.library.gait import GaitParameters
from stepstone.library.phases import PHASES
from stepstone.library.step_lengths import SWING_LEGS, check_steps, complete_steps
from stepstone.robot import a1
from stepstone.trajopt.bounds import variable_bounds
from stepstone.trajopt.gait_fit import gait_from_trajectory
from stepstone.trajopt.guess import initial_guess
from stepstone.trajopt.hybrid import a1_hybrid_model
from stepstone.trajopt.layout import (
    Constraints,
    PhaseTrajectory,
    TrotLayout,
    TrotNlpConfig,
    friction_rows,
    full_legs,
    unpack,
)
from stepstone.trajopt.solution_symmetry import (
    shift_bound_multipliers,
    shift_constraint_rows,
    shift_solution,
)
from stepstone.trajopt.solver import GaitSolution, build_derivatives, make_solver

FloatArray = NDArray[np.float64]
SXExpr = Any  # CasADi SX expression (casadi is untyped)


class TrotNlp:
    """The gait NLP, built once; :meth:`solve` / :meth:`solve_steps` run IPOPT on it."""

    def __init__(self, config: TrotNlpConfig | None = None) -> None:
        self.config = config or TrotNlpConfig()
        self.layout = TrotLayout(self.config)
        self.model = a1_hybrid_model(self.config.symmetric_model)
        t0 = time.perf_counter()
        x = ca.SX.sym("x", self.layout.n)
        p = ca.SX.sym("p", 8)
        f, con = self._build(x, p)
        self.constraint_names = con.names
        self._lbg, self._ubg = np.concatenate(con.lb), np.concatenate(con.ub)
        self._nlp = {"x": x, "p": p, "f": f, "g": ca.vertcat(*con.exprs)}
        self._g_fun = ca.Function("g", [x, p], [self._nlp["g"]])
        self._f_fun = ca.Function("f", [x, p], [self._nlp["f"]])
        self._lbx, self._ubx = variable_bounds(self.layout)
        self._solvers: dict[bool, Any] = {}
        self._derivs: dict[str, Any] | None = None
        self._g_perm: NDArray[np.intp] | None = None
        self.build_time_s = time.perf_counter() - t0

    @property
    def n_variables(self) -> int:
        """Length of x."""
        return self.layout.n

    @property
    def n_constraints(self) -> int:
        """Length of g."""
        return len(self._lbg)

    def _build(self, x: SXExpr, p: SXExpr) -> tuple[SXExpr, Constraints]:
        cfg, L, model = self.config, self.layout, self.model
        con, obj = Constraints(), type(x)(0)
        r, mu_eff = a1.FOOT_RADIUS_M, cfg.mu / np.sqrt(2.0)
        y_feet = a1.LEG_SIDE_SIGN * cfg.foot_y_m

        def blk(idx: Any) -> SXExpr:
            rows, cols = idx.shape
            a = int(idx[0, 0])
            return ca.reshape(x[a : a + rows * cols], rows, cols)

        def foothold(leg: int, k_done: int) -> SXExpr:
            dx = type(x)(0)
            for j in range(k_done):
                for side, sw in enumerate(SWING_LEGS[j % 2]):
                    if sw == leg:
                        dx = dx + p[2 * j + side]
            return ca.vertcat(x[int(L.f0x[leg])] + dx, y_feet[leg], r)

        delta: SXExpr = ca.sum1(p)
        delta = delta / 4.0  # Δ = mean per-foot displacement per cycle
        nodes = []
        for i, (ph, pl) in enumerate(zip(PHASES, L.phases, strict=True)):
            N, C = pl.n_nodes, pl.contacts
            h = x[pl.T] / (N - 1)
            Q, DQ, DDQ, TAU = blk(pl.q), blk(pl.dq), blk(pl.ddq), blk(pl.tau)
            LAM, GAM, ETA = blk(pl.lam), blk(pl.gam), blk(pl.eta)
            nodes.append((Q, DQ))
            rows = [3 * leg + j for leg in C for j in range(3)]
            res, pf, vf, af = model.node.map(N)(Q, DQ, DDQ, TAU, full_legs(LAM, C))
            con.add(f"{ph.name}:dynamics", res)
            con.add(f"{ph.name}:contact_acc", af[rows, :])
            held = ca.repmat(ca.vertcat(*[foothold(leg, i // 2) for leg in C]), 1, N - 1)
            con.add(f"{ph.name}:contact_pos", pf[rows, 1:] - held)
            con.add(f"{ph.name}:contact_vel", vf[rows, 1:])
            if ph.kind == "QS":
                con.add(f"{ph.name}:impact_vel", vf[:, 0])  # J_c q̇⁺ = 0, all four feet
                lifting = PHASES[i + 1].swing
                keep = [3 * C.index(leg) + j for leg in C if leg not in lifting for j in range(3)]
                con.add(f"{ph.name}:friction", friction_rows(LAM[:, : N - 1], mu_eff), -np.inf, 0.0)
                con.add(
                    f"{ph.name}:friction", friction_rows(LAM[keep, N - 1], mu_eff), -np.inf, 0.0
                )
            else:
                con.add(f"{ph.name}:friction", friction_rows(LAM, mu_eff), -np.inf, 0.0)
                s = np.arange(1, N - 1) / (N - 1)
                prof = cfg.clearance_m * (4 * s * (1 - s)) ** 2
                for leg in ph.swing:
                    z = pf[3 * leg + 2, 1 : N - 1] - r
                    con.add(f"{ph.name}:clearance", z - ca.DM(prof).T, 0.0, np.inf)
                    con.add(
                        f"{ph.name}:touchdown_pos",
                        pf[3 * leg : 3 * leg + 3, N - 1] - foothold(leg, i // 2 + 1),
                    )
                    con.add(
                        f"{ph.name}:touchdown_vel",
                        vf[3 * leg + 2, N - 1],
                        -cfg.touchdown_speed_mps[1],
                        -cfg.touchdown_speed_mps[0],
                    )
            w = np.ones(N)
            w[[0, -1]] = 0.5
            integrand = ca.sum1(TAU**2) + cfg.accel_weight * ca.sum1(DDQ**2)
            integrand = integrand + cfg.posture_weight * ca.sum1(Q[3:6, :] ** 2)
            obj = obj + h * ca.mtimes(integrand, ca.DM(w))
            cq, cdq = model.interval.map(N - 1)(
                Q[:, :-1],
                Q[:, 1:],
                DQ[:, :-1],
                DQ[:, 1:],
                DDQ[:, :-1],
                DDQ[:, 1:],
                h,
                full_legs(GAM, C),
                full_legs(ETA, C),
            )
            con.add(f"{ph.name}:collocation_q", cq)
            con.add(f"{ph.name}:collocation_dq", cdq)
        for i, ph in enumerate(PHASES):
            (Qa, DQa), (Qb, DQb) = nodes[i], nodes[(i + 1) % 8]
            if ph.kind == "QS":
                con.add(f"{ph.name}:reset_q", Qb[:, 0] - Qa[:, -1])
                con.add(f"{ph.name}:reset_dq", DQb[:, 0] - DQa[:, -1])
                continue
            shift = ca.vertcat(delta, ca.DM.zeros(17)) if i == 7 else ca.DM.zeros(18)
            imp = blk(L.phases[(i + 1) % 8].imp)
            con.add(
                f"{ph.name}:" + ("periodic_q" if i == 7 else "impact_q"),
                Qb[:, 0] - (Qa[:, -1] - shift),
            )
            con.add(f"{ph.name}:impact", model.impact(Qb[:, 0], DQa[:, -1], DQb[:, 0], imp))
            land = [3 * leg + j for leg in ph.swing for j in range(3)]
            con.add(f"{ph.name}:impact_friction", friction_rows(imp[land], mu_eff), -np.inf, 0.0)
        return obj, con

    # ------------------------------------------------------------------ solving
    def _derivatives(self) -> dict[str, Any]:
        if self._derivs is None:
            self._derivs = build_derivatives(self._nlp)
        return self._derivs

    def solver(self, warm: bool) -> Any:
        """The IPOPT solver (cold or warm-start options), created on first use."""
        if warm not in self._solvers:
            self._solvers[warm] = make_solver(
                self._nlp, self._derivatives(), warm, self.config.ipopt
            )
        return self._solvers[warm]

    def trajectory(self, x: ArrayLike) -> tuple[tuple[PhaseTrajectory, ...], FloatArray]:
        """Per-phase node arrays of a decision vector and the initial footholds' x (4,)."""
        return unpack(self.layout, np.asarray(x, dtype=np.float64))

    def gait(self, solution: GaitSolution, degree: int = 5) -> GaitParameters:
        """The gait parameters γ (:mod:`stepstone.library.gait`) of a solution."""
        return self.gait_from_x(solution.x, solution.steps, degree)

    def gait_from_x(self, x: ArrayLike, steps: ArrayLike, degree: int = 5) -> GaitParameters:
        """The gait parameters γ of a decision vector x for step lengths ``steps`` (4, 2)."""
        s = check_steps(steps)
        phases, f0x = self.trajectory(x)
        objective = self.objective_value(x, s)
        return gait_from_trajectory(phases, f0x, s, objective, self.config.foot_y_m, degree)

    def initial_guess(self, steps: ArrayLike) -> FloatArray:
        """The kinematic initial guess of :mod:`trot_guess` for ``steps`` (4, 2)."""
        return initial_guess(self.layout, self.model, check_steps(steps))

    def solve(
        self, l0: ArrayLike, l1: ArrayLike, warm_start: GaitSolution | None = None
    ) -> GaitSolution:
        """Solve γ(l0, l1) (steps completed by :func:`complete_steps`); ``warm_start``: a
        neighbouring solution whose primal point *and multipliers* start IPOPT."""
        return self.solve_steps(complete_steps(l0, l1), warm_start)

    def solve_steps(self, steps: ArrayLike, warm_start: GaitSolution | None = None) -> GaitSolution:
        """Solve for four step lengths ``steps`` (4, 2) (they must be periodic-consistent)."""
        s = check_steps(steps)
        args: dict[str, Any] = {
            "p": s.ravel(),
            "lbx": self._lbx,
            "ubx": self._ubx,
            "lbg": self._lbg,
            "ubg": self._ubg,
        }
        if warm_start is None:
            args["x0"] = self.initial_guess(s)
        else:
            if warm_start.x.shape != (self.layout.n,):
                raise ConfigError("warm_start comes from an NLP of a different size")
            args.update(x0=warm_start.x, lam_x0=warm_start.lam_x, lam_g0=warm_start.lam_g)
        solver = self.solver(warm_start is not None)
        t0 = time.perf_counter()
        out = solver(**args)
        wall = time.perf_counter() - t0
        stats = solver.stats()
        xs = np.array(out["x"]).ravel()
        return GaitSolution(
            steps=s,
            x=xs,
            lam_x=np.array(out["lam_x"]).ravel(),
            lam_g=np.array(out["lam_g"]).ravel(),
            status=str(stats["return_status"]),
            iterations=int(stats["iter_count"]),
            wall_time_s=wall,
            objective=float(out["f"]),
            max_violation=self.max_violation(xs, s),
            function_time_s=float(sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))),
        )

    def shifted(self, solution: GaitSolution) -> GaitSolution:
        """The solution re-started half a cycle later (:func:`.trot_mirror.shift_solution`):
        a solution of γ(Δ − l0, Δ − l1) with its multipliers, obtained without a solve
        (``iterations`` 0, ``wall_time_s`` the time to re-label and check it)."""
        t0 = time.perf_counter()
        x, steps = shift_solution(self.layout, solution.x, solution.steps)
        if self._g_perm is None:
            self._g_perm = shift_constraint_rows(self.constraint_names)
        return GaitSolution(
            steps=steps,
            x=x,
            lam_x=shift_bound_multipliers(self.layout, solution.lam_x),
            lam_g=np.asarray(solution.lam_g)[self._g_perm],
            status=solution.status,
            iterations=0,
            wall_time_s=time.perf_counter() - t0,
            objective=self.objective_value(x, steps),
            max_violation=self.max_violation(x, steps),
        )

    def objective_value(self, x: ArrayLike, steps: ArrayLike) -> float:
        """The NLP objective Σ∫ ‖τ‖² + w_Θ ‖Θ‖² + w_a ‖q̈‖² dt at x (N² m² s)."""
        return float(self._f_fun(np.asarray(x), check_steps(steps).ravel()))

    def constraint_values(self, x: ArrayLike, steps: ArrayLike) -> FloatArray:
        """g(x, p) (n_constraints,) for step lengths ``steps``."""
        return np.array(self._g_fun(np.asarray(x), check_steps(steps).ravel())).ravel()

    def violations(
        self, x: ArrayLike, steps: ArrayLike, by_phase: bool = False
    ) -> dict[str, float]:
        """Largest violation per constraint kind (``"phase:kind"`` if ``by_phase``), plus
        ``"bounds"`` for x's bounds."""
        g = self.constraint_values(x, steps)
        viol = np.maximum(np.maximum(self._lbg - g, g - self._ubg), 0.0)
        xa = np.asarray(x)
        out = {"bounds": float(np.max(np.maximum(np.maximum(self._lbx - xa, xa - self._ubx), 0.0)))}
        for name, a, b in self.constraint_names:
            key = name if by_phase else name.split(":")[-1]
            out[key] = max(out.get(key, 0.0), float(viol[a:b].max(initial=0.0)))
        return out

    def max_violation(self, x: ArrayLike, steps: ArrayLike) -> float:
        """Largest violation of any constraint or bound of x for ``steps``."""
        return max(self.violations(x, steps).values())
