"""Variation-based linearization of the discrete rigid-body model about a reference.

Error state ``δξ = (δp, δv, η, δω) ∈ R¹²`` and input variation ``δF = (δf, δτ) ∈ R⁶`` about
a reference ``ξᵈ_k = (pᵈ, vᵈ, Rᵈ, ωᵈ)`` with reference wrench ``Fᵈ_k``. The linear model
(paper eq. linear_discrete_time_dyn) is ``δξ_{k+1} = A_k δξ_k + B_k δF_k`` with, writing
``ΔRᵈ = exp(Δt ω̂ᵈ)``, ``J_r = J_r(Δt ωᵈ)``, ``J_l = J_l(Δt ωᵈ) = ΔRᵈ J_r``::

          | I  Δt I  0     0    |        | 0         0       |
    A_k = | 0  I     0     0    |  B_k = | Δt/m I    0       |
          | 0  0     ΔRᵈᵀ  A_ηω |        | 0         0       |
          | 0  0     0     A_ωω |        | 0         Δt I⁻¹  |

* ``form="exact"``: ``A_ηω = Δt J_r = Δt ΔRᵈᵀ J_l`` and
  ``A_ωω = I⁻¹(Δt (ΔRᵈᵀ I ωᵈ)^ J_r + ΔRᵈᵀ I) = I⁻¹ ΔRᵈᵀ (Δt (I ωᵈ)^ J_l + I)``.
  These are the exact first derivatives of :func:`~stepstone.control.rigid_body.step_variational`
  in the *logarithmic* error coordinates (:func:`error_state_log`): ``R = Rᵈ exp(η̂)``,
  ``ω = ωᵈ + δω`` (body frame), ``δp = p − pᵈ``, ``δv = v − vᵈ``, taken about the
  propagated reference ``ξᵈ_{k+1} = step_variational(ξᵈ_k, Fᵈ_k)`` (so η⁺ = log(Rᵈ⁺ᵀ R⁺),
  δω⁺ = ω⁺ − ωᵈ⁺). Derivation: ``R⁺ = Rᵈ exp(η̂) ΔRᵈ exp(Δt J_r δω)`` gives
  ``η⁺ = ΔRᵈᵀ η + Δt J_r δω``; ``exp(Δt(ωᵈ + δω))ᵀ ≈ (I − Δt (J_r δω)^) ΔRᵈᵀ`` in
  ``I ω⁺ = ΔRᵀ I ω + Δt τ`` gives the ω row. A and B do not depend on pᵈ, vᵈ, Rᵈ, Fᵈ.
* ``form="paper"``: the paper's matrices, ``A_ηω = Δt ΔRᵈᵀ``,
  ``A_ωω = I⁻¹ ΔRᵈᵀ (Δt (I ωᵈ)^ + I)`` (a_ω), i.e. the exact ones with ``J_l ≈ I``. They
  coincide at ωᵈ = 0; ``A_ηω`` differs by ≈ ½ Δt² |ωᵈ| (linear in ωᵈ) and ``A_ωω`` by
  ``O(Δt² |ωᵈ|²)`` (quadratic).

B is exact in either form (τ is a body-frame moment, f a world-frame force).

:func:`error_state` is the paper's approximation (eq. error_approx):
``(p − pᵈ, v − vᵈ, ½(RᵈᵀR − RᵀRᵈ)^∨, ω − RᵀRᵈ ωᵈ)``. Its η entry equals
``(sin|η|/|η|) η = η + O(|η|³)``; its ω entry is the transported error
``δω + η × ωᵈ + O(|δξ|²)``, which differs from δω at first order unless ωᵈ = 0 or η = 0.
Use :func:`error_state_log` where the coordinates of A must be matched exactly.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from stepstone.control.rigid_body import (
    RigidBodyParams,
    RigidBodyState,
    check_dt,
    step_variational,
)
from stepstone.errors import ConfigError, check_choice
from stepstone.geometry import so3, so3_batch

FloatArray = npt.NDArray[np.float64]

STATE_DIM = 12
INPUT_DIM = 6
FORMS: tuple[str, ...] = ("exact", "paper")


def error_state(state: RigidBodyState, ref: RigidBodyState) -> FloatArray:
    """The paper's error approximation (eq. error_approx), a (12,) array
    ``(p − pᵈ [m, world], v − vᵈ [m/s, world], ½(RᵈᵀR − RᵀRᵈ)^∨ [body], ω − RᵀRᵈωᵈ [body])``."""
    R, Rd = state.R_world_body, ref.R_world_body
    eta = so3.vee(0.5 * (Rd.T @ R - R.T @ Rd))
    e_omega = state.omega_body - R.T @ Rd @ ref.omega_body
    return np.concatenate([state.p_world - ref.p_world, state.v_world - ref.v_world, eta, e_omega])


def error_state_log(state: RigidBodyState, ref: RigidBodyState) -> FloatArray:
    """The coordinates the exact A, B are expressed in, a (12,) array
    ``(p − pᵈ, v − vᵈ, log(RᵈᵀR) [body, rad], ω − ωᵈ [body])``; inverse of :func:`retract`."""
    eta = so3.log(ref.R_world_body.T @ state.R_world_body)
    return np.concatenate(
        [
            state.p_world - ref.p_world,
            state.v_world - ref.v_world,
            eta,
            state.omega_body - ref.omega_body,
        ]
    )


def _as_delta(delta: npt.ArrayLike) -> FloatArray:
    d = np.asarray(delta, dtype=np.float64)
    if d.shape != (STATE_DIM,) or not np.isfinite(d).all():
        raise ConfigError(f"delta must be a finite array of shape ({STATE_DIM},), got {d}")
    return d


def retract(ref: RigidBodyState, delta: npt.ArrayLike) -> RigidBodyState:
    """The state at log-coordinate error ``delta = (δp, δv, η, δω)`` from ``ref``:
    ``(pᵈ + δp, vᵈ + δv, Rᵈ exp(η̂), ωᵈ + δω)``."""
    d = _as_delta(delta)
    return RigidBodyState(
        ref.p_world + d[0:3],
        ref.v_world + d[3:6],
        ref.R_world_body @ so3.exp(d[6:9]),
        ref.omega_body + d[9:12],
    )


def linearize(
    params: RigidBodyParams, ref_state: RigidBodyState, dt_s: float, form: str = "exact"
) -> tuple[FloatArray, FloatArray]:
    """``(A_k (12, 12), B_k (12, 6))`` about ``ref_state``; form is "exact" or "paper"."""
    check_choice("form", form, FORMS)
    dt = check_dt(dt_s)
    inertia, inertia_inv = params.inertia_body, params.inertia_inv_body
    w = ref_state.omega_body
    dRt = so3.exp(dt * w).T
    if form == "exact":
        J_r = so3.right_jacobian(dt * w)
        a_eta_omega = dt * J_r
        a_omega = inertia_inv @ (dt * so3.hat(dRt @ (inertia @ w)) @ J_r + dRt @ inertia)
    else:
        a_eta_omega = dt * dRt
        a_omega = inertia_inv @ dRt @ (dt * so3.hat(inertia @ w) + inertia)
    eye = np.eye(3)
    A = np.eye(STATE_DIM)
    A[0:3, 3:6] = dt * eye
    A[6:9, 6:9] = dRt
    A[6:9, 9:12] = a_eta_omega
    A[9:12, 9:12] = a_omega
    B = np.zeros((STATE_DIM, INPUT_DIM))
    B[3:6, 0:3] = (dt / params.mass_kg) * eye
    B[9:12, 3:6] = dt * inertia_inv
    return A, B


def linearize_horizon(
    params: RigidBodyParams,
    ref_states: Sequence[RigidBodyState],
    dt_s: float,
    form: str = "exact",
) -> tuple[FloatArray, FloatArray]:
    """Stack :func:`linearize` over ``ref_states`` = ξᵈ_0 … ξᵈ_{N−1}.

    Returns A (N, 12, 12) and B (N, 12, 6); A[k], B[k] map δξ_k, δF_k to δξ_{k+1}.
    """
    check_choice("form", form, FORMS)
    n = len(ref_states)
    if n == 0:
        raise ConfigError("ref_states is empty: allowed length >= 1")
    A = np.empty((n, STATE_DIM, STATE_DIM))
    B = np.empty((n, STATE_DIM, INPUT_DIM))
    for k, ref in enumerate(ref_states):
        A[k], B[k] = linearize(params, ref, dt_s, form)
    return A, B


def reference_residual(
    params: RigidBodyParams,
    ref_k: RigidBodyState,
    ref_k1: RigidBodyState,
    f_world: npt.ArrayLike,
    tau_body: npt.ArrayLike,
    dt_s: float,
) -> FloatArray:
    """Log-coordinate error (12,) of ``step_variational(ref_k, Fᵈ)`` relative to ``ref_k1``.

    Zero for a dynamically consistent reference; otherwise, to first order, the affine
    term c_k in ``δξ_{k+1} = A_k δξ_k + B_k δF_k + c_k`` when the error at k+1 is taken
    about ``ref_k1`` rather than about the propagated reference.
    """
    propagated = step_variational(params, ref_k, f_world, tau_body, dt_s)
    return error_state_log(propagated, ref_k1)


def rotation_blocks(
    params: RigidBodyParams, omega_body: FloatArray, dt_s: float, form: str = "exact"
) -> tuple[FloatArray, FloatArray]:
    """``A_k[6:12, 6:12]`` for a stack of reference angular velocities, (N, 3) -> (N, 6, 6),
    and the ΔR_k = exp(Δt ω̂_k) used on the way (N, 3, 3).

    The only part of A_k, B_k that changes with the reference (the rest is constant);
    the same matrices as :func:`linearize`, vectorised for the MPC's per-cycle update.
    """
    dt = check_dt(dt_s)
    inertia, inertia_inv = params.inertia_body, params.inertia_inv_body
    w = np.asarray(omega_body, dtype=np.float64)
    dR, J_r = so3_batch.exp_and_right_jacobian(dt * w)
    dRt = dR.transpose(0, 2, 1)
    out = np.empty((w.shape[0], 6, 6))
    out[:, 0:3, 0:3] = dRt
    out[:, 3:6, 0:3] = 0.0
    if form == "exact":
        out[:, 0:3, 3:6] = dt * J_r
        momentum = (dRt @ (w @ inertia.T)[:, :, None])[:, :, 0]  # ΔRᵀ I ω
        out[:, 3:6, 3:6] = inertia_inv @ (dt * so3_batch.hat(momentum) @ J_r + dRt @ inertia)
    elif form == "paper":
        out[:, 0:3, 3:6] = dt * dRt
        out[:, 3:6, 3:6] = inertia_inv @ dRt @ (dt * so3_batch.hat(w @ inertia.T) + inertia)
    else:
        check_choice("form", form, FORMS)
    return out, dR
