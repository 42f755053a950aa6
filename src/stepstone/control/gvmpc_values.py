"""The numbers of the GVMPC's QP for one cycle (:mod:`stepstone.control.gvmpc`).

The QP handed to OSQP is the problem of the GVMPC module's docstring with what is fixed
or implied taken out, so that each solve works on fewer variables and constraints
(192 × 240 instead of 312 × 392 for a trot's typical horizon):

* δξ_0 is the measured error, not a variable (its part of the first dynamics row moves
  to the right-hand side).
* For k < M the wrench deviation is eliminated, δF_k = G_k λ_k − F^d_k: the dynamics
  read δξ_{k+1} − A_k δξ_k − B G_k λ_k = c_k − B F^d_k and the cost ‖δF_k‖²_R becomes
  λᵀ GᵀRG λ − 2 F^dᵀ R G λ (+ const), a dense block per step in P.
* A foot out of contact at step k (c_ki = 0) has no force variable at all (its
  constraints would pin it to zero); friction rows exist only for feet in contact.  λz ≥ 0
  is implied by the pyramid, so each foot has one bound row 0 ≤ λz ≤ λ̄.

F^d_k is the reference trajectory's own wrench (for a hovering reference the paper's
[m|g|; 0], gravity g = (0, 0, −9.81) pointing down), and c_k the reference's dynamic
residual (zero for a consistent reference).  The grasp map maps forces to the body wrench:
f = Σ λ_i (world), τ = Rᵀ Σ (p_i − p) × λ_i (body frame, because the discrete angular
dynamics are written in the body frame); step 0 uses the measured R and CoM, later steps
the reference's.  The small α term (:data:`LAMBDA_REGULARIZATION`, toward λ̄_k, the
reference force split evenly over the feet in contact) only makes the force split unique
where the wrench leaves it free.

:class:`QpValues` holds the source vectors that every pattern's A and P gather their
nonzeros from (:class:`~stepstone.control.gvmpc_qp.PatternLayout` says where each
quantity lives) and writes each cycle's values into them and into a pattern's q, l, u.
"""

from __future__ import annotations

import numpy as np

from stepstone.control.gvmpc_qp import PatternLayout, PatternQp
from stepstone.control.linearization import rotation_blocks
from stepstone.control.mpc_types import FloatArray, MpcConfig, MpcProblem
from stepstone.geometry import so3_batch
from stepstone.robot.single_body import RigidBodyParams

LAMBDA_REGULARIZATION = 1e-4  # alpha, per N^2: a unique force split, and faster OSQP convergence


class QpValues:
    """The GVMPC's per-cycle QP values: source vectors ``a_src`` and ``p_src`` (the constant
    entries written once, the rest by :meth:`fill`) and the q, l, u of a pattern."""

    def __init__(self, config: MpcConfig, params: RigidBodyParams, layout: PatternLayout) -> None:
        self.config, self.params, L = config, params, layout
        N = self.N = config.horizon
        M = self.M = N if config.force_form == "all" else 1
        dt, m = config.dt_s, params.mass_kg
        self.a_src = np.zeros(L.a_size)
        self.a_src[[L.a_one, L.a_minus_one, L.a_minus_dt, L.a_minus_dt_m, L.a_minus_mu]] = (
            1.0, -1.0, -dt, -dt / m, -config.friction_mu,
        )  # fmt: skip
        self.a_src[L.a_minus_dt_iinv : L.a_minus_dt_iinv + 9] = (
            -dt * params.inertia_inv_body.ravel()
        )
        q = np.asarray(config.q_weights, dtype=np.float64)
        p = np.asarray(config.p_weights or config.q_weights, dtype=np.float64)
        r = np.asarray(config.r_weights, dtype=np.float64)
        self._r_force, self._r_moment = r[0:3], r[3:6]
        self._two_r_moment = 2.0 * self._r_moment
        self.p_src = np.zeros(L.p_size)
        self.p_src[L.p_q : L.p_q + 12] = 2.0 * q  # OSQP minimises ½ xᵀPx
        self.p_src[L.p_p : L.p_p + 12] = 2.0 * p
        self.p_src[L.p_r : L.p_r + 6] = 2.0 * r
        # 2(diag(r_f) + α I) on every (i, i) block and 2 diag(r_f) on every (i, j): the force
        # rows of G are [I I I I]; the moment part is added per cycle.
        p_const = np.zeros((M, 4, 4, 3, 3))
        p_const[...] = 2.0 * np.diag(self._r_force)
        p_const[:, np.arange(4), np.arange(4)] += 2.0 * LAMBDA_REGULARIZATION * np.eye(3)
        self._p_const = p_const
        self._p_lam_view = self.p_src[L.p_lam :].reshape(M, 4, 4, 3, 3)
        self._a_rot_view = self.a_src[L.a_rot : L.a_arm].reshape(N, 6, 6)
        self._a_arm_view = self.a_src[L.a_arm :].reshape(M, 4, 3, 3)
        self._minus_dt_iinv = -dt * params.inertia_inv_body

    def fill(self, problem: MpcProblem, qp: PatternQp, scaled: bool = True) -> FloatArray:
        """Write this cycle's values into the source vectors and ``qp``'s q, l, u (scaled,
        or raw into q_raw, l_raw, u_raw); return the measured error δξ_0."""
        cfg, params, N, M = self.config, self.params, self.N, self.M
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
            err0[6:9] = so3_batch.vee(rel[N])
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
