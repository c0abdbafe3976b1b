"""The symmetric-Kronecker algebra on ``svec`` coordinates, shared by the dense LMI solver and the moment maps.

``svec`` stacks the upper triangle of a symmetric matrix with the
off-diagonal entries times ``sqrt 2``, so that it is an isometry; a map
``K -> sum_t (V_t K U_t^T + U_t K V_t^T) / 2`` on symmetric matrices is then
the matrix :meth:`Svec.kron_gather` of ``n (n + 1) / 2`` rows (Todd, Toh and
Tutuncu 1998, SIAM J. Optim. 8(3)).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["Svec"]

#: Bytes of the working arrays of one chunk of :meth:`Svec.kron_gather` (a few cache-sized products).
CHUNK_BYTES = 1 << 25


class Svec:
    """``svec`` of symmetric matrices (off-diagonal entries times sqrt 2) and its index tables."""

    def __init__(self, n: int):
        self.n = n
        self.ia, self.ib = np.triu_indices(n)
        self.m = self.ia.size
        self.s = np.where(self.ia == self.ib, 1.0, np.sqrt(2.0))
        self.scale = np.where(self.ia == self.ib, 0.5, 1 / np.sqrt(2.0))  # E_p = scale_p (e_a e_b' + e_b e_a')

    def vec(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        return X[self.ia, self.ib] * self.s

    def mat(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        X = np.zeros((self.n, self.n))
        X[self.ia, self.ib] = v / self.s
        return X + np.triu(X, 1).T

    def kron_gather(self, V: NDArray[np.float64], U: NDArray[np.float64],
                    out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """The matrix of ``sum_t U_t (*) V_t`` in this basis from ``V``, ``U`` of shape (terms, n, n).

        ``(U (*) V)(K) = (V K U^T + U K V^T) / 2``; entry ``((a,b), (c,d))`` is
        ``scale scale (Y_cd + Y_dc)`` with ``Y = sum_t V_t[a]^T U_t[b] + V_t[b]^T U_t[a]``
        (rows ``a`` and ``b`` of each term): one batched product per chunk of rows,
        never the ``n^4`` entries of the full Kronecker product (768 MB at 99 states).
        `out`, of shape (m, m) or larger, receives it in its top left corner.
        """
        n, m = self.n, self.m
        Vt, Ut = V.transpose(1, 0, 2), U.transpose(1, 0, 2)  # (n, terms, n)
        flat = self.ia * n + self.ib
        H = np.empty((m, m)) if out is None else out[:m, :m]
        step = max(1, CHUNK_BYTES // (8 * n * max(n, 2 * V.shape[0])))
        for s in range(0, m, step):
            a, b = self.ia[s:s + step], self.ib[s:s + step]
            Y = np.concatenate([Vt[a], Vt[b]], axis=1).transpose(0, 2, 1) @ np.concatenate([Ut[b], Ut[a]], axis=1)
            Y += Y.transpose(0, 2, 1)
            np.multiply(Y.reshape(a.size, n * n)[:, flat], self.scale[s:s + step, None], out=H[s:s + step])
        H *= self.scale[None, :]
        return H
