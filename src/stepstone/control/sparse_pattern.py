"""A sparse matrix with a fixed pattern whose values are refilled in place.

OSQP's ``update(Ax=...)`` wants the new values in CSC order of the pattern given at
setup.  ``FixedPattern`` collects (row, col) blocks once, remembers where each entry
lands in CSC order, and turns block values written in the same order into that vector.
Explicit zeros are kept, so a value that is zero today may be nonzero tomorrow.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class FixedPattern:
    """Add dense blocks with :meth:`block`; call :meth:`freeze`; then fill values."""

    def __init__(self, n_rows: int, n_cols: int) -> None:
        self.shape = (n_rows, n_cols)
        self._rows: list[NDArray[np.int64]] = []
        self._cols: list[NDArray[np.int64]] = []
        self._sizes: list[int] = []
        self._perm: NDArray[np.int64] | None = None
        self._matrix: sp.csc_matrix | None = None

    def block(
        self, row0: int, col0: int, n_rows: int, n_cols: int, mask: np.ndarray | None = None
    ) -> int:
        """Reserve an n_rows x n_cols block at (row0, col0); return its index.

        ``mask`` (bool, n_rows x n_cols) keeps only the structurally nonzero entries
        (fewer nonzeros make OSQP's factorisation and iterations cheaper); values for a
        masked block are its entries where ``mask`` is true, in row-major order.
        """
        r, c = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
        keep = np.ones((n_rows, n_cols), dtype=bool) if mask is None else np.asarray(mask, bool)
        if keep.shape != (n_rows, n_cols):
            raise ValueError(f"mask shape {keep.shape} != block shape {(n_rows, n_cols)}")
        self._rows.append((row0 + r)[keep])
        self._cols.append((col0 + c)[keep])
        self._sizes.append(int(keep.sum()))
        return len(self._sizes) - 1

    def freeze(self) -> None:
        rows, cols = np.concatenate(self._rows), np.concatenate(self._cols)
        ids = np.arange(1, rows.size + 1, dtype=np.float64)
        m = sp.coo_matrix((ids, (rows, cols)), shape=self.shape).tocsc()
        if m.nnz != rows.size:
            raise ValueError("overlapping blocks in a FixedPattern")
        # m.data holds, in CSC order, the (1-based) position of each entry in block order.
        self._perm = (m.data.astype(np.int64) - 1).copy()
        self._matrix = m

    def csc(self, block_values: FloatArray) -> sp.csc_matrix:
        """The matrix with ``block_values`` (all blocks, row-major, in block order)."""
        m = self._require_matrix().copy()
        m.data = self.csc_values(block_values)
        return m

    def csc_values(self, block_values: FloatArray) -> FloatArray:
        if self._perm is None:
            raise ValueError("FixedPattern.freeze() has not been called")
        return np.asarray(block_values, dtype=np.float64)[self._perm]

    def _require_matrix(self) -> sp.csc_matrix:
        if self._matrix is None:
            raise ValueError("FixedPattern.freeze() has not been called")
        return self._matrix

    @property
    def n_values(self) -> int:
        return int(sum(self._sizes))

    def block_sizes(self) -> list[int]:
        return list(self._sizes)

    def offsets(self) -> NDArray[np.int64]:
        """Start of each block in the flat block-order value vector."""
        return np.concatenate([[0], np.cumsum(self._sizes)[:-1]]).astype(np.int64)
