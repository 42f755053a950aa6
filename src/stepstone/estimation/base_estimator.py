"""The base-state estimator the controllers and the map use: A1 sensors -> InEKF -> pose.

:class:`BaseStateEstimator` turns each :class:`~stepstone.sim.types.SensorReadings` into
the filter's inputs — the IMU sample (the IMU site is at the trunk origin, axes aligned
with the trunk) and the leg measurement (foot positions in the trunk frame from the joint
encoders through :class:`~stepstone.robot.kinematics.LegKinematics`, with their
covariance from encoder noise through the foot Jacobians; contact from the foot sensors)
— and returns the filter's :class:`BaseEstimate` of the trunk (IMU) pose and velocity.

**Rolling feet.** The filter assumes a foot in contact stays put, but the A1's sphere
feet roll over the ground as the leg swings through stance: rolling without slipping
moves the sphere's centre (the point the kinematics measure) by ω_foot × (r ẑ) per unit
time — about 6 % of the distance walked, all of it unseen by the filter (measured:
5.7-5.9 % position drift without this correction, ``benchmarks/inekf_drift.py``).
With ``rolling_feet`` the estimator integrates that displacement Δ_i since each foot's
touchdown (from the gyro, the leg's joint rates and the estimated attitude) and reports
the stationary point, centre − Δ_i, to the filter (it still moves ~1 mm per stance).

**Settling feet.** MuJoCo's contacts are soft: a landing foot sinks into the ground and
comes back. Measured on the library trots (sphere centre vs. time since the switch
fires, flat and stones, 0.25 and 0.5 m/s, ``benchmarks/estimator_runs.py``): 1-5 mm deep
at the first contact reading (the switch is 1 physics step stale and the sensor model
delays it 2 ms more), 9-11 mm at 20 ms, then an exponential return (~35 ms) to ~1.5 mm
at 150 ms and ~1 mm at lift-off, the same at every step (σ ≤ 1.6 mm). A filter that
trusts the foot from its first reading sees the foot rise by the difference and puts it
on the trunk: that was the filter's z drift of 1-1.5 cm/s (the per-stance rise of the
kinematic point, 1.4 mm at 0.5 m/s and 3.5 mm at 0.25 m/s, times the touchdown rate).
With ``settle_s > 0`` a foot in its first ``settle_s`` of contact gets the extra slip
density ``settle_slip_noise_density`` (:meth:`InvariantEKF.add_foot_noise`), along world
z only with ``settle_vertical_only`` (the sink is along the ground normal; a foot kept
tight horizontally keeps observing yaw and the gyro's z bias), so the filter lets the
foot sink and anchors it once settled. Defaults: 0.15 s and 0.05 m/s/sqrt(Hz) (19 mm
over the window, twice the sink); what is left, ~0.5 mm of rise per stance after
150 ms, gives ~2 mm/s of z drift.

**Creeping feet.** MuJoCo's friction is a soft constraint: a loaded stance foot creeps
over the ground at a velocity proportional to the tangential force on it (measured on
the stone stack's trots at 0.25 and 0.5 m/s, true contact forces from ``mj_contactForce``
beside the feet's unexplained motion after the first 30 ms of stance: −1.6 to −2.6 mm/s
per N, intercept ≈ 0, R² 0.5–0.9 per leg; the front feet, pushing forward at ≈ 8 N, creep
back ≈ 17 mm/s, about 2 mm a stance, which the filter put on the trunk). With
``creep_mps_per_n`` > 0 and the joint torques given to :meth:`BaseStateEstimator.update`,
the estimator takes each stance foot's ground force from them (``f = −J⁻ᵀ (τ − g(q))``,
the legs' inertia neglected), integrates the creep ``−c f`` (horizontal, world) with the
rolling displacement and reports the stationary point. In its first ~30 ms a landing
foot slides forward instead (1–4 mm: its momentum while the contact builds up, more than
the force explains); ``landing_release_s`` lets the filter release it along every axis
for that long (within ``settle_s``). Measured together (README, "Creeping feet"): the
drift at 0.5 m/s on stones 1.91 → 0.29 % of the distance. A real robot's feet do not
creep this way (rubber deforms, it does not flow): calibrate ``c`` on the hardware or
keep 0.

**Joint encoders.** ``encoder_std_rad`` 1e-4 rad: the A1's joint quantum 4.2e-5 rad
(``SensorNoiseConfig``) with one count of jitter is 4.6e-5 rad std, doubled for the
kinematic model's error; ``min_foot_std_m`` 0.5 mm for the rolling model's.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from stepstone.errors import SimulationError, check_fields, check_range
from stepstone.estimation.config import InEKFConfig
from stepstone.estimation.inekf import InvariantEKF
from stepstone.estimation.types import (
    MAX_IMU_DT_S,
    BaseEstimate,
    ImuSample,
    LegMeasurement,
    encoder_covariance,
    unchecked,
)
from stepstone.robot import a1
from stepstone.robot.kinematics import LegKinematics
from stepstone.sim.types import BaseState, FloatArray, SensorReadings

_VERTICAL = np.array([0.0, 0.0, 1.0])  # world z: a landing foot sinks along the normal
_ALL_AXES = np.ones(3)
_EYE3 = np.eye(3)
_MAX_FOOT_FORCE_N = 500.0  # a near-singular leg's J⁻ᵀ must not turn noise into a creep


@dataclass(frozen=True)
class BaseEstimatorConfig:
    """The filter's noise model and the encoder noise used for the kinematic covariance.

    encoder_std_rad: joint-angle noise behind each foot position, rad; a floor
    ``min_foot_std_m`` (m) keeps the covariance from collapsing at singular poses.
    settle_s, settle_slip_noise_density, settle_vertical_only: the touchdown model (s,
    m/s/sqrt(Hz), world z only). Defaults and their reasons: the module docstring.
    """

    inekf: InEKFConfig = field(default_factory=InEKFConfig)
    encoder_std_rad: float = 1e-4
    min_foot_std_m: float = 5e-4
    rolling_feet: bool = True
    settle_s: float = 0.15
    settle_slip_noise_density: float = 0.05
    settle_vertical_only: bool = True
    landing_release_s: float = 0.0
    """For this long after touchdown a foot is released along every axis (the settle
    density), not only along z: a landing foot slides forward by 1-4 mm in its first
    ~30 ms (its momentum, while MuJoCo's contact builds up), which no force model here
    predicts; s, within ``settle_s`` (the settle window is where the extra density is
    added)."""
    creep_mps_per_n: float = 0.0
    """Stance-foot creep velocity per newton of tangential ground force, m/s/N (the
    module docstring, "Creeping feet"); used with ``rolling_feet`` and joint torques."""

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("creep_mps_per_n", self.creep_mps_per_n, 0.0, 0.1)
        check_range("landing_release_s", self.landing_release_s, 0.0, 1.0)
        check_range("encoder_std_rad", self.encoder_std_rad, 0.0, 0.5)
        check_range("min_foot_std_m", self.min_foot_std_m, 0.0, 0.5)
        check_range("settle_s", self.settle_s, 0.0, 1.0)
        check_range("settle_slip_noise_density", self.settle_slip_noise_density, 0.0, 10.0)


class BaseStateEstimator:
    """Sensor readings in, trunk pose and velocity out (one filter step per reading).

    ``kinematics``: the leg model to use (default: a new one); a stack passes its
    controller's, which poses the same joint angles at each reading once for both."""

    def __init__(
        self, config: BaseEstimatorConfig | None = None, kinematics: LegKinematics | None = None
    ) -> None:
        self.config = config or BaseEstimatorConfig()
        self._kin = LegKinematics() if kinematics is None else kinematics
        self._ekf: InvariantEKF | None = None
        self._t_last = 0.0
        self._roll_world = np.zeros((4, 3))  # rolling displacement since touchdown, m
        self._was_contact = np.zeros(4, dtype=bool)
        self._contact_age_s = np.zeros(4)  # time since each foot's touchdown
        # (4, 3) m, trunk frame: the last reading's foot kinematics (before rolling), and
        # the points the filter was given (rolling and creep since touchdown taken off).
        self.foot_positions_body = np.zeros((4, 3))
        self.stationary_feet_body = np.zeros((4, 3))

    def reset(
        self,
        initial: BaseState,
        t_s: float,
        covariance: FloatArray | None = None,
        gyro_bias: FloatArray | None = None,
        gyro_bias_std: float | None = None,
    ) -> None:
        """Start the filter at a known pose (e.g. the spawn pose on the start platform),
        with the (9, 9) prior ``covariance`` of its (R, v, p) error (default: the
        config's, :meth:`InEKFConfig.initial_covariance`). ``gyro_bias`` (3,) rad/s and
        its ``gyro_bias_std`` (rad/s): a calibrated bias to start from
        (:mod:`~stepstone.estimation.gyro_calibration`; default zero, with the config's
        ``initial_gyro_bias_std``)."""
        cfg = self.config.inekf
        if gyro_bias_std is not None:
            cfg = replace(cfg, initial_gyro_bias_std=float(gyro_bias_std))  # checked there
        cov = cfg.initial_covariance() if covariance is None else covariance
        bias = np.zeros(3) if gyro_bias is None else gyro_bias
        self._ekf = InvariantEKF(
            cfg,
            BaseEstimate(
                initial.R_world_body, initial.v_world, initial.p_world, cov,
                bias_gyro=bias, t_s=t_s,
            ),
        )  # fmt: skip
        self._t_last = t_s
        self._roll_world[:] = 0.0
        self._was_contact[:] = False
        self._contact_age_s[:] = 0.0

    def update(
        self, readings: SensorReadings, joint_torques_nm: FloatArray | None = None
    ) -> BaseEstimate:
        """Propagate with the IMU over the time since the last reading, then correct.

        ``joint_torques_nm`` (12,): the torques applied since the last reading (the
        controller's last command), for the creep model (``creep_mps_per_n``); ignored
        without it. The readings were checked when they were made (shapes, NaN, inf), so
        the filter's inputs built from them here skip their own checks
        (:func:`unchecked`): at 500 Hz those cost more than the filter."""
        if self._ekf is None:
            raise SimulationError("BaseStateEstimator.reset() must be called before update()")
        dt = readings.t_s - self._t_last
        if dt > 0.0:
            self._ekf.propagate(_imu_sample(readings, dt))
            self._t_last = readings.t_s
        q, contact = readings.q_joints, readings.foot_contact
        cfg = self.config
        if cfg.settle_s > 0.0 and dt > 0.0:
            settling = self._was_contact & (self._contact_age_s < cfg.settle_s)
            if settling.any():
                var = settling * (cfg.settle_slip_noise_density**2 * dt)
                axes = _VERTICAL if cfg.settle_vertical_only else _ALL_AXES
                landing = (self._contact_age_s < cfg.landing_release_s)[:, None]
                self._ekf.add_foot_noise_unchecked(var[:, None] * np.where(landing, 1.0, axes))
        self._contact_age_s = np.where(
            contact & self._was_contact, self._contact_age_s + max(dt, 0.0), 0.0
        )
        J = self._kin.foot_jacobians_body(q)
        cov = encoder_covariance(J, cfg.encoder_std_rad) + self._foot_floor
        p_feet = self._kin.foot_positions_body(q)
        self.foot_positions_body = p_feet
        if cfg.rolling_feet:
            R = self._ekf.R_world_body
            self._roll_world[~self._was_contact] = 0.0  # touchdown: start a new stance
            v_roll = self._rolling_velocity_world(q, readings.dq_joints, readings.gyro_body, R)
            if cfg.creep_mps_per_n > 0.0 and joint_torques_nm is not None:
                v_roll += self._creep_velocity_world(q, joint_torques_nm, R)
            self._roll_world[contact] += max(dt, 0.0) * v_roll[contact]
            p_feet = p_feet - self._roll_world @ R  # rows: Rᵀ Δ_i
        self.stationary_feet_body = p_feet
        self._was_contact = contact.copy()
        legs = unchecked(LegMeasurement, contact=contact, p_foot_body=p_feet, cov_foot_body=cov)
        self._ekf.correct(legs)
        return self._ekf.estimate()

    @property
    def _foot_floor(self) -> FloatArray:
        return (self.config.min_foot_std_m**2) * _EYE3

    def _creep_velocity_world(
        self, q: FloatArray, tau: FloatArray, R_world_body: FloatArray
    ) -> FloatArray:
        """(4, 3) creep velocity −c f_t of each foot, world (z 0), from the ground force on
        it that the torques imply (:meth:`LegKinematics.foot_forces_body`)."""
        f_world = self._kin.foot_forces_body(q, tau, R_world_body) @ R_world_body.T
        f_world = np.clip(f_world, -_MAX_FOOT_FORCE_N, _MAX_FOOT_FORCE_N)
        v = -self.config.creep_mps_per_n * f_world
        v[:, 2] = 0.0
        return v

    @staticmethod
    def _rolling_velocity_world(
        q: np.ndarray, dq: np.ndarray, gyro_body: np.ndarray, R_world_body: np.ndarray
    ) -> np.ndarray:
        """(4, 3) centre velocity of each foot sphere rolling without slip on level ground.

        The sphere turns with the calf: ω_foot = ω_trunk + q̇_hip x̂ + (q̇_thigh + q̇_calf) ŷ',
        with ŷ' the pitch axis after the hip abduction; its centre moves by
        ω_foot × (r ẑ_world) = r (ω_y, −ω_x, 0) in the world.
        """
        qh, dqj = q.reshape(4, 3), dq.reshape(4, 3)
        pitch_rate = dqj[:, 1] + dqj[:, 2]
        omega_body = np.empty((4, 3))  # ω_trunk + q̇_hip x̂ + pitch rate · R_x(q_hip) ŷ
        omega_body[:, 0] = gyro_body[0] + dqj[:, 0]
        omega_body[:, 1] = gyro_body[1] + pitch_rate * np.cos(qh[:, 0])
        omega_body[:, 2] = gyro_body[2] + pitch_rate * np.sin(qh[:, 0])
        omega_world = omega_body @ R_world_body.T
        v = np.zeros((4, 3))
        v[:, 0] = a1.FOOT_RADIUS_M * omega_world[:, 1]
        v[:, 1] = -a1.FOOT_RADIUS_M * omega_world[:, 0]
        return v


def _imu_sample(readings: SensorReadings, dt_s: float) -> ImuSample:
    """The IMU sample held over ``dt_s`` (> 0); checked only where ``dt_s`` is too long
    (``ImuSample`` then says so)."""
    if dt_s > MAX_IMU_DT_S:
        return ImuSample(readings.gyro_body, readings.accel_body, dt_s)
    return unchecked(
        ImuSample, gyro_body=readings.gyro_body, accel_body=readings.accel_body, dt_s=dt_s
    )


def level_attitude_from_feet(p_feet_body: FloatArray) -> FloatArray:
    """``R_world_body`` (yaw 0) that puts the feet (trunk frame, (n >= 3, 3), m) in one
    level plane: roll and pitch of a robot standing on level ground, from the encoders
    alone. Unlike the accelerometer's gravity direction it carries no IMU bias (a
    0.1 m/s^2 bias tilts that by 10 mrad); its error is the feet's height differences
    over their spread (~1 mm of uneven contact sink over 0.3 m: ~3 mrad)."""
    feet = np.asarray(p_feet_body, dtype=np.float64)
    _, _, vt = np.linalg.svd(feet - feet.mean(axis=0))
    z = vt[-1] if vt[-1, 2] > 0.0 else -vt[-1]  # the plane's normal, world z in the trunk
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])  # rows: world axes in the trunk frame
