"""Contact-aided right-invariant EKF on SE_{2+K}(3) (Hartley et al., IJRR 2020).

State ``X = [[R, v, p, d_1..d_K], [0, I]]``: ``R = R_world_body``, ``v = v_world`` (m/s),
``p = p_world`` (m) of the IMU and ``d_i`` (m, world) the feet in contact (at most 4), plus
optional body-frame biases ``b = (b_g, b_a)`` as a Euclidean block. The error is
right-invariant, ``eta = X_hat X^-1 = exp(xi)``, with ``xi = (xi_R, xi_v, xi_p, xi_d..)``
in world coordinates, followed by ``zeta = b_hat - b``. Covariance ``P`` is that of
``(xi, zeta)``, size ``9 + 3K (+ 6)``, in the order ``feet_in_state`` lists the legs.

Propagation (IMU held over ``dt``; ``w = omega - b_g``, ``a = f - b_a``, ``g = (0, 0, -g0)``)::

    R+ = R Γ0(w dt),  v+ = v + R Γ1(w dt) a dt + g dt,
    p+ = p + v dt + R Γ2(w dt) a dt^2 + g dt^2 / 2,   d+ = d,   b+ = b

which is exact for piecewise-constant readings. The error obeys ``d xi/dt = A xi + Ad w``
with ``A = [[N, B], [0, 0]]``: ``N`` has ``hat(g)`` in (v, R) and ``I`` in (p, v) (so
``N^3 = 0``), ``B = -Ad_X[:, (R, v)]`` couples the biases. With ``A`` frozen at the start
estimate, ``Phi = exp(A dt)`` in closed form: ``e^{N dt} = I + N dt + N^2 dt^2 / 2`` and the
bias block ``(I dt + N dt^2/2 + N^2 dt^3/6) B``. Then
``P+ = Phi (P + Ĝ Q Ĝ^T dt) Phi^T`` (Hartley's discretisation), where for isotropic noise
``Ad Q Ad^T`` is ``σ_g^2 Λ Λ^T + diag(0, σ_a^2 I, 0, σ_d^2 I..)`` with
``Λ = (I, hat(v), hat(p), hat(d_i)..)``.

Correction: the kinematic reading ``s_i = R^T (d_i - p) + n`` is a left-invariant
observation ``Y = X^-1 b``; the innovation ``z_i = R s_i - (d_i - p)`` (world frame) is
linear in ``xi`` with ``H_i = [0, 0, -I, .. I (at d_i) ..]`` and noise ``R Σ_i R^T``; the
update is ``X+ = exp(K z) X``, ``b+ = b + (K z)_b`` and ``P+ = P - K S K^T``, computed
from the Cholesky factor ``S = L L^T`` as ``P - W^T W`` with ``W = L^-1 H P`` (exactly
symmetric, cheaper than the Joseph form, and equal to it for the optimal gain).
A foot whose contact begins joins the state (in leg order) with ``d = p + R s`` and error
``xi_d = xi_p + R n`` (its cross-covariances copied from ``p``); a foot whose contact ends
is marginalised (its rows and columns dropped). ``correct`` removes ended contacts, updates
with the continuing ones, then adds the new ones.

Cost: about 50 µs per propagate + correct on one core (``benchmarks/inekf_speed.py``);
keep BLAS single-threaded (``OPENBLAS_NUM_THREADS=1``): threads only slow tiny matrices.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dpotrf, dtrtri

from stepstone.errors import ConfigError, SensorError
from stepstone.estimation._layout import NAV as _NAV
from stepstone.estimation._layout import Layout as _Layout
from stepstone.estimation.config import InEKFConfig
from stepstone.estimation.types import (
    N_LEGS,
    BaseEstimate,
    FloatArray,
    ImuSample,
    LegMeasurement,
    unchecked,
)
from stepstone.geometry import so3_batch
from stepstone.geometry.gamma import exp_and_left_jacobian_rows, integration_matrix

IntArray = NDArray[np.intp]
# (error rows to copy, X columns to copy, new foot columns, their legs, their P blocks)
_Plan = tuple[IntArray, IntArray, IntArray, IntArray, list[slice]]


class InvariantEKF:
    """Contact-aided right-invariant EKF; see the module docstring for the model.

    With ``estimate_bias=False`` the biases stay at ``initial.bias_gyro/bias_accel`` (a known
    calibration) and the state has no bias block.
    """

    def __init__(self, config: InEKFConfig, initial: BaseEstimate) -> None:
        if not isinstance(config, InEKFConfig):
            raise ConfigError(f"config must be an InEKFConfig, not {type(config).__name__}")
        if not isinstance(initial, BaseEstimate):
            raise ConfigError(f"initial must be a BaseEstimate, not {type(initial).__name__}")
        r = initial.R_world_body
        if np.abs(r.T @ r - np.eye(3)).max() > 1e-6 or np.linalg.det(r) <= 0.0:
            raise ConfigError("initial.R_world_body is not a rotation: need R^T R = I, det R = 1")
        cov = initial.covariance
        scale = max(1.0, float(np.abs(cov).max()))
        if np.abs(cov - cov.T).max() > 1e-9 * scale:
            raise ConfigError("initial.covariance is not symmetric: it must equal its transpose")
        if float(np.linalg.eigvalsh(cov).min()) < -1e-12 * scale:
            raise ConfigError("initial.covariance has a negative eigenvalue: it must be PSD")
        self._cfg = config
        self._bias = config.estimate_bias
        # X = [R | v p d_1 .. d_K], the top three rows of the SE_{2+K}(3) matrix.
        u, _, vt = np.linalg.svd(r)  # remove the (tolerated) rounding from R
        self._X = np.column_stack([u @ vt, initial.v_world, initial.p_world])
        self._bg = initial.bias_gyro.copy()
        self._ba = initial.bias_accel.copy()
        self._t = initial.t_s
        self._feet: tuple[int, ...] = ()
        self._feet_idx = np.zeros(0, dtype=np.intp)
        self._layouts = [_Layout(k, config) for k in range(N_LEGS + 1)]
        n = self._layouts[0].n
        self._P = np.zeros((n, n))
        self._P[:_NAV, :_NAV] = 0.5 * (cov + cov.T)
        if self._bias:
            b_var = [config.initial_gyro_bias_std**2] * 3 + [config.initial_accel_bias_std**2] * 3
            self._P[_NAV:, _NAV:] = np.diag(b_var)
        self._g = np.array([0.0, 0.0, -config.gravity_mps2])
        self._kin_eye3 = np.eye(3) * config.kinematic_noise_std_m**2
        self._plans: dict[tuple[tuple[int, ...], tuple[int, ...]], _Plan] = {}

    @property
    def config(self) -> InEKFConfig:
        """The configuration the filter was built with."""
        return self._cfg

    @property
    def feet_in_state(self) -> tuple[int, ...]:
        """Legs (0..3, FR FL RR RL) whose foot positions are in the state, in state order."""
        return self._feet

    @property
    def full_covariance(self) -> FloatArray:
        """Copy of the whole covariance (9 + 3K (+ 6) square): (R, v, p, feet.., b_g, b_a)."""
        return self._P.copy()

    @property
    def foot_positions_world(self) -> FloatArray:
        """Estimated world positions (K, 3) of the feet in the state, in state order."""
        return np.array(self._X[:, 5:].T)

    def estimate(self) -> BaseEstimate:
        """The current base estimate and the (9, 9) covariance of its (R, v, p) error
        (one read-only object until the next propagate or correct)."""
        if self._estimate is None:
            self._estimate = self._make_estimate()
        return self._estimate

    @property
    def R_world_body(self) -> FloatArray:
        """The current attitude estimate (a copy), without building a whole estimate."""
        return self._X[:, :3].copy()

    _estimate: BaseEstimate | None = None

    def _make_estimate(self) -> BaseEstimate:
        # Built unchecked (the filter's own numbers), so the one check that matters here,
        # a state gone non-finite, is made once on the copies.
        x = self._X[:, :5].copy()
        cov = self._P[:_NAV, :_NAV].copy()
        # (a sum is finite iff every entry is, short of an overflow, which only a state
        # already far off — entries near 1e308 — could reach: then the error is right too)
        if not math.isfinite(float(x.sum()) + float(cov.sum())):
            raise SensorError(
                "the filter's state is no longer finite (NaN or inf in its pose, velocity or "
                "covariance): its inputs or noise settings made it diverge"
            )
        x.setflags(write=False)
        cov.setflags(write=False)
        bg, ba = self._bg.copy(), self._ba.copy()
        bg.setflags(write=False)
        ba.setflags(write=False)
        return unchecked(
            BaseEstimate,
            R_world_body=x[:, :3],
            v_world=x[:, 3],
            p_world=x[:, 4],
            covariance=cov,
            bias_gyro=bg,
            bias_accel=ba,
            t_s=self._t,
        )

    def propagate(self, imu: ImuSample) -> None:
        """Integrate one IMU sample (held over ``imu.dt_s``) and grow the covariance."""
        if not isinstance(imu, ImuSample):
            raise SensorError(f"propagate needs an ImuSample, not {type(imu).__name__}")
        dt = imu.dt_s
        self._estimate = None
        lay = self._layouts[len(self._feet)]
        lay.set_dt(dt, self._g)
        nn = lay.nn
        x = self._X
        r = x[:, :3]
        # Covariance first: A and Ĝ are evaluated at the estimate at the start of the step.
        lam = lay.lam
        lam[3:] = so3_batch.hat(x[:, 3:].T).reshape(-1, 3)  # hat(v), hat(p), hat(d_i)
        f = lay.noise_factor
        f[3:nn, :3] = lam[3:] * lay.sigma_g_sqrt_dt
        m = self._P + f @ f.T
        phi = lay.phi
        if self._bias:
            phi = phi.copy()
            b_in = lay.bias_in
            b_in[:, :3] = lam @ r
            b_in[3:6, 3:] = r
            phi[:nn, nn:] = lay.t_neg @ b_in
        p_new = phi @ m @ phi.T
        self._P = 0.5 * (p_new + p_new.T)
        # Mean: exact integration of piecewise-constant readings, [R v p] U + gravity.
        w = imu.gyro_body - self._bg
        u = integration_matrix(w * dt, imu.accel_body - self._ba, dt)
        x[:, :5] = x[:, :5] @ u + lay.gravity_step
        self._t += dt

    def add_foot_noise(self, var_m2: ArrayLike) -> None:
        """Add extra slip of each foot in the state over the last step to its
        position-error covariance (world frame): ``var_m2`` is (4,) variances (m², >= 0,
        times I) or (4, 3) variances per world axis (e.g. only z: a foot sinking into a
        compliant contact after touchdown). Legs not in the state are ignored."""
        var = np.asarray(var_m2, dtype=np.float64)
        if var.shape == (N_LEGS,):
            var = np.repeat(var[:, None], 3, axis=1)
        if var.shape != (N_LEGS, 3) or not np.isfinite(var).all() or var.min() < 0.0:
            raise SensorError(
                f"var_m2 must be {N_LEGS} or ({N_LEGS}, 3) finite variances >= 0, got {var!r}"
            )
        self.add_foot_noise_unchecked(var)

    def add_foot_noise_unchecked(self, var_m2: FloatArray) -> None:
        """:meth:`add_foot_noise` for (4, 3) variances the caller made finite and >= 0."""
        if self._feet:
            diag = self._layouts[len(self._feet)].feet_diagonal
            self._P[diag, diag] += var_m2[self._feet_idx].ravel()

    def correct(self, legs: LegMeasurement) -> None:
        """Apply one kinematic reading: drop ended contacts, update, then add new contacts."""
        if not isinstance(legs, LegMeasurement):
            raise SensorError(f"correct needs a LegMeasurement, not {type(legs).__name__}")
        contact = legs.contact.tolist()
        feet = self._feet
        if not all(contact[leg] for leg in feet):
            self._relayout(tuple(leg for leg in feet if contact[leg]), legs)
        if self._feet:
            self._update(legs)
        new = tuple(leg for leg in range(N_LEGS) if contact[leg] and leg not in self._feet)
        if new:
            self._relayout(tuple(sorted(self._feet + new)), legs)

    def _noise_blocks(self, legs: LegMeasurement, feet_idx: np.ndarray) -> FloatArray | None:
        """World-frame kinematic covariances ``R Σ_i R^T`` (m, 3, 3), or None if isotropic."""
        if legs.cov_foot_body is None:
            return None
        r = self._X[:, :3]
        return np.asarray(r @ legs.cov_foot_body[feet_idx] @ r.T)

    def _update(self, legs: LegMeasurement) -> None:
        self._estimate = None
        lay = self._layouts[len(self._feet)]
        nn, x, p_mat = lay.nn, self._X, self._P
        s_body = legs.p_foot_body if lay.k == N_LEGS else legs.p_foot_body[self._feet_idx]
        z = (x[:, :3] @ s_body.T + (x[:, 4:5] - x[:, 5:])).T.ravel()  # R s_i - (d_i - p)
        pht = p_mat @ lay.ht  # P H^T (n, 3K)
        blocks = self._noise_blocks(legs, self._feet_idx)
        if blocks is None:
            s_mat = lay.h @ pht + lay.kin_noise
        else:
            s_mat = lay.h @ pht
            s_mat[lay.blocks] += blocks.ravel()
        # S = L L^T; W = L^-1 H P, u = L^-1 z: then K z = W^T u and P+ = P - W^T W.
        # (L^-1 by dtrtri and a matmul: LAPACK's triangular solve goes multi-threaded even
        # at this size and can take 100x longer on a busy machine.)
        chol, info = dpotrf(s_mat, lower=1)
        if info != 0:
            raise SensorError(
                "innovation covariance is not positive definite: check cov_foot_body "
                "(each block must be a valid covariance) and the filter's noise settings"
            )
        l_inv, _ = dtrtri(chol, lower=1)  # a Cholesky factor is never singular
        rhs = lay.rhs
        rhs[:, :-1] = pht.T
        rhs[:, -1] = z
        sol = l_inv @ rhs
        w_mat = sol[:, :-1]
        delta = w_mat.T @ sol[:, -1]
        lift = lay.lift  # X+ = exp(δ) X = Γ0 X + Γ1 [0 | Δ]
        lift[:3] = x
        lift[3:, 3:] = delta[3:nn].reshape(-1, 3).T
        self._X = exp_and_left_jacobian_rows(delta[:3]) @ lift
        if self._bias:
            self._bg = self._bg + delta[nn : nn + 3]
            self._ba = self._ba + delta[nn + 3 :]
        p_new = p_mat - w_mat.T @ w_mat
        self._P = 0.5 * (p_new + p_new.T)

    def _relayout(self, feet: tuple[int, ...], legs: LegMeasurement) -> None:
        """Change the feet in the state to ``feet`` (sorted); new feet start at p + R s."""
        plan = self._plans.get((self._feet, feet))
        if plan is None:
            plan = self._plans[(self._feet, feet)] = self._plan(self._feet, feet)
        idx, cols, new_cols, legs_new, new_blocks = plan
        self._estimate = None
        p_mat = self._P[idx][:, idx]
        x = self._X[:, cols]
        if new_cols.size:
            x[:, new_cols] += x[:, :3] @ legs.p_foot_body[legs_new].T
            blocks = self._noise_blocks(legs, legs_new)
            for i, blk in enumerate(new_blocks):
                p_mat[blk, blk] += self._kin_eye3 if blocks is None else blocks[i]
        self._P, self._X = p_mat, x
        self._feet = feet
        self._feet_idx = np.asarray(feet, dtype=np.intp)

    def _plan(self, old_feet: tuple[int, ...], feet: tuple[int, ...]) -> _Plan:
        """Index maps from the state with ``old_feet`` to the state with ``feet``."""
        old = {leg: j for j, leg in enumerate(old_feet)}
        nn_old = _NAV + 3 * len(old_feet)
        src = list(range(_NAV))  # error row of the old state that each new row copies
        cols = [0, 1, 2, 3, 4]  # column of the old X that each new column copies
        for leg in feet:
            j = old.get(leg)
            src += list(range(6, 9)) if j is None else list(range(_NAV + 3 * j, _NAV + 3 * j + 3))
            cols.append(4 if j is None else 5 + j)
        if self._bias:
            src += list(range(nn_old, nn_old + 6))
        new = [k for k, leg in enumerate(feet) if leg not in old]
        return (
            np.asarray(src, dtype=np.intp),
            np.asarray(cols, dtype=np.intp),
            np.asarray([5 + k for k in new], dtype=np.intp),
            np.asarray([feet[k] for k in new], dtype=np.intp),
            [slice(_NAV + 3 * k, _NAV + 3 * k + 3) for k in new],
        )
