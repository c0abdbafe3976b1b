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


class HeldSpread:
    """``f_i(tau) = zeta_i(tau)^T Omega zeta_i(tau)``, ``zeta_i(tau) = e^{M^T tau} v_i``: outputs over a held flow.

    With ``Omega = T P^{-1} T^T`` and ``v_i = [c_i; d_i]``, ``sqrt(c f_i(tau))`` is
    the largest ``c_i^T x(t_k + tau) + d_i^T u_k`` over ``x_k^T P x_k <= c``
    (:mod:`sampledata.safety`). As for :class:`HeldFlow`, every derivative at
    ``a`` is exact, ``f^(j)(a) = zeta(a)^T Omega_j zeta(a)`` with
    ``Omega_(j+1) = M Omega_j + Omega_j M^T``, and the remainder of order ``K``
    on ``[a, a + w]`` is at most ``w^K / K! |zeta(a)|^2 e^{2 mu w} ||Omega_K||``.

    Parameters
    ----------
    M : ndarray, shape (k, k)
    Omega : ndarray, shape (k, k)
        Symmetric positive semidefinite.
    V : ndarray, shape (k, nrows)
        The outputs ``v_i``, one per column.
    """

    def __init__(self, M: NDArray[np.float64], Omega: NDArray[np.float64], V: NDArray[np.float64]):
        self.M, self.V = M, V
        self.omegas = [sym(Omega)]
        for _ in range(ORDER):
            last = self.omegas[-1]
            self.omegas.append(sym(M @ last + last @ M.T))
        self.top = float(np.linalg.norm(self.omegas[ORDER], 2))
        self.mu = max(0.0, float(np.linalg.eigvalsh(sym(M))[-1]))

    @functools.lru_cache(maxsize=None)
    def zeta(self, tau: float) -> NDArray[np.float64]:
        """``e^{M^T tau} V`` (every output at once: the intervals' ends are shared)."""
        return scipy.linalg.expm(self.M.T * tau) @ self.V

    def value(self, tau: float, i: int) -> float:
        """``f_i(tau)``."""
        z = self.zeta(tau)[:, i]
        return float(z @ self.omegas[0] @ z)

    def bound(self, a: float, b: float, i: int) -> float:
        """An upper bound of ``f_i`` on ``[a, b]`` (each Taylor term at its worst end, the remainder bounded)."""
        w = b - a
        z = self.zeta(a)[:, i]
        ds = [float(z @ O @ z) for O in self.omegas[:ORDER]]
        poly = ds[0] + sum(w**j / math.factorial(j) * max(0.0, ds[j]) for j in range(1, ORDER))
        growth = math.exp(min(2 * self.mu * w, 700.0))
        return poly + w**ORDER / math.factorial(ORDER) * self.top * growth * float(z @ z)
