"""Staggered updates: one Lyapunov matrix per phase of the cycle, for every gap in ``[shortest, delta]``.

With the sampled state ``z = (x, u)`` and the event maps ``M_i(h) = F(h) J_i``
of :mod:`sampledata.staggered` (group ``i``'s update, then ``h`` seconds
until the next), if ``P_1, ..., P_p > 0`` and

    D_i(h) = M_i(h)^T P_(i+1) M_i(h) - P_i < -eps I   for every h in [shortest, delta], i = 1..p  (P_(p+1) = P_1),

then ``V = z^T P_i z``, taken at each update of group ``i``, decreases by the
factor ``1 - eps / lambda_max`` from one update to the next: exponential
stability for every sequence of updates in the cyclic order whose gaps lie in
the interval. ``shortest > 0`` is needed: at ``h = 0``, ``M_i = J_i`` is a
projection and no decrease can be strict.

The check is the lifted one (:class:`~sampledata.lmi.stein.HoldFamily`) on a
bigger map: with ``P = diag(P_1, ..., P_p)`` and ``Pi(h)`` the cyclic block
shift with blocks ``M_i(h)`` (block ``(i + 1, i)``),
``Pi^T P Pi - P = diag(D_1, ..., D_p)``, so one interval check of the family
``Pi`` proves every phase (evaluated block by block: only the ``P_i`` enter). Only the plant rows of ``M_i`` move,
``M_i'(h) = S e^{Ah} W_i`` with ``W_i = [A, B] J_i``, so the family's bounds
apply with ``||W|| = max_i ||W_i||``. The SDP that proposes the ``P_i`` has
one block per phase and hold of its grid (cvxpy; the structured solver of
:mod:`sampledata.lmi.dense` takes one matrix).

A *symmetry* of the cycle makes that SDP one of a single matrix: if
``M_(i+1)(h) = R M_i(h) R^-1`` for every phase (and ``R^p = I``), as for
evenly spaced guided vehicles on a ring of alike drivers with ``R`` the
rotation by one spacing of them, then ``P_i = R^-iT P_0 R^-i`` turns every
phase's condition into the one Stein inequality of ``R^-1 M_1(h)``:

    (R^-1 M_1(h))^T P_0 (R^-1 M_1(h)) - P_0 < -eps' I,

which the structured solver proposes in seconds. The interval check of every
phase is the same either way: the symmetry only proposes.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..options import CertifyOptions, STAGGERED_DEFAULTS
from ..errors import HoldLimitWarning, InvalidValueError
from ..exact import continuous_abscissa, periodic_hold_limit
from ..results import Certificate, CertifiedHoldLimit, Form, Status
from ..scaling import Normalisation, normalise
from ..search import descending_search
from ..staggered import StaggeredLoop
from ..validation import as_matrix, as_positive
from ._interval import cutting_planes, log_norm, verified, Verifier
from .lifted import DESCENT_PROBES
from .solve import choose_solver, neg_def, pos_def, solve_congruences, solve_for_margin
from .stein import HoldFamily
from .._blas import one_blas_thread

__all__ = ["staggered_certificate", "staggered_hold_limit"]


@dataclass(frozen=True)
class StaggeredFamily(HoldFamily):
    """The cyclic block shift of the event maps (module notes), evaluated phase by phase.

    ``maps(h)`` returns the event maps ``M_i(h)`` and their slopes, stacked
    (shape ``(ngroups, N, N)``); only the diagonal blocks ``P_i`` of a ``P``
    enter, so the family's matrices are block diagonal and their largest
    eigenvalue is the largest of the blocks'.

    Attributes
    ----------
    block : int
        ``N``, the size of one phase's matrix.
    """

    block: int = 1

    def _blocks(self, P: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        N = self.block
        return [P[i * N:(i + 1) * N, i * N:(i + 1) * N] for i in range(self.nstates // N)]

    def terms(self, h: float) -> list:
        """Not used: the SDP of :func:`staggered_certificate` has a matrix per phase.

        Parameters
        ----------
        h : float

        Returns
        -------
        list

        Raises
        ------
        InvalidValueError
            Always.
        """
        raise InvalidValueError("a staggered family has one matrix per phase, not one P")

    def value(self, h: float, P: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``diag(M_i^T P_(i+1) M_i - P_i)`` and its derivative in ``h``.

        Parameters
        ----------
        h : float
        P : ndarray, shape (nstates, nstates)
            Its diagonal blocks ``P_i`` are used.

        Returns
        -------
        D, dD : ndarray, shape (nstates, nstates)
        """
        M, dM = self.maps(h)
        Ps = self._blocks(P)
        p = len(Ps)
        D, dD = [], []
        for i in range(p):
            nxt = Ps[(i + 1) % p]
            X = dM[i].T @ nxt @ M[i]
            D.append(M[i].T @ nxt @ M[i] - Ps[i])
            dD.append(X + X.T)
        return scipy.linalg.block_diag(*D), scipy.linalg.block_diag(*dD)

    def lmax(self, X: NDArray[np.float64]) -> float:
        """The largest eigenvalue of a block-diagonal matrix of the family, block by block.

        Parameters
        ----------
        X : ndarray, shape (nstates, nstates)

        Returns
        -------
        float
        """
        return max(float(np.linalg.eigvalsh((B + B.T) / 2)[-1]) for B in self._blocks(X))

    def map_norm(self, h: float) -> float:
        """``||Pi(h)|| = max_i ||M_i(h)||``: the norm of a block shift is its largest block's.

        Parameters
        ----------
        h : float

        Returns
        -------
        float
        """
        return max(float(np.linalg.norm(M, 2)) for M in self.maps(h)[0])


def staggered_family(loop: StaggeredLoop) -> StaggeredFamily:
    """The cyclic block shift of the event maps, as one lifted family (module notes).

    Parameters
    ----------
    loop : StaggeredLoop

    Returns
    -------
    StaggeredFamily
        Of size ``ngroups * nstates``.
    """
    n, N, p = loop.system.nstates, loop.nstates, loop.ngroups
    Abar = loop.Abar
    jumps = np.array([loop.jump(i) for i in range(p)])
    W = [Abar[:n] @ J for J in jumps]
    S = np.eye(N, n)

    def maps(h):
        E = scipy.linalg.expm(Abar * h)
        return E @ jumps, np.array([S @ E[:n, :n] @ w for w in W])

    return StaggeredFamily(p * N, maps, float(np.linalg.norm(loop.A, 2)),
                           max(float(np.linalg.norm(w, 2)) for w in W), log_norm(loop.A), block=N)


def staggered_normalisation(loop: StaggeredLoop) -> Normalisation[StaggeredLoop]:
    """The staggered loop of the normalised synchronous loop; each phase's matrix scaled like ``(x, u)``.

    Parameters
    ----------
    loop : StaggeredLoop

    Returns
    -------
    Normalisation
    """
    norm = normalise(loop.system)
    scaled = StaggeredLoop(norm.system, loop.phases, loop.groups)
    d = np.tile(np.concatenate([norm.d, np.ones(loop.ninputs)]), loop.ngroups)
    d.setflags(write=False)
    return Normalisation(scaled, d, norm.c)


@one_blas_thread
def staggered_certificate(
    loop: StaggeredLoop,
    delta: float,
    *,
    shortest: float,
    grid_size: int = STAGGERED_DEFAULTS.grid_size,
    solver: str | None = STAGGERED_DEFAULTS.solver,
    margin: float = STAGGERED_DEFAULTS.margin,
    rounds: int = STAGGERED_DEFAULTS.rounds,
    budget: int = STAGGERED_DEFAULTS.budget,
    symmetry: ArrayLike | None = None,
) -> Certificate:
    """Certificate that every cycle of updates with gaps in ``[shortest, delta]`` is stable.

    The groups are updated in their cyclic order (:attr:`StaggeredLoop.groups`),
    consecutive updates (of any two groups) at least `shortest` and at most
    `delta` apart; the phases of `loop` play no part.

    Parameters
    ----------
    loop : StaggeredLoop
    delta : float
        Longest gap between consecutive updates, > 0.
    shortest : float
        Shortest gap, in ``(0, delta]`` (module notes: not 0).
    grid_size : int, optional
        Gaps in the first SDP, equally spaced on the interval.
    solver : {"auto", "DENSE", "CLARABEL", "SCS"}, optional
        Who proposes the matrices: a cvxpy solver, or with a `symmetry` the
        structured solver ("DENSE", the default then); the interval check decides.
    margin : float, optional
        Verified margin (``D_i(h) <= -margin I`` and ``P_i >= margin I`` for
        ``P`` of unit norm, in normalised coordinates).
    rounds : int, optional
        SDP solves at most, each adding the gap where the last matrices failed (:mod:`sampledata.options`).
    budget : int, optional
        Interval splits of the check.
    symmetry : array_like, shape (nstates, nstates), optional
        A map ``R`` of the sampled state ``(x, u)`` with ``M_(i+1) = R M_i R^-1``
        for every phase and ``R^ngroups = I`` (module notes); checked, and an
        error if it is not one.

    Returns
    -------
    Certificate
        ``Form.STAGGERED`` with ``P = diag(P_1, ..., P_p)`` (one block of the
        state and the held inputs per phase), ``grid`` the SDP's gaps and
        ``shortest_hold`` the shortest gap.
    """
    if not isinstance(loop, StaggeredLoop):
        raise InvalidValueError(f"loop must be a sampledata.StaggeredLoop; got {type(loop).__name__}")
    delta = as_positive(delta, "delta")
    shortest = as_positive(shortest, "shortest")
    if shortest > delta:
        raise InvalidValueError(f"shortest={shortest:g} exceeds delta={delta:g}")
    options = CertifyOptions(grid_size=grid_size, rounds=rounds, budget=budget, solver=solver, margin=margin)
    if continuous_abscissa(loop.system) >= 0:
        return Certificate(Status.UNSTABLE_LOOP, delta, form=Form.STAGGERED, shortest_hold=shortest)
    norm = staggered_normalisation(loop)
    scaled = norm.system
    family = staggered_family(scaled).cached()
    a, b = norm.time(shortest), norm.time(delta)
    N, p = scaled.nstates, scaled.ngroups
    R = None if symmetry is None else _symmetry(loop, symmetry, norm, (shortest, delta))
    name = choose_solver(options.solver, N, dense=R is not None)

    def certificate(status, got, mats, stats, hs):
        return Certificate(status, b, got, mats, stats, form=Form.STAGGERED, grid=hs, shortest_hold=a)

    def check(P):
        verifier = Verifier(family, (P + P.T) / 2, options.budget)
        return (*verifier.run(a, b, options.margin), verifier.P)

    # the event maps of the SDP's gaps come from the family's cache, shared with the interval checks
    def symmetric_sdp(hs):
        Ri = np.linalg.inv(R)
        I = np.eye(N)
        turned = [Ri @ family.maps(h)[0][0] for h in hs]
        blocks = [[(M, M, 1.0), (I, I, -1.0)] for M in turned]
        failure, stats, t_opt, P0 = solve_congruences(blocks, N, name)
        if P0 is None:
            return failure, stats, t_opt, None
        powers = [np.linalg.matrix_power(Ri, i) for i in range(p)]
        return failure, stats, t_opt, scipy.linalg.block_diag(*[Q.T @ P0 @ Q for Q in powers])

    def sdp(hs):
        if R is not None:
            return symmetric_sdp(hs)
        Ps = [cp.Variable((N, N), symmetric=True, name=f"P{i + 1}") for i in range(p)]
        t = cp.Variable(name="t")
        cons = [c for P in Ps for c in (pos_def(P, t), P << np.eye(N))]
        for h in hs:
            for i, M in enumerate(family.maps(h)[0]):
                cons.append(neg_def(M.T @ Ps[(i + 1) % p] @ M - Ps[i], t))
        failure, stats, t_opt = solve_for_margin(cp.Problem(cp.Maximize(t), cons), t, name)
        P = None if failure is not None else scipy.linalg.block_diag(*[X.value for X in Ps])
        return failure, stats, t_opt, P

    hs = [float(h) for h in np.linspace(a, b, options.grid_size)]
    return norm.restore(cutting_planes(sdp, check, hs, options.rounds, options.margin, certificate), delta)


@one_blas_thread
def staggered_hold_limit(
    loop: StaggeredLoop,
    resolution: float | None = None,
    *,
    spread: float = 0.5,
    upper: float | None = None,
    symmetry: ArrayLike | None = None,
    solver: str | None = STAGGERED_DEFAULTS.solver,
    margin: float = STAGGERED_DEFAULTS.margin,
    grid_size: int = STAGGERED_DEFAULTS.grid_size,
    rounds: int = STAGGERED_DEFAULTS.rounds,
    budget: int = STAGGERED_DEFAULTS.budget,
    time_limit: float | None = STAGGERED_DEFAULTS.time_limit,
) -> CertifiedHoldLimit:
    """The longest gap ``delta`` on the grid ``k * resolution`` certified for gaps in ``[(1 - spread) delta, delta]``.

    Parameters
    ----------
    loop : StaggeredLoop
    resolution : float, optional
        The grid (a hundredth of the decade of `upper` by default).
    spread : float, optional
        How far each gap may fall below the longest, as a fraction in ``(0, 1)``.
    upper : float, optional
        Upper bracket; by default the exact limit of equal gaps, the evenly
        staggered period's limit over ``ngroups`` (equal gaps of ``delta``
        are among those certified, so no certificate exceeds it).
    symmetry, solver, margin, grid_size, rounds, budget
        As in :func:`staggered_certificate`.
    time_limit : float, optional
        Seconds after which no new probe starts.

    Returns
    -------
    CertifiedHoldLimit
        Its ``delta`` is the longest gap (a cycle of updates takes at most
        ``ngroups * delta``); the certificate is ``Form.STAGGERED``.
    """
    if not isinstance(loop, StaggeredLoop):
        raise InvalidValueError(f"loop must be a sampledata.StaggeredLoop; got {type(loop).__name__}")
    if not (isinstance(spread, (int, float, np.floating)) and 0 < spread < 1):
        raise InvalidValueError(f"spread must be a number in (0, 1); got {spread!r}")
    if upper is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HoldLimitWarning)
            even = StaggeredLoop(loop.system, groups=loop.groups)
            upper = float(periodic_hold_limit(even)) / loop.ngroups

    def certify(delta: float) -> Certificate:
        return staggered_certificate(loop, delta, shortest=(1 - spread) * delta, grid_size=grid_size, solver=solver,
                                     margin=margin, rounds=rounds, budget=budget, symmetry=symmetry)

    def empty(status: Status) -> Certificate:
        return Certificate(status, 0.0, form=Form.STAGGERED)

    return descending_search(certify, upper, resolution, loop.system, unstable=continuous_abscissa(loop.system) >= 0,
                             empty=empty, probes=DESCENT_PROBES, time_limit=time_limit)


def _symmetry(loop: StaggeredLoop, symmetry: ArrayLike, norm: Normalisation, holds) -> NDArray[np.float64]:
    """A symmetry of the cycle in normalised coordinates, checked at the ends of the gaps."""
    N, p = loop.nstates, loop.ngroups
    R = as_matrix(symmetry, "symmetry", rows=N, cols=N, context="(nstates, nstates) of the sampled state (x, u)")
    if abs(np.linalg.det(R)) < 1e-12 or not np.allclose(np.linalg.matrix_power(R, p), np.eye(N), atol=1e-9):
        raise InvalidValueError(f"symmetry must be invertible with symmetry^{p} = I (one step per phase)")
    Ri = np.linalg.inv(R)
    for h in holds:
        for i in range(p):
            M, nxt = loop.event_map(i, h), loop.event_map((i + 1) % p, h)
            if not np.allclose(R @ M @ Ri, nxt, rtol=0, atol=1e-9 * max(1.0, float(np.linalg.norm(M)))):
                raise InvalidValueError(f"symmetry does not map phase {i + 1}'s event map to phase "
                                        f"{(i + 1) % p + 1}'s at the gap {h:g}: it is not a symmetry of the cycle")
    d = norm.d[:N]
    return R * d[None, :] / d[:, None]


def _verify(norm: Normalisation[StaggeredLoop], cert: Certificate, mats, margin: float,
            budget: int) -> tuple[Status, float]:
    return verified(staggered_family(norm.system), mats["P"], budget, norm.time(cert.shortest_hold),
                    norm.time(cert.delta), margin)


def _normalise(loop) -> Normalisation[StaggeredLoop]:
    if not isinstance(loop, StaggeredLoop):
        raise InvalidValueError(f"a STAGGERED certificate is checked on a StaggeredLoop; got {type(loop).__name__}")
    return staggered_normalisation(loop)


# One quadratic form per phase of the sampled state: z^T P_i z does not depend on the time unit.
STAGGERED = Form.register(Form(
    "STAGGERED",
    claim="staggered updates (one quadratic Lyapunov function of the state and the held inputs per phase of the "
          "cycle): stability for every sequence of updates of the input groups in their fixed cyclic order, "
          "consecutive updates between {shortest_hold} and {delta} apart, no reaction delay",
    rate_powers={"P": 0},
    applies_to="a StaggeredLoop (a static gain whose groups of inputs are refreshed one after another)",
    certificate="staggered_certificate", search="staggered_hold_limit", verify=_verify,
    normalise=_normalise))
