"""Prop. 2 of Li, Dong, Wu: Fridman's Lyapunov-Krasovskii LMIs for ZOH holds.

The paper's LMIs, with ``Acl = A + A1`` and ``Phi11 = P2^T Acl + Acl^T P2``::

    M1 = [[Phi11, P - P2^T + Acl^T P3], [*, -P3 - P3^T + delta U]] < 0
    M2 = [[Phi11, P - P2^T + Acl^T P3, -delta P2^T A1],
          [*,     -P3 - P3^T,          -delta P3^T A1],
          [*,      *,                  -delta U     ]] < 0,    P > 0, U > 0

certify stability for every sampling pattern with ``t_{k+1} - t_k <= delta``.

How they are solved here (an exact reformulation, not an approximation):

* ``A1`` has rank ``r`` (1 for a single-input gain): ``A1 = -Bt Kt``. Only
  ``Kt v`` of the integral state ``v`` enters the dynamics, so ``U`` may be
  taken as ``Kt^T u Kt`` with ``u`` of size r x r: for any feasible ``U`` the
  choice ``u = (Kt U^{-1} Kt^T)^{-1}`` keeps ``M2`` unchanged and makes ``M1``
  no harder, since ``Kt^T u Kt <= U``. ``M2`` shrinks from 3n to 2n + r.
* The congruence ``diag(I, I, I/delta)`` with ``Y = u / delta`` removes delta
  from ``M2`` altogether and leaves ``s = delta**2`` in one place,
  ``s Kt^T Y Kt`` in the corner of ``M1``.
* The LMIs are homogeneous, so for r = 1 one may fix ``Y = 1``; then ``s``
  multiplies a constant matrix and the largest certifiable delta is one SDP,
  ``max s``, instead of a bisection.

Whatever the solver returns, a certificate is reported only after the
paper's own LMIs (full size, ``U = delta Kt^T Y Kt + eps I``) pass a numpy
eigenvalue check with a margin.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ..exact import continuous_abscissa
from ..results import Certificate, Form, SolverStats, Status
from ..scaling import Normalisation, normalise
from ..system import SampledDataSystem
from ..validation import as_positive
from ._factor import Factored, bmat, descriptor_blocks, factor
from .delay import delay_certificate
from .solve import (
    DEFAULT_MARGIN,
    FEASIBILITY_EPS,
    choose_solver,
    neg_def,
    pos_def,
    solve,
    solve_for_margin,
    verify,
)
from .._blas import one_blas_thread

# Public; the other unprefixed names serve the package's own modules (limit.py).
__all__ = ["lk_certificate", "fridman_lmis"]


def _verify(norm: Normalisation[SampledDataSystem], cert: Certificate, mats, margin: float,
            budget: int) -> tuple[Status, float]:
    checked = _checked(norm.system.A, norm.system.A1, norm.time(cert.delta), dict(mats), None, margin)
    return checked.status, checked.margin


#: x^T P x is unchanged by the time unit; (Delta - tau) int xdot^T U xdot has one factor c from the time and 1/c
#: from xdot^T xdot dt; the descriptor multiplier of xdot (P3) one 1/c.
PROP2 = Form.register(Form(
    "PROP2",
    claim="Prop. 2 (Fridman's functional): stability for every sampling pattern with holds t_{{k+1}} - t_k <= {delta}, "
          "no reaction delay",
    rate_powers={"P": 0, "U": 0, "P2": 0, "P3": -1},
    applies_to="a static gain (SampledDataSystem) without reaction delay",
    certificate="lk_certificate", search="lk_hold_limit", verify=_verify, normalise=normalise))


@one_blas_thread
def fridman_lmis(
    A: NDArray[np.float64],
    A1: NDArray[np.float64],
    delta: float,
    P: NDArray[np.float64],
    U: NDArray[np.float64],
    P2: NDArray[np.float64],
    P3: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The two matrices of Prop. 2 in numpy.

    Parameters
    ----------
    A, A1 : ndarray, shape (n, n)
        The loop ``x' = A x + A1 x(t_k)``.
    delta : float
        Longest hold.
    P, U, P2, P3 : ndarray, shape (n, n)
        A certificate's matrices (``Certificate.matrices`` of ``Form.PROP2``).

    Returns
    -------
    M1 : ndarray, shape (2n, 2n)
    M2 : ndarray, shape (3n, 3n)
        Both must be negative definite.
    """
    return _paper_expressions(A, A1, delta, P, U, P2, P3)


def paper_lmi_feasible(sys: SampledDataSystem, delta: float, *, solver: str = "CLARABEL") -> Certificate:
    """Prop. 2 exactly as the paper writes it: full ``U``, 3n x 3n ``M2``.

    A fresh problem per call, no reformulation, no normalisation: the slow
    reference that :func:`lk_hold_limit` is tested and benchmarked against.
    The matrices are re-checked in numpy like every other certificate.

    Parameters
    ----------
    sys : SampledDataSystem
    delta : float
        Longest hold, > 0.
    solver : str, optional
        Solver name (no fallback).

    Returns
    -------
    Certificate
    """
    delta = as_positive(delta, "delta")
    n = sys.nstates
    P = cp.Variable((n, n), symmetric=True)
    U = cp.Variable((n, n), symmetric=True)
    P2, P3 = cp.Variable((n, n)), cp.Variable((n, n))
    M1, M2 = _paper_expressions(sys.A, sys.A1, delta, P, U, P2, P3)
    eps = FEASIBILITY_EPS
    problem = cp.Problem(cp.Minimize(0), [neg_def(M1, eps), neg_def(M2, eps), pos_def(P, eps), pos_def(U, eps)])
    failure, stats = solve(problem, choose_solver(solver, n), fallback=False)
    if failure is not None:
        return Certificate(failure, delta, stats=stats, form=Form.PROP2)
    return _checked(sys.A, sys.A1, delta, {"P": P.value, "U": U.value, "P2": P2.value, "P3": P3.value}, stats,
                    DEFAULT_MARGIN)


def _paper_expressions(A, A1, delta, P, U, P2, P3):
    Phi, X, Z = descriptor_blocks(A + A1, P, P2, P3)
    C1, C2 = -delta * P2.T @ A1, -delta * P3.T @ A1
    M1 = bmat([[Phi, X], [X.T, Z + delta * U]])
    M2 = bmat([[Phi, X, C1], [X.T, Z, C2], [C1.T, C2.T, -delta * U]])
    return M1, M2


def _checked(A, A1, delta, mats: dict, stats: SolverStats | None, margin: float) -> Certificate:
    """The paper's LMIs re-checked for `mats`, scaled so the largest of ``|P|, |P2|, |P3|, delta |U|`` is 1."""
    scale = max(np.linalg.norm(M, 2) * (delta if k == "U" else 1.0) for k, M in mats.items())
    mats = {k: M / scale for k, M in mats.items()}
    M1, M2 = fridman_lmis(A, A1, delta, **mats)
    status, got = verify([M1, M2], [mats["P"], delta * mats["U"]], margin)
    return Certificate(status, delta, got, mats, stats, form=Form.PROP2)


def _reduced_lmis(f: Factored, s, P, Y, P2, P3):
    """Reduced M1 (with ``s = delta**2``) and delta-free M2; numpy or cvxpy."""
    Phi, X, Z = descriptor_blocks(f.A + f.A1, P, P2, P3)
    G1, G2 = P2.T @ f.Bt, P3.T @ f.Bt
    M1 = bmat([[Phi, X], [X.T, Z + s * (f.Kt.T @ Y @ f.Kt)]])
    M2 = bmat([[Phi, X, G1], [X.T, Z, G2], [G1.T, G2.T, -Y]])
    return M1, M2


@dataclass(frozen=True)
class _Variables:
    P: cp.Variable
    P2: cp.Variable
    P3: cp.Variable
    Y: cp.Variable | NDArray[np.float64]

    @classmethod
    def new(cls, f: Factored, y_fixed: bool) -> "_Variables":
        n, r = f.n, f.r
        Y = np.eye(r) if y_fixed else cp.Variable((r, r), symmetric=True, name="Y")
        return cls(cp.Variable((n, n), symmetric=True, name="P"), cp.Variable((n, n), name="P2"),
                   cp.Variable((n, n), name="P3"), Y)

    def values(self) -> dict[str, NDArray[np.float64]] | None:
        vals = {"P": self.P.value, "P2": self.P2.value, "P3": self.P3.value,
                "Y": self.Y if isinstance(self.Y, np.ndarray) else self.Y.value}
        if any(v is None for v in vals.values()):
            return None
        return {k: np.array(v, dtype=float) for k, v in vals.items()}  # copies: the problem is re-solved


@dataclass(frozen=True)
class FixedDeltaProblem:
    """The margin-maximising reduced Prop. 2 problem, built once per system (DPP).

    Set ``s.value = delta**2``; solve; ``t`` is the margin, ``variables`` the
    reduced matrices, ``factored`` the rank factorisation of ``A1``.
    """

    problem: cp.Problem
    s: cp.Parameter
    t: cp.Variable
    variables: _Variables
    factored: Factored


@functools.lru_cache(maxsize=16)
def fixed_delta_problem(sys: SampledDataSystem) -> FixedDeltaProblem:
    """``maximize t`` s.t. both reduced LMIs ``<= -t I``, ``P >= t I`` and ``Y <= I``.

    Always feasible and bounded (``t <= 1``), and strictly feasible LMIs exist
    iff ``t* > 0``.
    """
    f = factor(sys)
    v = _Variables.new(f, y_fixed=False)
    s = cp.Parameter(nonneg=True, name="s")
    t = cp.Variable(name="t")
    M1, M2 = _reduced_lmis(f, s, v.P, v.Y, v.P2, v.P3)
    cons = [neg_def(M1, t), neg_def(M2, t), pos_def(v.P, t), v.Y << np.eye(f.r)]  # type: ignore[operator]
    return FixedDeltaProblem(cp.Problem(cp.Maximize(t), cons), s, t, v, f)


#: LMI margin of the supremum SDP, above each solver's accuracy so that its
#: matrices survive the numpy re-check (with ``Y = 1`` and unit-norm ``Bt``).
_SUPREMUM_MARGIN = {"CLARABEL": 1e-7, "SCS": 1e-5}
#: The default ring needs about 2,000 SCS iterations for the supremum; one that
#: needs far more (small gains, long holds) is left to bisection.
SUPREMUM_SCS_ITERS = 5000


@dataclass(frozen=True)
class SupremumProblem:
    """``maximize s = delta**2`` with ``Y = 1`` fixed (rank-1 ``A1`` only): one SDP."""

    problem: cp.Problem
    s: cp.Variable
    variables: _Variables


def supremum_problem(f: Factored, s_cap: float, solver: str) -> SupremumProblem:
    """The supremum SDP for the factored loop `f`, with ``s <= s_cap``."""
    v = _Variables.new(f, y_fixed=True)
    s = cp.Variable(name="s")
    eps = _SUPREMUM_MARGIN[solver]
    M1, M2 = _reduced_lmis(f, s, v.P, v.Y, v.P2, v.P3)
    cons = [neg_def(M1, eps), neg_def(M2, eps), pos_def(v.P, eps), s <= s_cap]
    return SupremumProblem(cp.Problem(cp.Maximize(s), cons), s, v)


def paper_certificate(
    f: Factored, delta: float, red: dict, stats: SolverStats | None, margin: float
) -> Certificate:
    """Map reduced matrices to the paper's form at `delta` and re-check them."""
    P, Y, P2, P3 = red["P"], red["Y"], red["P2"], red["P3"]
    M1r, M2r = _reduced_lmis(f, delta**2, P, Y, P2, P3)
    _, t_red = verify([M1r, M2r], [P], 0.0)
    if not t_red > 0:
        return Certificate(Status.NOT_VERIFIED, delta, t_red, {}, stats, form=Form.PROP2)
    # U must be positive definite; eps I costs M1 at most delta * eps.
    U = f.expand(delta * Y, t_red / (2 * delta))
    return _checked(f.A, f.A1, delta, {"P": P, "U": U, "P2": P2, "P3": P3}, stats, margin)


def delta_free_margin(f: Factored, red: dict) -> float:
    """Margin of the parts that do not depend on delta: reduced M2 and P."""
    _, M2 = _reduced_lmis(f, 0.0, red["P"], red["Y"], red["P2"], red["P3"])
    return verify([M2], [red["P"]], 0.0)[1]


@one_blas_thread
def lk_certificate(
    sys: SampledDataSystem,
    delta: float,
    *,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    reaction_delay: float = 0.0,
) -> Certificate:
    """Prop. 2 certificate that every hold up to `delta` keeps the loop stable.

    Parameters
    ----------
    sys : SampledDataSystem
    delta : float
        Largest hold length (sampling interval) to certify, > 0.
    solver : {"auto", "CLARABEL", "SCS"}, optional
        "auto" (default) picks Clarabel for small systems, SCS for large.
    margin : float, optional
        Margin the numpy re-check demands, after scaling the matrices so that
        the largest of ``|P|, |P2|, |P3|, delta |U|`` is 1.
    reaction_delay : float, optional
        Instructions act this long after their update (Sigma >= 0). Then the
        certificate is one of :mod:`sampledata.lmi.delay`'s two functionals
        (not the paper's unsound direct extension), ``form`` says which:
        ``Form.SAWTOOTH_DELAY`` (matrices ``P, U, R, P2, P3``) covers every
        hold up to `delta` with any constant reaction delay in ``[0, Sigma]``;
        ``Form.INTERVAL_DELAY`` (``P, S0, S1, R0, R1, S12, P2, P3``), tried when
        the sawtooth form fails, covers every hold up to `delta` with the
        constant delay Sigma exactly, and no other constant delay (in
        time-delay terms: any delay of the acting instruction between Sigma
        and ``Sigma + delta``). :func:`sampledata.lmi.delay.delay_lmis` rebuilds
        either LMI set.

    Returns
    -------
    Certificate
        Never raises for infeasible or failed solves: its ``status`` says why
        nothing was certified. ``certified`` is True only after the LMIs hold
        for the returned matrices in numpy; ``form`` and ``claim`` say which
        certificate it is and what it covers.

    Notes
    -----
    The LMIs are solved and re-checked for the normalised loop of
    :mod:`sampledata.scaling` (balanced coordinates, the loop's own time
    unit; exact powers of two), so the answer does not depend on the unit of
    time or on a scaling of the states; the matrices are returned in the
    user's coordinates.
    """
    delta, margin = as_positive(delta, "delta"), as_positive(margin, "margin")
    sigma = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    form = Form.PROP2 if sigma == 0 else None
    if continuous_abscissa(sys) >= 0:
        return Certificate(Status.UNSTABLE_LOOP, delta, form=form, reaction_delay=sigma)
    name = choose_solver(solver, sys.nstates)
    norm = normalise(sys)
    if sigma > 0:
        cert = delay_certificate(norm.system, norm.time(delta), norm.time(sigma), name, margin)
    else:
        cert = solve_fixed(norm.system, norm.time(delta), name, margin)
    return norm.restore(cert, delta, sigma)


def solve_fixed(sys: SampledDataSystem, delta: float, solver: str, margin: float) -> Certificate:
    """One margin-maximising solve of Prop. 2 at `delta`, re-checked (no normalisation here)."""
    return solve_fixed_reduced(sys, delta, solver, margin)[0]


def solve_fixed_reduced(sys: SampledDataSystem, delta: float, solver: str, margin: float
                        ) -> tuple[Certificate, dict[str, NDArray[np.float64]] | None]:
    """:func:`solve_fixed` with the reduced matrices its certificate was built from.

    They are read right after the solve and copied (None when it failed): the
    problem is cached and re-solved by the next call, so nothing may read them later.
    """
    fp = fixed_delta_problem(sys)
    fp.s.value = delta**2
    failure, stats, t_opt = solve_for_margin(fp.problem, fp.t, solver)
    found = fp.variables.values()
    if failure is not None or found is None:
        return Certificate(failure or Status.SOLVER_FAILED, delta, t_opt, stats=stats, form=Form.PROP2), None
    return paper_certificate(fp.factored, delta, found, stats, margin), found
