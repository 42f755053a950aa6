"""Replay an optimised trotting gait in MuJoCo: feed-forward torques plus joint PD.

:func:`replay_gait` takes the eight phases of a solved gait (:class:`PhaseTrajectory`, as
:meth:`stepstone.library.TrotNlp.trajectory` returns them, or the library's stored
``PhaseNodes``: anything with the fields of :class:`ReplayPhase`), builds the project's own A1
model on the ``flat`` terrain (:class:`stepstone.sim.world.World`: the ground plane at
z = 0, so a foot sphere in contact has its centre at z = FOOT_RADIUS_M, the NLP's
convention; its friction 0.8 exceeds the NLP's μ = 0.6), puts the robot in the state of
QS0's first node (the post-impact state at the cycle start) and simulates one cycle
(duration T = Σ phase durations) and the next cycle's QS0 at the world's physics rate with
the joint torques

    τ(t) = τ_opt(t) + Kp (q_j^d(t) − q_j) + Kd (q̇_j^d(t) − q̇_j)

(MuJoCo clips them to ±33.5 N m), held over each physics step, the reference evaluated
at the step's start.  Reference per phase: q_j^d a cubic Hermite through the nodes'
(q, q̇), q̇_j^d its derivative, τ_opt linear between nodes; each phase is interpolated on
its own, so the velocity jump of the rigid impact at a DS → QS switch (the DS's last node
holds q̇⁻, the QS's first q̇⁺) stays a jump.  After T the reference is QS0 again.

The loop is the run loop's shared core, :func:`stepstone.sim.stepping.drive` (the same
controller interface, stepping and timing as :func:`~stepstone.sim.loop.run_trial`), with
:class:`~stepstone.trajopt.replay_reference.GaitTracker` as the controller at the physics
rate and a measurement after every step.  Not ``run_trial`` itself: a trial starts from
``World.reset`` (the spawn pose, at rest) and is scored — a fall, a non-foot contact or
the goal ends it — while a replay starts from the gait's own post-impact state (with its
velocities), must run the whole cycle whatever happens, and measures MuJoCo's derived
quantities at each physics step instead.

Coordinates: the NLP's q = (p_world; ZYX Euler (roll, pitch, yaw), R = Rz Ry Rx; joints
in MuJoCo's order) and q̇ its time derivative; MuJoCo's free joint has a unit quaternion
(w, x, y, z), the world linear velocity and the *body* angular velocity ω = E(Θ) Θ̇
(:mod:`stepstone.trajopt.euler`).

Measured (:class:`ReplayResult`), per foot over each of its stance intervals (maximal
runs of phases whose contact set holds it; the feet standing at t = 0 count from 0, the
next cycle's QS0 closes the runs still open at T):

* **Drift**: the largest horizontal and vertical displacement of the foot-sphere centre
  (the NLP's foot point) from where it was at the interval's start (its touchdown).
* **Slip**: the largest horizontal sliding distance of the contact point, i.e. the
  integral of the velocity of the sphere's lowest point as a point of the foot, v + ω ×
  (−r e_z).  A sphere that rolls without sliding drifts by r × its rotation and slips 0.
* **Foothold error**: horizontal distance of each foot at each touchdown from the planned
  foothold (the reference's foot position there, by MuJoCo's kinematics).
* **Return to the initial state**: at t = T the base position against the initial one
  shifted by the cycle displacement Δ e_x (Δ = x at DS3's end − x at QS0's start), the
  attitude (rotation angle between the two) and the joint angles; the velocities (base
  linear in world, angular in body axes, joint rates) at the end of the next QS0 against
  QS0's last node.  Not at T itself: there the rigid model jumps to the post-impact
  velocity in zero time, while MuJoCo's soft touchdown takes several milliseconds.
* Whether any robot geom other than the four feet touched the ground.

:class:`ReplayTolerance` states the pass/fail limits and why they are what they are.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from stepstone.geometry import omega_body_from_euler_zyx_rates, quat_wxyz_from_euler_zyx
from stepstone.robot import a1
from stepstone.sim.stepping import drive
from stepstone.sim.types import SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import TerrainConfig, make_terrain
from stepstone.trajopt.replay_reference import GaitReference, GaitTracker, check_phases
from stepstone.trajopt.replay_types import (
    ReplayConfig,
    ReplayPhase,
    ReplayResult,
    ReplayTolerance,
)

__all__ = [
    "ReplayConfig",
    "ReplayPhase",
    "ReplayResult",
    "ReplayTolerance",
    "mujoco_state",
    "replay_gait",
    "stance_intervals",
]
FloatArray = NDArray[np.float64]
_E_X = np.eye(18)[0]  # the base-x direction of q


def mujoco_state(q: FloatArray, dq: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(qpos (19,), qvel (18,)) of MuJoCo's A1 for the NLP's (q, q̇) (18,) each."""
    qpos = np.concatenate([q[0:3], quat_wxyz_from_euler_zyx(q[3:6]), q[6:]])
    qvel = np.concatenate([dq[0:3], omega_body_from_euler_zyx_rates(q[3:6], dq[3:6]), dq[6:]])
    return qpos, qvel


def _rotation_angle(qa: FloatArray, qb: FloatArray) -> float:
    """Angle (rad) of the rotation between two unit quaternions."""
    c = abs(float(np.dot(qa, qb))) / float(np.linalg.norm(qa) * np.linalg.norm(qb))
    return float(2.0 * np.arccos(min(1.0, c)))


def stance_intervals(
    spans: Sequence[tuple[float, float, tuple[int, ...]]],
) -> list[tuple[int, float, float]]:
    """(leg, t_start, t_end) of every maximal run of consecutive ``(t0, t1, contacts)``
    spans whose contact set holds the leg (a run still open at the end closes there)."""
    out = []
    for leg in range(4):
        start: float | None = None
        for t0, _, contacts in spans:
            if leg in contacts and start is None:
                start = t0
            elif leg not in contacts and start is not None:
                out.append((leg, start, t0))
                start = None
        if start is not None:
            out.append((leg, start, spans[-1][1]))
    return out


def _planned_feet(model: mujoco.MjModel, q: FloatArray, site_ids: NDArray[np.intp]) -> FloatArray:
    """Foot-sphere centres (4, 3) of the NLP configuration q by MuJoCo's kinematics."""
    d = mujoco.MjData(model)
    d.qpos[:] = mujoco_state(q, np.zeros(18))[0]
    mujoco.mj_kinematics(model, d)
    return np.asarray(d.site_xpos[site_ids].copy())


# --- replay --------------------------------------------------------------------------
def replay_gait(phases: Sequence[ReplayPhase], config: ReplayConfig | None = None) -> ReplayResult:
    """Simulate one cycle of the gait ``phases`` (and the next cycle's first phase) in
    MuJoCo and measure it (module docstring)."""
    cfg = config or ReplayConfig()
    check_phases(phases)
    ref = GaitReference(phases)
    T = ref.period
    first, last = phases[0], phases[-1]
    delta = float(last.q[-1, 0] - first.q[0, 0])
    t_first = float(first.t_s[-1] - first.t_s[0])

    world = World(
        make_terrain(TerrainConfig(kind="flat")), WorldConfig(physics_dt_s=cfg.physics_dt_s)
    )
    m, d = world.model, world.data
    m.opt.noslip_iterations = cfg.noslip_iterations
    site_ids = np.array([m.site(f"{n}_foot").id for n in a1.LEG_NAMES], dtype=np.intp)
    foot_geoms = {int(g) for g in world.foot_geom_ids}
    mujoco.mj_resetData(m, d)
    d.qpos[:], d.qvel[:] = mujoco_state(first.q[0], first.dq[0])
    mujoco.mj_forward(m, d)

    dt = float(m.opt.timestep)
    n_cycle = round(T / dt)
    n_total = n_cycle + round(t_first / dt)
    qpos = np.empty((n_total + 1, m.nq))
    qvel = np.empty((n_total + 1, m.nv))
    feet = np.empty((n_total + 1, 4, 3))  # foot-sphere centres, world, m
    v_contact = np.empty((n_total + 1, 4, 2))  # horizontal velocity of the contact points
    qpos[0], qvel[0] = d.qpos, d.qvel
    touched: set[int] = set()
    vel6 = np.zeros(6)

    def record(n: int) -> None:
        # MuJoCo's derived quantities (site_xpos, cvel, contacts) after mj_step still
        # describe the state at the step's start, t_n.
        feet[n] = d.site_xpos[site_ids]
        for leg, sid in enumerate(site_ids):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, int(sid), vel6, 0)
            w, v = vel6[:3], vel6[3:]
            # material point at the sphere's bottom: v + ω × (−r e_z)
            r = a1.FOOT_RADIUS_M
            v_contact[n, leg] = (v[0] - r * w[1], v[1] + r * w[0])
        touched.update(int(g) for g in world.robot_geoms_in_contact())

    tracker = GaitTracker(ref, cfg, dt, t_first)

    def after_step(readings: SensorReadings, tau: FloatArray) -> bool:
        n = tracker.n_steps  # steps taken, so the state is that of t_n
        record(n - 1)
        qpos[n], qvel[n] = d.qpos, d.qvel
        return False  # no scoring: the whole cycle is measured

    drive(world, tracker, world.readings(), n_total, 1, after_step)
    mujoco.mj_forward(m, d)
    record(n_total)

    spans = [(float(ph.t_s[0]), float(ph.t_s[-1]), ph.contacts) for ph in phases]
    spans.append((T, T + t_first, first.contacts))
    drift_xy, drift_z, slip = np.zeros(4), np.zeros(4), np.zeros(4)
    for leg, ta, tb in stance_intervals(spans):
        a, b = round(ta / dt), round(tb / dt)
        p = feet[a : b + 1, leg]
        drift_xy[leg] = max(drift_xy[leg], float(np.linalg.norm(p[:, :2] - p[0, :2], axis=1).max()))
        drift_z[leg] = max(drift_z[leg], float(np.abs(p[:, 2] - p[0, 2]).max()))
        vc = v_contact[a : b + 1, leg]
        s = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * dt * (vc[1:] + vc[:-1]), axis=0)])
        slip[leg] = max(slip[leg], float(np.linalg.norm(s, axis=1).max()))
    foothold = np.zeros(4)
    for i, (t0, _, contacts) in enumerate(spans[1:], start=1):
        landing = [leg for leg in contacts if leg not in spans[i - 1][2]]
        if landing:
            q_td = phases[i].q[0] if i < len(phases) else first.q[0] + delta * _E_X
            planned = _planned_feet(m, q_td, site_ids)
            a = round(t0 / dt)
            for leg in landing:
                e = float(np.linalg.norm(feet[a, leg, :2] - planned[leg, :2]))
                foothold[leg] = max(foothold[leg], e)

    qpos_0, _ = mujoco_state(first.q[0] + delta * _E_X, first.dq[0])
    _, qvel_1 = mujoco_state(first.q[-1] + delta * _E_X, first.dq[-1])
    qp, qv = qpos[n_cycle], qvel[n_total]
    names = tuple(sorted(m.geom(g).name for g in touched - foot_geoms))
    return ReplayResult(
        period_s=T,
        displacement_m=delta,
        foot_drift_xy_m=drift_xy,
        foot_drift_z_m=drift_z,
        slip_m=slip,
        foothold_error_m=foothold,
        position_error_m=float(np.linalg.norm(qp[0:3] - qpos_0[0:3])),
        orientation_error_rad=_rotation_angle(qp[3:7], qpos_0[3:7]),
        joint_error_rad=float(np.abs(qp[7:] - qpos_0[7:]).max()),
        linear_velocity_error_mps=float(np.linalg.norm(qv[0:3] - qvel_1[0:3])),
        angular_velocity_error_radps=float(np.linalg.norm(qv[3:6] - qvel_1[3:6])),
        joint_velocity_error_radps=float(np.abs(qv[6:] - qvel_1[6:]).max()),
        max_joint_tracking_rad=tracker.max_track_rad,
        max_torque_nm=tracker.max_tau_nm,
        non_foot_contacts=names,
    )
