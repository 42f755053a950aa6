"""What every stance MPC takes and returns, so GVMPC and the convex baseline swap by name.

An MPC sees the measured rigid-body state, a reference trajectory of N+1 states at
the MPC time step, the contact schedule over the horizon and where the feet are (or
will be) in the world.  It returns ground-reaction forces for the feet now.

Sign convention: ``forces_world[i]`` is the force the ground exerts ON foot i (z > 0
pushes the robot up).  The stance-leg torques that realise it are tau = -J_i^T R^T f_i
(J_i the trunk-frame foot Jacobian), see :mod:`stepstone.control.stance`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError, check_fields, check_range
from stepstone.robot.single_body import RigidBodyState

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class MpcConfig:
    """Settings shared by the stance MPCs (defaults: the paper's N = 10, dt = 0.05 s).

    q_weights: diagonal of Q on the 12-d error state (position, velocity, orientation,
        angular velocity); p_weights: terminal P (defaults to Q); r_weights: diagonal
        of R on the 6-d wrench deviation (force N, moment N m).
    friction_mu: friction coefficient of the linearised (pyramid) cone.
    max_normal_force_n: the paper's lambda-bar, per foot in contact.
    force_form: "first" (the paper: contact forces tied to the first wrench only) or
        "all" (contact forces and their constraints at every horizon step).
    linearization: "exact" (the exact variation, with J_r) or "paper" (the paper's A_k).
    """

    horizon: int = 10
    dt_s: float = 0.05
    q_weights: tuple[float, ...] = (
        50.0, 50.0, 200.0,  # position x, y, z
        5.0, 5.0, 10.0,  # velocity
        200.0, 200.0, 50.0,  # orientation (roll, pitch, yaw error, rad)
        2.0, 2.0, 2.0,  # angular velocity
    )  # fmt: skip
    p_weights: tuple[float, ...] | None = None
    r_weights: tuple[float, ...] = (1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3)
    friction_mu: float = 0.6
    max_normal_force_n: float = 150.0
    force_form: str = "all"
    linearization: str = "exact"
    solver_eps: float = 1e-4  # OSQP absolute and relative tolerance
    solver_max_iter: int = 4000

    def __post_init__(self) -> None:
        check_fields(self)
        if not (1 <= int(self.horizon) <= 100):
            raise ConfigError(f"horizon={self.horizon!r} is out of range: allowed 1-100 steps")
        check_range("dt_s", self.dt_s, 1e-3, 0.5)
        check_range("friction_mu", self.friction_mu, 0.05, 2.0)
        check_range("max_normal_force_n", self.max_normal_force_n, 1.0, 2000.0)
        check_range("solver_eps", self.solver_eps, 1e-9, 1e-1)
        if not (1 <= int(self.solver_max_iter) <= 1_000_000):
            raise ConfigError(f"solver_max_iter={self.solver_max_iter!r}: allowed 1-1000000")
        for name, w, n in (
            ("q_weights", self.q_weights, 12),
            ("p_weights", self.p_weights or self.q_weights, 12),
            ("r_weights", self.r_weights, 6),
        ):
            if len(w) != n or not all(np.isfinite(w)) or min(w) < 0:
                raise ConfigError(f"{name} must be {n} finite non-negative weights, got {w!r}")
        if self.force_form not in ("first", "all"):
            raise ConfigError(f"force_form={self.force_form!r}: choose 'first' or 'all'")
        if self.linearization not in ("exact", "paper"):
            raise ConfigError(f"linearization={self.linearization!r}: choose 'exact' or 'paper'")


@dataclass(frozen=True)
class MpcProblem:
    """One MPC cycle's inputs.

    state: measured trunk state (CoM position/velocity in world, R_world_body, omega_body).
    reference: N+1 desired states at t, t+dt, ..., t+N dt.
    contact: (N, 4) bool, foot i in contact during horizon step k.
    p_feet_world: (N, 4, 3) foot positions during each step (current stance feet, and
        planned footholds for feet that will land within the horizon).
    """

    state: RigidBodyState
    reference: Sequence[RigidBodyState]
    contact: BoolArray
    p_feet_world: FloatArray

    def __post_init__(self) -> None:
        n = len(self.reference) - 1
        contact = np.asarray(self.contact, dtype=bool)
        feet = np.asarray(self.p_feet_world, dtype=np.float64)
        if n < 1:
            raise ConfigError("reference needs at least 2 states (N >= 1)")
        if contact.shape != (n, 4):
            raise ConfigError(f"contact must have shape ({n}, 4), got {contact.shape}")
        if feet.shape != (n, 4, 3) or not np.isfinite(feet).all():
            raise ConfigError(f"p_feet_world must be finite with shape ({n}, 4, 3)")
        object.__setattr__(self, "contact", contact)
        object.__setattr__(self, "p_feet_world", feet)

    @property
    def horizon(self) -> int:
        return len(self.reference) - 1


@dataclass(frozen=True)
class MpcSolution:
    """Contact forces for the feet now, and how the solve went.

    forces_world: (4, 3) ground-reaction forces on the feet (zero for feet in swing).
    status: OSQP's status string, or the fallback used ("last_good", "static").
    solve_time_s: the QP solve alone; update_time_s: linearise + update + solve.
    iterations: the solver's iteration count (None where the MPC does not report it).
    """

    forces_world: FloatArray
    status: str
    solve_time_s: float
    update_time_s: float
    fallback: str | None = None
    predicted: FloatArray | None = field(default=None, repr=False)  # (N+1, 12) error states
    iterations: int | None = None  # OSQP iterations of the solve, where the MPC reports them


class StanceMpc(Protocol):
    """A stance-force MPC: GVMPC or the convex (Jacobian-linearised) baseline."""

    config: MpcConfig

    def solve(self, problem: MpcProblem) -> MpcSolution: ...

    @property
    def fallback_count(self) -> int: ...
