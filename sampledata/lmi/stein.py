"""Lifted certificates on an interval of holds ``[a0, delta]``: digital loops and reaction delays.

Two loops are certified on an interval of holds with ``a0 > 0`` rather than on
``(0, delta]``. A digital controller keeps stepping as the hold shrinks while
the plant freezes (``a0`` is by default the controller's own period). A static
gain whose instructions act ``sigma`` late: with holds of at least ``sigma``
at most one instruction is pending, so the samples ``z_k = (x_k, u_{k-1})``
obey

    z_{k+1} = Phi(h_k) z_k,   Phi(h) = e^{Abar (h - sigma)} Phi(sigma),   Abar = [[A, B], [0, 0]],
    Phi(sigma) = [[e^{A sigma}, Gamma(sigma) B], [-K, 0]],

for every ``h`` in ``[sigma, delta]`` (``Gamma(s) = int_0^s e^{At} dt``; for
``h > sigma`` this is the delayed lifted map of the exact analysis). With
``P > 0`` and

    D(h) = Phi(h)^T P Phi(h) - P < -eps I   for every h in [a0, delta]

``V(z_{k+1}) <= (1 - eps / lambda_max(P)) V(z_k)`` for any sequence of holds in
the interval. In both loops only the plant rows of ``Phi`` depend on ``h``:
``Phi'(h) = S e^{A (h - h0)} W`` with ``S = [I; 0]`` (``h0 = 0`` and
``W = [A + B Lx, B Lc]`` for the digital loop, ``h0 = sigma`` and
``W = [A e^{A sigma} - B K, A Gamma(sigma) B]`` with a delay), so
``||Phi'|| <= e^{mu (h - h0)} ||W||`` and ``||Phi''|| <= ||A|| ||Phi'||`` (``mu`` the
logarithmic norm of ``A``, clipped at 0). On ``[a, b]``

    lambda_max(D(h)) <= max(lambda_max(D(a)), lambda_max(D(a) + (b - a) D'(a))) + (b - a)^2 M2 / 2,
    M2 = 2 ||Phi''|| (||Phi(a)|| + (b - a) ||Phi'||) + 2 ||Phi'||^2   (sup over [a, b], ||P|| = 1),

as in :mod:`sampledata.lmi.lifted`: an SDP on a grid of holds proposes ``P``,
this bound checks it on the whole interval in numpy, and failing holds are
added to the grid.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..loop import HeldLoop
from ..results import Certificate, Form
from ..system import SampledDataSystem
from ._interval import EXP_MAX, cutting_planes, interval_check
from .solve import choose_solver, definiteness_margin, solve_congruences

__all__ = ["HoldFamily", "digital_family", "delayed_family", "interval_certificate"]


@dataclass(frozen=True)
class HoldFamily:
    """The lifted maps ``Phi(h)`` of a loop on an interval of holds, with what the interval check needs.

    Attributes
    ----------
    nstates : int
        Size of ``Phi``.
    maps : callable
        ``maps(h)`` returns ``(Phi(h), Phi'(h))``.
    norm_A, norm_W, mu : float
        ``||A||``, ``||W||`` and the clipped logarithmic norm of the plant's ``A``.
    h0 : float
        The hold at which ``Phi' = S W`` (module notes).
    """

    nstates: int
    maps: Callable[[float], tuple[NDArray[np.float64], NDArray[np.float64]]]
    norm_A: float
    norm_W: float
    mu: float
    h0: float = 0.0

    def slope_bound(self, b: float) -> float:
        """``sup ||Phi'||`` on ``[h0, b]``.

        Parameters
        ----------
        b : float
            Right end of the holds.

        Returns
        -------
        float
            ``e^{mu (b - h0)} ||W||``; inf where the exponential would overflow.
        """
        if self.mu * (b - self.h0) > EXP_MAX:
            return math.inf
        return math.exp(self.mu * (b - self.h0)) * self.norm_W


def _log_norm(A: NDArray[np.float64]) -> float:
    return max(0.0, float(np.linalg.eigvalsh((A + A.T) / 2)[-1]))


def digital_family(loop: HeldLoop) -> HoldFamily:
    """The lifted maps of a loop analysed from its own shortest hold: a digital loop's plant and controller samples.

    Parameters
    ----------
    loop : HeldLoop
        A :class:`DigitalLoop`, or any loop whose sampled state starts with
        the plant's and whose held input is ``u_k = L z_k``.

    Returns
    -------
    HoldFamily
    """
    n = loop.A.shape[0]
    B, L = loop.held_input("the lifted maps")
    S = np.eye(loop.nstates, n)
    W = loop.A @ np.eye(n, loop.nstates) + B @ L
    aug = loop.augmented()

    def maps(h):
        E = scipy.linalg.expm(aug * h)
        return loop.phi_from_exp(E), S @ E[:n, :n] @ W

    return HoldFamily(loop.nstates, maps, float(np.linalg.norm(loop.A, 2)), float(np.linalg.norm(W, 2)),
                      _log_norm(loop.A))


def delayed_family(sys: SampledDataSystem, reaction_delay: float) -> HoldFamily:
    """The lifted maps of a static gain whose instructions act `reaction_delay` late, holds >= the delay.

    Parameters
    ----------
    sys : SampledDataSystem
        With ``B`` and ``K`` (not built from matrices).
    reaction_delay : float
        ``sigma >= 0``.

    Returns
    -------
    HoldFamily
        On the samples ``(x_k, u_{k-1})``, valid for holds ``h >= sigma``.
    """
    B, K = sys.require_input_data("a lifted certificate with a reaction delay")
    n, m = B.shape
    Abar = np.zeros((n + m, n + m))
    Abar[:n, :n], Abar[:n, n:] = sys.A, B
    E = scipy.linalg.expm(Abar * reaction_delay)
    Phi_sigma = np.vstack([E[:n], np.hstack([-K, np.zeros((m, m))])])
    W = (Abar @ Phi_sigma)[:n]
    S = np.vstack([np.eye(n), np.zeros((m, n))])

    def maps(h):
        E = scipy.linalg.expm(Abar * (h - reaction_delay))
        return E @ Phi_sigma, S @ E[:n, :n] @ W

    return HoldFamily(n + m, maps, float(np.linalg.norm(sys.A, 2)), float(np.linalg.norm(W, 2)), _log_norm(sys.A),
                      reaction_delay)


class _Verifier:
    """The interval check of the module notes, every evaluation cached."""

    def __init__(self, family: HoldFamily, P: NDArray[np.float64], budget: int):
        self.family = family
        self.P = P / np.linalg.norm(P, 2)
        self.budget = budget
        self.cache: dict[float, tuple] = {}

    def at(self, h: float):
        if h not in self.cache:
            Phi, dPhi = self.family.maps(h)
            X = dPhi.T @ self.P @ Phi
            self.cache[h] = (Phi.T @ self.P @ Phi - self.P, X + X.T, float(np.linalg.norm(Phi, 2)))
        return self.cache[h]

    def bound(self, a: float, b: float) -> float:
        """An upper bound of ``lambda_max(D(h))`` on ``[a, b]``."""
        g1 = self.family.slope_bound(b)
        if not math.isfinite(g1):
            return math.inf
        Da, dDa, nPhi = self.at(a)
        d = b - a
        M2 = 2 * g1 * self.family.norm_A * (nPhi + d * g1) + 2 * g1 * g1
        return max(-definiteness_margin([Da]), -definiteness_margin([Da + d * dDa])) + d * d * M2 / 2

    def run(self, a0: float, delta: float, margin: float) -> tuple[float, float | None]:
        """``(verified margin, None)``, or ``(-inf, h)`` with a failing hold (None: budget or resolution)."""
        return interval_check(self.bound, lambda h: -definiteness_margin([self.at(h)[0]]), a0, delta, margin,
                              self.budget, float(np.linalg.eigvalsh(self.P)[0]))


def _sdp(family: HoldFamily, grid: list[float], solver: str):
    I = np.eye(family.nstates)
    Phis = [family.maps(h)[0] for h in grid]
    return solve_congruences([[(Phi, Phi, 1.0), (I, I, -1.0)] for Phi in Phis], family.nstates, solver)


def interval_certificate(family: HoldFamily, delta: float, shortest: float, form: Form, *, grid: int,
                         solver: str | None, margin: float, rounds: int, budget: int,
                         reaction_delay: float = 0.0) -> Certificate:
    """The certificate of the module notes for holds in ``[shortest, delta]`` (arguments validated by the caller).

    Parameters
    ----------
    family : HoldFamily
    delta, shortest : float
        The interval of holds, ``0 < shortest <= delta`` (and ``shortest >= h0``).
    form : Form
        ``Form.LIFTED_DIGITAL`` or ``Form.LIFTED_DELAY``.
    grid, solver, margin, rounds, budget
        As in :func:`sampledata.lifted_certificate`.
    reaction_delay : float, optional
        Recorded on the certificate.

    Returns
    -------
    Certificate
        `form` with ``P`` and the SDP's hold grid.
    """
    name = choose_solver(solver, family.nstates, dense=True)
    # one matrix exponential per hold, shared by the SDP rounds and the interval checks
    family = dataclasses.replace(family, maps=functools.lru_cache(maxsize=None)(family.maps))

    def certificate(status, got, mats, stats, hs):
        return Certificate(status, delta, got, mats, stats, form=form, grid=hs, shortest_hold=shortest,
                           reaction_delay=reaction_delay)

    def check(P):
        verifier = _Verifier(family, P, budget)
        return (*verifier.run(shortest, delta, margin), verifier.P)

    hs = [float(h) for h in np.linspace(shortest, delta, grid)]
    return cutting_planes(lambda hs: _sdp(family, hs, name), check, hs, rounds, margin, certificate)
