"""The solver boundary: the only module that calls cvxpy's ``solve``.

It chooses the solver, maps statuses (a solver's word never certifies
anything), and re-verifies definiteness in numpy with an explicit margin.
"""

from __future__ import annotations

import time
import warnings
from typing import Sequence, cast

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ..options import DEFAULT_MARGIN
from ..validation import sym
from ..errors import InvalidValueError
from ..results import SolverStats, Status
from .dense import Block, Congruence, Stacked, max_margin, maximise

__all__ = ["SOLVERS", "DENSE", "DEFAULT_MARGIN", "FEASIBILITY_EPS", "HINF_EPS", "H2_EPS", "choose_solver", "solve",
           "solve_for_margin", "solve_congruences",
           "solve_blocks", "definiteness_margin", "verify", "neg_def", "pos_def"]


#: Strictness the feasibility forms ask of the solver (``M <= -eps I``, ``P >= eps I``): it only shapes the
#: candidate, the numpy re-check with the verified margin decides. Prop. 2 and Cor. 1 at 1e-6; Prop. 4's
#: level search at 1e-7 (a tighter level); the H2 SDP's ``X > 0`` at 1e-9.
FEASIBILITY_EPS = 1e-6
HINF_EPS = 1e-7
H2_EPS = 1e-9

#: Solvers known to this module, with the options used for each.
SOLVERS: dict[str, dict] = {
    "CLARABEL": {},
    # First-order: cheap iterations, so large problems solve in seconds. Its
    # solutions are only ever used after the numpy re-check below. The budget:
    # Prop. 4's level SDP of the 10-vehicle open road at 1 s takes 10,775
    # iterations with SCS 3.3.2 and 20,375 with 3.4.0 (which stops inaccurate at 20,000).
    "SCS": {"eps_abs": 1e-5, "eps_rel": 1e-5, "max_iters": 50000},
}

#: Above this many states "auto" picks SCS: one Clarabel solve of the Prop. 2
#: LMIs of a 39-state plant takes about a minute, SCS about ten seconds.
AUTO_CLARABEL_MAX_STATES = 12


#: The dense interior-point method of :mod:`sampledata.lmi.dense`, for the
#: lifted forms' one-matrix LMIs only (:func:`solve_congruences`).
DENSE = "DENSE"


def choose_solver(solver: str | None, nstates: int, *, dense: bool = False) -> str:
    """Resolve ``solver``: None or "auto" picks by problem size, or :data:`DENSE` where `dense` allows it."""
    names = sorted(SOLVERS) + ([DENSE] if dense else [])
    if solver is None or str(solver).lower() == "auto":
        return DENSE if dense else ("CLARABEL" if nstates <= AUTO_CLARABEL_MAX_STATES else "SCS")
    name = str(solver).upper()
    if name not in names:
        raise InvalidValueError(f"solver must be 'auto' or one of {names}; got {solver!r}")
    return name


#: When Clarabel stops inaccurate or fails, SCS gets a try (its answer is
#: re-verified like any other); the reverse would cost a minute on large plants.
FALLBACK = {"CLARABEL": "SCS"}


def solve(problem: cp.Problem, solver: str, *, fallback: bool = True, **overrides) -> tuple[Status | None, SolverStats]:
    """Solve `problem`; return ``(failure, stats)``.

    `overrides` replace this module's default options for `solver`. With
    `fallback`, an inaccurate or failed solve is retried with
    ``FALLBACK[solver]``; ``stats.raw_status`` then names both attempts.

    ``failure`` is None when the solver reports an optimal solution, which the
    caller must still re-verify; otherwise the Status that explains why
    nothing can be certified. Exceptions from the solver become
    ``Status.SOLVER_FAILED``.
    """
    failure, stats = _solve_once(problem, solver, overrides)
    other = FALLBACK.get(solver)
    if fallback and other and failure in (Status.INACCURATE, Status.SOLVER_FAILED):
        failure, retry = _solve_once(problem, other, {})
        stats = SolverStats(retry.solver, f"{solver}: {stats.raw_status}; {other}: {retry.raw_status}",
                            retry.solve_time, retry.setup_time, retry.num_iters,
                            (stats.wall_time or 0.0) + (retry.wall_time or 0.0))
    return failure, stats


def solve_for_margin(problem: cp.Problem, t: cp.Variable, solver: str,
                     **overrides) -> tuple[Status | None, SolverStats, float]:
    """Solve a margin-maximising problem: ``NOT_FEASIBLE`` unless its margin ``t* > 0``.

    Returns ``(failure, stats, t*)`` with ``t* = nan`` when the solve failed.
    """
    failure, stats = solve(problem, solver, **overrides)
    t_opt = float(t.value) if failure is None and t.value is not None else float("nan")
    if failure is None and not t_opt > 0:
        failure = Status.NOT_FEASIBLE
    return failure, stats, t_opt


def solve_congruences(
    blocks: Sequence[Sequence[tuple[NDArray[np.float64], NDArray[np.float64], float]]], n: int, solver: str,
    *, early: float = 0.0,
) -> tuple[Status | None, SolverStats, float, NDArray[np.float64] | None]:
    """Maximise ``t`` over ``P`` with ``t I <= P <= I`` and ``sum_r c_r sym(L_r^T P R_r) <= -t I`` for each block.

    This is the SDP of both lifted certificates, whose ``P`` is then checked
    on a whole interval of holds in numpy: with :data:`DENSE` an inaccurate
    end of the interior-point method still proposes its ``P`` (the raw status
    says so), since that check, not the solver, decides.

    Parameters
    ----------
    blocks : sequence of sequences of (L, R, c)
        Each block's terms, ``L`` and ``R`` of shape (n, n).
    n : int
        Size of ``P``.
    solver : str
        :data:`DENSE` or a cvxpy solver of :data:`SOLVERS`.
    early : float, optional
        With :data:`DENSE`, stop once the margin is this fraction of its upper
        bound (0: solve to the optimum; the status is then "early").

    Returns
    -------
    failure : Status or None
    stats : SolverStats
    t : float
        The optimal margin, or the margin reached (nan when the solve failed).
    P : ndarray, shape (n, n), or None
    """
    I = np.eye(n)
    if solver == DENSE:
        lmis = [Congruence(((I, I, -1.0),), tau=1.0), Congruence(((I, I, 1.0),), C=I)]
        lmis += [Congruence(tuple(terms), tau=1.0) for terms in blocks]
        sol = max_margin(lmis, early=early)
        stats = SolverStats(DENSE, sol.status, sol.wall_time, 0.0, sol.iterations, sol.wall_time)
        if sol.status == "failed" or not np.isfinite(sol.t):
            return Status.SOLVER_FAILED, stats, float("nan"), None
        return (None if sol.t > 0 else Status.NOT_FEASIBLE), stats, sol.t, sol.P
    P = cp.Variable((n, n), symmetric=True, name="P")
    t = cp.Variable(name="t")
    cons = [pos_def(P, t), P << I]
    cons += [neg_def(_congruences(terms, P), t) for terms in blocks]
    failure, stats, t_opt = solve_for_margin(cp.Problem(cp.Maximize(t), cons), t, solver)
    return failure, stats, t_opt, P.value


def solve_blocks(unknown: Stacked, blocks: Sequence[Block], objective: NDArray[np.float64], *,
                 t_weight: float = 0.0, solver: str = DENSE, **overrides
                 ) -> tuple[Status | None, SolverStats, NDArray[np.float64] | None, float]:
    """Maximise ``<objective, X> + t_weight t`` over a stacked unknown, subject to LMIs of ``Block`` form.

    The same problem through :func:`~sampledata.lmi.dense.maximise` (:data:`DENSE`)
    or cvxpy; as in :func:`solve_congruences`, an inaccurate end of the
    interior-point method still proposes its point: the caller verifies it.

    Parameters
    ----------
    unknown : Stacked
    blocks : sequence of Block
    objective : ndarray, shape (rows, cols)
    t_weight : float, optional
    solver : str
        :data:`DENSE` or a cvxpy solver of :data:`SOLVERS`.
    **overrides
        Options of a cvxpy solver (as in :func:`solve`).

    Returns
    -------
    failure : Status or None
    stats : SolverStats
    X : ndarray, shape (rows, cols), or None
    t : float
        The margin (nan without one or when the solve failed).
    """
    if solver == DENSE:
        sol = maximise(unknown, blocks, objective, t_weight=t_weight)
        stats = SolverStats(DENSE, sol.status, sol.wall_time, 0.0, sol.iterations, sol.wall_time)
        if sol.status == "infeasible":
            return Status.NOT_FEASIBLE, stats, None, float("nan")
        if sol.status == "failed" or not np.all(np.isfinite(sol.X)):
            return Status.SOLVER_FAILED, stats, None, float("nan")
        return None, stats, sol.X, sol.t
    pieces = [cp.Variable((rows, unknown.cols), symmetric=symmetric, name=f"X{i}")
              for i, (rows, symmetric) in enumerate(unknown.pieces)]
    X = cp.vstack(pieces) if len(pieces) > 1 else pieces[0]
    margin = any(b.tau != 0 for b in blocks)
    t = cp.Variable(name="t")
    cons = []
    for b in blocks:
        const = np.zeros((b.size, b.size)) if b.C is None else np.asarray(b.C, dtype=float)
        cons.append(pos_def(-_congruences(b.terms, X) + const - (b.tau * t * np.eye(b.size) if b.tau else 0), 0.0))
    goal = cp.trace(np.asarray(objective).T @ X) + (t_weight * t if margin else 0)
    problem = cp.Problem(cp.Maximize(goal), cons)
    failure, stats = solve(problem, solver, **overrides)
    if failure is None and X.value is None:
        failure = Status.SOLVER_FAILED
    if failure is not None:
        return failure, stats, None, float("nan")
    t_opt = float(np.asarray(t.value)) if margin and t.value is not None else float("nan")
    return None, stats, np.asarray(X.value, dtype=float), t_opt


def _solve_once(problem: cp.Problem, solver: str, overrides: dict) -> tuple[Status | None, SolverStats]:
    start = time.perf_counter()
    try:
        # cvxpy warns on inaccurate solutions; the returned status says so instead.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=solver, **{**SOLVERS[solver], **overrides})
    except (cp.error.SolverError, ArithmeticError, ValueError) as exc:
        return Status.SOLVER_FAILED, SolverStats(solver, f"error: {exc}", wall_time=time.perf_counter() - start)
    raw = str(problem.status)
    s = problem.solver_stats
    stats = SolverStats(
        solver=solver,
        raw_status=raw,
        solve_time=getattr(s, "solve_time", None),
        setup_time=getattr(s, "setup_time", None),
        num_iters=getattr(s, "num_iters", None),
        wall_time=time.perf_counter() - start,
    )
    if raw == cp.OPTIMAL:
        return None, stats
    if raw in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return Status.NOT_FEASIBLE, stats
    if raw == cp.OPTIMAL_INACCURATE:
        return Status.INACCURATE, stats
    return Status.SOLVER_FAILED, stats


def _congruences(terms, X: cp.Expression) -> cp.Expression:
    """``sum_k c_k L_k^T X R_k``, the affine block of one LMI."""
    return cast(cp.Expression, sum(c * (L.T @ X @ R) for L, R, c in terms))


def neg_def(M: cp.Expression, margin: float | cp.Expression) -> cp.Constraint:
    """``sym(M) <= -margin I`` with the block explicitly symmetrised."""
    return (M + M.T) / 2 << -margin * np.eye(M.shape[0])


def pos_def(M: cp.Expression, margin: float | cp.Expression) -> cp.Constraint:
    """``sym(M) >= margin I`` with the block explicitly symmetrised."""
    return (M + M.T) / 2 >> margin * np.eye(M.shape[0])


def definiteness_margin(
    negative: Sequence[NDArray[np.float64]] = (), positive: Sequence[NDArray[np.float64]] = ()
) -> float:
    """Smallest of ``-lambda_max(sym(N))`` over `negative` and ``lambda_min(sym(P))``
    over `positive`, computed in numpy; > 0 means every matrix has its sign."""
    vals = [-np.linalg.eigvalsh(sym(N))[-1] for N in negative]
    vals += [np.linalg.eigvalsh(sym(P))[0] for P in positive]
    return float(min(vals))


def verify(negative: Sequence[NDArray[np.float64]], positive: Sequence[NDArray[np.float64]], margin: float,
           scale: float = 1.0) -> tuple[Status, float]:
    """The one re-check every certificate passes: ``(status, margin)`` in numpy.

    The margin is :func:`definiteness_margin` divided by `scale`;
    ``Status.CERTIFIED`` only when it is at least `margin`.
    """
    got = definiteness_margin(negative, positive) / scale
    return (Status.CERTIFIED if got >= margin else Status.NOT_VERIFIED), got
