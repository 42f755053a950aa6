"""IPOPT set-up for the gait NLP: options, shared exact derivatives, the solution record.

Both solvers of a :class:`stepstone.trajopt.nlp.TrotNlp` — cold start and warm start
(``warm_start_init_point``, primal point and multipliers from a neighbouring gait) — reuse
one set of derivative Functions (∇f, ∂g/∂x and the upper triangle of the Lagrangian
Hessian, all CasADi SX), since building those is most of the set-up time.  Linear solver
MUMPS with METIS ordering (measured fastest of MUMPS's orderings on this KKT system).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

DEFAULT_IPOPT: dict[str, float | int | str] = {
    "print_level": 0,
    "sb": "yes",
    "max_iter": 1000,
    "tol": 1e-6,
    "constr_viol_tol": 1e-8,
    "linear_solver": "mumps",
    "mumps_pivot_order": 5,
    "mu_strategy": "adaptive",
}
WARM_IPOPT: dict[str, float | int | str] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-6,
    "warm_start_bound_frac": 1e-6,
    "warm_start_slack_bound_push": 1e-6,
    "warm_start_slack_bound_frac": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
    "mu_init": 1e-5,
}


@dataclass(frozen=True)
class GaitSolution:
    """One IPOPT solve: ``steps`` (4, 2) m, primal ``x``, multipliers ``lam_x``/``lam_g``,
    IPOPT ``status`` string and ``iterations``, ``wall_time_s``, ``objective`` (N² m² s),
    ``max_violation`` (largest violation of any constraint or bound, SI units) and
    ``function_time_s`` (the part of the wall time spent evaluating f, g and derivatives;
    the rest is IPOPT's linear algebra)."""

    steps: FloatArray
    x: FloatArray
    lam_x: FloatArray
    lam_g: FloatArray
    status: str
    iterations: int
    wall_time_s: float
    objective: float
    max_violation: float
    function_time_s: float = 0.0

    @property
    def success(self) -> bool:
        """IPOPT reported Solve_Succeeded."""
        return self.status == "Solve_Succeeded"

    @property
    def time_per_iteration_s(self) -> float:
        """Wall time per IPOPT iteration, s."""
        return self.wall_time_s / max(self.iterations, 1)


def build_derivatives(nlp: dict[str, Any]) -> dict[str, Any]:
    """nlpsol's ``grad_f``, ``jac_g`` and ``hess_lag`` options for an SX NLP dict."""
    x, p, f, g = (nlp[k] for k in ("x", "p", "f", "g"))
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
    hess = ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])
    return {
        "grad_f": ca.Function(
            "nlp_grad_f", [x, p], [f, ca.gradient(f, x)], ["x", "p"], ["f", "grad_f_x"]
        ),
        "jac_g": ca.Function(
            "nlp_jac_g", [x, p], [g, ca.jacobian(g, x)], ["x", "p"], ["g", "jac_g_x"]
        ),
        "hess_lag": ca.Function(
            "nlp_hess_l",
            [x, p, lam_f, lam_g],
            [hess],
            ["x", "p", "lam_f", "lam_g"],
            ["hess_gamma_x_x"],
        ),
    }


def make_solver(
    nlp: dict[str, Any],
    derivatives: dict[str, Any],
    warm: bool,
    extra: dict[str, float | int | str] | None = None,
) -> Any:
    """An IPOPT nlpsol with the default (and, if ``warm``, the warm-start) options."""
    opts = {**DEFAULT_IPOPT, **(WARM_IPOPT if warm else {}), **(extra or {})}
    return ca.nlpsol(
        "trot_warm" if warm else "trot_cold",
        "ipopt",
        nlp,
        {"ipopt": opts, "print_time": False, **derivatives},
    )
