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

    def kron_gather(self, V: NDArray[np.float64], U: NDArray[np.float64]) -> NDArray[np.float64]:
        """The matrix of ``sum_t U_t (*) V_t`` in this basis from ``V``, ``U`` of shape (terms, n, n).

        ``(U (*) V)(K) = (V K U^T + U K V^T) / 2``; entry ``((a,b), (c,d))`` is
        ``scale scale (V_ac U_bd + V_ad U_bc + V_bc U_ad + V_bd U_ac)``.
        """
        n = self.n
        T = (V.reshape(-1, n * n).T @ U.reshape(-1, n * n)).reshape(n, n, n, n)  # T[a,c,b,d] = sum V_ac U_bd
        Y = T[self.ia, :, self.ib, :] + T[self.ib, :, self.ia, :]
        H = Y[:, self.ia, self.ib] + Y[:, self.ib, self.ia]
        return H * np.outer(self.scale, self.scale)
