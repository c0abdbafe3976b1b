"""Aperiodic holds from the lifted maps: one quadratic Lyapunov function for every hold length.

With holds ``h_k = t_{k+1} - t_k`` in ``(0, Delta]`` the samples obey
``x_{k+1} = Phi(h_k) x_k``, ``Phi(h) = I + h G(h) Acl``, ``G(h) = int_0^1 e^{A h u} du``,
``Acl = A + A1``. If ``P > 0`` and, for every ``h`` in ``[0, Delta]``,

    F(h) = (Phi(h)^T P Phi(h) - P) / h = He(P G(h) Acl) + h Acl^T G(h)^T P G(h) Acl < -eps I,

then ``V(x_{k+1}) <= (1 - eps h_k / lambda_max(P)) V(x_k)``: exponential
stability for every sampling pattern with holds at most Delta (between
samples ``x(t) = Phi(t - t_k) x_k`` stays bounded). ``F(0) < 0`` is the
continuous Lyapunov inequality. ``F`` is linear in ``P``, so an SDP on a grid
of hold lengths proposes ``P``; the claim is then checked on the whole
interval in numpy. On ``[a, b]`` Taylor's theorem with ``F'(a)`` exact and
``||F''|| <= M2(b)`` gives

    lambda_max(F(h)) <= max(lambda_max(F(a)), lambda_max(F(a) + (b - a) F'(a))) + (b - a)^2 M2(b) / 2

(``lambda_max`` of an affine family is convex, so its ends bound it; the
check is the one of :mod:`sampledata.lmi._interval`, shared with the digital
and delayed families). ``M2`` comes from bounds of ``||G^(k)||``, k <= 2, tried
in turn where the one before does not prove an interval:

* the norm bound ``||A||^k e^{mu h} / (k + 1)`` (``mu`` the logarithmic 2-norm
  of ``A``, clipped at 0);
* the modal bound ``kappa(V) max_i |lambda_i|^k int_0^1 u^k e^{Re(lambda_i) h u} du``
  for ``A = V diag(lambda) V^-1``, taken where it is smaller; it stays small
  for a fast stable mode at long holds, where ``||A||^k`` does not;
* both again in the coordinates ``P^(1/2) x``, where ``F`` is ``P^(1/2)``
  times the inequality with ``P = I`` on each side (the P-relative bound);
* last, not a curvature but a direct bound: the Taylor model of the held
  flow (:mod:`sampledata.lmi._taylor`), exact derivatives of ``h F(h)`` at
  ``a`` from the semigroup ``xi(a + r) = e^{M r} xi(a)`` and a remainder that
  grows with the flow over one interval only. On the OVM ring held for
  seconds the bounds above exceed the true curvature 10^3 to 10^5 times; with
  the model the lifted check of a gain designed for 5 s takes 0.8 s instead of 82 s.

Intervals where the bound is not below ``-margin`` are halved; a point with
``F(h)`` not negative definite is added to the SDP grid and the SDP solved
again. Whatever cannot be verified within the budget is not certified. ``G``
and ``G'`` come from one exponential of a 3n x 3n block matrix, accurate
down to ``h = 0``. ``benchmarks/bench_verifier.py`` measures the bounds against
the norm bound alone.

This is the discrete-time approach to aperiodic sampling (e.g. Fujioka 2009,
Automatica 45(3)) with the continuum of hold lengths covered rigorously. It
is far tighter than Prop. 2 (classic example 1.72 s against 1.61 s, periodic
limit 1.7294 s). Each SDP has a dense n x n LMI per grid point, every one
depending on all of ``P``: :mod:`sampledata.lmi.dense` solves it in seconds
for 39 states where Clarabel takes minutes, and :func:`lifted_hold_limit`
descends from the exact periodic limit, near which the lifted limit usually
lies, so that one or two probes usually suffice.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..options import DEFAULTS, CertifyOptions
from ..specs import as_delay
from ..validation import as_count, as_matrix, as_positive
from ..errors import InvalidValueError, warn
from ..exact import continuous_abscissa
from ..results import Certificate, CertifiedHoldLimit, Form, Status
from ..scaling import Normalisation, normalise
from ..search import GridSearch, Progress, grid_bracket, nothing_certifiable
from ..system import SampledDataSystem
from ._interval import interval_certificate, verified
from ._static import StaticFamily, decrease, held_integrals
from .jitter import jitter_certificate
from .stein import balanced_normalisation, delayed_family, digital_family
from .limit import lk_hold_limit
from .solve import DENSE, choose_solver
from .._blas import one_blas_thread

__all__ = ["lifted_certificate", "lifted_hold_limit", "lifted_lmi"]



@one_blas_thread
def lifted_lmi(A, A1, h: float, P):
    """The lifted decrease ``F(h) = (Phi(h)^T P Phi(h) - P) / h`` (module notes).

    Parameters
    ----------
    A, A1 : array_like, shape (n, n)
        The loop.
    h : float
        Hold length, >= 0 (``F(0)`` is the continuous Lyapunov inequality).
    P : ndarray or cvxpy expression, shape (n, n)

    Returns
    -------
    ndarray or cvxpy expression, shape (n, n)
        Negative definite for every ``h`` in ``[0, Delta]`` certifies Delta.
    """
    G, _ = held_integrals(np.asarray(A, dtype=float), h)
    return decrease(A + A1, G, P, h)



@one_blas_thread
def lifted_certificate(
    sys: SampledDataSystem,
    delta: float,
    *,
    grid_size: int = DEFAULTS.grid_size,
    solver: str | None = DEFAULTS.solver,
    margin: float = DEFAULTS.margin,
    rounds: int = DEFAULTS.rounds,
    budget: int = DEFAULTS.budget,
    candidates: Sequence[ArrayLike] = (),
    shortest: float | None = None,
    reaction_delay: Any = 0.0,
    grid: int | None = None,
    delay_grid: int = 3,
) -> Certificate:
    """Certificate that every sampling pattern with holds in ``(0, delta]`` is stable.

    Parameters
    ----------
    sys : SampledDataSystem or DigitalLoop
        A :class:`~sampledata.DigitalLoop` is certified for holds in
        ``[shortest, delta]`` (:mod:`sampledata.lmi.stein`).
    delta : float
        Longest hold, > 0.
    grid_size : int, optional
        Hold lengths in the first SDP (equally spaced on ``[0, delta]``), as
        in :func:`lifted_hold_limit`; the certificate's ``grid`` holds them.
    solver : {"auto", "DENSE", "CLARABEL", "SCS"}, optional
        Who proposes ``P``: "auto" is "DENSE", the interior-point method of
        :mod:`sampledata.lmi.dense` (seconds at 39 states, where Clarabel
        takes minutes); the interval check decides either way.
    margin : float, optional
        Verified margin: ``F(h) <= -margin I`` on all of ``[0, delta]`` and
        ``P >= margin I``, for ``P`` scaled to unit norm in the normalised
        coordinates of :mod:`sampledata.scaling`.
    rounds : int, optional
        SDP solves at most, each adding the hold where the last ``P`` failed (:mod:`sampledata.options`).
    budget : int, optional
        Interval splits (each at most one matrix exponential) the check may
        spend per candidate ``P``; an undecided check is not a certificate.
    candidates : sequence of array_like, shape (nstates, nstates), optional
        Matrices ``P`` checked before any SDP (for instance a Prop. 2
        certificate's ``P``, which is always a lifted certificate at its own
        delta); the first that verifies is returned (static feedback only;
        with a range of delays, matrices of ``(x_k, u_{k-1})``).
    shortest : float, optional
        The shortest hold covered: of a :class:`~sampledata.DigitalLoop` (its
        controller's period by default), or with a reaction delay (the delay
        by default, and never less); not used for static feedback without delay.
    reaction_delay : float or Delay, optional
        A constant delay ``sigma`` (a number or ``Delay.constant``) after which
        each instruction acts (static feedback built from a plant and a gain).
        The certificate (``Form.LIFTED_DELAY``) then covers every pattern of
        holds in ``[shortest, delta]`` with exactly this delay; ``P`` acts on
        the samples of the state and the pending instruction, ``(x_k, u_{k-1})``.
        ``Delay.range(tau_min, tau_max)``: each instruction acts after its own
        delay in that range (jitter); the certificate
        (``Form.LIFTED_JITTER``, a :class:`~sampledata.JitterCertificate`)
        covers every sequence of holds in ``[shortest, delta]`` and delays in
        the range, checked on the whole box of holds and delays (`shortest`
        is ``tau_max`` by default, and never less). The pair ``(tau_min,
        tau_max)`` is the deprecated spelling of the range.
    grid : int, optional
        Deprecated spelling of `grid_size` (0.1); warns.
    delay_grid : int, optional
        Delays per hold in the first SDP with a range of delays.

    Returns
    -------
    Certificate
        ``form`` is ``Form.LIFTED`` (or as above); ``matrices`` holds ``P`` and
        ``grid`` the SDP's hold lengths. ``certified`` only when the whole
        interval verified; ``Status.BUDGET_SPENT`` when the check could not decide.
    """
    delta = as_positive(delta, "delta")
    margin = as_positive(margin, "margin")
    if grid is not None:
        warn("lifted_certificate(..., grid=) is deprecated: the count is grid_size (as in "
                      "lifted_hold_limit); a certificate's grid is its tuple of holds", DeprecationWarning)
        grid_size = as_count(grid, "grid", 2)
    options = CertifyOptions(grid_size=grid_size, rounds=rounds, budget=budget, solver=solver, margin=margin)
    as_count(delay_grid, "delay_grid", 1)
    n = sys.nstates
    spec = as_delay(reaction_delay, kinds=("constant", "range"), purpose="lifted_certificate")
    if spec.kind == "range":
        lo, hi = spec.lo, spec.hi
        if hi == 0:
            raise InvalidValueError("reaction_delay as a range must be (tau_min, tau_max) with 0 <= tau_min <= "
                                    "tau_max, tau_max > 0; got [0, 0] (a delay of 0 is the plain lifted form)")
        if sys.is_digital:
            raise InvalidValueError("reaction_delay is not supported by the lifted certificate of a DigitalLoop")
        size = n + sys.require_input_data("a lifted certificate with varying reaction delays")[0].shape[1]
        pairs = [as_matrix(P, f"candidates[{i}]", rows=size, cols=size, context="(nstates + ninputs, the same)")
                 for i, P in enumerate(candidates)]
        return jitter_certificate(sys, delta, (lo, hi), _shortest(sys, shortest, delta, hi), options, delay_grid,
                                  pairs)
    sigma = spec.lo
    if sys.is_digital:  # analysed from its own shortest hold
        if sigma > 0:
            raise InvalidValueError("reaction_delay is not supported by the lifted certificate of a DigitalLoop")
        # in balanced coordinates (exact powers of two), so that the answer does not depend on the user's
        balanced = balanced_normalisation(sys)
        cert = interval_certificate(digital_family(balanced.system), delta, _shortest(sys, shortest, delta),
                                    Form.LIFTED_DIGITAL, options)
        return balanced.restore(cert, delta)
    if sigma > 0:
        return _delayed_certificate(sys, delta, sigma, _shortest(sys, shortest, delta, sigma), options)
    Ps = [as_matrix(P, f"candidates[{i}]", rows=n, cols=n, context="(nstates, nstates)")
          for i, P in enumerate(candidates)]
    if continuous_abscissa(sys) >= 0:
        return Certificate(Status.UNSTABLE_LOOP, delta, form=Form.LIFTED)
    norm = normalise(sys)
    nsys, d = norm.system, norm.d
    cert = _certify(nsys, norm.time(delta), [d[:, None] * P * d[None, :] for P in Ps],
                    options.replace(solver=choose_solver(solver, n, dense=True)))
    return norm.restore(cert, delta)


def _shortest(sys, shortest: float | None, delta: float, reaction_delay: float = 0.0) -> float:
    """The shortest hold of an interval family: a digital loop's period or the reaction delay by default."""
    if shortest is None:
        if reaction_delay > 0:
            shortest = reaction_delay
        elif sys.shortest_hold() is None:
            raise InvalidValueError("shortest is required for a DigitalLoop whose controller has dt=True")
        else:
            shortest = sys.shortest_hold()
    shortest = as_positive(shortest, "shortest")
    if shortest < reaction_delay:
        raise InvalidValueError(
            f"shortest={shortest:g} is below reaction_delay={reaction_delay:g}: holds shorter than the delay "
            "(more than one pending instruction) are not covered by the lifted certificate")
    if shortest > delta:
        raise InvalidValueError(f"shortest={shortest:g} exceeds delta={delta:g}")
    return shortest


def _delayed_certificate(sys: SampledDataSystem, delta: float, sigma: float, a0: float,
                         options: CertifyOptions) -> Certificate:
    """The ``Form.LIFTED_DELAY`` certificate, computed on the normalised loop."""
    if continuous_abscissa(sys) >= 0:
        return Certificate(Status.UNSTABLE_LOOP, delta, form=Form.LIFTED_DELAY, reaction_delay=sigma,
                           shortest_hold=a0)
    norm = normalise(sys)
    fam = delayed_family(norm.system, norm.time(sigma))
    cert = interval_certificate(fam, norm.time(delta), norm.time(a0), Form.LIFTED_DELAY, options,
                                reaction_delay=norm.time(sigma))
    return norm.restore(cert, delta, sigma)


def _certify(sys: SampledDataSystem, delta: float, candidates: Sequence[NDArray[np.float64]],
             options: CertifyOptions) -> Certificate:
    """:func:`lifted_certificate` on the normalised loop."""
    return interval_certificate(StaticFamily.of(sys), delta, 0.0, Form.LIFTED, options, candidates=candidates)


def _verify(norm: Normalisation[SampledDataSystem], cert: Certificate, mats, margin: float,
            budget: int) -> tuple[Status, float]:
    family = StaticFamily.of(norm.system)
    return verified(family, mats["P"], budget, 0.0, norm.time(cert.delta), margin)


# One quadratic form of the samples: x^T P x does not depend on the time unit.
LIFTED = Form.register(Form(
    "LIFTED",
    claim="lifted maps (one quadratic Lyapunov function of the samples): stability for every sampling pattern with "
          "holds <= {delta}, no reaction delay",
    rate_powers={"P": 0},
    applies_to="a static gain (SampledDataSystem) without reaction delay",
    certificate="lifted_certificate", search="lifted_hold_limit", verify=_verify, normalise=normalise))


#: Probes of the descent from the top of the bracket, at gaps 1, 2, 4, ... grid steps.
DESCENT_PROBES = 4


@one_blas_thread
def lifted_hold_limit(
    sys: SampledDataSystem,
    resolution: float | None = None,
    *,
    lower: float | None = None,
    upper: float | None = None,
    h_max: float | None = None,
    solver: str | None = DEFAULTS.solver,
    margin: float = DEFAULTS.margin,
    grid_size: int = DEFAULTS.grid_size,
    rounds: int = DEFAULTS.rounds,
    budget: int = DEFAULTS.budget,
    time_limit: float | None = DEFAULTS.time_limit,
    progress: bool = False,
    shortest: float | None = None,
    reaction_delay: float = 0.0,
) -> CertifiedHoldLimit:
    """Largest ``delta`` on the grid ``k * resolution`` with a verified lifted certificate.

    Parameters
    ----------
    sys : SampledDataSystem or DigitalLoop
        A :class:`~sampledata.DigitalLoop` is certified for holds in
        ``[shortest, delta]``; there is no Prop. 2 to start from.
    resolution : float, optional
        The grid, as in :func:`lk_hold_limit`.
    lower : float, optional
        A hold length believed certifiable. The search first descends from
        the top of the bracket (the exact periodic limit by default: the top,
        then one, three and seven grid steps below it). If the top fails and
        `lower` is not given or fails too, Prop. 2's limit
        (:func:`lk_hold_limit`) is computed and its ``P`` checked as a lifted
        certificate, so that the answer is never below Prop. 2's: if even that
        check fails, the Prop. 2 certificate itself is returned (its ``form``
        says so). The answer is then found by bisection.
    solver, margin
        As in :func:`lifted_certificate`.
    grid_size, rounds, budget : int, optional
        ``grid_size``, ``rounds`` and ``budget`` of each :func:`lifted_certificate`.
    upper, h_max, time_limit, progress
        The search's bracket, budget and progress lines, as in :func:`lk_hold_limit`.
    shortest : float, optional
        The shortest hold covered, as in :func:`lifted_certificate`.
    reaction_delay : float, optional
        Certify holds in ``[shortest, delta]`` with this constant delay
        (``Form.LIFTED_DELAY``); the bracket is then the exact delayed
        periodic limit, and there is no Prop. 2 to start from.

    Returns
    -------
    CertifiedHoldLimit
        ``delta`` with its certificate (``Form.LIFTED``, ``Form.LIFTED_DIGITAL``,
        ``Form.LIFTED_DELAY``, or ``Form.PROP2`` in the fallback above) and
        every probe; with an empty bracket the status says why
        (``UNSTABLE_LOOP`` or ``NO_STABLE_HOLD``).
    """
    margin = as_positive(margin, "margin")
    lower = None if lower is None else as_positive(lower, "lower", allow_zero=True)
    sigma = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    upper, resolution, j_max = grid_bracket(sys, resolution, upper, h_max, reaction_delay=sigma)
    grid = GridSearch(resolution, time_limit, progress=Progress(progress, "lifted hold limit", time_limit))
    digital = sys.is_digital
    form = Form.LIFTED_DIGITAL if digital else (Form.LIFTED_DELAY if sigma > 0 else Form.LIFTED)
    if j_max == 0:
        return grid.result(nothing_certifiable(sys, form, sigma), upper)
    candidates: list[NDArray[np.float64]] = []
    a0 = _shortest(sys, shortest, upper, sigma) if digital or sigma > 0 else None

    def certify(j: int) -> Certificate:
        return lifted_certificate(sys, grid.delta(j), solver=solver, margin=margin, candidates=candidates,
                                  grid_size=grid_size, rounds=rounds, budget=budget, shortest=a0,
                                  reaction_delay=sigma)

    # The lifted limit is usually within a grid step or two of the exact periodic one: descend from it.
    lo, best, hi = grid.descend(certify, j_max, 0 if a0 is None else grid.top(a0), DESCENT_PROBES)
    if a0 is not None:
        best = grid.bisect(certify, lo, hi) or best
        return grid.result(best or grid.nothing(form=form, shortest_hold=a0, reaction_delay=sigma), upper)
    if lo == j_max and best is not None:
        return grid.result(best, upper)
    j0 = 0 if lower is None else min(grid.top(lower), hi - 1)
    if j0 > lo:
        cert = grid.record(certify(j0))
        lo, best = (j0, cert) if cert.certified else (lo, best)
    left = grid.remaining()  # read before expired(): if it is spent, expired() is True
    if (lo < j0 or lower is None) and not grid.expired():
        # Prop. 2's P is a lifted certificate at its own delta: the answer is never below it.
        # It runs on what is left of this search's budget: one deadline for both.
        lk_solver = None if choose_solver(solver, sys.nstates, dense=True) == DENSE else solver
        lk = lk_hold_limit(sys, resolution, solver=lk_solver, upper=upper, time_limit=left, progress=progress)
        grid.probes.extend(lk.probes)
        j_lk = grid.index(lk.delta) if lk.certified else 0
        if j_lk > lo:
            candidates.append(np.asarray(lk.certificate.matrices["P"]))
            jc = min(j_lk, hi - 1)  # the lifted probe at hi failed, so Prop. 2 may only tie it
            cert = grid.record(certify(jc)) if jc >= 1 else lk.certificate
            lo, best = (jc, cert) if cert.certified and jc == j_lk else (j_lk, lk.certificate)
    best = grid.bisect(certify, lo, hi) or best
    return grid.result(best or grid.nothing(form=Form.LIFTED), upper)
