"""The balancing and the rate scale of :mod:`sampledata.scaling`, below the system object that needs its time unit."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

__all__ = ["balancing"]


def _rate_scale(norm: float, per_unit: float) -> float:
    return 2.0 ** math.floor(math.log2(norm * per_unit)) if norm > 0 else 1.0


def balancing(A: NDArray[np.float64], A1: NDArray[np.float64], *, balance: bool = True,
              per_unit: float = 0.125) -> tuple[NDArray[np.float64], float]:
    """The diagonal ``d`` and the rate scale ``c`` of the loop ``x' = A x + A1 x_k``, powers of two.

    Parameters
    ----------
    A, A1 : ndarray, shape (n, n)
    balance : bool, optional
        False gives ``d = 1``.
    per_unit : float, optional
        ``c`` is the largest power of two at most `per_unit` times the larger
        balanced norm of ``A`` and ``A1``.

    Returns
    -------
    d : ndarray, shape (n,)
    c : float
    """
    if balance:
        _, (d, _) = scipy.linalg.matrix_balance(np.abs(A) + np.abs(A1), permute=False, separate=True)
        d = np.asarray(d, dtype=float)
    else:
        d = np.ones(A.shape[0])
    A_b, A1_b = (M / d[:, None] * d[None, :] for M in (A, A1))
    return d, _rate_scale(max(float(np.linalg.norm(A_b, 2)), float(np.linalg.norm(A1_b, 2))), per_unit)
