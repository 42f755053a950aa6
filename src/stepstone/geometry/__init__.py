"""stepstone.geometry: rotations and the Lie groups of the stack, one copy (numpy only).

The bottom layer (it imports numpy and :mod:`stepstone.errors`, nothing else), used by
control, estimation, planning, perception, the runtime gait library and the robot model:

* :mod:`~stepstone.geometry.so3` — SO(3), validated, one vector or matrix at a time:
  ``hat``, ``vee``, ``exp``, ``log``, ``right_jacobian``, ``left_jacobian``,
  ``right_jacobian_inv``, ``left_jacobian_inv``, ``project_to_so3`` and the Rodrigues
  ``coefficients`` (used as ``so3.exp(phi)``).
* :mod:`~stepstone.geometry.so3_batch` — the same maps over stacks, unvalidated, for the
  MPC's per-cycle path: ``hat``, ``vee``, ``exp``, ``right_jacobian``,
  ``exp_and_right_jacobian``, ``log``.
* :mod:`~stepstone.geometry.gamma` — Hartley's Γ0, Γ1, Γ2 (the exponential and its time
  integrals) and the InEKF's IMU step from them: ``gammas``, ``exp_and_left_jacobian``,
  ``integration_matrix``, ``exp_and_left_jacobian_rows``.
* :mod:`~stepstone.geometry.sek3` — SE_K(3), the InEKF's state group: ``sek3_exp``,
  ``sek3_log``, ``sek3_inverse``, ``sek3_adjoint``, ``sek3_matrix``.
* :mod:`~stepstone.geometry.rotations` — headings, ZYX Euler angles and (w, x, y, z)
  quaternions: ``yaw_of``, ``rot_z``, ``euler_zyx_from_matrix``, ``matrix_from_euler_zyx``,
  ``omega_body_from_euler_zyx_rates``, ``quat_wxyz_from_euler_zyx`` (and its arithmetic,
  ``quat_wxyz_from_half_angles``, shared with the optimiser's symbolic form),
  ``matrix_from_quat_wxyz``, ``quat_wxyz_from_matrix``.

Small angles: the scalar maps and the Γ functions share one set of coefficients with one
switch to Taylor series, :data:`so3.SERIES_BELOW_RAD` = 0.1 rad (Γ2 needs it that high);
the batched maps switch at :data:`so3_batch.SERIES_BELOW_RAD` = 1e-4 rad (two terms, so
the MPC's common case skips the series). Each module's docstring gives the error bounds.
The symbolic (CasADi) forms of the trajectory optimiser stay in
:mod:`stepstone.trajopt.spatial` and :mod:`stepstone.trajopt.euler`.
"""

from stepstone.geometry import gamma, sek3, so3, so3_batch
from stepstone.geometry.rotations import (
    euler_zyx_from_matrix,
    matrix_from_euler_zyx,
    matrix_from_quat_wxyz,
    omega_body_from_euler_zyx_rates,
    quat_wxyz_from_euler_zyx,
    quat_wxyz_from_half_angles,
    quat_wxyz_from_matrix,
    rot_z,
    yaw_of,
)
from stepstone.geometry.sek3 import sek3_adjoint, sek3_exp, sek3_inverse, sek3_log, sek3_matrix

__all__ = [
    "euler_zyx_from_matrix",
    "gamma",
    "matrix_from_euler_zyx",
    "matrix_from_quat_wxyz",
    "omega_body_from_euler_zyx_rates",
    "quat_wxyz_from_euler_zyx",
    "quat_wxyz_from_half_angles",
    "quat_wxyz_from_matrix",
    "rot_z",
    "sek3",
    "sek3_adjoint",
    "sek3_exp",
    "sek3_inverse",
    "sek3_log",
    "sek3_matrix",
    "so3",
    "so3_batch",
    "yaw_of",
]
