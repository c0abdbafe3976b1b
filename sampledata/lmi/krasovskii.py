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
import math
import time

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from .._validation import as_positive
from ..errors import InvalidValueError
from ..exact import continuous_abscissa, periodic_hold_limit
from ..results import Certificate, LKHoldLimit, Probe, SolverStats, Status
from ..system import SampledDataSystem
from ._factor import Factored, descriptor_blocks, factor
from .delay import FORMS as DELAY_FORMS
from .delay import delay_certificate
from .solve import choose_solver, definiteness_margin, neg_def, pos_def, solve, solve_for_margin

__all__ = ["lk_certificate", "lk_hold_limit", "fridman_lmis", "paper_lmi_feasible"]

#: Default verified margin (after scaling the matrices to unit largest norm).
DEFAULT_MARGIN = 1e-9


def fridman_lmis(
    A: NDArray[np.float64],
    A1: NDArray[np.float64],
    delta: float,
    P: NDArray[np.float64],
    U: NDArray[np.float64],
    P2: NDArray[np.float64],
    P3: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The two matrices of Prop. 2 in numpy; both must be negative definite."""
    return _paper_expressions(A, A1, delta, P, U, P2, P3)


def paper_lmi_feasible(sys: SampledDataSystem, delta: float, *, solver: str = "CLARABEL") -> Certificate:
    """Prop. 2 exactly as the paper writes it: full ``U``, 3n x 3n ``M2``.

    A fresh problem per call, no reformulation: the slow reference that
    :func:`lk_hold_limit` is tested and benchmarked against. The matrices are
    re-checked in numpy like every other certificate.
    """
    delta = as_positive(delta, "delta")
    n = sys.nstates
    P = cp.Variable((n, n), symmetric=True)
    U = cp.Variable((n, n), symmetric=True)
    P2, P3 = cp.Variable((n, n)), cp.Variable((n, n))
    M1, M2 = _paper_expressions(sys.A, sys.A1, delta, P, U, P2, P3)
    eps = 1e-6
    problem = cp.Problem(cp.Minimize(0), [neg_def(M1, eps), neg_def(M2, eps), pos_def(P, eps), pos_def(U, eps)])
    # The plain reference: no fallback solver.
    failure, stats = solve(problem, choose_solver(solver, n), fallback=False)
    if failure is not None:
        return Certificate(failure, delta, stats=stats)
    mats = {"P": P.value, "U": U.value, "P2": P2.value, "P3": P3.value}
    scale = max(np.linalg.norm(mats[k], 2) * (delta if k == "U" else 1.0) for k in mats)
    mats = {k: m / scale for k, m in mats.items()}
    N1, N2 = fridman_lmis(sys.A, sys.A1, delta, **mats)
    got = definiteness_margin([N1, N2], [mats["P"], delta * mats["U"]])
    return Certificate(Status.CERTIFIED if got >= DEFAULT_MARGIN else Status.NOT_VERIFIED, delta, got, mats, stats)


def _paper_expressions(A, A1, delta, P, U, P2, P3):
    Phi, X, Z = descriptor_blocks(A + A1, P, P2, P3)
    C1, C2 = -delta * P2.T @ A1, -delta * P3.T @ A1
    bmat = cp.bmat if isinstance(P, cp.Expression) else np.block
    M1 = bmat([[Phi, X], [X.T, Z + delta * U]])
    M2 = bmat([[Phi, X, C1], [X.T, Z, C2], [C1.T, C2.T, -delta * U]])
    return M1, M2


def _reduced_lmis(f: Factored, s, P, Y, P2, P3):
    """Reduced M1 (with ``s = delta**2``) and delta-free M2; numpy or cvxpy."""
    Phi, X, Z = descriptor_blocks(f.A + f.A1, P, P2, P3)
    G1, G2 = P2.T @ f.Bt, P3.T @ f.Bt
    bmat = cp.bmat if isinstance(P, cp.Expression) else np.block
    M1 = bmat([[Phi, X], [X.T, Z + s * (f.Kt.T @ Y @ f.Kt)]])
    M2 = bmat([[Phi, X, G1], [X.T, Z, G2], [G1.T, G2.T, -Y]])
    return M1, M2


class _Variables:
    def __init__(self, f: Factored, y_fixed: bool):
        n, r = f.n, f.r
        self.P = cp.Variable((n, n), symmetric=True, name="P")
        self.P2 = cp.Variable((n, n), name="P2")
        self.P3 = cp.Variable((n, n), name="P3")
        self.Y = np.eye(r) if y_fixed else cp.Variable((r, r), symmetric=True, name="Y")

    def values(self) -> dict[str, NDArray[np.float64]] | None:
        vals = {"P": self.P.value, "P2": self.P2.value, "P3": self.P3.value,
                "Y": self.Y if isinstance(self.Y, np.ndarray) else self.Y.value}
        return None if any(v is None for v in vals.values()) else vals


@functools.lru_cache(maxsize=16)
def _fixed_delta_problem(sys: SampledDataSystem):
    """Margin-maximising problem at a given ``s = delta**2``, built once (DPP).

    ``maximize t`` s.t. both reduced LMIs ``<= -t I``, ``P >= t I`` and the
    normalisation ``Y <= I``: always feasible and bounded (``t <= 1``), and
    strictly feasible LMIs exist iff ``t* > 0``.
    """
    f = factor(sys)
    v = _Variables(f, y_fixed=False)
    s = cp.Parameter(nonneg=True, name="s")
    t = cp.Variable(name="t")
    M1, M2 = _reduced_lmis(f, s, v.P, v.Y, v.P2, v.P3)
    cons = [neg_def(M1, t), neg_def(M2, t), pos_def(v.P, t), v.Y << np.eye(f.r)]
    return cp.Problem(cp.Maximize(t), cons), s, t, v, f


#: LMI margin of the supremum SDP, above each solver's accuracy so that its
#: matrices survive the numpy re-check (with ``Y = 1`` and unit-norm ``Bt``).
_SUPREMUM_MARGIN = {"CLARABEL": 1e-7, "SCS": 1e-5}
_SUPREMUM_SCS_ITERS = 5000


def _supremum_problem(f: Factored, s_cap: float, solver: str):
    """``maximize s`` with ``Y = 1`` fixed (rank-1 ``A1`` only): one SDP."""
    v = _Variables(f, y_fixed=True)
    s = cp.Variable(name="s")
    eps = _SUPREMUM_MARGIN[solver]
    M1, M2 = _reduced_lmis(f, s, v.P, v.Y, v.P2, v.P3)
    cons = [neg_def(M1, eps), neg_def(M2, eps), pos_def(v.P, eps), s <= s_cap]
    return cp.Problem(cp.Maximize(s), cons), s, v


def _paper_certificate(
    f: Factored, delta: float, red: dict, stats: SolverStats | None, margin: float
) -> Certificate:
    """Map reduced matrices to the paper's form at `delta` and re-check them."""
    P, Y, P2, P3 = red["P"], red["Y"], red["P2"], red["P3"]
    M1r, M2r = _reduced_lmis(f, delta**2, P, Y, P2, P3)
    t_red = definiteness_margin([M1r, M2r], [P])
    if not t_red > 0:
        return Certificate(Status.NOT_VERIFIED, delta, t_red, {}, stats)
    # U must be positive definite; eps I costs M1 at most delta * eps.
    n = f.n
    U = delta * (f.Kt.T @ Y @ f.Kt) + (t_red / (2 * delta)) * np.eye(n)
    scale = max(np.linalg.norm(P, 2), np.linalg.norm(P2, 2), np.linalg.norm(P3, 2), delta * np.linalg.norm(U, 2))
    P, U, P2, P3 = P / scale, U / scale, P2 / scale, P3 / scale
    M1, M2 = fridman_lmis(f.A, f.A1, delta, P, U, P2, P3)
    got = definiteness_margin([M1, M2], [P, delta * U])
    status = Status.CERTIFIED if got >= margin else Status.NOT_VERIFIED
    return Certificate(status, delta, got, {"P": P, "U": U, "P2": P2, "P3": P3}, stats)


def _delta_free_margin(f: Factored, red: dict) -> float:
    """Margin of the parts that do not depend on delta: reduced M2 and P."""
    _, M2 = _reduced_lmis(f, 0.0, red["P"], red["Y"], red["P2"], red["P3"])
    return definiteness_margin([M2], [red["P"]])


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
        (not the paper's unsound direct extension): the sawtooth form
        (matrices ``P, U, R, P2, P3``; it also covers every constant delay
        below Sigma) or, when that fails, the interval-delay form (``P, S0,
        S1, R0, R1, S12, P2, P3``; delays in ``[Sigma, delta + Sigma]``).
        :func:`sampledata.lmi.delay.delay_lmis` rebuilds either LMI set.

    Returns
    -------
    Certificate
        Never raises for infeasible or failed solves: its ``status`` says why
        nothing was certified. ``certified`` is True only after the LMIs hold
        for the returned matrices in numpy.
    """
    delta, margin = as_positive(delta, "delta"), as_positive(margin, "margin")
    sigma = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    if continuous_abscissa(sys) >= 0:
        return Certificate(Status.UNSTABLE_LOOP, delta)
    name = choose_solver(solver, sys.nstates)
    if sigma > 0:
        return _delayed(sys, delta, sigma, name, margin)
    return _solve_fixed(sys, delta, name, margin)


def _delayed(sys: SampledDataSystem, delta: float, sigma: float, solver: str, margin: float,
             forms: tuple[str, ...] = DELAY_FORMS) -> Certificate:
    """The first certified of the delay forms, else the last attempt."""
    for form in forms:
        cert = delay_certificate(sys, delta, sigma, solver, margin, form)
        if cert.certified:
            break
    return cert


def _solve_fixed(sys: SampledDataSystem, delta: float, solver: str, margin: float) -> Certificate:
    problem, s, t, v, f = _fixed_delta_problem(sys)
    s.value = delta**2
    failure, stats, t_opt = solve_for_margin(problem, t, solver)
    if failure is not None:
        return Certificate(failure, delta, t_opt, stats=stats)
    return _paper_certificate(f, delta, v.values(), stats, margin)


def lk_hold_limit(
    sys: SampledDataSystem,
    resolution: float = 0.01,
    *,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    upper: float | None = None,
    h_max: float = 100.0,
    reaction_delay: float = 0.0,
) -> LKHoldLimit:
    """Largest hold length certified by Prop. 2 on the grid ``k * resolution``.

    Parameters
    ----------
    sys : SampledDataSystem
    resolution : float, optional
        Grid spacing of the answer (the paper uses 0.01 s).
    solver : {"auto", "CLARABEL", "SCS"}, optional
    margin : float, optional
        Verified margin, as in :func:`lk_certificate`.
    upper : float, optional
        Upper bracket; by default the exact periodic hold limit, which no
        certificate for aperiodic holds can exceed (``h_max`` if infinite).
    h_max : float, optional
        Scan range of the exact periodic limit.
    reaction_delay : float, optional
        Sigma >= 0; see :func:`lk_certificate`. The grid is then bisected with
        the delay certificate, below the exact periodic limit with that delay.

    Returns
    -------
    LKHoldLimit
        ``delta`` with the certificate at it and every probe.

    Notes
    -----
    For rank-1 ``A1`` (one input) the supremum of certifiable delta is one
    SDP (see the module notes); its matrices are re-checked on the grid, and
    fixed-delta solves move the answer up while the solver's supremum allows.
    Otherwise the grid is bisected with fixed-delta solves, each certified
    solve's matrices re-checked upward to skip grid points.
    """
    start = time.perf_counter()
    resolution = as_positive(resolution, "resolution")
    margin = as_positive(margin, "margin")
    name = choose_solver(solver, sys.nstates)
    sigma = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    if upper is None:
        exact = periodic_hold_limit(sys, h_max=h_max, reaction_delay=sigma)
        upper = h_max if math.isinf(exact) else exact
    upper = as_positive(upper, "upper", allow_zero=True)
    probes: list[Probe] = []
    if continuous_abscissa(sys) >= 0 or upper == 0.0:
        cert = Certificate(Status.UNSTABLE_LOOP, 0.0)
        return LKHoldLimit(0.0, cert, (), resolution, upper, wall_time=time.perf_counter() - start)
    j_max = int(math.floor(upper / resolution * (1 + 1e-12)))
    if j_max < 1:
        raise InvalidValueError(f"resolution={resolution} exceeds the upper bracket {upper:.6g}")
    search = _Search(sys, resolution, name, margin, probes, sigma)
    supremum, best = search.from_supremum(upper) if search.f.r == 1 and sigma == 0 else (math.nan, None)
    if sigma > 0:
        best = search.delayed(j_max)
    elif math.isnan(supremum):
        best = search.bisect(0, j_max + 1)
    elif best is not None:
        best = search.climb(best, supremum)
    if best is None:
        best = Certificate(Status.NOT_FEASIBLE, 0.0)
    return LKHoldLimit(best.delta, best, tuple(probes), resolution, upper, supremum, time.perf_counter() - start)


class _Search:
    """Grid search state: every solve and re-check is appended to `probes`."""

    def __init__(self, sys, resolution, solver, margin, probes, sigma=0.0):
        self.sys, self.res, self.solver, self.margin, self.probes = sys, resolution, solver, margin, probes
        self.sigma, self.forms = sigma, DELAY_FORMS
        self.f = factor(sys)

    def _record(self, cert: Certificate, kind: str) -> Certificate:
        self.probes.append(Probe(cert.delta, kind, cert.status, cert.margin, cert.stats))
        return cert

    def solve(self, j: int) -> tuple[Certificate, dict | None]:
        delta = round(j * self.res, 12)
        if self.sigma > 0:
            cert = _delayed(self.sys, delta, self.sigma, self.solver, self.margin, self.forms)
            return self._record(cert, "solve"), None
        v = _fixed_delta_problem(self.sys)[3]
        cert = _solve_fixed(self.sys, delta, self.solver, self.margin)
        self._record(cert, "solve")
        return cert, (v.values() if cert.certified else None)

    def recheck(self, j: int, red: dict, stats) -> Certificate:
        return self._record(_paper_certificate(self.f, round(j * self.res, 12), red, stats, self.margin), "recheck")

    def extend(self, j: int, cert: Certificate, red: dict, j_hi: int) -> tuple[int, Certificate]:
        """Largest grid point in ``[j, j_hi]`` where `red` still verifies."""
        lo, hi = j, j_hi + 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            c = self.recheck(mid, red, cert.stats)
            if c.certified:
                lo, cert = mid, c
            else:
                hi = mid
        return lo, cert

    def bisect(self, lo: int, hi: int) -> Certificate | None:
        """Largest certified grid index in ``(lo, hi)`` by fixed-delta solves."""
        best = None
        while hi - lo > 1:
            mid = (lo + hi) // 2
            cert, red = self.solve(mid)
            if cert.certified and red is None:
                lo, best = mid, cert
            elif cert.certified:
                lo, best = self.extend(mid, cert, red, hi - 1)
            else:
                hi = mid
        return best

    def delayed(self, j_max: int) -> Certificate | None:
        """Bisect with the sawtooth form, then let the interval form try above it."""
        best = None
        for form in DELAY_FORMS:
            self.forms = (form,)
            lo = 0 if best is None else int(round(best.delta / self.res))
            if lo >= j_max:
                break
            if lo > 0:
                cert, _ = self.solve(lo + 1)
                if not cert.certified:
                    continue
                best, lo = cert, lo + 1
            best = self.bisect(lo, j_max + 1) or best
        self.forms = DELAY_FORMS
        return best

    def from_supremum(self, upper: float) -> tuple[float, Certificate | None]:
        """Solve the supremum SDP, then certify on the grid just below it."""
        problem, s, v = _supremum_problem(self.f, upper**2, self.solver)
        # The default ring needs about 2,000 SCS iterations here; a supremum
        # that needs far more (small gains, long holds) is left to bisection.
        cap = {"max_iters": _SUPREMUM_SCS_ITERS} if self.solver == "SCS" else {}
        failure, stats = solve(problem, self.solver, **cap)
        if failure is not None or s.value is None:
            self.probes.append(Probe(math.nan, "supremum", failure or Status.SOLVER_FAILED, stats=stats))
            return math.nan, None
        sup = math.sqrt(max(float(s.value), 0.0))
        self.probes.append(Probe(sup, "supremum", Status.NOT_VERIFIED, stats=stats))
        j_hi = int(math.floor(sup / self.res * (1 + 1e-12)))
        red = v.values()
        if j_hi < 1 or red is None:
            return sup, None
        if _delta_free_margin(self.f, red) > 0:
            j, cert = self.extend(0, Certificate(Status.NOT_VERIFIED, 0.0, stats=stats), red, j_hi)
            if j > 0:
                return sup, cert
        # The solver's matrices sit on the boundary; a margin-maximising solve
        # just below the supremum gives central ones.
        for j in (j_hi, j_hi - 1):
            if j >= 1:
                cert, _ = self.solve(j)
                if cert.certified:
                    return sup, cert
        return sup, self.bisect(0, j_hi - 1) if j_hi > 2 else None

    def climb(self, best: Certificate, supremum: float) -> Certificate:
        """Try fixed-delta solves above `best` while the supremum allows them."""
        j = int(round(best.delta / self.res))
        while (j + 1) * self.res <= supremum:
            cert, red = self.solve(j + 1)
            if not cert.certified:
                break
            j, best = j + 1, cert
        return best
