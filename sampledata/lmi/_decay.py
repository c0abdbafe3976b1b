"""Proved rates of a lifted certificate: how fast ``x^T P x`` decays, how fast a bounded disturbance can push it.

With ``T = P^(1/2)`` the lifted decrease in the coordinates ``y = T x`` is
``F_I(h) = (Phi_y(h)^T Phi_y(h) - I) / h``; proving ``F_I(h) <= -a I`` on
``[0, delta]`` by the interval check of :mod:`sampledata.lmi._interval` gives
``Phi(h)^T P Phi(h) <= (1 - a h) P`` for every hold there. A disturbance column
``b_j`` moves ``x`` by ``int_0^tau e^{A r} b_j w_j dr``, whose ``P``-norm is at
most ``tau beta_j |w_j|_max`` with ``beta_j^2 = max_r b_j^T e^{A^T r} P e^{A r} b_j``
on ``[0, delta]``, proved by the Taylor models of
:class:`~sampledata.lmi._taylor.HeldSpread` (with ``M = A^T``).
:func:`fastest_decay` bounds from above the rate any such ``P`` can prove.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, Callable

import numpy as np
from numpy.typing import NDArray

from .._blas import one_blas_thread
from ..validation import as_count, as_positive
from ._interval import Verifier, interval_check
from ._rounds import Stop, add_failing_hold, refine_rounds
from ._taylor import HeldSpread
from ._static import StaticFamily, held_integrals

if TYPE_CHECKING:
    from ..system import SampledDataSystem

#: Fractions of the sampled decay rate tried in turn as the margin to prove.
SHAVES = (1e-3, 1e-2, 0.1, 0.5)


def peak(value: Callable[[float], float], bound: Callable[[float, float], float], end: float, tol: float,
         budget: int, samples: int = 64, rounds: int = 4) -> tuple[float, bool]:
    """``(top, proved)``: ``value <= (1 + tol) top`` on ``[0, end]``, proved by halving intervals.

    Parameters
    ----------
    value : callable
        ``tau -> f(tau)``, nonnegative.
    bound : callable
        ``(a, b) -> `` an upper bound of ``f`` on ``[a, b]``.
    end, tol : float
    budget : int
        Interval splits per attempt.

    Returns
    -------
    top : float
        The largest value seen.
    proved : bool
    """
    seen = functools.lru_cache(maxsize=None)(value)

    def propose(points):
        top = max(seen(float(t)) for t in points)
        return Stop((top, True)) if not (1 + tol) * top > 0 else top  # f is 0 at every sample, and so bounded

    def check(top, points):
        target = (1 + tol) * top
        got, bad = interval_check(lambda a, b: bound(a, b) / target - 1.0, lambda t: value(t) / target - 1.0,
                                  0.0, end, tol / (2 * (1 + tol)), budget, math.inf)
        return (top, got > 0), bad

    return refine_rounds(propose, check, np.linspace(0.0, end, samples), rounds, add_failing_hold,
                         done=lambda result: result[1])


def proved_decay(A: NDArray[np.float64], Acl: NDArray[np.float64], P: NDArray[np.float64], end: float,
                 budget: int) -> float:
    """The largest ``a`` proved (to a few per mille) with ``Phi(h)^T P Phi(h) <= (1 - a h) P`` on ``[0, end]``.

    Parameters
    ----------
    A, Acl : ndarray, shape (n, n)
        The plant's and the continuous closed loop's matrices (normalised).
    P : ndarray, shape (n, n)
        Positive definite.
    end : float
        Longest hold (normalised).
    budget : int

    Returns
    -------
    float
        0 when no positive rate is proved.
    """
    w, Q = np.linalg.eigh((P + P.T) / 2)
    if not w[0] > 0:
        return 0.0
    T, Ti = (Q * np.sqrt(w)) @ Q.T, (Q / np.sqrt(w)) @ Q.T
    Ay, Acly = T @ A @ Ti, T @ Acl @ Ti
    family = StaticFamily(Ay, Acly, functools.partial(held_integrals, Ay)).cached()
    check = Verifier(family, np.eye(A.shape[0]), budget)
    # F_I(0) is the continuous inequality; the samples share the check's cache of held maps
    sampled = min(-family.lmax(check.at(float(h))[0]) for h in np.linspace(0.0, end, 64))
    for shave in SHAVES:
        margin = (1 - shave) * sampled
        if not margin > 0:
            return 0.0
        got, _ = interval_check(lambda a, b: check.bound(a, b, margin), lambda h: family.lmax(check.at(h)[0]),
                                0.0, end, margin, budget, math.inf)
        if got >= margin:
            return float(min(got, sampled))
    return 0.0


def proved_push(A: NDArray[np.float64], P: NDArray[np.float64], Bw: NDArray[np.float64], end: float, tol: float,
                budget: int) -> NDArray[np.float64] | None:
    """``beta_j >= max_r ||P^(1/2) e^{A r} b_j||`` on ``[0, end]`` for each column ``b_j`` of `Bw`, proved.

    Parameters
    ----------
    A, P : ndarray, shape (n, n)
    Bw : ndarray, shape (n, nw)
    end, tol : float
        ``beta_j`` is within ``sqrt(1 + tol)`` of the largest value seen.
    budget : int

    Returns
    -------
    ndarray, shape (nw,), or None
        None when a column's maximum is undecided within the budget.
    """
    spread = HeldSpread(A.T, P, Bw)
    out = np.empty(Bw.shape[1])
    for j in range(Bw.shape[1]):
        top, proved = peak(functools.partial(spread.value, i=j), functools.partial(spread.bound, i=j), end, tol,
                           budget)
        if not proved:
            return None
        out[j] = math.sqrt((1 + tol) * top)
    return out


@one_blas_thread
def fastest_decay(sys: SampledDataSystem, delta: float, grid_size: int = 10) -> float:
    """An upper bound of the decay rate any quadratic ``x^T P x`` can have for every hold up to `delta`.

    ``Phi(h)^T P Phi(h) <= (1 - gamma h) P`` needs ``rho(Phi(h))^2 <= 1 - gamma h``,
    so ``gamma <= min_h (1 - rho(Phi(h))^2) / h`` (``-2 max Re eig(Acl)`` at ``h = 0``).

    Parameters
    ----------
    sys : SampledDataSystem
    delta : float
        Longest hold, > 0.
    grid_size : int, optional
        Holds on ``(0, delta]`` at which the minimum is taken (an upper bound at any grid).

    Returns
    -------
    float
        In 1/time unit of the plant; 0 when some hold is unstable.
    """
    delta = as_positive(delta, "delta")
    as_count(grid_size, "grid_size", 1)
    rates = [-2 * float(np.max(np.linalg.eigvals(sys.closed_loop_matrix).real))]
    for h in np.linspace(delta / grid_size, delta, grid_size):
        rho = float(np.max(np.abs(np.linalg.eigvals(sys.lifted_matrix(float(h))))))
        rates.append((1 - rho * rho) / h)
    return max(0.0, min(rates))
