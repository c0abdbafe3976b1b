"""Inputs on clocks of their own beside an instruction held any pattern: one Lyapunov matrix for every phase.

The setting is a :class:`~sampledata.MultirateLoop` whose *last* group is the
instruction: it is refreshed at arbitrary times, consecutive refreshes at
least `shortest` and at most `delta` apart, all on the loop's step grid; the
other groups keep their clocks (their periods and their phases relative to
one another), at any offset from the instruction's updates. Sampled at the
instruction's updates, the state ``z = (x, u_o)`` (the plant and the other
groups' held inputs; the instruction's own is refreshed there) obeys

    z_(k+1) = M(h_k, c_k) z_k,

``h_k`` the gap in steps and ``c_k`` the other groups' clock (steps into their
hyperperiod) at the update: ``M`` refreshes the instruction (and the groups
due at ``c``), then steps the held flow ``e^{Abar step}`` ``h`` times, refreshing
each other group when its clock comes round. If ``P > 0`` and

    M(h, c)^T P M(h, c) - P <= -eps I   for every clock c and every gap h on the grid of [shortest, delta],

then ``V = z^T P z`` shrinks by the factor ``1 - eps / lambda_max(P)`` at every
update whatever the gaps and the clock: exponential stability for every hold
pattern of the instruction and every offset between the clocks (even one
that drifts). The maps are finitely many, so the check is exact: each
inequality is verified in numpy with the margin, in the normalised
coordinates of :mod:`sampledata.scaling` (the state balanced, the time
unit the loop's own).

Why `shortest`: a gap that ends before some other group comes round keeps
that group's held input as it was (an identity block of ``M``), and no
decrease can be strict. Its default is the longest of the other periods, so
that every gap holds an update of every other group; a shorter one is
allowed and fails where that happens. With no other group ``M`` is the
lifted map of the hold on the grid, and this is the lifted certificate for
holds on a grid.

Not covered: other groups whose phases relative to one another are unknown
(each human driver deciding at a moment of their own): every combination
of phases is another map, and the combinations grow as the phases' count
to the power of the groups.

A dense SDP (:func:`~sampledata.lmi.solve.solve_congruences`) proposes ``P`` from
the maps of the gaps' ends; the maps whose inequality it fails are added and
the SDP solved again, for at most `rounds` solves.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .._blas import one_blas_thread
from ..errors import HoldLimitWarning, InvalidValueError
from ..exact import continuous_abscissa
from ..multirate import MultirateLoop, grid_steps, multirate_periodic_limit
from ..staggered import held_flow_matrix
from ..options import DEFAULTS
from ..results import Certificate, CertifiedHoldLimit, Form, Result, Status
from ..scaling import Normalisation, normalise
from ..search import Progress, descending_search
from ..validation import as_count, as_matrix, as_positive, as_real_array
from .solve import DENSE, solve_congruences

__all__ = ["multirate_certificate", "multirate_hold_limit", "multirate_safe_level", "MultirateSafeSet"]

#: Maps added to the SDP per round: the worst-failing ones.
ADDED = 8


def multirate_normalisation(loop: MultirateLoop) -> Normalisation[Any]:
    """The loop of the normalised plant, its clocks in the normalised time; held inputs keep their units.

    Parameters
    ----------
    loop : MultirateLoop

    Returns
    -------
    Normalisation
    """
    norm = normalise(loop.system)
    scaled = MultirateLoop(norm.system, [norm.time(t) for t in loop.periods], loop.groups,
                           [norm.time(o) for o in loop.phases], step=norm.time(loop.step))
    return Normalisation(scaled, norm.d, norm.c)  # type: ignore[type-var]


def _steps(loop: MultirateLoop, t: float, name: str) -> int:
    return grid_steps(t, loop.step, name, grid="the loop's step")


def _held_steps(loop: MultirateLoop, b: int):
    """``(c, j, W)``: the sampled state ``j = 0..b`` steps after an update of the instruction at clock ``c``.

    ``W`` maps ``z = (x, u_o)`` before the update to the state ``(x, u)`` then
    (before the updates due at ``c + j``): the instruction and the groups due
    at ``c`` refreshed, ``j`` flows of one step, the other groups refreshed
    as their clocks come round in between.
    """
    n, N = loop.system.nstates, loop.nstates
    others = range(loop.ngroups - 1)
    L = loop.clock_steps(others)
    keep = [i for i in range(N) if i - n not in loop.groups[-1]]
    E = scipy.linalg.expm(held_flow_matrix(loop.A, loop.B) * loop.step)
    jumps = {t: loop.jump(loop.due(t, others)) for t in range(L)}
    for c in range(L):
        W = jumps[c] @ loop.jump([loop.ngroups - 1]) @ np.eye(N)[:, keep]
        yield c, 0, W
        for j in range(1, b + 1):
            W = E @ W
            yield c, j, W
            W = jumps[(c + j) % L] @ W


def event_maps(loop: MultirateLoop, a: int, b: int) -> dict[tuple[int, int], NDArray[np.float64]]:
    """``M(h, c)`` for every gap ``h`` in ``a..b`` steps and every clock ``c`` of the other groups (module notes).

    Parameters
    ----------
    loop : MultirateLoop
        Its last group is the instruction.
    a, b : int
        Shortest and longest gap, in steps (``1 <= a <= b``).

    Returns
    -------
    dict of (h, c) to ndarray, shape (n + m_o, n + m_o)
    """
    n = loop.system.nstates
    keep = [i for i in range(loop.nstates) if i - n not in loop.groups[-1]]
    return {(j, c): W[keep] for c, j, W in _held_steps(loop, b) if j >= a}


def _check(maps, P: NDArray[np.float64], margin: float) -> tuple[float, list[tuple[int, int]]]:
    """The verified margin of ``P`` (scaled to unit norm) and the maps in the order of their failure."""
    P = _sym(P)
    eig = np.linalg.eigvalsh(P)
    if not eig[0] > 0:  # scaled by its largest eigenvalue a negative P would turn positive: refuse it first
        return -math.inf, list(maps)
    P = P / eig[-1]
    low = float(eig[0] / eig[-1])
    worst = {key: float(np.linalg.eigvalsh(_sym(M.T @ P @ M - P))[-1]) for key, M in maps.items()}
    got = min(low, -max(worst.values()))
    failing = sorted((k for k, w in worst.items() if w > -margin), key=lambda k: -worst[k])
    return got, failing


def _sym(X: NDArray[np.float64]) -> NDArray[np.float64]:
    return (X + X.T) / 2


@one_blas_thread
def multirate_certificate(
    loop: MultirateLoop,
    delta: float,
    *,
    shortest: float | None = None,
    margin: float = DEFAULTS.margin,
    rounds: int = DEFAULTS.rounds,
) -> Certificate:
    """Certificate that the instruction (the last group) may be held any pattern of gaps in ``[shortest, delta]``.

    The other groups keep their clocks at any offset from the instruction's
    updates; every update falls on the loop's step grid (module notes).

    Parameters
    ----------
    loop : MultirateLoop
        Its last group is the instruction (its period and phase play no part).
    delta : float
        Longest gap between the instruction's updates (s), a multiple of the step.
    shortest : float, optional
        Shortest gap (s), a multiple of the step in ``[step, delta]``; by
        default the longest period of the other groups (module notes).
    margin : float, optional
        Verified margin in normalised coordinates (``P`` of unit norm).
    rounds : int, optional
        SDP solves at most, each adding the maps the last ``P`` failed.

    Returns
    -------
    Certificate
        ``Form.MULTIRATE`` with ``P`` of the sampled state ``(x, u_o)``
        (the plant and the other groups' inputs), ``grid`` the gaps (s) of the
        last SDP and ``shortest_hold`` the shortest gap.
    """
    if not isinstance(loop, MultirateLoop):
        raise InvalidValueError(f"loop must be a sampledata.MultirateLoop; got {type(loop).__name__}")
    delta = as_positive(delta, "delta")
    b = _steps(loop, delta, "delta")
    default = max((t for t in loop.periods[:-1]), default=loop.step)
    shortest = min(default, delta) if shortest is None else as_positive(shortest, "shortest")
    a = _steps(loop, shortest, "shortest")
    if a > b:
        raise InvalidValueError(f"shortest={shortest:g} exceeds delta={delta:g}")
    rounds = as_count(rounds, "rounds", 1)
    margin = as_positive(margin, "margin")
    if continuous_abscissa(loop.system) >= 0:
        return Certificate(Status.UNSTABLE_LOOP, delta, form=MULTIRATE, shortest_hold=shortest)
    norm = multirate_normalisation(loop)
    maps = event_maps(norm.system, a, b)
    size = next(iter(maps.values())).shape[0]
    I = np.eye(size)
    if max(float(np.max(np.abs(np.linalg.eigvals(M)))) for M in maps.values()) >= 1:
        # M^T P M < P forces rho(M) < 1: the LMIs are infeasible, no solve needed
        return Certificate(Status.NOT_FEASIBLE, delta, form=MULTIRATE, shortest_hold=shortest)
    chosen = [k for k in maps if k[0] in (a, b)]
    status, got, P, stats = Status.NOT_VERIFIED, -math.inf, None, None
    for _ in range(rounds):
        failure, stats, _t, proposed = solve_congruences([[(maps[k], maps[k], 1.0), (I, I, -1.0)] for k in chosen],
                                                         size, DENSE)
        if proposed is None or failure is not None:
            status = failure or Status.SOLVER_FAILED
            break
        got, failing = _check(maps, proposed, margin)
        P = proposed / np.linalg.norm(_sym(proposed), 2)
        if not failing:
            status = Status.CERTIFIED
            break
        new = [k for k in failing if k not in chosen][:ADDED]
        if not new:
            break
        chosen += new
    grid = tuple(sorted({h * norm.system.step for h, _ in chosen}))
    cert = Certificate(status, norm.time(delta), got, {} if P is None else {"P": _sym(P)}, stats, form=MULTIRATE,
                       grid=grid, shortest_hold=norm.time(shortest))
    return norm.restore(cert, delta)


@one_blas_thread
def multirate_hold_limit(
    loop: MultirateLoop,
    *,
    shortest: float | None = None,
    upper: float | None = None,
    margin: float = DEFAULTS.margin,
    rounds: int = DEFAULTS.rounds,
    time_limit: float | None = 300.0,
    progress: bool = False,
) -> CertifiedHoldLimit:
    """The longest gap ``delta`` on the loop's step grid certified by :func:`multirate_certificate`.

    Parameters
    ----------
    loop : MultirateLoop
        Its last group is the instruction.
    shortest : float, optional
        As in :func:`multirate_certificate` (the same for every probe).
    upper : float, optional
        Upper bracket (s); by default the exact limit of the periodic
        instruction refreshed in step with the other clocks from 0
        (:func:`~sampledata.multirate_periodic_limit`): its periodic holds are
        among the patterns certified, so no certificate exceeds it.
    margin, rounds
        As in :func:`multirate_certificate`.
    time_limit : float, optional
        Seconds after which no new probe starts.
    progress : bool, optional
        A line on stderr after each probe once the search has taken 5 s.

    Returns
    -------
    CertifiedHoldLimit
        On the grid of the loop's step; the certificate is ``Form.MULTIRATE``.
    """
    if not isinstance(loop, MultirateLoop):
        raise InvalidValueError(f"loop must be a sampledata.MultirateLoop; got {type(loop).__name__}")
    if upper is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HoldLimitWarning)
            upper = multirate_periodic_limit(loop, loop.ngroups - 1).delta
    least = max((t for t in loop.periods[:-1]), default=loop.step) if shortest is None else shortest

    done: dict[int, Certificate] = {}
    lines = Progress(progress, "multirate hold limit", time_limit)

    def certify(delta: float) -> Certificate:
        key = round(delta / loop.step)
        if key not in done:
            done[key] = (Certificate(Status.NOT_FEASIBLE, delta, form=MULTIRATE, shortest_hold=least)
                         if delta < least - 1e-12 else
                         multirate_certificate(loop, delta, shortest=shortest, margin=margin, rounds=rounds))
            lines.update(f"{len(done)} probes, the last at {delta:g} s: {done[key].status.name.lower()}")
        return done[key]

    def empty(status: Status) -> Certificate:
        return Certificate(status, 0.0, form=MULTIRATE)

    # the maps of a longer delta include a shorter one's: if the shortest fails, every delta does
    if upper >= least and not certify(least).certified:
        upper = least
    return descending_search(certify, upper, loop.step, loop.system, unstable=continuous_abscissa(loop.system) >= 0,
                             empty=empty, probes=4, time_limit=time_limit)


@dataclass(frozen=True, repr=False)
class MultirateSafeSet(Result):
    """A level set of a multirate certificate whose held trajectories satisfy ``H x <= b`` at every grid time.

    Attributes
    ----------
    status : Status
        ``CERTIFIED`` when the certificate passes its recheck; else the level is 0.
    level : float
        The largest ``c``: from ``z^T P z <= c`` at an update of the instruction, the
        state satisfies ``H x <= b`` at every grid time of every hold pattern and
        clock offset the certificate covers (module notes of :func:`multirate_safe_level`).
    start : ndarray, shape (nstates, nstates), or None
        ``G``: a start ``x0`` at which every group is refreshed (the clocks at 0)
        lies in the set when ``x0^T G x0 <= level`` (the Schur complement of ``P``
        on the plant's state: the held inputs it carries in are overwritten).
    row_levels : ndarray
        ``b_i^2 / max h_i^T X P^-1 X^T h_i`` over the grid times, per row.
    certificate : Certificate
    """

    status: Status
    level: float
    start: NDArray[np.float64] | None
    row_levels: NDArray[np.float64]
    certificate: Certificate

    @property
    def certified(self) -> bool:
        return self.status.certified

    @property
    def binding(self) -> int:
        """The row that sets the level; -1 when not certified."""
        return int(np.argmin(self.row_levels)) if self.certified else -1

    def summary(self) -> str:
        """The level and what it covers.

        Returns
        -------
        str
        """
        head = f"MultirateSafeSet for the instruction's gaps up to {self.certificate.delta:g}"
        if not self.certified:
            return f"{head}: {self.status.message}"
        return (f"{head}: z'Pz <= {self.level:.6g} at the instruction's updates, row {self.binding} binding\n"
                "  claim: H x <= b at every time of the step grid, for the linear loop, every pattern and clock "
                "offset the certificate covers")


@one_blas_thread
def multirate_safe_level(loop: MultirateLoop, certificate: Certificate, H: ArrayLike,
                         b: ArrayLike) -> MultirateSafeSet:
    """The largest level of a multirate certificate whose trajectories keep ``H x <= b`` at every grid time.

    With ``V = z^T P z`` non-increasing from one update of the instruction to
    the next, a trajectory from ``V <= c`` stays there at every update. A
    ``j`` steps after an update at clock ``c`` the plant's state is
    ``x = X(j, c) z`` (the flow and the other groups' updates of
    :func:`event_maps`, for ``j`` below the longest gap), so row ``i`` holds at
    every grid time exactly when ``c h_i^T X P^-1 X^T h_i <= b_i^2`` for every
    ``(j, c)``: finitely many, computed exactly. Between grid times nothing is
    claimed.

    Parameters
    ----------
    loop : MultirateLoop
        The certificate's loop.
    certificate : Certificate
        ``Form.MULTIRATE`` of `loop`, checked again here.
    H : array_like, shape (nrows, nstates of the plant)
    b : array_like, shape (nrows,)
        All > 0.

    Returns
    -------
    MultirateSafeSet
    """
    if not isinstance(loop, MultirateLoop):
        raise InvalidValueError(f"loop must be a sampledata.MultirateLoop; got {type(loop).__name__}")
    if not isinstance(certificate, Certificate) or certificate.form is not MULTIRATE:
        raise InvalidValueError("certificate must be a multirate Certificate (Form.MULTIRATE) of loop")
    n = loop.system.nstates
    Hm = as_matrix(H, "H", cols=n, context="(nrows, nstates of the plant)")
    bv = as_real_array(b, "b").ravel()
    if bv.shape != (Hm.shape[0],) or not np.all(bv > 0):
        raise InvalidValueError(f"b must be {Hm.shape[0]} offsets > 0, one per row of H")
    from .recheck import verify_certificate

    cert = verify_certificate(loop, certificate)
    if not cert.certified:
        return MultirateSafeSet(cert.status, 0.0, None, np.zeros(Hm.shape[0]), cert)
    P = _sym(cert.matrices["P"])
    b_steps = _steps(loop, cert.delta, "the certificate's delta")
    inv = np.linalg.inv(P)
    worst = np.zeros(Hm.shape[0])
    for X in state_maps(loop, b_steps):
        R = Hm @ X
        worst = np.maximum(worst, np.einsum("ij,jk,ik->i", R, inv, R))
    row_levels = bv ** 2 / np.maximum(worst, 1e-300)
    Pxx, Pxu, Puu = P[:n, :n], P[:n, n:], P[n:, n:]
    start = Pxx - Pxu @ np.linalg.solve(Puu, Pxu.T) if Puu.size else Pxx
    return MultirateSafeSet(Status.CERTIFIED, float(row_levels.min()), _sym(start), row_levels, cert)


def state_maps(loop: MultirateLoop, b: int) -> list[NDArray[np.float64]]:
    """``X(j, c)``: the plant's state ``j = 0..b-1`` steps after an update of the instruction at clock ``c``.

    Parameters
    ----------
    loop : MultirateLoop
    b : int
        The longest gap in steps.

    Returns
    -------
    list of ndarray, shape (nstates of the plant, n + m_o)
        Clock by clock, ``b`` maps each.
    """
    n = loop.system.nstates
    return [W[:n] for _, _, W in _held_steps(loop, b - 1)]


def _verify(norm: Normalisation[Any], cert: Certificate, mats, margin: float, budget: int) -> tuple[Status, float]:
    loop = norm.system
    a = _steps(loop, norm.time(cert.shortest_hold), "shortest_hold")
    b = _steps(loop, norm.time(cert.delta), "delta")
    got, failing = _check(event_maps(loop, a, b), mats["P"], margin)
    return (Status.NOT_VERIFIED if failing else Status.CERTIFIED), got


def _normalise(loop) -> Normalisation[Any]:
    if not isinstance(loop, MultirateLoop):
        raise InvalidValueError(f"a MULTIRATE certificate is checked on a MultirateLoop; got {type(loop).__name__}")
    return multirate_normalisation(loop)


# One quadratic form of the plant and the other groups' held inputs, at the instruction's updates.
MULTIRATE = Form.register(Form(
    "MULTIRATE",
    claim="inputs on clocks of their own (one quadratic Lyapunov function of the state and the other groups' held "
          "inputs at the instruction's updates): stability for every pattern of the instruction's updates "
          "between {shortest_hold} and {delta} apart and every offset of the other groups' clocks, every update "
          "on the loop's step grid, no reaction delay",
    rate_powers={"P": 0},
    applies_to="a MultirateLoop whose last group is the instruction (the others keep their periods and relative "
               "phases)",
    certificate="multirate_certificate", search="multirate_hold_limit", verify=_verify,
    normalise=_normalise))
