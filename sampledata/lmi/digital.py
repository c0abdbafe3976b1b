"""The lifted-map certificate of a digital loop: one quadratic Lyapunov function for holds in ``[a0, delta]``.

A digital controller keeps stepping as the hold shrinks while the plant
freezes, so such a loop is certified on an interval of holds ``[a0, delta]``
with ``a0 > 0`` (by default the controller's own period), not on ``(0, delta]``.
With ``z_{k+1} = Phi(h_k) z_k`` (:class:`sampledata.DigitalLoop`), ``P > 0`` and

    D(h) = Phi(h)^T P Phi(h) - P < -eps I   for every h in [a0, delta]

give ``V(z_{k+1}) <= (1 - eps / lambda_max(P)) V(z_k)`` for any sequence of
holds in the interval. Only the plant rows of ``Phi`` depend on ``h``:
``Phi'(h) = S e^{Ah} W`` with ``S = [I; 0]`` and ``W = [A + B Lx, B Lc]``, so
``||Phi'|| <= e^{mu h} ||W||`` and ``||Phi''|| <= e^{mu h} ||A|| ||W||`` (``mu`` the
logarithmic norm of ``A``, clipped at 0). On ``[a, b]``

    lambda_max(D(h)) <= max(lambda_max(D(a)), lambda_max(D(a) + (b - a) D'(a))) + (b - a)^2 M2 / 2,
    M2 = 2 ||Phi''|| (||Phi(a)|| + (b - a) ||Phi'||) + 2 ||Phi'||^2   (sup over [a, b], ||P|| = 1),

as in :mod:`sampledata.lmi.lifted`: an SDP on a grid of holds proposes ``P``,
this bound checks it on the whole interval in numpy, and failing holds are
added to the grid.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..digital import DigitalLoop
from ..results import Certificate, Form
from ._interval import EXP_MAX, cutting_planes, interval_check
from .solve import choose_solver, definiteness_margin, solve_congruences

__all__ = ["digital_certificate"]


class _DigitalVerifier:
    """The interval check of the module notes, every evaluation cached."""

    def __init__(self, loop: DigitalLoop, P: NDArray[np.float64], budget: int):
        self.loop = loop
        self.P = P / np.linalg.norm(P, 2)
        self.budget = budget
        n = loop.A.shape[0]
        Lx, Lc = loop.input_gains
        self.S = np.vstack([np.eye(n), np.zeros((loop.nstates - n, n))])
        self.W = np.hstack([loop.A + loop.B @ Lx, loop.B @ Lc])
        self.nA, self.nW = np.linalg.norm(loop.A, 2), np.linalg.norm(self.W, 2)
        self.mu = max(0.0, float(np.linalg.eigvalsh((loop.A + loop.A.T) / 2)[-1]))
        self.cache: dict[float, tuple] = {}

    def at(self, h: float):
        if h not in self.cache:
            E = scipy.linalg.expm(self.loop.augmented() * h)
            Phi = self.loop.phi_from_exp(E)
            dPhi = self.S @ E[: self.S.shape[1], : self.S.shape[1]] @ self.W
            X = dPhi.T @ self.P @ Phi
            self.cache[h] = (Phi.T @ self.P @ Phi - self.P, X + X.T, np.linalg.norm(Phi, 2))
        return self.cache[h]

    def bound(self, a: float, b: float) -> float:
        """An upper bound of ``lambda_max(D(h))`` on ``[a, b]``."""
        if self.mu * b > EXP_MAX:
            return math.inf
        Da, dDa, nPhi = self.at(a)
        d = b - a
        g1 = math.exp(self.mu * b) * self.nW
        M2 = 2 * g1 * self.nA * (nPhi + d * g1) + 2 * g1 * g1
        return max(-definiteness_margin([Da]), -definiteness_margin([Da + d * dDa])) + d * d * M2 / 2

    def run(self, a0: float, delta: float, margin: float) -> tuple[float, float | None]:
        """``(verified margin, None)``, or ``(-inf, h)`` with a failing hold (None: budget or resolution)."""
        return interval_check(self.bound, lambda h: -definiteness_margin([self.at(h)[0]]), a0, delta, margin,
                              self.budget, float(np.linalg.eigvalsh(self.P)[0]))


def _sdp(loop: DigitalLoop, grid: list[float], solver: str):
    I = np.eye(loop.nstates)
    return solve_congruences([[(Phi, Phi, 1.0), (I, I, -1.0)] for Phi in map(loop.lifted_matrix, grid)],
                             loop.nstates, solver)


def digital_certificate(loop: DigitalLoop, delta: float, shortest: float, *, grid: int, solver: str | None,
                        margin: float, rounds: int, budget: int) -> Certificate:
    """The certificate of the module notes for holds in ``[shortest, delta]`` (arguments validated by the caller).

    Parameters
    ----------
    loop : DigitalLoop
    delta, shortest : float
        The interval of holds, ``0 < shortest <= delta``.
    grid, solver, margin, rounds, budget
        As in :func:`sampledata.lifted_certificate`.

    Returns
    -------
    Certificate
        ``Form.LIFTED_DIGITAL`` with ``P`` and the SDP's hold grid.
    """
    name = choose_solver(solver, loop.nstates, dense=True)

    def certificate(status, got, mats, stats, hs):
        return Certificate(status, delta, got, mats, stats, form=Form.LIFTED_DIGITAL, grid=hs,
                           shortest_hold=shortest)

    def check(P):
        verifier = _DigitalVerifier(loop, P, budget)
        return (*verifier.run(shortest, delta, margin), verifier.P)

    hs = [float(h) for h in np.linspace(shortest, delta, grid)]
    return cutting_planes(lambda hs: _sdp(loop, hs, name), check, hs, rounds, margin, certificate)
