"""A guaranteed cost for every hold pattern: ``int x^T Q x + u^T R u dt <= x_0^T P x_0`` whatever the holds.

With ``u = -K x_k`` held on ``[t_k, t_k + h_k)``, the cost of one hold is
``x_k^T S(h_k) x_k`` with ``S(h) = T^T int_0^h e^{M^T s} W e^{M s} ds T``,
``M = [[A, B], [0, 0]]``, ``W = diag(Q, R)`` and ``T = [I; -K]`` (Van Loan,
as in :func:`sampledata.held_cost`). If for every ``h`` in ``[0, delta]``

    X_P(h) = F_P(h) + C(h) <= 0,    F_P(h) = (Phi(h)^T P Phi(h) - P) / h,   C(h) = S(h) / h,

then ``V(x_{k+1}) - V(x_k) <= -x_k^T S(h_k) x_k`` and, summed, the whole cost,
intersample included, is at most ``x_0^T P x_0`` for every pattern of holds in
``(0, delta]`` (and at most ``trace(P X0)`` in expectation over initial states
of covariance ``X0``). ``F_P`` is the lifted decrease of
:mod:`sampledata.lmi.lifted`; ``C(h) = int_0^1 g(h u) du`` with
``g(s) = T^T e^{M^T s} W e^{M s} T`` is positive semidefinite and does not
depend on ``P``.

The check of one ``P`` on the whole interval uses the Taylor models of the
held flow (:mod:`sampledata.lmi._taylor`): ``h X_P(h)`` is the undivided
``xi(h)^T diag(P, 0) xi(h) - P + int_0^h xi^T W xi ds`` with ``xi(h) = e^{M h} T``,
whose derivatives at any hold are exact, and whose remainder grows with the
loop's own intersample response rather than with ``e^{mu delta}``. The SDP that
proposes ``P`` minimises ``trace(P X0)`` on a grid of holds; its optimum is
tight at the grid, so the bound verified is that of ``(1 + eta) P`` for the
least ``eta`` of :data:`INFLATIONS` that verifies: the returned bound is always
the verified one. A hold where the check fails joins the grid, as for the
lifted certificates.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..options import GUARANTEED_DEFAULTS, CertifyOptions
from ..errors import InvalidValueError
from ..results import Result, SolverStats, Status, Verifiable
from ..scaling import Normalisation, normalise
from ..system import SampledDataSystem
from ..validation import as_matrix, as_positive, sym
from ._interval import _status, interval_check
from ._taylor import HeldFlow
from .dense import Block, Stacked
from ._rounds import Stop, add_failing_hold, refine_rounds
from ._static import StaticFamily
from .solve import choose_solver, definiteness_margin, solve_blocks
from .._blas import one_blas_thread

__all__ = ["GuaranteedCost", "guaranteed_cost"]

#: Inflations ``eta`` of the SDP's ``P`` tried in turn by the check (the bound is ``(1 + eta) trace(P X0)``).
INFLATIONS = (1e-4, 1e-3, 1e-2, 3e-2, 0.1)


@dataclass(frozen=True, repr=False)
class GuaranteedCost(Result, Verifiable):
    """A verified bound of the cost for every hold pattern up to `delta` (:func:`guaranteed_cost`).

    Attributes
    ----------
    status : Status
        ``CERTIFIED`` only when ``X_P(h) <= -margin ||P|| I`` was verified on all of ``[0, delta]``.
    bound : float
        ``trace(P X0)``: the cost of every hold pattern is at most this in
        expectation over initial states of covariance ``X0`` (``x0^T P x0`` for one
        state); inf when not certified.
    delta : float
    P : ndarray, shape (nstates, nstates), or None
        The verified matrix (the SDP's, inflated by ``1 + eta``), user coordinates.
    eta : float
        The inflation that verified (nan if none).
    margin : float
        The verified margin, relative to ``||P||`` in normalised coordinates.
    grid : tuple of float
        The SDP's holds (s); empty when a candidate verified.
    stats : SolverStats or None
    Q, R, X0 : ndarray or None
        The weights and the initial covariance the bound is of (user
        coordinates), what :func:`~sampledata.verify_certificate` checks it with.
    """

    status: Status
    bound: float
    delta: float
    P: NDArray[np.float64] | None = None
    eta: float = math.nan
    margin: float = math.nan
    grid: tuple[float, ...] = ()
    stats: SolverStats | None = field(default=None, compare=False)
    Q: NDArray[np.float64] | None = field(default=None, compare=False)
    R: NDArray[np.float64] | None = field(default=None, compare=False)
    X0: NDArray[np.float64] | None = field(default=None, compare=False)

    @property
    def certified(self) -> bool:
        return self.status.certified

    def recheck(self, loop: Any, *, margin: float, budget: int) -> GuaranteedCost:
        """The bound checked again for `loop`: ``X_P(h) <= 0`` on ``[0, delta]`` and ``trace(P X0)`` recomputed.

        Parameters
        ----------
        loop : SampledDataSystem
            The loop the bound is of.
        margin : float
            Demanded of ``X_P(h) <= -margin ||P|| I`` (normalised coordinates).
        budget : int
            Interval splits.

        Returns
        -------
        GuaranteedCost
            Certified only if ``P`` passes and the stored bound is at least ``trace(P X0)``.
        """
        if self.P is None:
            return dataclasses.replace(self, status=Status.NOT_VERIFIED, bound=math.inf, margin=-math.inf)
        if self.Q is None or self.R is None or self.X0 is None:
            raise InvalidValueError("this GuaranteedCost has no weights (Q, R, X0): there is nothing to check it by")
        if not isinstance(loop, SampledDataSystem):
            raise InvalidValueError(f"loop must be the SampledDataSystem the bound is of; got {type(loop).__name__}")
        n = loop.nstates
        if self.P.shape != (n, n) or self.Q.shape != (n, n):
            raise InvalidValueError(f"the bound's P has shape {self.P.shape}; expected ({n}, {n}) for this loop")
        norm = normalise(loop)
        fam = _CostFamily.of(norm, self.Q, self.R, self.delta)
        got, bad = fam.check(norm.normalised(self.P, 0), margin, budget)
        status = _status(got, bad, margin)
        # the claim is the stored bound: it may not be below what P gives (rounding aside)
        if status.certified and not self.bound >= float(np.trace(self.P @ self.X0)) * (1 - 1e-12):
            status = Status.NOT_VERIFIED
        return dataclasses.replace(self, status=status, margin=got)

    def summary(self) -> str:
        """The bound, the holds it covers and its status, in a few lines.

        Returns
        -------
        str
        """
        if not self.certified:
            return f"GuaranteedCost for every hold pattern up to {self.delta:g}: {self.status.message}"
        return (f"GuaranteedCost for every hold pattern up to {self.delta:g}: cost <= {self.bound:.6g}\n"
                f"  claim: int x'Qx + u'Ru dt <= x0' P x0 for every sequence of holds in (0, {self.delta:g}], "
                f"intersample included\n  verified with P inflated by {self.eta:g} (margin {self.margin:.2e})")


class _CostFamily:
    """``X_P(h) = F_P(h) + C(h)`` of a normalised loop: the lifted terms and the held flow with the cost."""

    @classmethod
    def of(cls, norm: Normalisation, Q: NDArray[np.float64], R: NDArray[np.float64], delta: float) -> _CostFamily:
        """The family of a loop's normalisation for the user's weights and longest hold."""
        # x = D z, s = c t: int x'Qx + u'Ru dt = int z'(DQD/c)z + u'(R/c)u ds
        return cls(norm.system, norm.normalised(Q, 1), R / norm.c, norm.time(delta))

    def __init__(self, sys: SampledDataSystem, Qn: NDArray[np.float64], Rn: NDArray[np.float64], end: float):
        B, K = sys.require_input_data("a guaranteed cost")
        n, m = B.shape
        self.n = n
        self.family = StaticFamily.of(sys)
        M = np.zeros((n + m, n + m))
        M[:n, :n], M[:n, n:] = sys.A, B
        self.flow = HeldFlow(M, np.vstack([np.eye(n), -K]), scipy.linalg.block_diag(Qn, Rn))
        self.end = end

    def blocks(self, hs: Sequence[float]) -> list[Block]:
        """The SDP of the bound for this gain: ``-C(h) - F_P(h) >= 0`` at each hold, on ``P``."""
        zero = np.zeros((self.n, self.n))
        return [Block(tuple(self.family.terms(h)), C=-self.flow.value(h, zero)) for h in hs]

    def check(self, P: NDArray[np.float64], margin: float, budget: int) -> tuple[float, float | None]:
        """``(margin relative to ||P||, failing hold)`` of ``X_P <= 0`` on ``[0, end]`` (see interval_check)."""
        scale = float(np.linalg.norm(P, 2))
        bound = self.flow.bound(P)
        return interval_check(lambda a, b: bound(a, b) / scale,
                              lambda h: -definiteness_margin([self.flow.value(h, P)]) / scale,
                              0.0, self.end, margin, budget, math.inf)


@one_blas_thread
def guaranteed_cost(
    sys: SampledDataSystem,
    Q: ArrayLike,
    R: ArrayLike,
    delta: float,
    X0: ArrayLike | None = None,
    *,
    candidates: Sequence[ArrayLike] = (),
    grid_size: int = GUARANTEED_DEFAULTS.grid_size,
    solver: str | None = GUARANTEED_DEFAULTS.solver,
    margin: float = GUARANTEED_DEFAULTS.margin,
    rounds: int = GUARANTEED_DEFAULTS.rounds,
    budget: int = GUARANTEED_DEFAULTS.budget,
) -> GuaranteedCost:
    """The least verified bound of the cost ``int x^T Q x + u^T R u dt`` over every hold pattern up to `delta`.

    Parameters
    ----------
    sys : SampledDataSystem
        A plant and a static gain (``B`` and ``K`` are needed).
    Q : array_like, shape (nstates, nstates)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (ninputs, ninputs)
        Input weight, symmetric positive definite.
    delta : float
        Longest hold, > 0.
    X0 : array_like, shape (nstates, nstates), optional
        Covariance of the initial state (identity by default): the bound is
        ``trace(P X0)``, as :func:`~sampledata.held_cost`'s cost.
    candidates : sequence of array_like, shape (nstates, nstates), optional
        Matrices ``P`` checked (and inflated) before any SDP; the first that verifies is returned.
    grid_size : int, optional
        Holds of the first SDP, equally spaced on ``[0, delta]``.
    solver : {"auto", "DENSE", "CLARABEL", "SCS"}, optional
        Who proposes ``P`` ("auto": the interior-point method of :mod:`sampledata.lmi.dense`).
    margin : float, optional
        Verified margin of ``X_P(h) <= -margin ||P|| I`` (normalised coordinates).
    rounds : int, optional
        SDP solves at most, each adding the hold where the last check failed (:mod:`sampledata.options`).
    budget : int, optional
        Interval splits per check.

    Returns
    -------
    GuaranteedCost
        The bound with its verified ``P``; ``status`` says why there is none.
    """
    delta = as_positive(delta, "delta")
    options = CertifyOptions(grid_size=grid_size, rounds=rounds, budget=budget, solver=solver, margin=margin)
    B, K = sys.require_input_data("a guaranteed cost")
    n, m = B.shape
    Qm = sym(as_matrix(Q, "Q", rows=n, cols=n, context="(nstates, nstates)"))
    Rm = sym(as_matrix(R, "R", rows=m, cols=m, context="(ninputs, ninputs)"))
    if np.linalg.eigvalsh(Rm)[0] <= 0 or np.linalg.eigvalsh(Qm)[0] < -1e-12 * max(1.0, float(np.linalg.norm(Qm))):
        raise InvalidValueError("Q must be symmetric positive semidefinite and R symmetric positive definite")
    X = np.eye(n) if X0 is None else sym(as_matrix(X0, "X0", rows=n, cols=n, context="(nstates, nstates)"))
    Ps = [sym(as_matrix(P, f"candidates[{i}]", rows=n, cols=n, context="(nstates, nstates)"))
          for i, P in enumerate(candidates)]
    if np.max(np.linalg.eigvals(sys.closed_loop_matrix).real) >= 0:
        return GuaranteedCost(Status.UNSTABLE_LOOP, math.inf, delta)
    name = choose_solver(options.solver, n, dense=True)
    norm = normalise(sys)
    fam = _CostFamily.of(norm, Qm, Rm, delta)
    # x0'P x0 = z0'(DPD)z0: the covariance of z0 is D^-1 X0 D^-1 (P's inverse scaling)
    Xn = norm.matrix(X, 0)
    weights = dict(Q=Qm, R=Rm, X0=X)

    def restore(status, Pn, eta, got, hs, stats):
        grid = norm.seconds(tuple(hs))
        if Pn is None:
            return GuaranteedCost(status, math.inf, delta, grid=grid, stats=stats, **weights)
        P = norm.matrix(Pn, 0)
        P.setflags(write=False)
        bound = float(np.trace(Pn @ Xn)) if status.certified else math.inf
        return GuaranteedCost(status, bound, delta, P, eta, got, grid, stats, **weights)

    def verify(Pn):
        bad = None
        for eta in INFLATIONS:
            Pv = (1 + eta) * Pn
            got, bad = fam.check(Pv, options.margin, options.budget)
            if got >= options.margin:
                return Status.CERTIFIED, Pv, eta, got, None
        return _status(-math.inf, bad, options.margin), None, math.nan, -math.inf, bad

    for P in Ps:
        status, Pv, eta, got, _ = verify(norm.normalised(P, 0))
        if status.certified:
            return restore(status, Pv, eta, got, (), None)

    def propose(hs):
        failure, stats, sol, _ = solve_blocks(Stacked(((n, True),), n), fam.blocks(hs), -Xn, solver=name)
        if failure is not None or sol is None:
            return Stop(restore(failure or Status.SOLVER_FAILED, None, math.nan, math.nan, hs, stats))
        return sol, stats

    def check(proposal, hs):
        sol, stats = proposal
        status, Pv, eta, got, bad = verify(sym(sol))
        return restore(status, Pv, eta, got, hs, stats), bad

    hs = [float(h) for h in np.linspace(0.0, fam.end, options.grid_size)]
    return refine_rounds(propose, check, hs, options.rounds, add_failing_hold)
