"""Bounds of a held flow's growth: ``||e^{A t}|| <= sum_k c_k t^j_k e^{mu_k t}`` and the Gramian of a cost.

:func:`exp_growth` bounds the matrix exponential by Lyapunov norms
(``||e^{At}|| <= sqrt(cond P) e^{mu t}`` for ``mu`` above the abscissa) and,
for small plants, Van Loan's bound on the Schur form (slow and fast modes
apart); :class:`Growth` carries such bounds, adds, multiplies and integrates
them, and bounds their expectation beyond a point under a law
(:meth:`Growth.tail`). :func:`gramian` is ``int_0^t e^{N^T s} Qt e^{N s} ds``
by doubling. The enclosures of :mod:`~sampledata.timing.enclose` bound the
tail of every expectation with them.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..errors import MapOverflowError
from ..laws import Law
from ..validation import sym

#: Where exponentials are cut to keep the bounds finite.
EXP_MAX = 700.0


def norm2(X: NDArray) -> float:
    return float(np.linalg.norm(X, 2)) if X.size else 0.0


def checked_expm(M: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(over="ignore", invalid="ignore"):
        E = scipy.linalg.expm(M)
    if not np.all(np.isfinite(E)):
        raise MapOverflowError("the held flow overflows in floating point on this panel")
    return E


def capped_exp(x: float) -> float:
    return math.exp(min(x, EXP_MAX))


def gramian(N: NDArray[np.float64], Qt: NDArray[np.float64], t: float
            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``Y(t) = int_0^t e^{N^T s} Qt e^{N s} ds`` and ``e^{N t}``, by doubling: ``Y(2s) = Y(s) + E^T Y(s) E``.

    Van Loan's block exponential gives ``Y`` on a short first step; one block
    over a long hold would multiply a huge ``e^{-N^T t}`` block by a tiny one,
    where doubling only adds congruences of positive semidefinite matrices.

    Parameters
    ----------
    N, Qt : ndarray, shape (k, k)
    t : float
        ``>= 0``.

    Returns
    -------
    Y, E : ndarray
    """
    k = N.shape[0]
    if t == 0:
        return np.zeros((k, k)), np.eye(k)
    doublings = max(0, math.ceil(math.log2(max(norm2(N) * abs(t), 1.0))))
    s = t / 2.0**doublings
    V = checked_expm(np.block([[-N.T, Qt], [np.zeros((k, k)), N]]) * s)
    E = V[k:, k:]
    Y = sym(E.T @ V[:k, k:])
    for _ in range(doublings):
        Y = sym(Y + E.T @ Y @ E)
        E = E @ E
    if not (np.all(np.isfinite(Y)) and np.all(np.isfinite(E))):
        raise MapOverflowError("the held flow overflows in floating point on this panel")
    return Y, E


class Growth:
    """An upper bound ``sum_k c_k t^j_k e^{r_k t}`` of a norm for ``t >= 0`` (terms ``(c, j, r)``, ``c >= 0``)."""

    def __init__(self, terms: Sequence[tuple[float, int, float]]):
        merged: dict[tuple[int, float], float] = {}
        for c, j, r in terms:
            if c > 0:
                merged[(int(j), float(r))] = merged.get((int(j), float(r)), 0.0) + float(c)
        self.terms = [(c, j, r) for (j, r), c in merged.items()]

    def __add__(self, other: "Growth") -> "Growth":
        return Growth(self.terms + other.terms)

    def scaled(self, k: float) -> "Growth":
        return Growth([(k * c, j, r) for c, j, r in self.terms])

    def __mul__(self, other: "Growth") -> "Growth":
        return Growth([(c1 * c2, j1 + j2, r1 + r2) for c1, j1, r1 in self.terms for c2, j2, r2 in other.terms])

    def integral(self) -> "Growth":
        """A bound of ``int_0^t`` of this one."""
        out = []
        for c, j, r in self.terms:
            if r > 0:
                out.append((c / r, j, r))
            elif r == 0:
                out.append((c / (j + 1), j + 1, 0.0))
            else:
                out.append((c * math.factorial(j) / (-r) ** (j + 1), 0, 0.0))
        return Growth(out)

    def tail(self, law: Law, H: float) -> float:
        """An upper bound of ``E[bound(h); h > H]``."""
        total = 0.0
        for c, j, r in self.terms:
            total += c * law.tail(r, H, j)
            if not math.isfinite(total):
                return math.inf
        return total


def _lyapunov_bounds(A: NDArray[np.float64], scale: float) -> list[Growth]:
    """``||e^{At}|| <= sqrt(cond P) e^{mu t}`` for a few ``mu > alpha(A)`` (``(A - mu I)^T P + P (A - mu I) = -I``)."""
    n = A.shape[0]
    alpha = float(np.linalg.eigvals(A).real.max())
    rates = [alpha + scale * e for e in (1e-1, 1e-3, 1e-6)]
    if alpha < 0:
        rates += [alpha / 2, alpha * 0.9]
    out = []
    for mu in rates:
        try:
            P = scipy.linalg.solve_continuous_lyapunov((A - mu * np.eye(n)).T, -np.eye(n))
        except (ValueError, np.linalg.LinAlgError):
            continue
        P = sym(P)
        ev = np.linalg.eigvalsh(P)
        if not np.all(np.isfinite(ev)) or ev[0] <= 0:
            continue
        if np.linalg.eigvalsh(sym(A.T @ P + P @ A - 2 * mu * P))[-1] > 1e-9 * norm2(P) * scale:
            continue  # the inequality does not hold in floating point
        out.append(Growth([(math.sqrt(ev[-1] / ev[0]), 0, mu)]))
    return out


def _van_loan(A: NDArray[np.float64], scale: float) -> Growth:
    """``||e^{At}|| <= e^{alpha t} sum_{k < n} (||N|| t)^k / k!`` on the complex Schur form ``D + N``."""
    n = A.shape[0]
    T, _ = scipy.linalg.schur(A.astype(complex), output="complex")
    a = float(np.diag(T).real.max())
    if abs(a) <= 1e-12 * scale:
        a = 0.0  # an integrator, to rounding
    nu = norm2(np.triu(T, 1))
    return Growth([(nu**k / math.factorial(k), k, a) for k in range(n)])


#: Largest block of slow modes Van Loan's polynomial bound is used on.
SLOW_MODES = 8


def exp_growth(A: NDArray[np.float64]) -> list[Growth]:
    """Bounds of ``||e^{A t}||_2`` for ``t >= 0``, the least of which :func:`enclose` uses.

    * Lyapunov norms: for ``mu > alpha(A)`` the solution of
      ``(A - mu I)^T P + P (A - mu I) = -I`` gives ``A^T P + P A <= 2 mu P``
      (re-checked in numpy), so ``||e^{At}|| <= sqrt(cond P) e^{mu t}``;
    * Van Loan's bound on the complex Schur form, ``e^{alpha t}`` times a
      polynomial of degree ``n - 1`` (``alpha`` taken as 0 where it is zero to
      rounding, an integrator), for small plants;
    * split: the real Schur form ordered so that the slow modes (real part
      above ``-1e-6 ||A||``, at most :data:`SLOW_MODES` of them) come first,
      ``A = U [[A_s, Z], [0, A_f]] U^T``: ``||e^{At}|| <= g_s + g_f + ||Z|| g_s sup g_f / |mu_f|``
      with ``g_s`` Van Loan's bound of the slow block and ``g_f <= kappa e^{mu_f t}``, ``mu_f < 0``,
      the fast block's. A plant with an integrator and fast stable modes then grows
      polynomially (its lifted maps are bounded or grow linearly), so that a law
      without exponential moments (log-normal, Pareto) keeps a bounded tail.

    Parameters
    ----------
    A : ndarray, shape (n, n)

    Returns
    -------
    list of Growth
    """
    n = A.shape[0]
    if n == 0:
        return [Growth([(1.0, 0, 0.0)])]
    scale = max(norm2(A), 1e-300)
    out = _lyapunov_bounds(A, scale)
    if n <= SLOW_MODES:
        out.append(_van_loan(A, scale))
        return out
    threshold = -1e-6 * scale
    T, U, slow = scipy.linalg.schur(A, output="real", sort=lambda re, im: re > threshold)
    if 0 < slow <= SLOW_MODES:
        As, Z, Af = T[:slow, :slow], T[:slow, slow:], T[slow:, slow:]
        gs = _van_loan(As, scale)
        for gf in _lyapunov_bounds(Af, scale):
            (kf, _, muf), = gf.terms
            if muf < 0:
                out.append(gs + gf + gs.scaled(norm2(Z) * kf / -muf))
    return out


def flow_growth(A: NDArray[np.float64], X: NDArray[np.float64]) -> list[Growth]:
    """Bounds of ``||e^{N t}||`` for ``N = [[A, X], [0, 0]]``: ``||e^{At}|| + ||X|| int_0^t ||e^{As}|| ds + 1``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    X : ndarray, shape (n, m)

    Returns
    -------
    list of Growth
    """
    one = Growth([(1.0, 0, 0.0)])
    return [g + g.integral().scaled(norm2(X)) + one for g in exp_growth(A)]
