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

by the one interval check of :mod:`sampledata.lmi._interval`, shared with
:mod:`sampledata.lmi.lifted`: an SDP on a grid of holds proposes ``P``, this
bound checks it on the whole interval in numpy, and failing holds are added to
the grid. (The modal bound of :mod:`sampledata.lmi.lifted` is not used here.)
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
from ..results import Certificate, Form, Status
from ..scaling import Normalisation, normalise
from ..system import SampledDataSystem
from ._interval import EXP_MAX, Family, Term, interval_certificate, log_norm, verified

__all__ = ["HoldFamily", "digital_family", "delayed_family", "interval_certificate", "balanced_normalisation",
           "verified"]


@dataclass(frozen=True)
class HoldFamily(Family):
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

    def terms(self, h: float) -> list[Term]:
        """``D(h) = Phi(h)^T P Phi(h) - P`` as congruences.

        Parameters
        ----------
        h : float

        Returns
        -------
        list of (ndarray, ndarray, float)
        """
        Phi = self.maps(h)[0]
        return [(Phi, Phi, 1.0), (np.eye(self.nstates), np.eye(self.nstates), -1.0)]

    def value(self, h: float, P: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``D(h)`` and ``D'(h) = Phi'^T P Phi + Phi^T P Phi'``.

        Parameters
        ----------
        h : float
        P : ndarray, shape (nstates, nstates)

        Returns
        -------
        D, dD : ndarray, shape (nstates, nstates)
        """
        Phi, dPhi = self.maps(h)
        X = dPhi.T @ P @ Phi
        return Phi.T @ P @ Phi - P, X + X.T

    def curvature(self, P: NDArray[np.float64]) -> list[Callable[[float, float], float]]:
        """``sup ||D''||`` on ``[a, b]`` for ``||P|| = 1`` (module notes).

        Parameters
        ----------
        P : ndarray, shape (nstates, nstates)

        Returns
        -------
        list of one callable
            ``(a, b) -> 2 ||Phi''|| (||Phi(a)|| + (b - a) ||Phi'||) + 2 ||Phi'||^2``.
        """
        def bound(a: float, b: float) -> float:
            g1 = self.slope_bound(b)
            if not math.isfinite(g1):
                return math.inf
            return 2 * g1 * self.norm_A * (self.map_norm(a) + (b - a) * g1) + 2 * g1 * g1
        return [bound]

    def map_norm(self, h: float) -> float:
        """``||Phi(h)||``.

        Parameters
        ----------
        h : float

        Returns
        -------
        float
        """
        return float(np.linalg.norm(self.maps(h)[0], 2))

    def cached(self) -> "HoldFamily":
        """The family with ``maps`` computed once per hold.

        Returns
        -------
        HoldFamily
        """
        return dataclasses.replace(self, maps=functools.lru_cache(maxsize=None)(self.maps))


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
                      log_norm(loop.A))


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

    return HoldFamily(n + m, maps, float(np.linalg.norm(sys.A, 2)), float(np.linalg.norm(W, 2)), log_norm(sys.A),
                      reaction_delay)


def balanced_normalisation(loop: HeldLoop) -> Normalisation[HeldLoop]:
    """A loop's own balanced coordinates (:meth:`HeldLoop.balanced`) as a :class:`~sampledata.scaling.Normalisation`.

    The time unit stays the second: the digital family's bounds already use
    the loop's rates in its own unit.

    Parameters
    ----------
    loop : HeldLoop

    Returns
    -------
    Normalisation
    """
    scaled, d = loop.balanced()
    d.setflags(write=False)
    return Normalisation(scaled, d, 1.0)


def _verify_digital(norm: Normalisation, cert: Certificate, mats, margin: float,
                    budget: int) -> tuple[Status, float]:
    return verified(digital_family(norm.system), mats["P"], budget, cert.shortest_hold, cert.delta, margin)


def _verify_delayed(norm: Normalisation[SampledDataSystem], cert: Certificate, mats, margin: float,
                    budget: int) -> tuple[Status, float]:
    family = delayed_family(norm.system, norm.time(cert.reaction_delay))
    return verified(family, mats["P"], budget, norm.time(cert.shortest_hold), norm.time(cert.delta), margin)


# One quadratic form of the samples: x^T P x does not depend on the time unit.
LIFTED_DIGITAL = Form.register(Form(
    "LIFTED_DIGITAL",
    claim="lifted maps of a digital loop (one quadratic Lyapunov function of the plant and controller samples): "
          "stability for every sampling pattern with holds in [{shortest_hold}, {delta}], no reaction delay",
    rate_powers={"P": 0},
    applies_to="a DigitalLoop (a plant under a discrete-time controller), holds from the controller's period",
    certificate="lifted_certificate", search="lifted_hold_limit", verify=_verify_digital,
    normalise=balanced_normalisation))
LIFTED_DELAY = Form.register(Form(
    "LIFTED_DELAY",
    claim="lifted maps with a reaction delay (one quadratic Lyapunov function of the state and the pending "
          "instruction at the samples): stability for every sampling pattern with holds in [{shortest_hold}, {delta}] "
          "whose instructions each act exactly {reaction_delay} after their sample "
          "({shortest_hold} >= {reaction_delay}: one instruction pending at most); it does not cover other delays or "
          "shorter holds",
    rate_powers={"P": 0},
    applies_to="a static gain (SampledDataSystem built from a plant and a gain) with a reaction delay",
    certificate="lifted_certificate", search="lifted_hold_limit", verify=_verify_delayed, normalise=normalise))
