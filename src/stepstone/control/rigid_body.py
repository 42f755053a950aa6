"""Discrete-time single-rigid-body model of the GVMPC (Agrawal et al., ICRA 2022).

State ``ξ = (p, v, R, ω)``: ``p_world`` CoM position [m] and ``v_world`` CoM velocity
[m/s] in the world frame (z up), ``R_world_body`` body-to-world rotation, ``omega_body``
angular velocity [rad/s] in the body frame. Input ``F = (f, τ)``: ``f_world`` total
force on the body [N] in the world frame, ``tau_body`` total moment about the CoM
[N·m] in the body frame. ``I`` is the body-frame inertia about the CoM [kg·m²].

The paper's discrete equations of motion (eqs. discrete_pos_dyn … discrete_angvel_dynamics),
as implemented by :func:`step_variational` (the input applied over ``[t_k, t_{k+1}]`` is
indexed k here; the paper writes it ``F_{k+1}``)::

    p⁺ = p + v Δt
    v⁺ = v + Δt g + Δt f / m            g = gravity_world = (0, 0, −9.81) m/s² by default:
                                         the paper's "m g" in its wrench equality is the
                                         magnitude; here g is the vector, pointing down.
    R⁺ = R ΔR,        ΔR = exp(Δt ω̂)
    I ω⁺ = ΔRᵀ I ω + Δt τ

R stays on SO(3) (a product of rotations) and ``|I ω|`` is conserved exactly when τ = 0
(ΔRᵀ is orthogonal). Note: the kinetic energy ``½ ωᵀ I ω`` is *not* conserved by this
explicit scheme — to leading order it grows by ``½ Δt² |ω × Iω|²_{I⁻¹}`` per step, the same
rate as explicit Euler, until the body spins about its minor axis (the bound
``|Iω|²/(2 I_min)``). The genuinely variational, energy-conserving scheme is the implicit
Lie group variational integrator of Lee, Leok & McClamroch, :func:`step_lie_group_variational`.
:func:`step_explicit_euler` is the naive baseline that leaves SO(3).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from stepstone.errors import SimulationError
from stepstone.geometry import so3
from stepstone.robot.single_body import (
    RigidBodyParams,
    RigidBodyState,
    check_dt,
    frozen_array,
)

FloatArray = npt.NDArray[np.float64]


def _inputs(
    f_world: npt.ArrayLike, tau_body: npt.ArrayLike, dt_s: float
) -> tuple[FloatArray, FloatArray, float]:
    f = frozen_array("f_world", f_world, (3,))
    return f, frozen_array("tau_body", tau_body, (3,)), check_dt(dt_s)


def _translate(
    params: RigidBodyParams, state: RigidBodyState, f: FloatArray, dt: float
) -> tuple[FloatArray, FloatArray]:
    p1 = state.p_world + dt * state.v_world
    v1 = state.v_world + dt * params.gravity_world + (dt / params.mass_kg) * f
    return p1, v1


def step_variational(
    params: RigidBodyParams,
    state: RigidBodyState,
    f_world: npt.ArrayLike,
    tau_body: npt.ArrayLike,
    dt_s: float,
) -> RigidBodyState:
    """One step of the paper's discrete model (module docstring); the MPC's prediction model."""
    f, tau, dt = _inputs(f_world, tau_body, dt_s)
    p1, v1 = _translate(params, state, f, dt)
    dR = so3.exp(dt * state.omega_body)
    momentum1 = dR.T @ (params.inertia_body @ state.omega_body) + dt * tau
    return RigidBodyState(p1, v1, state.R_world_body @ dR, params.inertia_inv_body @ momentum1)


def step_explicit_euler(
    params: RigidBodyParams,
    state: RigidBodyState,
    f_world: npt.ArrayLike,
    tau_body: npt.ArrayLike,
    dt_s: float,
) -> RigidBodyState:
    """Forward Euler of the continuous equations (baseline): R⁺ = R + Δt R ω̂ (no
    re-projection), ω⁺ = ω + Δt I⁻¹(τ − ω × Iω); translation as in step_variational."""
    f, tau, dt = _inputs(f_world, tau_body, dt_s)
    p1, v1 = _translate(params, state, f, dt)
    w = state.omega_body
    R1 = state.R_world_body + dt * state.R_world_body @ so3.hat(w)
    w1 = w + dt * params.inertia_inv_body @ (tau - np.cross(w, params.inertia_body @ w))
    return RigidBodyState(p1, v1, R1, w1)


def _lgvi_residual_and_jacobian(
    inertia: FloatArray, f: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """G(f) = vee(F J_d − J_d Fᵀ) with F = exp(f̂), J_d = ½ tr(I) 1 − I, and dG/df."""
    theta = float(np.linalg.norm(f))
    a, b, _ = so3.rodrigues_coefficients(theta)
    if theta < 1e-2:
        t2 = theta * theta
        da, db = -1.0 / 3.0 + t2 / 30.0, -1.0 / 12.0 + t2 / 180.0  # a'(θ)/θ, b'(θ)/θ
    else:
        s, c = math.sin(theta), math.cos(theta)
        da = (theta * c - s) / theta**3
        db = (theta * s - 2.0 * (1.0 - c)) / theta**4
    Jf = inertia @ f
    fxJf = np.cross(f, Jf)
    G = a * Jf + b * fxJf
    dG = (
        a * inertia
        + da * np.outer(Jf, f)
        + b * (so3.hat(f) @ inertia - so3.hat(Jf))
        + db * np.outer(fxJf, f)
    )
    return G, dG


def step_lie_group_variational(
    params: RigidBodyParams,
    state: RigidBodyState,
    f_world: npt.ArrayLike,
    tau_body: npt.ArrayLike,
    dt_s: float,
    *,
    tol: float = 1e-13,
    max_iter: int = 30,
) -> RigidBodyState:
    """Implicit Lie group variational integrator (Lee, Leok & McClamroch 2005/2007).

    Solves ``Δt (I ω)^ = F J_d − J_d Fᵀ`` (J_d = ½ tr(I) 1 − I) for F = exp(f̂) by Newton's
    method, then ``R⁺ = R F`` and ``I ω⁺ = Fᵀ I ω + Δt τ`` (translation as above). It is
    symplectic and, for the free body, conserves ``½ ωᵀ I ω`` and ``|I ω|``. F ≈ exp(Δt ω̂)
    to first order only, which is what the paper's explicit model uses instead.
    """
    f, tau, dt = _inputs(f_world, tau_body, dt_s)
    p1, v1 = _translate(params, state, f, dt)
    inertia = params.inertia_body
    target = dt * (inertia @ state.omega_body)
    rot = dt * state.omega_body
    scale = max(float(np.linalg.norm(target)), 1e-300)
    for _ in range(max_iter):
        G, dG = _lgvi_residual_and_jacobian(inertia, rot)
        r = G - target
        if float(np.linalg.norm(r)) <= tol * scale:
            break
        rot = rot - np.linalg.solve(dG, r)
    else:
        raise SimulationError(f"LGVI Newton solve did not converge for dt_s={dt} (|r|={r})")
    F = so3.exp(rot)
    momentum1 = F.T @ (inertia @ state.omega_body) + dt * tau
    return RigidBodyState(p1, v1, state.R_world_body @ F, params.inertia_inv_body @ momentum1)


def reference_wrench(
    params: RigidBodyParams, state_k: RigidBodyState, state_k1: RigidBodyState, dt_s: float
) -> tuple[FloatArray, FloatArray]:
    """The wrench (f_world [N], tau_body [N·m]) that takes the model from ξ_k to ξ_{k+1}.

    Inverts the velocity and angular-velocity updates of :func:`step_variational`:
    ``f = m ((v⁺ − v)/Δt − g)``, ``τ = (I ω⁺ − ΔRᵀ I ω)/Δt`` with ``ΔR = exp(Δt ω)``. This
    is the F^d of a moving reference (for a hovering body it is the paper's ``[m|g|; 0]``).
    p⁺ and R⁺ do not depend on the wrench: ξ_{k+1} is reproduced exactly only if it is
    kinematically consistent (``p⁺ = p + v Δt``, ``R⁺ = R exp(Δt ω̂)``).
    """
    dt = check_dt(dt_s)
    f = params.mass_kg * ((state_k1.v_world - state_k.v_world) / dt - params.gravity_world)
    dR = so3.exp(dt * state_k.omega_body)
    inertia = params.inertia_body
    tau = (inertia @ state_k1.omega_body - dR.T @ (inertia @ state_k.omega_body)) / dt
    return f, tau


def rotational_kinetic_energy(params: RigidBodyParams, state: RigidBodyState) -> float:
    """½ ωᵀ I ω [J] (body frame)."""
    w = state.omega_body
    return 0.5 * float(w @ params.inertia_body @ w)


def angular_momentum_body(params: RigidBodyParams, state: RigidBodyState) -> FloatArray:
    """Angular momentum about the CoM in the body frame, I ω [kg·m²/s]."""
    return np.asarray(params.inertia_body @ state.omega_body, dtype=np.float64)
