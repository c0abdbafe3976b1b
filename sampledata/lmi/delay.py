"""Holds with a reaction delay: a time-varying-delay Lyapunov-Krasovskii certificate.

With instructions acting up to Sigma late, ``x' = A x + A1 x(t - tau(t))`` with
``tau(t) = t - t_k`` in ``[0, Delta + Sigma]``. The paper proposes Prop. 2 with
``Delta`` replaced by ``Delta + Sigma``, unproven; it is unsound: on the default
OVM ring Prop. 2 certifies 1.09 s, which would certify ``Delta = 0.09`` s at
``Sigma = 1.0`` s, yet that periodic hold has lifted spectral radius 1.013. (Its
functional does not vanish at the switching instants, so it may jump up.)

This module uses a functional valid for any delay ``0 <= tau(t) <= h``, however
fast it varies (Jensen's inequality with Park's reciprocally convex bound,
descriptor multipliers ``P2, P3``; e.g. Fridman 2014, Introduction to
Time-Delay Systems, Sec. 3.6)::

    V = x^T P x + int_{t-h}^t x^T S x + h int_{-h}^0 int_{t+theta}^t xdot^T R xdot

with ``eta = col(x, xdot, x(t - tau), x(t - h))`` and the LMIs

    Psi < 0,  [[R, S12], [S12^T, R]] >= 0,  P > 0,  S > 0,  R > 0,

    Psi = [[He(P2^T A) + S - R, P - P2^T + A^T P3, P2^T A1 + R - S12, S12],
           [*, -P3 - P3^T + h^2 R, P3^T A1, 0],
           [*, *, -2 R + S12 + S12^T, R - S12],
           [*, *, *, -S - R]].

It covers sampled-data holds without delay too, more conservatively than
Prop. 2; here it is used only when a reaction delay is asked for.
"""

from __future__ import annotations

import functools

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ..results import Certificate, SolverStats, Status
from ..system import SampledDataSystem
from .solve import definiteness_margin, neg_def, pos_def, solve_for_margin

__all__ = ["delay_lmis", "delay_certificate"]


def delay_lmis(A, A1, h_squared, P, S, R, S12, P2, P3):
    """``Psi`` and the Park matrix ``[[R, S12], [S12^T, R]]``, numpy or cvxpy.

    `h_squared` is ``h**2`` (a cvxpy Parameter in the solve: DPP allows no
    product of parameters).
    """
    n = A.shape[0]
    bmat = cp.bmat if isinstance(P, cp.Expression) else np.block
    Z = np.zeros((n, n))
    P11 = P2.T @ A + A.T @ P2 + S - R
    P12 = P - P2.T + A.T @ P3
    P13 = P2.T @ A1 + R - S12
    P23 = P3.T @ A1
    P34 = R - S12
    Psi = bmat([[P11, P12, P13, S12],
                [P12.T, -P3 - P3.T + h_squared * R, P23, Z],
                [P13.T, P23.T, -2 * R + S12 + S12.T, P34],
                [S12.T, Z, P34.T, -S - R]])
    return Psi, bmat([[R, S12], [S12.T, R]])


@functools.lru_cache(maxsize=16)
def _problem(sys: SampledDataSystem):
    """Margin-maximising problem at a given ``h**2`` (DPP); homogeneous, so
    ``P, S, R <= I`` bound it and ``t* > 0`` iff the LMIs are strictly feasible."""
    n = sys.nstates
    sym = lambda name: cp.Variable((n, n), symmetric=True, name=name)  # noqa: E731
    P, S, R = sym("P"), sym("S"), sym("R")
    S12, P2, P3 = cp.Variable((n, n)), cp.Variable((n, n)), cp.Variable((n, n))
    h2 = cp.Parameter(nonneg=True)
    t = cp.Variable()
    I = np.eye(n)
    Psi, park = delay_lmis(sys.A, sys.A1, h2, P, S, R, S12, P2, P3)
    cons = [neg_def(Psi, t), pos_def(park, t), pos_def(P, t), pos_def(S, t), pos_def(R, t), P << I, S << I, R << I]
    return cp.Problem(cp.Maximize(t), cons), h2, t, (P, S, R, S12, P2, P3)


def delay_certificate(sys: SampledDataSystem, h: float, solver: str, margin: float) -> Certificate:
    """Certificate for every delay ``0 <= tau(t) <= h``; `delta` of the result is `h`."""
    problem, h2, t, variables = _problem(sys)
    h2.value = h**2
    failure, stats, t_opt = solve_for_margin(problem, t, solver)
    if failure is not None:
        return Certificate(failure, h, t_opt, stats=stats)
    names = ("P", "S", "R", "S12", "P2", "P3")
    mats = dict(zip(names, (v.value for v in variables)))
    return _verified(sys, h, mats, stats, margin)


def _verified(sys, h, mats: dict[str, NDArray[np.float64]], stats: SolverStats, margin: float) -> Certificate:
    scale = max(np.linalg.norm(m, 2) for m in mats.values())
    mats = {k: m / scale for k, m in mats.items()}
    Psi, park = delay_lmis(sys.A, sys.A1, h**2, **mats)
    got = definiteness_margin([Psi], [park, mats["P"], mats["S"], mats["R"]])
    status = Status.CERTIFIED if got >= margin else Status.NOT_VERIFIED
    return Certificate(status, h, got, mats, stats)
