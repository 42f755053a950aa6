"""QP building blocks shared by the stance MPCs (convex baseline and GVMPC).

* Friction pyramid: for a contact force ``f`` (world frame, the force the ground exerts
  on the foot) and a contact frame ``R_world_contact = [t1 t2 n]`` (n the surface normal,
  default world z), the linearised cone ``|t1·f| ≤ μ n·f``, ``|t2·f| ≤ μ n·f`` plus the
  unilateral / bound constraint ``0 ≤ n·f ≤ λ̄`` is ``l ≤ C f ≤ u`` with the 5 rows of
  :func:`friction_pyramid_rows` and the bounds of :func:`friction_pyramid_bounds`. For a
  foot in swing the bounds are all zero, which forces ``f = 0`` (the 5 rows have rank 3).
* :class:`SparseBuilder` / :class:`CscPattern`: assemble a sparse matrix block by block
  with a fixed sparsity pattern (explicit zeros kept), so that OSQP's ``update(Ax=...)``
  can change its values in place every cycle without a new ``setup``.
* :func:`static_force_distribution`: the weight split evenly over the feet in contact,
  the last-resort fallback of an MPC whose QP failed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from stepstone.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

OSQP_INF = 1e30  # OSQP's OSQP_INFTY: bounds beyond it are treated as infinite
PYRAMID_ROWS = 5  # rows per foot: +t1, -t1, +t2, -t2 (each ≤ 0), then the normal force


def _contact_frame(R_world_contact: npt.ArrayLike | None) -> FloatArray:
    if R_world_contact is None:
        return np.eye(3)
    R = np.asarray(R_world_contact, dtype=np.float64)
    if R.shape != (3, 3) or not np.isfinite(R).all():
        raise ConfigError(f"R_world_contact must be a finite (3, 3) rotation, got {R.shape}")
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
        raise ConfigError("R_world_contact must be orthonormal (columns t1, t2, n)")
    return R


def _check_mu(mu: float) -> float:
    m = float(mu)
    if not (np.isfinite(m) and m > 0.0):
        raise ConfigError(f"friction mu={mu!r} is out of range: allowed (0, inf)")
    return m


def friction_pyramid_rows(mu: float, R_world_contact: npt.ArrayLike | None = None) -> FloatArray:
    """The (5, 3) matrix C with rows ``±t1 − μn``, ``±t2 − μn``, ``n`` acting on a world-frame
    force; use with :func:`friction_pyramid_bounds` as ``l ≤ C f ≤ u``.

    ``R_world_contact`` has columns (t1, t2, n) in the world frame (default: identity, i.e.
    flat ground with normal +z). ``mu`` > 0 is the pyramid's half-width (not inscribed in
    the cone: the pyramid's corners lie outside the circular cone by a factor √2).
    """
    m = _check_mu(mu)
    R = _contact_frame(R_world_contact)
    t1, t2, n = R[:, 0], R[:, 1], R[:, 2]
    return np.stack([t1 - m * n, -t1 - m * n, t2 - m * n, -t2 - m * n, n])


def friction_pyramid_bounds(
    in_contact: npt.ArrayLike, max_normal_force_n: float
) -> tuple[FloatArray, FloatArray]:
    """Bounds (l, u), each of shape ``in_contact.shape + (5,)``, for the rows of
    :func:`friction_pyramid_rows`: in contact ``(-inf, 0]`` on the four pyramid rows and
    ``[0, λ̄]`` on the normal force (N); in swing all zero (forces f = 0).

    Infinite bounds are written as ``-OSQP_INF``.
    """
    f_max = float(max_normal_force_n)
    if not (np.isfinite(f_max) and f_max >= 0.0):
        raise ConfigError(f"max_normal_force_n={max_normal_force_n!r}: allowed [0, inf) N")
    contact = np.asarray(in_contact, dtype=bool)
    lo_on = np.array([-OSQP_INF] * 4 + [0.0])
    hi_on = np.array([0.0] * 4 + [f_max])
    mask = contact[..., None]
    return np.where(mask, lo_on, 0.0), np.where(mask, hi_on, 0.0)


def friction_violation(
    forces_world: npt.ArrayLike,
    in_contact: npt.ArrayLike,
    mu: float,
    max_normal_force_n: float,
    R_world_contact: npt.ArrayLike | None = None,
) -> FloatArray:
    """How far each force breaks its pyramid constraints, ≥ 0 (N), shape ``in_contact.shape``.

    ``forces_world``: (..., 3) world-frame forces on the feet; 0 means the force is feasible.
    """
    f = np.asarray(forces_world, dtype=np.float64)
    C = friction_pyramid_rows(mu, R_world_contact)
    lo, hi = friction_pyramid_bounds(in_contact, max_normal_force_n)
    rows = f @ C.T
    return np.asarray(np.max(np.maximum(lo - rows, rows - hi), axis=-1).clip(min=0.0))


def static_force_distribution(
    mass_kg: float,
    gravity_world: npt.ArrayLike,
    in_contact: npt.ArrayLike,
    max_normal_force_n: float,
) -> FloatArray:
    """(n_feet, 3) world-frame forces that hold the weight ``−m g``, split evenly over the feet
    in contact (zero for the others and when no foot is in contact), each clipped to
    ``max_normal_force_n`` in magnitude. ``gravity_world`` is the gravity vector (m/s²)."""
    contact = np.asarray(in_contact, dtype=bool)
    g = np.asarray(gravity_world, dtype=np.float64)
    out = np.zeros((contact.size, 3))
    n = int(np.count_nonzero(contact))
    if n == 0:
        return out
    f = -float(mass_kg) * g / n
    norm = float(np.linalg.norm(f))
    if norm > max_normal_force_n > 0.0:
        f = f * (max_normal_force_n / norm)
    out[contact.ravel()] = f
    return out


@dataclass(frozen=True, eq=False)
class CscPattern:
    """A fixed CSC sparsity pattern whose values are given in the builder's entry order.

    ``order[j]`` is the builder entry stored at CSC data position j, so
    ``data(values) = values[order]`` is what OSQP's ``update(Ax=...)`` wants.
    """

    shape: tuple[int, int]
    indptr: IntArray
    indices: IntArray
    order: IntArray

    @property
    def nnz(self) -> int:
        return int(self.order.size)

    def data(self, values: FloatArray) -> FloatArray:
        """CSC data array (a fresh copy) of the builder-ordered ``values``."""
        return np.ascontiguousarray(values[self.order], dtype=np.float64)

    def matrix(self, values: FloatArray) -> sp.csc_matrix:
        """The matrix with these values (explicit zeros kept, indices sorted)."""
        m = sp.csc_matrix((self.data(values), self.indices, self.indptr), shape=self.shape)
        m.has_sorted_indices = True
        return m


class SparseBuilder:
    """Collects the structural entries of a sparse matrix block by block.

    Each ``dense``/``diag`` call reserves entries and returns the slice of the value vector
    that holds them (dense blocks row-major), so a caller keeps one value vector of length
    ``nnz`` and writes each block's values into its slice.
    """

    def __init__(self) -> None:
        self._rows: list[IntArray] = []
        self._cols: list[IntArray] = []
        self._n = 0

    def _add(self, rows: IntArray, cols: IntArray) -> slice:
        start = self._n
        self._rows.append(rows)
        self._cols.append(cols)
        self._n += int(rows.size)
        return slice(start, self._n)

    def dense(self, row0: int, col0: int, n_rows: int, n_cols: int) -> slice:
        """Reserve the block rows row0..row0+n_rows-1, cols col0..col0+n_cols-1."""
        r, c = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
        return self._add((r.ravel() + row0).astype(np.int64), (c.ravel() + col0).astype(np.int64))

    def masked(self, row0: int, col0: int, mask: npt.ArrayLike) -> slice:
        """Reserve the entries of a block where ``mask`` (bool, 2-d) is true, row-major.

        For blocks with structural zeros: fewer entries make OSQP's factorisation and
        iterations cheaper, and the pattern still holds every entry that can be nonzero.
        """
        r, c = np.nonzero(np.asarray(mask, dtype=bool))
        return self._add((r + row0).astype(np.int64), (c + col0).astype(np.int64))

    def diag(self, row0: int, col0: int, n: int) -> slice:
        """Reserve the n diagonal entries (row0 + j, col0 + j)."""
        j = np.arange(n, dtype=np.int64)
        return self._add(j + row0, j + col0)

    @property
    def nnz(self) -> int:
        return self._n

    def finalize(self, shape: tuple[int, int]) -> CscPattern:
        """The CSC pattern; raises ConfigError on duplicate or out-of-range entries."""
        rows = np.concatenate(self._rows) if self._rows else np.zeros(0, np.int64)
        cols = np.concatenate(self._cols) if self._cols else np.zeros(0, np.int64)
        inside = (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])
        if not np.all(inside):
            raise ConfigError(f"sparse entries fall outside the shape {shape}")
        order = np.lexsort((rows, cols)).astype(np.int64)
        key = cols[order] * shape[0] + rows[order]
        if np.any(np.diff(key) == 0):
            raise ConfigError("sparse pattern has duplicate entries")
        indptr = np.searchsorted(cols[order], np.arange(shape[1] + 1)).astype(np.int64)
        return CscPattern(shape, indptr, rows[order], order)
