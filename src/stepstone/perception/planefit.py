"""Window operations on height grids: plane fits and neighbourhood max/min (vectorised).

:func:`plane_fit` fits, for every cell c, ``z(c + d) = a·d_x + b·d_y + z0`` to the cells d
of the ``(2r+1)²`` window around it by weighted least squares (``weight`` 0 excludes a
cell: normalised convolution), from ten window moments computed as separable sums of
shifted slices. It returns the window's support (weight sum / window size), the slope
``|(a, b)|`` (the normal's tilt from vertical is its arctangent) and the RMS residual (m); NaN
where the fit is degenerate (fewer than 3 cells, or collinear). Cells off the grid count
as weight 0.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Arr = NDArray[Any]


def _pass(f: FloatArray, kernel: FloatArray, axis: int) -> FloatArray:
    """Correlate ``f`` with ``kernel`` (odd length) along ``axis``, zeros outside."""
    r = kernel.size // 2
    out = f * kernel[r] if kernel[r] != 1.0 else f.copy()
    for k in range(1, r + 1):
        for w, dst, src in (
            (kernel[r + k], np.s_[:-k], np.s_[k:]),
            (kernel[r - k], np.s_[k:], np.s_[:-k]),
        ):
            if w == 0.0:
                continue
            idx_dst = (dst, slice(None)) if axis == 0 else (slice(None), dst)
            idx_src = (src, slice(None)) if axis == 0 else (slice(None), src)
            out[idx_dst] += f[idx_src] if w == 1.0 else w * f[idx_src]
    return out


def neighbourhood(a: Arr, op: Callable[[Arr, Arr], Arr], fill: float | bool) -> Arr:
    """``op``-reduction (e.g. ``np.maximum``, ``np.logical_and``) of every cell's 3×3
    neighbourhood, the cell included; ``fill`` off the grid."""
    p = np.pad(a, 1, constant_values=fill)
    nx, ny = a.shape
    out = a.copy()
    for i in range(3):
        for j in range(3):
            if i != 1 or j != 1:
                out = op(out, p[i : i + nx, j : j + ny])
    return out


def plane_fit(
    height: FloatArray, weight: FloatArray, r: int, h: float, where: NDArray[np.bool_] | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(support fraction, slope |∇z|, RMS residual m) of the plane fit around every cell
    of ``height`` (n_x, n_y) m with ``weight`` (n_x, n_y) ≥ 0 (height is ignored where the
    weight is 0), window radius ``r`` cells of side ``h`` m (see the module docstring);
    the normal's tilt from vertical is ``arctan(slope)``. With ``where`` (n_x, n_y) bool,
    slope and RMS are computed only there (NaN elsewhere)."""
    d = np.arange(-r, r + 1, dtype=np.float64) * h
    ones = np.ones(2 * r + 1)
    wz = weight * np.where(weight > 0.0, height, 0.0)
    # First passes along y (axis 1), second along x (axis 0).
    w1, wy, wyy = _pass(weight, ones, 1), _pass(weight, d, 1), _pass(weight, d * d, 1)
    z1, zy = _pass(wz, ones, 1), _pass(wz, d, 1)
    zz1 = _pass(wz * height, ones, 1)
    a33_full = _pass(w1, ones, 0)
    sel = np.ones(height.shape, dtype=np.bool_) if where is None else where
    a33 = a33_full[sel]
    a13, a11 = _pass(w1, d, 0)[sel], _pass(w1, d * d, 0)[sel]
    a23, a12, a22 = _pass(wy, ones, 0)[sel], _pass(wy, d, 0)[sel], _pass(wyy, ones, 0)[sel]
    b3, b1, b2 = _pass(z1, ones, 0)[sel], _pass(z1, d, 0)[sel], _pass(zy, ones, 0)[sel]
    szz = _pass(zz1, ones, 0)[sel]
    c11 = a22 * a33 - a23 * a23
    c12 = a12 * a33 - a23 * a13
    c13 = a12 * a23 - a22 * a13
    det = a11 * c11 - a12 * c12 + a13 * c13
    ok = (a33 >= 3.0 - 1e-9) & (np.abs(det) > 1e-9 * np.abs(a11 * a22 * a33))
    inv_det = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    # Cramer's rule for [a11 a12 a13; a12 a22 a23; a13 a23 a33] (ga, gb, z0) = (b1, b2, b3).
    ga = (b1 * c11 - a12 * (b2 * a33 - a23 * b3) + a13 * (b2 * a23 - a22 * b3)) * inv_det
    gb = (a11 * (b2 * a33 - b3 * a23) - b1 * c12 + a13 * (a12 * b3 - b2 * a13)) * inv_det
    z0 = (a11 * (a22 * b3 - a23 * b2) - a12 * (a12 * b3 - b2 * a13) + b1 * c13) * inv_det
    sse = (
        szz
        + ga * ga * a11
        + gb * gb * a22
        + z0 * z0 * a33
        + 2.0 * (ga * gb * a12 + ga * z0 * a13 + gb * z0 * a23)
        - 2.0 * (ga * b1 + gb * b2 + z0 * b3)
    )
    rms = np.full(height.shape, np.nan)
    slope = np.full(height.shape, np.nan)
    rms[sel] = np.where(ok, np.sqrt(np.maximum(sse, 0.0) / np.maximum(a33, 1.0)), np.nan)
    slope[sel] = np.where(ok, np.sqrt(ga * ga + gb * gb), np.nan)
    return a33_full / float((2 * r + 1) ** 2), slope, rms
