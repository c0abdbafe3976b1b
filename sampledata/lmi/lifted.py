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

(``lambda_max`` of an affine family is convex, so its ends bound it), with
``M2`` from ``||e^{A t}|| <= e^{mu t}`` (``mu`` the logarithmic 2-norm of
``A``, clipped at 0). Intervals where the bound is not below ``-margin`` are
halved; a point with ``F(h)`` not negative definite is added to the SDP grid
and the SDP solved again. Whatever cannot be verified within the budget is
not certified. ``G`` and ``G'`` come from one exponential of a 3n x 3n block
matrix, accurate down to ``h = 0``.

This is the discrete-time approach to aperiodic sampling (e.g. Fujioka 2009,
Automatica 45(3)) with the continuum of hold lengths covered rigorously. It
is far tighter than Prop. 2 (classic example 1.72 s against 1.61 s, periodic
limit 1.7294 s) but each SDP has a dense n x n LMI per grid point: seconds for
15 states, minutes for 39.
"""

from __future__ import annotations

import math
import time

import cvxpy as cp
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .._validation import as_positive
from ..errors import InvalidValueError
from ..exact import continuous_abscissa
from ..results import Certificate, CertifiedHoldLimit, Probe, Status
from ..system import SampledDataSystem
from .limit import grid_bracket
from .solve import choose_solver, definiteness_margin, neg_def, pos_def, solve_for_margin

__all__ = ["lifted_certificate", "lifted_hold_limit", "lifted_lmi"]

#: Default verified margin, for ``P`` scaled to unit norm.
DEFAULT_MARGIN = 1e-9


def _G(A: NDArray[np.float64], h: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``G(h) = int_0^1 e^{A h u} du`` and ``G'(h) = A int_0^1 u e^{A h u} du``."""
    n = A.shape[0]
    I, Z = np.eye(n), np.zeros((n, n))
    E = scipy.linalg.expm(np.block([[A * h, I, Z], [Z, Z, I], [Z, Z, Z]]))
    G, H = E[:n, n:2 * n], E[:n, 2 * n:]  # H = int_0^1 (1 - u) e^{A h u} du
    return G, A @ (G - H)


def lifted_lmi(A, A1, h: float, P):
    """``F(h)`` (numpy, or cvxpy in `P`); negative definite on ``[0, Delta]`` certifies Delta."""
    G, _ = _G(np.asarray(A, dtype=float), h)
    return _F(A + A1, G, P, h)


def _F(Acl, G, P, h):
    X = P @ (G @ Acl)
    return X + X.T + h * ((G @ Acl).T @ P @ (G @ Acl))


def _dF(Acl, G, G1, P, h):
    X = P @ (G1 @ Acl)
    Y = (G1 @ Acl).T @ P @ (G @ Acl)
    return X + X.T + (G @ Acl).T @ P @ (G @ Acl) + h * (Y + Y.T)


def _lmax(X: NDArray[np.float64]) -> float:
    return -definiteness_margin([X])


class _Verifier:
    """The rigorous interval check of the module notes, with every evaluation cached."""

    def __init__(self, sys: SampledDataSystem, P: NDArray[np.float64], budget: int, gs: dict | None = None):
        self.A, self.Acl = sys.A, sys.closed_loop_matrix
        self.P = P / np.linalg.norm(P, 2)
        self.budget = budget
        self.nA = np.linalg.norm(self.A, 2)
        self.c = np.linalg.norm(self.Acl, 2)
        self.mu = max(0.0, float(np.linalg.eigvalsh((self.A + self.A.T) / 2)[-1]))
        self.gs = {} if gs is None else gs  # h -> (G, G'), shared with the SDP rounds
        self.cache: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def at(self, h: float):
        if h not in self.cache:
            G, G1 = _cached_G(self.gs, self.A, h)
            self.cache[h] = (_F(self.Acl, G, self.P, h), _dF(self.Acl, G, G1, self.P, h))
        return self.cache[h]

    def second_derivative_bound(self, b: float) -> float:
        """``sup ||F''||`` on ``[0, b]`` for ``||P|| = 1``."""
        E = math.exp(self.mu * b)
        g0, g1, g2 = E, self.nA * E / 2, self.nA**2 * E / 3
        c = self.c
        return 2 * c * g2 + 4 * c * c * g0 * g1 + b * c * c * (2 * g0 * g2 + 2 * g1 * g1)

    def bound(self, a: float, b: float) -> float:
        """An upper bound of ``lambda_max(F(h))`` on ``[a, b]``."""
        Fa, dFa = self.at(a)
        d = b - a
        return max(_lmax(Fa), _lmax(Fa + d * dFa)) + d * d * self.second_derivative_bound(b) / 2

    def run(self, delta: float, margin: float) -> tuple[float, float | None]:
        """``(verified margin, None)``, or ``(-inf, h)`` with ``h`` a failing hold (None: budget spent)."""
        worst = float(np.linalg.eigvalsh(self.P)[0])
        stack = [(0.0, delta)]
        while stack:
            a, b = stack.pop()
            ub = self.bound(a, b)
            if ub <= -margin:
                worst = min(worst, -ub)
                continue
            for h in (a, b):
                if _lmax(self.at(h)[0]) > -margin:
                    return -math.inf, h
            if len(self.cache) >= self.budget:
                return -math.inf, None
            m = (a + b) / 2
            stack += [(a, m), (m, b)]
        return worst, None


def _cached_G(gs: dict, A, h: float):
    if h not in gs:
        gs[h] = _G(A, h)
    return gs[h]


def _sdp(sys: SampledDataSystem, grid: list[float], solver: str, gs: dict):
    n = sys.nstates
    P = cp.Variable((n, n), symmetric=True, name="P")
    t = cp.Variable(name="t")
    Acl = sys.closed_loop_matrix
    cons = [pos_def(P, t), P << np.eye(n)]
    cons += [neg_def(_F(Acl, _cached_G(gs, sys.A, h)[0], P, h), t) for h in grid]
    problem = cp.Problem(cp.Maximize(t), cons)
    failure, stats, t_opt = solve_for_margin(problem, t, solver)
    return failure, stats, t_opt, P.value


def lifted_certificate(
    sys: SampledDataSystem,
    delta: float,
    *,
    grid: int = 10,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    rounds: int = 4,
    budget: int = 4000,
) -> Certificate:
    """Certificate that every sampling pattern with holds in ``(0, delta]`` is stable.

    Parameters
    ----------
    sys : SampledDataSystem
    delta : float
        Longest hold, > 0.
    grid : int, optional
        Hold lengths in the first SDP (equally spaced on ``[0, delta]``).
    solver : {"auto", "CLARABEL", "SCS"}, optional
    margin : float, optional
        Verified margin: ``F(h) <= -margin I`` on all of ``[0, delta]`` and
        ``P >= margin I``, for ``P`` scaled to unit norm.
    rounds : int, optional
        SDP solves at most (each adds the hold lengths where the last ``P`` failed).
    budget : int, optional
        Matrix exponentials the interval check may spend per round.

    Returns
    -------
    Certificate
        ``matrices`` holds ``P`` (unit norm) and ``grid`` (the SDP's hold
        lengths). ``certified`` only when the whole interval verified.
    """
    delta = as_positive(delta, "delta")
    margin = as_positive(margin, "margin")
    for name, value, least in (("grid", grid, 2), ("rounds", rounds, 1), ("budget", budget, 2)):
        if not isinstance(value, (int, np.integer)) or value < least:
            raise InvalidValueError(f"{name} must be an integer >= {least}; got {value!r}")
    if continuous_abscissa(sys) >= 0:
        return Certificate(Status.UNSTABLE_LOOP, delta)
    name = choose_solver(solver, sys.nstates)
    hs = [float(h) for h in np.linspace(0.0, delta, grid)]
    cert = Certificate(Status.NOT_VERIFIED, delta)
    gs: dict = {}
    for _ in range(rounds):
        failure, stats, t_opt, P = _sdp(sys, hs, name, gs)
        if failure is not None:
            return Certificate(failure, delta, t_opt, stats=stats)
        verifier = _Verifier(sys, P, budget, gs)
        got, bad = verifier.run(delta, margin)
        mats = {"P": verifier.P, "grid": np.array(hs)}
        if got >= margin:  # includes lambda_min(P)
            return Certificate(Status.CERTIFIED, delta, got, mats, stats)
        cert = Certificate(Status.NOT_VERIFIED, delta, got, mats, stats)
        if bad is None or bad in hs:
            break
        hs = sorted(hs + [bad])
    return cert


def lifted_hold_limit(
    sys: SampledDataSystem,
    resolution: float = 0.01,
    *,
    lower: float = 0.0,
    upper: float | None = None,
    h_max: float = 100.0,
    **options,
) -> CertifiedHoldLimit:
    """Largest ``delta`` on the grid ``k * resolution`` with a verified lifted certificate.

    Parameters
    ----------
    sys : SampledDataSystem
    resolution : float, optional
    lower : float, optional
        A hold length believed certifiable (e.g. the Prop. 2 limit): the
        search starts there and bisects below it only if it fails.
    upper : float, optional
        Upper bracket; by default the exact periodic limit, which no
        certificate for aperiodic holds can exceed.
    h_max : float, optional
        Scan range of the exact periodic limit.
    **options
        Passed to :func:`lifted_certificate`.
    """
    start = time.perf_counter()
    resolution = as_positive(resolution, "resolution")
    lower = as_positive(lower, "lower", allow_zero=True)
    upper, j_max = grid_bracket(sys, resolution, upper, h_max)
    if j_max == 0:
        return CertifiedHoldLimit(0.0, Certificate(Status.UNSTABLE_LOOP, 0.0), (), resolution, upper,
                                  wall_time=time.perf_counter() - start)
    probes: list[Probe] = []

    def probe(j: int) -> Certificate:
        cert = lifted_certificate(sys, round(j * resolution, 12), **options)
        probes.append(Probe(cert.delta, "solve", cert.status, cert.margin, cert.stats))
        return cert

    lo, hi, best = 0, j_max + 1, None
    j0 = min(int(math.floor(lower / resolution + 1e-9)), j_max)
    if j0 >= 1:
        cert = probe(j0)
        lo, hi, best = (j0, hi, cert) if cert.certified else (0, j0, None)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        cert = probe(mid)
        if cert.certified:
            lo, best = mid, cert
        else:
            hi = mid
    best = best or Certificate(Status.NOT_FEASIBLE, 0.0)
    return CertifiedHoldLimit(best.delta, best, tuple(probes), resolution, upper, wall_time=time.perf_counter() - start)
