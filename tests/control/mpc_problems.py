"""Small stance-MPC problems shared by the GVMPC tests: a hovering or moving reference,
the trunk's four feet, a trot contact pattern, and seeded random problems around them."""

from __future__ import annotations

import numpy as np

from stepstone.control.mpc_types import MpcProblem
from stepstone.geometry import so3
from stepstone.robot.single_body import RigidBodyState

N, DT = 10, 0.05
FEET = np.array([[0.18, -0.13, 0.0], [0.18, 0.13, 0.0], [-0.18, -0.13, 0.0], [-0.18, 0.13, 0.0]])
TROT = np.array([[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 1, 1], [0, 1, 1, 0]], dtype=bool)


def hover(p: np.ndarray, yaw_rate: float = 0.0, vx: float = 0.0) -> list[RigidBodyState]:
    """N + 1 reference states from p: constant forward speed vx and yaw rate."""
    return [
        RigidBodyState(
            p + np.array([vx * k * DT, 0.0, 0.0]),
            np.array([vx, 0.0, 0.0]),
            so3.exp([0.0, 0.0, yaw_rate * k * DT]),
            np.array([0.0, 0.0, yaw_rate]),
        )
        for k in range(N + 1)
    ]


def random_problem(rng: np.random.Generator) -> MpcProblem:
    """A seeded problem: a moving reference, a perturbed state, a trot contact schedule."""
    ref = hover(np.array([0.0, 0.0, 0.27]), rng.uniform(-1, 1), rng.uniform(-0.5, 1.0))
    state = RigidBodyState(
        ref[0].p_world + rng.normal(scale=0.02, size=3),
        ref[0].v_world + rng.normal(scale=0.1, size=3),
        so3.exp(rng.normal(scale=0.15, size=3)),
        rng.normal(scale=0.5, size=3),
    )
    start = rng.integers(0, 4)
    contact = np.array([TROT[(start + k // 3) % 4] for k in range(N)])
    feet = np.broadcast_to(FEET + rng.normal(scale=0.02, size=(4, 3)), (N, 4, 3)).copy()
    return MpcProblem(state, ref, contact, feet)
