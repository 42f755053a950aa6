"""NEES consistency of the (R, v, p) error on a synthetic trot (seeded Monte Carlo).

The data come from the filter's own noise model (IMU white noise and bias random walks,
feet that slip as random walks while in contact, Gaussian kinematic noise) on a trotting
body: 0.5 m/s forward with 2 Hz rocking and bobbing, diagonal pairs alternating every
0.25 s with a 20 ms four-foot overlap, 200 Hz. Each run starts from an error drawn from the
prior, ``X_hat_0 = exp(xi_0) X_0`` with ``xi_0 ~ N(0, P_0)``, and biases drawn from theirs.

For a consistent filter ``xi^T P^-1 xi ~ chi2(9)``, so the mean over M runs times M is
``chi2(9 M)``; it must lie inside the two-sided 95 % interval at every checkpoint. Yaw and
position are unobservable, so their covariance grows and NEES must stay consistent anyway.
(Checked beyond this test: 800 runs at 200 Hz, seeds 0-399 and 20000-20399, give mean NEES
9.15 to 9.46 at these checkpoints, a slight ~3 % overconfidence from the discretisation;
200 runs at 1 kHz give 8.4 to 8.9. So any 60-run set fails by chance with probability
~15-20 %; the seeds here are simply the first 60.)
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from stepstone.estimation import BaseEstimate, ImuSample, InEKFConfig, InvariantEKF, LegMeasurement
from stepstone.geometry import sek3_exp, sek3_inverse, sek3_log
from tests.estimation.inekf_sim import (
    FEET_BODY,
    Trajectory,
    simulate_truth,
    state_matrix,
    trot_contacts,
)

DT = 0.005
DURATION_S = 3.0
CHECKPOINTS_S = (0.5, 1.0, 2.0, 3.0)
N_RUNS = 60


@pytest.fixture(scope="module")
def trot() -> Trajectory:
    return simulate_truth(DURATION_S, DT)


def _run(seed: int, cfg: InEKFConfig, traj: Trajectory) -> tuple[list[float], list[float]]:
    """One Monte Carlo run: NEES and the position variance at each checkpoint."""
    rng = np.random.default_rng(seed)
    n = traj.omega.shape[0]
    root = np.sqrt(DT)
    gyro = traj.omega + rng.normal(0.0, cfg.gyro_noise_density / root, (n, 3))
    accel = traj.accel + rng.normal(0.0, cfg.accel_noise_density / root, (n, 3))
    b_g = rng.normal(0.0, cfg.initial_gyro_bias_std, 3) + np.cumsum(
        rng.normal(0.0, cfg.gyro_bias_random_walk * root, (n, 3)), axis=0
    )
    b_a = rng.normal(0.0, cfg.initial_accel_bias_std, 3) + np.cumsum(
        rng.normal(0.0, cfg.accel_bias_random_walk * root, (n, 3)), axis=0
    )
    slip = rng.normal(0.0, cfg.foot_slip_noise_density * root, (n, 4, 3))
    kin_noise = rng.normal(0.0, cfg.kinematic_noise_std_m, (n, 4, 3))
    p0 = cfg.initial_covariance()
    x0 = state_matrix(traj.R[0], traj.v[0], traj.p[0])
    x_hat = sek3_exp(rng.multivariate_normal(np.zeros(9), p0)) @ x0
    ekf = InvariantEKF(cfg, BaseEstimate(x_hat[:3, :3], x_hat[:3, 3], x_hat[:3, 4], p0))
    checks = {round(t / DT) for t in CHECKPOINTS_S}
    feet = np.zeros((4, 3))
    in_contact = np.zeros(4, dtype=bool)
    nees, pos_var = [], []
    for k in range(n):
        # The reading over [t_k, t_k+1] carries the bias of that interval.
        ekf.propagate(ImuSample(gyro[k] + b_g[k], accel[k] + b_a[k], DT))
        feet[in_contact] += slip[k, in_contact]  # feet slip while they are in contact
        r, p = traj.R[k + 1], traj.p[k + 1]
        contact = trot_contacts((k + 1) * DT)
        touchdown = contact & ~in_contact
        feet[touchdown] = p + FEET_BODY[touchdown] @ r.T
        in_contact = contact
        ekf.correct(LegMeasurement(contact, (feet - p) @ r + kin_noise[k]))
        if k + 1 in checks:
            e = ekf.estimate()
            x = state_matrix(r, traj.v[k + 1], p)
            xi = sek3_log(state_matrix(e.R_world_body, e.v_world, e.p_world) @ sek3_inverse(x))
            nees.append(float(xi @ np.linalg.solve(e.covariance, xi)))
            pos_var.append(float(np.trace(e.covariance[6:9, 6:9])))
    return nees, pos_var


@pytest.mark.slow
def test_average_nees_is_inside_the_chi_square_bounds(trot: Trajectory) -> None:
    cfg = InEKFConfig()
    results = [_run(seed, cfg, trot) for seed in range(N_RUNS)]
    nees = np.array([r[0] for r in results])  # (runs, checkpoints)
    pos_var = np.array([r[1] for r in results])
    low, high = chi2.ppf([0.025, 0.975], 9 * N_RUNS) / N_RUNS
    mean = nees.mean(axis=0)
    assert ((mean > low) & (mean < high)).all(), (mean, (low, high))
    # Unobservable directions: the position covariance keeps growing.
    assert (np.diff(pos_var.mean(axis=0)) > 0.0).all()
