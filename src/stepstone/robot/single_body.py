"""Shared value types of the single-rigid-body model, and the A1's numbers for it.

``RigidBodyState`` ξ = (p_world, v_world, R_world_body, omega_body) and ``RigidBodyParams``
(mass, body-frame inertia about the CoM, gravity vector) are the currency between the
estimator, the planners and the MPCs, so they live here, below all of them.  The dynamics
of the model are in :mod:`stepstone.control.rigid_body`.

:func:`a1_single_body` — the A1 as one rigid body: total mass, CoM offset and composite
inertia at the nominal stance.  Its numbers come from the same MJCF the simulator uses:
every body's mass and inertia, posed at the nominal joint angles, summed about the
whole-robot CoM and expressed in the trunk frame.  The legs move the CoM and the inertia
a little as they swing; that is the model error the MPC absorbs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import mujoco
import numpy as np
import numpy.typing as npt

from stepstone.errors import ConfigError
from stepstone.robot import a1, mjcf

FloatArray = npt.NDArray[np.float64]

GRAVITY_WORLD_M_S2: tuple[float, float, float] = (0.0, 0.0, -9.81)


def frozen_array(name: str, value: npt.ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    arr = np.array(value, dtype=np.float64)  # a private copy
    if arr.shape != shape:
        raise ConfigError(f"{name} must have shape {shape}, got {arr.shape}")
    # One sum: finite iff every entry is (the elementwise test clears an overflow).
    if not (math.isfinite(float(arr.sum())) or np.isfinite(arr).all()):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def check_dt(dt_s: float) -> float:
    """Return the time step as a float if it is finite and > 0, else raise ConfigError."""
    dt = float(dt_s)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"dt_s={dt_s!r} is out of range: allowed (0, inf) seconds")
    return dt


@dataclass(frozen=True, eq=False)
class RigidBodyParams:
    """Mass properties of the single rigid body.

    mass_kg: total mass, > 0. inertia_body: (3, 3) symmetric positive definite inertia
    about the CoM in the body frame [kg·m²]. gravity_world: gravity *vector* in the world
    frame [m/s²], default (0, 0, −9.81) (z up).
    """

    mass_kg: float
    inertia_body: FloatArray
    gravity_world: FloatArray = field(
        default_factory=lambda: np.array(GRAVITY_WORLD_M_S2, dtype=np.float64)
    )
    inertia_inv_body: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = float(self.mass_kg)
        if not (math.isfinite(m) and m > 0.0):
            raise ConfigError(f"mass_kg={self.mass_kg!r} is out of range: allowed (0, inf) kg")
        inertia = frozen_array("inertia_body", self.inertia_body, (3, 3))
        scale = float(np.max(np.abs(inertia)))
        if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-9 * max(scale, 1e-300)):
            raise ConfigError(f"inertia_body must be symmetric, got {inertia.tolist()}")
        eig = np.linalg.eigvalsh(inertia)
        if not eig[0] > 0.0:
            raise ConfigError(
                f"inertia_body must be positive definite (eigenvalues > 0 kg·m²), "
                f"got eigenvalues {eig.tolist()}"
            )
        inv = np.linalg.inv(inertia)
        inv.setflags(write=False)
        object.__setattr__(self, "mass_kg", m)
        object.__setattr__(self, "inertia_body", inertia)
        object.__setattr__(
            self, "gravity_world", frozen_array("gravity_world", self.gravity_world, (3,))
        )
        object.__setattr__(self, "inertia_inv_body", inv)


@dataclass(frozen=True, eq=False)
class RigidBodyState:
    """ξ = (p_world [m], v_world [m/s], R_world_body, omega_body [rad/s]).

    Shapes (3,), (3,), (3, 3), (3,); all entries finite (arrays are copied, read-only).
    R_world_body is not required to be orthonormal, so that the explicit-Euler baseline
    (which leaves SO(3)) can be represented; the geometric steps keep it on SO(3).
    """

    p_world: FloatArray
    v_world: FloatArray
    R_world_body: FloatArray
    omega_body: FloatArray

    def __post_init__(self) -> None:
        fields = (
            ("p_world", self.p_world, (3,)),
            ("v_world", self.v_world, (3,)),
            ("R_world_body", self.R_world_body, (3, 3)),
            ("omega_body", self.omega_body, (3,)),
        )
        arrays = [np.array(value, dtype=np.float64) for _, value, _ in fields]  # copies
        total = 0.0
        for (name, _, shape), arr in zip(fields, arrays, strict=True):
            if arr.shape != shape:
                raise ConfigError(f"{name} must have shape {shape}, got {arr.shape}")
            total += float(arr.sum())
        # One finiteness test for the four (a sum is finite iff every entry is, short of
        # an overflow, which the exact per-array check then clears).
        for (name, value, shape), arr in zip(fields, arrays, strict=True):
            if not math.isfinite(total):
                arr = frozen_array(name, value, shape)  # raises on the non-finite one
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)


def trusted_state(
    p_world: FloatArray, v_world: FloatArray, R_world_body: FloatArray, omega_body: FloatArray
) -> RigidBodyState:
    """A :class:`RigidBodyState` of arrays the package computed itself (float64, the
    right shapes, finite by construction: e.g. a gait reference from the checked library
    at an estimated state), stored read-only without the copies and checks — the gait
    reference makes a dozen per MPC cycle. The caller must not change them afterwards."""
    state = object.__new__(RigidBodyState)
    for name, arr in (
        ("p_world", p_world),
        ("v_world", v_world),
        ("R_world_body", R_world_body),
        ("omega_body", omega_body),
    ):
        arr.setflags(write=False)
        object.__setattr__(state, name, arr)
    return state


@dataclass(frozen=True, eq=False)
class SingleBodyModel:
    """``params`` for the MPC and ``com_offset_body_m``: trunk origin -> CoM, trunk frame."""

    params: RigidBodyParams
    com_offset_body_m: FloatArray


@lru_cache(maxsize=1)
def a1_single_body() -> SingleBodyModel:
    """Composite mass properties of the A1 at its nominal stance (trunk level at the origin)."""
    model = mujoco.MjModel.from_xml_string(mjcf.robot_xml())
    data = mujoco.MjData(model)
    data.qpos[:7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    data.qpos[7:] = a1.NOMINAL_JOINT_ANGLES_RAD
    mujoco.mj_kinematics(model, data)
    masses = model.body_mass[1:]
    com_pos = data.xipos[1:]
    mass = float(masses.sum())
    com = (masses[:, None] * com_pos).sum(axis=0) / mass
    inertia = np.zeros((3, 3))
    for b in range(1, model.nbody):
        R = data.ximat[b].reshape(3, 3)
        r = data.xipos[b] - com
        inertia += R @ np.diag(model.body_inertia[b]) @ R.T
        inertia += model.body_mass[b] * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return SingleBodyModel(RigidBodyParams(mass, 0.5 * (inertia + inertia.T)), com)
