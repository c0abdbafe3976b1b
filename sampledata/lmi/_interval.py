"""The one lifted verifier: a family of inequalities on an interval of holds, checked rigorously in numpy.

Every lifted certificate (static, digital, delayed) proves ``X_P(h) < -margin I``
for every hold ``h`` of an interval, where ``X_P(h)`` is linear in ``P`` and
smooth in ``h``. A :class:`Family` says what ``X_P`` is: its terms for the
SDP that proposes ``P``, its value and slope at a hold, and a bound of its
curvature on an interval. Everything else is written once here: the Taylor
bound on ``[a, b]``,

    lambda_max(X(h)) <= max(lambda_max(X(a)), lambda_max(X(a) + (b - a) X'(a))) + (b - a)^2 sup ||X''|| / 2

(``lambda_max`` of an affine family is convex, so its ends bound it), the
halving of intervals where it is not below ``-margin``, the cache of
evaluations, the SDP on a grid of holds and the cutting-plane rounds that add
a failing hold to that grid.
"""

from __future__ import annotations

import abc
import math
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..options import CertifyOptions
from ..results import Certificate, Form, Status
from ._rounds import Stop, add_failing_hold, refine_rounds
from .solve import DENSE, choose_solver, definiteness_margin, solve_congruences

#: ``math.exp`` overflows above about 709: a Taylor bound needing more is infinite.
EXP_MAX = 700.0
#: Loops of at least this many states have their SDP stopped once its margin is EARLY of its upper bound (the
#: 99-state ring: 12 iterations of 27, and that P certified), solved to the optimum only where that P fails.
EARLY_STATES = 64
EARLY = 0.5

Term = tuple[NDArray[np.float64], NDArray[np.float64], float]


class Family(abc.ABC):
    """A family of lifted inequalities ``X_P(h) = sum_r c_r (L_r^T P R_r + R_r^T P L_r) / 2 < 0``."""

    nstates: int

    @abc.abstractmethod
    def terms(self, h: float) -> list[Term]:
        """The terms ``(L_r, R_r, c_r)`` of ``X_P(h)``, the SDP's congruences at `h`.

        Parameters
        ----------
        h : float
            A hold of the family's interval.

        Returns
        -------
        list of (ndarray, ndarray, float)
        """

    @abc.abstractmethod
    def value(self, h: float, P: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``X_P(h)`` and its derivative in ``h``.

        Parameters
        ----------
        h : float
        P : ndarray, shape (nstates, nstates)

        Returns
        -------
        X, dX : ndarray, shape (nstates, nstates)
        """

    @abc.abstractmethod
    def curvature(self, P: NDArray[np.float64]) -> Sequence[Callable[[float, float], float]]:
        """Bounds of ``sup ||X_P''||`` on ``[a, b]``, each a function of ``(a, b)``, cheapest first.

        Parameters
        ----------
        P : ndarray, shape (nstates, nstates)
            Of unit 2-norm.

        Returns
        -------
        sequence of callable
            ``(a, b) -> float``, inf where a bound would overflow. The check
            tries the next only where the ones before do not prove the interval.
        """

    def models(self, P: NDArray[np.float64]) -> Sequence[Callable[[float, float], float]]:
        """Direct bounds of ``lambda_max(X_P)`` on ``[a, b]``, tried where the curvature bounds fail (none by default).

        Parameters
        ----------
        P : ndarray, shape (nstates, nstates)
            Of unit 2-norm.

        Returns
        -------
        sequence of callable
            ``(a, b) -> float`` (:mod:`sampledata.lmi._taylor`).
        """
        return ()

    def lmax(self, X: NDArray[np.float64]) -> float:
        """``lambda_max`` of one of the family's matrices (a family whose matrices have structure may use it).

        Parameters
        ----------
        X : ndarray, shape (nstates, nstates)

        Returns
        -------
        float
        """
        return _lmax(X)

    @abc.abstractmethod
    def cached(self) -> "Family":
        """The same family with every matrix exponential computed once per hold.

        Returns
        -------
        Family
        """


def log_norm(A: NDArray[np.float64]) -> float:
    """The logarithmic 2-norm of `A` clipped at 0: ``||e^{At}|| <= e^{mu t}`` for ``t >= 0``."""
    return max(0.0, float(np.linalg.eigvalsh((A + A.T) / 2)[-1]))


def _lmax(X: NDArray[np.float64]) -> float:
    return -definiteness_margin([X])


class Verifier:
    """The interval check of a family for one ``P`` (scaled to unit norm), every evaluation cached."""

    def __init__(self, family: Family, P: NDArray[np.float64], budget: int):
        self.family = family
        self.P = P / np.linalg.norm(P, 2)
        self.budget = budget
        self.curvatures = family.curvature(self.P)
        self.models = family.models(self.P)
        self.cache: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def at(self, h: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if h not in self.cache:
            self.cache[h] = self.family.value(h, self.P)
        return self.cache[h]

    def bound(self, a: float, b: float, margin: float = 0.0) -> float:
        """An upper bound of ``lambda_max(X(h))`` on ``[a, b]``: the first bound below ``-margin``, or the least."""
        Xa, dXa = self.at(a)
        d = b - a
        linear = max(self.family.lmax(Xa), self.family.lmax(Xa + d * dXa))
        best = math.inf
        for curvature in self.curvatures:
            bound = curvature(a, b)
            if math.isfinite(bound):
                best = min(best, linear + d * d * bound / 2)
                if best <= -margin:
                    return best
        for model in self.models:
            best = min(best, model(a, b))
            if best <= -margin:
                break
        return best

    def run(self, start: float, end: float, margin: float) -> tuple[float, float | None]:
        """``(verified margin, None)``, or ``(-inf, h)`` with a failing hold (None: budget or resolution)."""
        return interval_check(lambda a, b: self.bound(a, b, margin), lambda h: self.family.lmax(self.at(h)[0]),
                              start, end, margin, self.budget, float(np.linalg.eigvalsh(self.P)[0]))


def interval_check(bound: Callable[[float, float], float], lmax_at: Callable[[float], float], start: float,
                   end: float, margin: float, budget: int, floor: float) -> tuple[float, float | None]:
    """Prove ``lambda_max <= -margin`` on ``[start, end]`` from an interval bound.

    `bound(a, b)` bounds ``lambda_max`` on ``[a, b]`` from above; `lmax_at(h)`
    is its value at ``h``. Intervals whose bound is not below ``-margin`` are
    halved (:func:`region_check`).

    Returns ``(verified margin, None)`` (at most `floor`), ``(-inf, h)`` with
    a hold where the sign fails, or ``(-inf, None)`` when undecided.
    """
    def halves(r):
        a, b = r
        m = (a + b) / 2
        return [(a, m), (m, b)] if a < m < b else None

    return region_check((start, end), lambda r: bound(*r), lambda r: r, halves, lmax_at, margin, budget, floor)


def region_check(root: Any, bound: Callable[[Any], float], corners: Callable[[Any], Sequence[Any]],
                 split: Callable[[Any], list | None], lmax_at: Callable[[Any], float], margin: float, budget: int,
                 floor: float) -> tuple[float, Any]:
    """Prove ``lambda_max <= -margin`` on a region (an interval, a box) by splitting it where a bound fails.

    `bound(region)` bounds ``lambda_max`` on a region from above, `corners`
    lists its corner points, `split` divides it (None when float arithmetic
    cannot), and `lmax_at(point)` is the value at a point. Every split costs
    one unit of `budget`, so the check always stops.

    Returns ``(verified margin, None)`` (at most `floor`), ``(-inf, point)``
    with a corner where the sign fails, or ``(-inf, None)`` when undecided.
    """
    worst = floor
    stack, splits = [root], 0
    while stack:
        region = stack.pop()
        ub = bound(region)
        if ub <= -margin:
            worst = min(worst, -ub)
            continue
        for point in corners(region):
            if lmax_at(point) > -margin:
                return -math.inf, point
        children = split(region)
        if splits >= budget or children is None:
            return -math.inf, None
        splits += 1
        stack += children
    return worst, None


def _status(got: float, bad: Any, margin: float) -> Status:
    """A check's verdict: certified at the margin, undecided within its budget, or failing at a hold."""
    if got >= margin:
        return Status.CERTIFIED
    return Status.BUDGET_SPENT if bad is None else Status.NOT_VERIFIED


def verified(family: Family, P: NDArray[np.float64], budget: int, start: float, end: float,
             margin: float) -> tuple[Status, float]:
    """The status and margin of one interval check of `P` on ``[start, end]`` (undecided: ``BUDGET_SPENT``).

    Parameters
    ----------
    family : Family
    P : ndarray, shape (nstates, nstates)
    budget : int
        Interval splits at most.
    start, end : float
        The holds, in the family's time unit.
    margin : float

    Returns
    -------
    status : Status
    margin : float
    """
    got, bad = Verifier(family.cached(), (P + P.T) / 2, budget).run(start, end, margin)
    return _status(got, bad, margin), got


def cutting_planes(sdp: Callable, check: Callable, hs: list, rounds: int, margin: float,
                   certificate: Callable[..., Certificate],
                   candidates: Sequence[NDArray[np.float64]] = (), early: bool = False) -> Certificate:
    """Propose ``P`` by an SDP on the holds `hs`, check it on the whole interval, add the failing hold, repeat.

    `sdp(hs)` returns ``(failure, stats, t_opt, P)``; `check(P)` returns
    ``(margin, failing hold or None, P scaled)`` (see :func:`interval_check`);
    `certificate(status, margin, matrices, stats, hs)` builds the result. The
    `candidates` are checked first, and the first that verifies is returned
    (with no grid). At most `rounds` SDPs
    (:func:`~sampledata.lmi._rounds.refine_rounds`); an undecided check ends
    the rounds as ``BUDGET_SPENT``. With `early`, `sdp(holds, early=True)`
    may stop its solve at a fraction of the optimal margin (a large loop's
    SDP, where every iteration costs a factorisation of order ``n^2 / 2``);
    where that ``P`` fails the check, the same holds are solved to the
    optimum before a failing hold is added.
    """
    for P in candidates:
        got, _, P = check(P)
        if got >= margin:
            return certificate(Status.CERTIFIED, got, {"P": P}, None, ())

    def propose(holds, soon: bool = early):
        failure, stats, t_opt, P = sdp(holds, early=True) if soon else sdp(holds)
        return Stop(certificate(failure, t_opt, {}, stats, holds)) if failure is not None else (P, stats, soon)

    def checked(proposal, holds):
        P, stats, soon = proposal
        got, bad, P = check(P)
        if got < margin and soon:
            again = propose(holds, False)
            if isinstance(again, Stop):
                return again.result, None
            P, stats, _ = again
            got, bad, P = check(P)
        return certificate(_status(got, bad, margin), got, {"P": P}, stats, holds), bad

    return refine_rounds(propose, checked, hs, rounds, add_failing_hold)


def interval_certificate(family: Family, delta: float, shortest: float, form: Form, options: CertifyOptions, *,
                         reaction_delay: float = 0.0,
                         candidates: Sequence[NDArray[np.float64]] = ()) -> Certificate:
    """A lifted certificate for holds in ``[shortest, delta]`` (arguments validated by the caller).

    Parameters
    ----------
    family : Family
    delta, shortest : float
        The interval of holds, ``0 <= shortest <= delta``.
    form : Form
        Recorded on the certificate.
    options : CertifyOptions
        Grid size, rounds, budget, solver and margin (:mod:`sampledata.options`).
    reaction_delay : float, optional
        Recorded on the certificate.
    candidates : sequence of ndarray, optional
        Matrices ``P`` checked before any SDP; the first that verifies is returned.

    Returns
    -------
    Certificate
        `form` with ``P`` and the SDP's hold grid (empty for a candidate).
    """
    name = choose_solver(options.solver, family.nstates, dense=True)
    margin, budget = options.margin, options.budget
    family = family.cached()  # one matrix exponential per hold, shared by the SDP rounds and the checks

    def certificate(status, got, mats, stats, hs):
        return Certificate(status, delta, got, mats, stats, form=form, grid=hs, shortest_hold=shortest,
                           reaction_delay=reaction_delay)

    def check(P):
        verifier = Verifier(family, (P + P.T) / 2, budget)
        return (*verifier.run(shortest, delta, margin), verifier.P)

    def sdp(hs, early=False):
        return solve_congruences([family.terms(h) for h in hs], family.nstates, name, early=EARLY if early else 0.0)

    hs = [float(h) for h in np.linspace(shortest, delta, options.grid_size)]
    return cutting_planes(sdp, check, hs, options.rounds, margin, certificate, candidates,
                          early=name == DENSE and family.nstates >= EARLY_STATES)
