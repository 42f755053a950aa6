"""Spatial-vector algebra on CasADi SX expressions (Featherstone's conventions).

A spatial motion vector (twist) is ``(omega; v)`` (rad/s; m/s, the velocity of the frame's
origin), a spatial force (wrench) ``(n; f)`` (N m about the origin; N), both 6×1 and in the
axes of the frame they are expressed in.  A frame ``i`` placed in frame ``p`` by rotation
``R`` (i-axes to p-axes) and origin ``r`` (in p) transforms a twist from p to i by
``X m = (R^T w; R^T (v + w × r))`` and a wrench from i to p by
``X^T f = (R n + r × R f; R f)``.  A spatial inertia is the triple ``(m, h, I_o)`` of
:mod:`stepstone.robot.model_tree`.

Numeric constants are passed as numpy arrays; CasADi drops products with exact zeros,
so axis-aligned joints yield small graphs.  These are symbolic (SX) forms for the NLP; the
numeric SO(3) and rotation maps (``hat`` = :func:`skew` here) are in :mod:`stepstone.geometry`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import casadi as ca
import numpy as np

SX = Any  # casadi.SX (casadi has no type stubs)


class Inertia(NamedTuple):
    """Spatial inertia about a frame's origin in its axes: mass (kg), first moment
    h = m c (kg m, 3×1), rotational inertia about the origin (kg m^2, 3×3)."""

    mass: float
    h: SX
    inertia: SX


def skew(v: SX) -> SX:
    """3×3 cross-product matrix of a 3-vector."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def quat_to_rotation(quat_wxyz: SX) -> SX:
    """Rotation matrix (body axes to world axes) of a unit quaternion (w, x, y, z).

    The quadratic formula assumes ``|quat| = 1``; it is not normalised here.
    """
    w, x, y, z = quat_wxyz[0], quat_wxyz[1], quat_wxyz[2], quat_wxyz[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def quat_rate(quat_wxyz: SX, omega_body: SX) -> SX:
    """d(quat)/dt = ½ quat ⊗ (0, omega_body), with omega_body in rad/s (body axes)."""
    w, x, y, z = quat_wxyz[0], quat_wxyz[1], quat_wxyz[2], quat_wxyz[3]
    a, b, c = omega_body[0], omega_body[1], omega_body[2]
    return 0.5 * ca.vertcat(
        -x * a - y * b - z * c,
        w * a + y * c - z * b,
        w * b + z * a - x * c,
        w * c + x * b - y * a,
    )


def axis_rotation(axis: np.ndarray, angle: SX) -> SX:
    """Rotation by ``angle`` (rad) about the numeric unit ``axis``; exact for ±e_x/e_y/e_z."""
    c, s = ca.cos(angle), ca.sin(angle)
    k = int(np.argmax(np.abs(axis)))
    if np.count_nonzero(axis) == 1:
        s = s * float(np.sign(axis[k]))
        i, j = (k + 1) % 3, (k + 2) % 3
        out = ca.SX.zeros(3, 3)
        out[k, k] = 1
        out[i, i], out[j, j] = c, c
        out[j, i], out[i, j] = s, -s
        return out
    kx = skew(ca.DM(axis))
    kx2: SX = ca.mtimes(kx, kx)
    return ca.DM.eye(3) + s * kx + (1 - c) * kx2


def twist_to_child(R: SX, r: SX, m: SX) -> SX:
    """Twist ``m`` in parent coordinates, expressed in the child frame (R, r)."""
    w, v = m[0:3], m[3:6]
    return ca.vertcat(ca.mtimes(R.T, w), ca.mtimes(R.T, v + ca.cross(w, r)))


def wrench_to_parent(R: SX, r: SX, f: SX) -> SX:
    """Wrench ``f`` in child coordinates, expressed in the parent frame."""
    n_p = ca.mtimes(R, f[0:3])
    f_p = ca.mtimes(R, f[3:6])
    return ca.vertcat(n_p + ca.cross(r, f_p), f_p)


def cross_motion(V: SX, m: SX) -> SX:
    """Spatial cross product V ×ₘ m of two twists."""
    w, v = V[0:3], V[3:6]
    return ca.vertcat(ca.cross(w, m[0:3]), ca.cross(w, m[3:6]) + ca.cross(v, m[0:3]))


def cross_force(V: SX, f: SX) -> SX:
    """Spatial cross product V ×* f of a twist and a wrench."""
    w, v = V[0:3], V[3:6]
    return ca.vertcat(ca.cross(w, f[0:3]) + ca.cross(v, f[3:6]), ca.cross(w, f[3:6]))


def inertia_times(inertia: Inertia, m: SX) -> SX:
    """Momentum wrench I m = (I_o w + h × v; m v − h × w) of a twist m."""
    w, v = m[0:3], m[3:6]
    return ca.vertcat(
        ca.mtimes(inertia.inertia, w) + ca.cross(inertia.h, v),
        inertia.mass * v - ca.cross(inertia.h, w),
    )


def inertia_to_parent(R: SX, r: SX, inertia: Inertia) -> Inertia:
    """A child-frame spatial inertia expressed about the parent origin, parent axes
    (parallel-axis theorem): h_p = R h + m r, I_p = R I R^T − S(Rh)S(r) − S(r)S(Rh) − m S(r)²."""
    h_rot = ca.mtimes(R, inertia.h)
    i_rot = ca.mtimes(ca.mtimes(R, inertia.inertia), R.T)
    sr, sh = skew(r), skew(h_rot)
    sr2: SX = ca.mtimes(sr, sr)
    i_p = i_rot - ca.mtimes(sh, sr) - ca.mtimes(sr, sh) - inertia.mass * sr2
    return Inertia(inertia.mass, h_rot + inertia.mass * r, i_p)


def add_inertia(a: Inertia, b: Inertia) -> Inertia:
    """Sum of two spatial inertias in the same frame."""
    return Inertia(a.mass + b.mass, a.h + b.h, a.inertia + b.inertia)
