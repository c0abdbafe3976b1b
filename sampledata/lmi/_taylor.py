"""Taylor models of a held loop's lifted inequality, from the semigroup of the held flow.

A held loop's state and held input obey ``xi' = M xi`` between samples, so
``xi(h) = e^{M h} T x_k`` (``T`` stacks the state and the held signal of
``x_k``: ``[I; -K]`` for a plant and a gain, ``[I; I]`` for ``x' = A x + A1 x_k``
with ``M = [[A, A1], [0, 0]]``). For a weight ``W >= 0`` (zero for stability
alone) the undivided inequality

    D(h) = xi(h)^T Pbar xi(h) - P + int_0^h xi^T W xi ds,    Pbar = diag(P, 0),

is ``h`` times the lifted ``X_P(h)`` of :mod:`sampledata.lmi.lifted` (plus the
cost rate of :mod:`sampledata.lmi.guaranteed`). Since ``xi(a + r) = e^{M r} xi(a)``,
every derivative at ``a`` is exact, ``D^(k)(a) = xi(a)^T Omega_k xi(a)`` with
``Omega_1 = M^T Pbar + Pbar M + W`` and ``Omega_(k+1) = M^T Omega_k + Omega_k M``,
and the remainder of order ``K`` on ``[a, a + w]`` is at most
``w^K / K! ||xi(a)||^2 e^{2 mu w} ||Omega_K||`` (``mu`` the logarithmic norm of
``M``). With ``lambda_max(X + Y) <= lambda_max(X) + lambda_max(Y)`` and the
convexity of ``lambda_max`` on the affine part,

    lambda_max(D(a + r)) <= max(lambda_max(D(a)), lambda_max(D(a) + w D'(a)))
                            + sum_{2 <= k < K} w^k / k! max(0, lambda_max(D^(k)(a))) + remainder,

and ``X = D / h`` on ``[a, b]`` is below that bound over ``b`` (if negative) or
``a``. At ``a = 0`` the same model of ``X(h) = sum_k h^(k-1) / k! D^(k)(0)``. The
remainder grows with the loop's actual flow ``||xi(a)||`` and with ``e^{mu w}``
over one interval only, where the curvature bounds of
:mod:`sampledata.lmi.lifted` grow with ``e^{mu h}`` over the whole hold: on the
OVM ring held for seconds they are 10^3 to 10^5 times the true curvature.
"""

from __future__ import annotations

import functools
import math
from typing import Callable

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..validation import sym
from .solve import definiteness_margin

#: Order ``K`` of the models (derivatives below it exact, the remainder bounded).
ORDER = 4


def _lmax(X: NDArray[np.float64]) -> float:
    return -definiteness_margin([X])


class HeldFlow:
    """The held flow ``xi(h) = e^{M h} T`` with a weight ``W``, and the Taylor model of its lifted inequality.

    Parameters
    ----------
    M : ndarray, shape (k, k)
    T : ndarray, shape (k, n)
        Its first ``n`` rows are the identity (the state itself).
    W : ndarray, shape (k, k), optional
        Positive semidefinite weight (None: zero).
    """

    def __init__(self, M: NDArray[np.float64], T: NDArray[np.float64], W: NDArray[np.float64] | None = None):
        self.M, self.T = M, T
        self.n = T.shape[1]
        self.W = W
        self.mu = max(0.0, float(np.linalg.eigvalsh(sym(M))[-1]))

    @functools.lru_cache(maxsize=None)
    def flow(self, h: float) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """``xi(h)`` and ``S(h) = int_0^h xi^T W xi ds`` (Van Loan; None without a weight)."""
        k = self.M.shape[0]
        if self.W is None:
            return scipy.linalg.expm(self.M * h) @ self.T, None
        if h == 0:
            return self.T, np.zeros((self.n, self.n))
        V = scipy.linalg.expm(np.block([[-self.M.T, self.W], [np.zeros((k, k)), self.M]]) * h)
        F = V[k:, k:]
        return F @ self.T, sym(self.T.T @ F.T @ V[:k, k:] @ self.T)

    def padded(self, P: NDArray[np.float64]) -> NDArray[np.float64]:
        """``Pbar = diag(P, 0)``."""
        Pbar = np.zeros_like(self.M)
        Pbar[:self.n, :self.n] = P
        return Pbar

    def omegas(self, P: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        """``[Pbar, Omega_1, ..., Omega_ORDER]`` (module notes)."""
        Pbar = self.padded(P)
        first = self.M.T @ Pbar + Pbar @ self.M
        out = [Pbar, sym(first if self.W is None else first + self.W)]
        for _ in range(ORDER - 1):
            out.append(sym(self.M.T @ out[-1] + out[-1] @ self.M))
        return out

    def value(self, h: float, P: NDArray[np.float64]) -> NDArray[np.float64]:
        """``X_P(h) = D(h) / h`` (``D'(0)`` at ``h = 0``)."""
        if h == 0:
            return sym(self.T.T @ self.omegas(P)[1] @ self.T)
        xi, S = self.flow(h)
        D = xi.T @ self.padded(P) @ xi - P
        return sym(D if S is None else D + S) / h

    def bound(self, P: NDArray[np.float64]) -> Callable[[float, float], float]:
        """``(a, b) ->`` an upper bound of ``lambda_max(X_P(h))`` on ``[a, b]`` (module notes)."""
        omegas = self.omegas(P)
        Pbar = omegas[0]
        top = float(np.linalg.norm(omegas[ORDER], 2))
        T = self.T
        series = [T.T @ O @ T / math.factorial(k) for k, O in enumerate(omegas[1:ORDER], start=1)]

        def remainder(xi, w, power):
            growth = math.exp(min(2 * self.mu * w, 700.0))
            return w**power / math.factorial(ORDER) * float(np.linalg.norm(xi, 2)) ** 2 * growth * top

        def at(a: float, b: float) -> float:
            w = b - a
            if a == 0:
                out = max(_lmax(series[0]), _lmax(series[0] + w * series[1]))
                for j, Xj in enumerate(series[2:], start=2):
                    out += w**j * max(0.0, _lmax(Xj))
                return out + remainder(T, w, ORDER - 1)
            xi, S = self.flow(a)
            D0 = xi.T @ Pbar @ xi - P
            if S is not None:
                D0 = D0 + S
            Ds = [xi.T @ O @ xi for O in omegas[1:ORDER]]
            ub = max(_lmax(D0), _lmax(D0 + w * Ds[0]))
            for k, Dk in enumerate(Ds[1:], start=2):
                ub += w**k / math.factorial(k) * max(0.0, _lmax(Dk))
            ub += remainder(xi, w, ORDER)
            return ub / b if ub < 0 else ub / a

        return at
