"""Jitter: one lifted certificate for holds and reaction delays that both vary, on a box.

A static gain samples at ``t_k`` with holds ``h_k`` in ``[h_min, delta]``; the
instruction ``u_k = -K x_k`` acts from ``t_k + tau_k`` with its own delay
``tau_k`` in ``[tau_min, tau_max]``. With ``tau_max <= h_min`` every instruction
acts before the next sample (at most one pending), and the samples
``z_k = (x_k, u_{k-1})`` obey ``z_{k+1} = Phi(h_k, tau_k) z_k``,

    Phi(h, tau) = [[e^{Ah} - Gamma(r) B K, (Gamma(h) - Gamma(r)) B], [-K, 0]],   r = h - tau,

``Gamma(s) = int_0^s e^{At} dt``. One ``P > 0`` with
``D(h, tau) = Phi^T P Phi - P < -eps I`` on the whole box makes ``z^T P z``
decrease along every sequence of holds and delays in it.

The check on a rectangle ``[a, b] x [c, d]`` expands ``D`` at its corner
``(a, c)``: ``lambda_max`` of the linear part is convex, so its four corners
bound it, and along any segment from ``(a, c)`` into the rectangle the
remainder is at most

    D2 (||S^T P Phi(a, c)|| + p D1) + p D1^2,   S = [I; 0],  p = ||S^T P S|| <= ||P|| = 1,

since only the plant rows of ``Phi`` move (``Phi' = S f'``, so
``Phi''^T P Phi = f''^T S^T P Phi`` and ``Phi'^T P Phi' = f'^T S^T P S f'``;
the instruction row ``[-K, 0]``, often the largest, does not enter). The
top rows of ``Phi`` are ``f1(h) - f2(r)`` with ``f1' = e^{Ah} [A, B]`` and
``f2' = e^{Ar} B [K, I]``; on the rectangle ``h`` moves by at most ``b - a``
up from ``a`` and ``r`` by at most ``b - a`` up and ``d - c`` down from
``a - c``, so with ``mu`` and ``nu`` the clipped logarithmic norms of ``A`` and
``-A``, ``w = max(b - a, d - c)``,

    G1 = e^{mu (b - a)} ||f1'(a)||,   G2 = max(e^{mu (b - a)}, e^{nu (d - c)}) ||f2'(a - c)||,
    D1 = (b - a) G1 + w G2,           D2 = ||A|| ((b - a)^2 G1 + w^2 G2)

bound the first and second derivatives of ``Phi`` along the segment (``r``
moves by at most ``w``, and ``||f''|| <= ||A|| ||f'||``). Rectangles whose
bound is not below ``-margin`` are halved along their longer side
(:func:`~sampledata.lmi._interval.region_check`); an SDP on a grid of the box
proposes ``P`` and a failing corner is added to the grid (the cutting planes of
:mod:`sampledata.lmi._interval`).
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Sequence, cast

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..exact import continuous_abscissa
from ..options import CertifyOptions
from ..results import Certificate, Form, Status
from ..scaling import Normalisation, normalise
from ..system import SampledDataSystem
from ._interval import EXP_MAX, Term, _lmax, _status, cutting_planes, log_norm, region_check
from .solve import choose_solver, solve_congruences

__all__ = ["JitterCertificate"]

Point = tuple[float, float]
Box = tuple[float, float, float, float]  # a <= h <= b, c <= tau <= d


@dataclass(frozen=True, repr=False)
class JitterCertificate(Certificate):
    """A lifted certificate for holds in ``[shortest_hold, delta]``, delays in ``[reaction_delay, longest_delay]``.

    Attributes
    ----------
    longest_delay : float
        The longest reaction delay covered (``reaction_delay`` is the shortest).
    delays : tuple of float
        The delays of the SDP's points, one per hold of ``grid``.
    """

    longest_delay: float = 0.0
    delays: tuple[float, ...] = ()
    TIME_FIELDS: ClassVar[tuple[str, ...]] = (*Certificate.TIME_FIELDS, "longest_delay", "delays")

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "delays", tuple(float(t) for t in self.delays))

    def claim_fields(self) -> dict[str, str]:
        """The claim's numbers, with the longest delay (``longest_delay``).

        Returns
        -------
        dict of str to str
        """
        return {**super().claim_fields(), "longest_delay": f"{self.longest_delay:g}"}


class JitterFamily:
    """The maps ``Phi(h, tau)`` of a static gain with their derivatives and the box check's bounds."""

    def __init__(self, sys: SampledDataSystem):
        B, K = sys.require_input_data("a lifted certificate with varying reaction delays")
        n, m = B.shape
        self.n, self.m, self.nstates = n, m, n + m
        self.K = K
        self.Abar = np.zeros((n + m, n + m))
        self.Abar[:n, :n], self.Abar[:n, n:] = sys.A, B
        self.AB = np.hstack([sys.A, B])
        self.BKI = B @ np.hstack([K, np.eye(m)])
        self.norm_A = float(np.linalg.norm(sys.A, 2))
        self.mu, self.nu = log_norm(sys.A), log_norm(-sys.A)
        self.expm = functools.lru_cache(maxsize=None)(lambda s: scipy.linalg.expm(self.Abar * s)[:n])
        self.maps = functools.lru_cache(maxsize=None)(self._maps)
        self.slopes = functools.lru_cache(maxsize=None)(self._slopes)

    def _maps(self, h: float, tau: float) -> tuple[NDArray[np.float64], ...]:
        """``Phi``, ``dPhi/dh`` and ``dPhi/dtau`` at ``(h, tau)``."""
        n, m = self.n, self.m
        Eh, Er = self.expm(h), self.expm(h - tau)  # top rows [e^{As}, Gamma(s) B]
        Phi = np.vstack([np.hstack([Eh[:, :n] - Er[:, n:] @ self.K, Eh[:, n:] - Er[:, n:]]),
                         np.hstack([-self.K, np.zeros((m, m))])])
        f1, f2 = self._f(h, tau)
        zero = np.zeros((m, n + m))
        return Phi, np.vstack([f1 - f2, zero]), np.vstack([f2, zero])

    def _f(self, h: float, tau: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``f1'(h) = e^{Ah} [A, B]`` and ``f2'(h - tau) = e^{A (h - tau)} B [K, I]``."""
        return self.expm(h)[:, :self.n] @ self.AB, self.expm(h - tau)[:, :self.n] @ self.BKI

    def _slopes(self, h: float, tau: float) -> tuple[float, float]:
        """``||f1'(h)||`` and ``||f2'(h - tau)||``, for the box check only."""
        f1, f2 = self._f(h, tau)
        return float(np.linalg.norm(f1, 2)), float(np.linalg.norm(f2, 2))

    def terms(self, point: Point) -> list[Term]:
        Phi = self.maps(*point)[0]
        I = np.eye(self.nstates)
        return [(Phi, Phi, 1.0), (I, I, -1.0)]

    def value(self, point: Point, P: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """``D``, ``dD/dh`` and ``dD/dtau`` at a point."""
        Phi, Ph, Pt = self.maps(*point)
        Xh, Xt = Ph.T @ P @ Phi, Pt.T @ P @ Phi
        return Phi.T @ P @ Phi - P, Xh + Xh.T, Xt + Xt.T

    def remainder(self, box: Box, sp_phi: float, p: float) -> float:
        """The bound of ``lambda_max(D)`` minus its linear part on `box` (module notes); inf on overflow.

        `sp_phi` is ``||S^T P Phi(a, c)||`` and `p` is ``||S^T P S||``.
        """
        a, b, c, d = box
        dh, dt = b - a, d - c
        if max(self.mu * dh, self.nu * dt) > EXP_MAX:
            return math.inf
        g1, g2 = self.slopes(a, c)
        G1 = math.exp(self.mu * dh) * g1
        G2 = max(math.exp(self.mu * dh), math.exp(self.nu * dt)) * g2
        w = max(dh, dt)
        D1 = dh * G1 + w * G2
        D2 = self.norm_A * (dh * dh * G1 + w * w * G2)
        return D2 * (sp_phi + p * D1) + p * D1 * D1


def box_check(family: JitterFamily, P: NDArray[np.float64], box: Box, margin: float,
              budget: int) -> tuple[float, Point | None, NDArray[np.float64]]:
    """``(verified margin, failing point or None, P scaled to unit norm)`` of `P` on `box`."""
    P = (P + P.T) / 2
    P = P / np.linalg.norm(P, 2)
    SP = P[:family.n]
    p = float(np.linalg.norm(SP[:, :family.n], 2))
    cache: dict[Point, tuple[Any, ...]] = {}

    def at(point: Point) -> tuple[Any, ...]:  # D, its slopes and ||S^T P Phi||
        if point not in cache:
            cache[point] = (*family.value(point, P), float(np.linalg.norm(SP @ family.maps(*point)[0], 2)))
        return cache[point]

    def bound(box: Box) -> float:
        a, b, c, d = box
        X, Xh, Xt, sp_phi = at((a, c))
        dh, dt = b - a, d - c
        linear = max(_lmax(X + s * Xh + t * Xt) for s in (0.0, dh) for t in (0.0, dt))
        return linear + family.remainder(box, sp_phi, p)

    def corners(box: Box) -> list[Point]:
        a, b, c, d = box
        return [(a, c), (b, c), (a, d), (b, d)]

    def split(box: Box) -> list[Box] | None:
        a, b, c, d = box
        if b - a >= d - c:
            m = (a + b) / 2
            return [(a, m, c, d), (m, b, c, d)] if a < m < b else None
        m = (c + d) / 2
        return [(a, b, c, m), (a, b, m, d)] if c < m < d else None

    got, bad = region_check(box, bound, corners, split, lambda p: _lmax(at(p)[0]), margin, budget,
                            float(np.linalg.eigvalsh(P)[0]))
    return got, bad, P


def box_certificate(sys: SampledDataSystem, box: Box, options: CertifyOptions, *, delay_grid: int,
                    candidates: Sequence[NDArray[np.float64]] = ()) -> JitterCertificate:
    """The ``Form.LIFTED_JITTER`` certificate of the normalised loop `sys` on `box` (validated by the caller).

    Each of `candidates` is checked on the box before any SDP; the first that verifies is returned.
    """
    a, b, c, d = box
    family = JitterFamily(sys)
    name = choose_solver(options.solver, family.nstates, dense=True)
    margin, budget = options.margin, options.budget

    def certificate(status, got, mats, stats, points):
        return JitterCertificate(status, b, got, mats, stats, form=LIFTED_JITTER, reaction_delay=c,
                                 shortest_hold=a, grid=[p[0] for p in points], delays=[p[1] for p in points],
                                 longest_delay=d)

    def sdp(points):
        return solve_congruences([family.terms(p) for p in points], family.nstates, name)

    holds = np.unique(np.linspace(a, b, options.grid_size))  # one hold when the sampling is periodic (a = b)
    delays = np.unique(np.linspace(c, d, delay_grid))
    points = [(float(h), float(t)) for h, t in itertools.product(holds, delays)]
    return cast(JitterCertificate, cutting_planes(sdp, lambda P: box_check(family, P, box, margin, budget), points,
                                                  options.rounds, margin, certificate, candidates))


def jitter_certificate(sys: SampledDataSystem, delta: float, delays: tuple[float, float], shortest: float,
                       options: CertifyOptions, delay_grid: int,
                       candidates: Sequence[NDArray[np.float64]] = ()) -> JitterCertificate:
    """``Form.LIFTED_JITTER`` on the normalised loop, restored to the user's coordinates and seconds.

    `candidates` are matrices ``P`` of ``(x_k, u_{k-1})`` in the user's coordinates.
    """
    lo, hi = delays
    if continuous_abscissa(sys) >= 0:
        return JitterCertificate(Status.UNSTABLE_LOOP, delta, form=LIFTED_JITTER, reaction_delay=lo,
                                 longest_delay=hi, shortest_hold=shortest)
    norm = normalise(sys)
    t = norm.time
    cert = box_certificate(norm.system, (t(shortest), t(delta), t(lo), t(hi)),
                           options, delay_grid=delay_grid, candidates=[norm.normalised(P, 0) for P in candidates])
    return cast(JitterCertificate, norm.restore(cert, delta, lo))


def _verify(norm: Normalisation[SampledDataSystem], cert: Certificate, mats, margin: float,
            budget: int) -> tuple[Status, float]:
    if not isinstance(cert, JitterCertificate):
        return Status.NOT_VERIFIED, -math.inf
    t = norm.time
    box = (t(cert.shortest_hold), t(cert.delta), t(cert.reaction_delay), t(cert.longest_delay))
    got, bad, _ = box_check(JitterFamily(norm.system), mats["P"], box, margin, budget)
    return _status(got, bad, margin), got


# One quadratic form of the samples (x_k, u_{k-1}): it does not depend on the time unit.
LIFTED_JITTER = Form.register(Form(
    "LIFTED_JITTER",
    claim="lifted maps with a varying reaction delay (one quadratic Lyapunov function of the state and the pending "
          "instruction at the samples): stability for every sampling pattern with holds in [{shortest_hold}, {delta}] "
          "whose instructions each act after their own delay in [{reaction_delay}, {longest_delay}] "
          "({longest_delay} <= {shortest_hold}: one instruction pending at most)",
    rate_powers={"P": 0},
    applies_to="a static gain (SampledDataSystem built from a plant and a gain) with a varying reaction delay",
    certificate="lifted_certificate", search="jitter_margin", verify=_verify, normalise=normalise))
