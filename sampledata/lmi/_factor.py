"""What every LK form here shares: the rank factorisation of ``A1``, the descriptor blocks, block matrices."""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ..system import SampledDataSystem


@dataclass(frozen=True)
class Factored:
    """``A1 = -Bt Kt`` with unit-norm columns ``Bt`` (rank r >= 1)."""

    A: NDArray[np.float64]
    A1: NDArray[np.float64]
    Bt: NDArray[np.float64]
    Kt: NDArray[np.float64]

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def r(self) -> int:
        return self.Kt.shape[0]

    def expand(self, y, eps: float = 0.0) -> NDArray[np.float64]:
        """A full-size matrix from its reduced factor: ``Kt^T y Kt + eps I``.

        The integral states enter the dynamics only through ``Kt``, so the LK
        forms' ``U`` (and ``R``) are solved as ``y``; ``eps I`` makes the full
        matrix positive definite for the re-check.
        """
        return self.Kt.T @ y @ self.Kt + eps * np.eye(self.n)


def factor(sys: SampledDataSystem) -> Factored:
    U, S, Vt = np.linalg.svd(sys.A1)
    r = int(np.sum(S > max(S[0], 1.0) * 1e-12)) if S.size else 0
    if r == 0:
        # A zero gain: a unit column with a zero row keeps A1 = -Bt Kt.
        return Factored(sys.A, sys.A1, U[:, :1], np.zeros((1, sys.nstates)))
    # Unit-norm Bt with the gain's size in Kt: SCS needs several times fewer
    # iterations in this scaling than with orthonormal Kt.
    return Factored(sys.A, sys.A1, -U[:, :r], S[:r, None] * Vt[:r])


def descriptor_blocks(Acl, P, P2, P3):
    """``Phi11 = He(P2^T Acl)``, the off-diagonal ``P - P2^T + Acl^T P3`` and ``-P3 - P3^T``."""
    return P2.T @ Acl + Acl.T @ P2, P - P2.T + Acl.T @ P3, -P3 - P3.T


def bmat(blocks):
    """A block matrix of numpy arrays or cvxpy expressions (any block decides)."""
    if any(isinstance(b, cp.Expression) for row in blocks for b in row):
        return cp.bmat(blocks)
    return np.block(blocks)
