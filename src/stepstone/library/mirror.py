"""Left–right mirror symmetry of the A1 (reflection y → −y of the world and body frames).

The mirror M swaps the legs FR ↔ FL and RR ↔ RL (:data:`MIRROR_LEG`) and reflects every
vector through the x–z plane with S = diag(1, −1, 1).  On the paper's coordinates
q = (p_world [m]; Θ = (roll, pitch, yaw) ZYX Euler [rad]; 12 joints [rad]) it is the
signed permutation

    p → S p,   (roll, pitch, yaw) → (−roll, pitch, −yaw),
    joints of leg i → joints of leg MIRROR_LEG[i] with (hip, thigh, calf) → (−hip, thigh, calf),

since S Rz(ψ) Ry(θ) Rx(φ) S = Rz(−ψ) Ry(θ) Rx(−φ).  Being linear, the same map acts on q̇,
q̈, the generalised forces and the joint torques (hip torques flip sign); per-foot vectors
(positions, velocities, contact forces λ and impulses Λ, all world frame) map by S with the
legs swapped.

Unitree's A1 trunk is *not* mirror-symmetric: its centre of mass sits 2.2 mm to the left
(y = +0.002186 m) and its inertia has small xy / yz products.  The legs are exact mirror
images.  :func:`stepstone.trajopt.symmetric_model.symmetric_a1_euler_dynamics` builds the
dynamics of a model whose trunk inertia is replaced by its mirror average (com y = 0,
I_xy = I_yz = 0, same mass and diagonal); on that model the mirror of a solution of the
equations of motion is again a solution, exactly.  The difference to the simulator's
trunk is a 0.2 N m roll moment (4.7 kg × 9.81 m/s² × 2.2 mm) at rest.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: MIRROR_LEG[i] is the leg that leg i becomes under the mirror (FR, FL, RR, RL order).
MIRROR_LEG: tuple[int, int, int, int] = (1, 0, 3, 2)
#: S = diag(1, −1, 1): the reflection of world and body vectors.
S_MIRROR = np.array([1.0, -1.0, 1.0])


def _signed_permutation() -> tuple[NDArray[np.intp], FloatArray]:
    """(perm, sign) with mirror(v)[perm[i]] = sign[i] v[i] for an 18-vector q, q̇, q̈."""
    perm = np.arange(18)
    sign = np.ones(18)
    sign[1], sign[3], sign[5] = -1.0, -1.0, -1.0  # p_y, roll, yaw
    for leg in range(4):
        for j in range(3):
            perm[6 + 3 * leg + j] = 6 + 3 * MIRROR_LEG[leg] + j
        sign[6 + 3 * leg] = -1.0  # hip abduction
    return perm, sign


_PERM_Q, _SIGN_Q = _signed_permutation()


def mirror_generalized(v: FloatArray) -> FloatArray:
    """Mirror of q, q̇, q̈ or a generalised force, shape (18,) or (18, N) (columns mirrored)."""
    a = np.asarray(v, dtype=np.float64)
    out = np.empty_like(a)
    out[_PERM_Q] = (_SIGN_Q * a.T).T
    return out


def mirror_torques(tau: FloatArray) -> FloatArray:
    """Mirror of 12 joint torques (N m), shape (12,) or (12, N)."""
    a = np.asarray(tau, dtype=np.float64)
    out = np.empty_like(a)
    out[_PERM_Q[6:] - 6] = (_SIGN_Q[6:] * a.T).T
    return out


def mirror_foot_vectors(v: FloatArray, legs: tuple[int, ...]) -> tuple[FloatArray, tuple[int, ...]]:
    """Mirror stacked per-foot 3-vectors ``v`` (3·len(legs), …) of legs ``legs``.

    Returns the mirrored vectors (S applied to each) and the mirrored legs, in the same
    stacking order (entry i belongs to leg ``MIRROR_LEG[legs[i]]``).
    """
    a = np.asarray(v, dtype=np.float64)
    n = len(legs)
    s = np.tile(S_MIRROR, n)
    return (s * a.T).T, tuple(MIRROR_LEG[leg] for leg in legs)
