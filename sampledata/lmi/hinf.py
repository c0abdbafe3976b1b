"""Prop. 4 of Li, Dong, Wu: H-infinity Lyapunov-Krasovskii LMIs under magnitude error.

For ``x' = A x + A1 x(t_k) + Bd d(t)`` the LMIs (paper Eq. 15)::

    [[Phi11 + I, X, P2^T Bd], [*, -P3 - P3^T + delta U, P3^T Bd], [*, *, -gamma^2 I]] < 0
    [[Phi11 + I, X, -delta P2^T A1, P2^T Bd], [*, -P3 - P3^T, -delta P3^T A1, P3^T Bd],
     [*, *, -delta U, 0], [*, *, 0, -gamma^2 I]] < 0

certify, for every hold up to delta, stability and the L2 gain
``||x||_2 <= gamma ||d||_2``. The rank reduction of ``U`` and the
substitution ``Y = u / delta`` of :mod:`sampledata.lmi.krasovskii` apply
unchanged (the integral state still enters only through ``A1``); ``gamma^2``
enters linearly, so the smallest gamma at a delta is one SDP. The ``+ I``
fixes the scale, so margins here are absolute; they are those of the loop in
its own time unit (:func:`sampledata.scaling.normalise` without balancing: the
gain from ``d`` to ``x`` is measured in the user's states, so only time is
rescaled, which leaves gamma unchanged).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..validation import as_matrix, as_positive
from ..errors import InvalidValueError
from ..exact import continuous_abscissa
from ..results import Certificate, Form, Probe, SolverStats, Status
from ..scaling import normalise
from ..system import SampledDataSystem
from ._factor import Factored, descriptor_blocks, factor
from .krasovskii import DEFAULT_MARGIN
from .limit import grid_bracket, grid_point, nothing_certifiable
from .solve import choose_solver, definiteness_margin, neg_def, pos_def, solve, solve_for_margin

__all__ = ["HinfCertificate", "HinfHoldLimit", "hinf_certificate", "hinf_min_gamma", "hinf_hold_limit", "hinf_lmis"]


@dataclass(frozen=True)
class HinfCertificate(Certificate):
    """A Prop. 4 certificate: `gamma` is the verified attenuation level (inf if none)."""

    gamma: float = math.inf


@dataclass(frozen=True)
class HinfHoldLimit:
    """Largest grid delta with a verified Prop. 4 certificate at level `gamma`."""

    delta: float
    gamma: float
    certificate: HinfCertificate
    probes: tuple[Probe, ...]
    resolution: float
    wall_time: float = math.nan


def hinf_lmis(A, A1, Bd, delta, gamma, P, U, P2, P3):
    """The two matrices of Prop. 4 in numpy; both must be negative definite."""
    n, nd = Bd.shape
    Phi, X, Z = descriptor_blocks(A + A1, P, P2, P3)
    Phi = Phi + np.eye(n)
    D1, D2 = P2.T @ Bd, P3.T @ Bd
    C1, C2 = -delta * P2.T @ A1, -delta * P3.T @ A1
    g = gamma**2 * np.eye(nd)
    M1 = np.block([[Phi, X, D1], [X.T, Z + delta * U, D2], [D1.T, D2.T, -g]])
    zero = np.zeros((n, nd))
    M2 = np.block([[Phi, X, C1, D1], [X.T, Z, C2, D2], [C1.T, C2.T, -delta * U, zero], [D1.T, D2.T, zero.T, -g]])
    return M1, M2


def _bd(sys: SampledDataSystem, Bd: ArrayLike | None) -> NDArray[np.float64]:
    n = sys.nstates
    return np.eye(n) if Bd is None else as_matrix(Bd, "Bd", rows=n, context="(nstates, nd)")


@functools.lru_cache(maxsize=16)
def _problems(sys: SampledDataSystem, Bd_key: bytes, nd: int):
    """Two problems on shared variables at a given ``s = delta**2`` (both DPP).

    ``minimum``: minimise ``gamma^2``; ``central``: at a fixed ``gamma^2``,
    maximise the margin ``t`` (always feasible, bounded by ``gamma^2``), whose
    matrices sit inside the LMIs and survive the numpy re-check.
    """
    f = factor(sys)
    Bd = np.frombuffer(Bd_key).reshape(f.n, nd)
    n, r = f.n, f.r
    P = cp.Variable((n, n), symmetric=True)
    P2, P3 = cp.Variable((n, n)), cp.Variable((n, n))
    Y = cp.Variable((r, r), symmetric=True)
    s = cp.Parameter(nonneg=True)

    def lmis(g):
        Phi, X, Z = descriptor_blocks(f.A + f.A1, P, P2, P3)
        Phi = Phi + np.eye(n)
        D1, D2 = P2.T @ Bd, P3.T @ Bd
        G1, G2 = P2.T @ f.Bt, P3.T @ f.Bt
        I_d = np.eye(nd)
        M1 = cp.bmat([[Phi, X, D1], [X.T, Z + s * (f.Kt.T @ Y @ f.Kt), D2], [D1.T, D2.T, -g * I_d]])
        M2 = cp.bmat([[Phi, X, G1, D1], [X.T, Z, G2, D2], [G1.T, G2.T, -Y, np.zeros((r, nd))],
                      [D1.T, D2.T, np.zeros((nd, r)), -g * I_d]])
        return M1, M2

    g = cp.Variable(nonneg=True)
    eps = 1e-7
    M1, M2 = lmis(g)
    minimum = cp.Problem(cp.Minimize(g), [neg_def(M1, eps), neg_def(M2, eps), P >> eps * np.eye(n),
                                          Y >> eps * np.eye(r)])
    g_fixed = cp.Parameter(nonneg=True)
    t = cp.Variable()
    N1, N2 = lmis(g_fixed)
    central = cp.Problem(cp.Maximize(t), [neg_def(N1, t), neg_def(N2, t), pos_def(P, t), pos_def(Y, t)])
    return minimum, central, s, g, g_fixed, t, (P, Y, P2, P3), f


def hinf_certificate(
    sys: SampledDataSystem,
    delta: float,
    gamma: float,
    Bd: ArrayLike | None = None,
    *,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
) -> HinfCertificate:
    """Prop. 4 certificate of stability and L2 gain ``<= gamma`` for every hold up to `delta`.

    Parameters
    ----------
    sys : SampledDataSystem
    delta : float
        Largest hold length, > 0.
    gamma : float
        Attenuation level, > 0.
    Bd : array_like, shape (nstates, nd), optional
        Disturbance input matrix (identity by default).
    solver : {"auto", "CLARABEL", "SCS"}, optional
    margin : float, optional
        Eigenvalue margin demanded by the numpy re-check, relative to
        ``max(1, largest matrix norm)``.

    Returns
    -------
    HinfCertificate
        Certified only when the paper's LMIs hold in numpy at `gamma`.
    """
    delta, gamma = as_positive(delta, "delta"), as_positive(gamma, "gamma")
    margin = as_positive(margin, "margin")
    Bdm = _bd(sys, Bd)
    if continuous_abscissa(sys) >= 0:
        return HinfCertificate(Status.UNSTABLE_LOOP, delta, form=Form.HINF)
    norm = normalise(sys, balance=False, per_unit=1.0)
    Bdn = Bdm / norm.c
    minimum, central, s, g, g_fixed, t, (P, Y, P2, P3), f = _problems(norm.system, _key(Bdn), Bdn.shape[1])
    s.value, g_fixed.value = norm.time(delta) ** 2, gamma**2
    failure, stats, t_opt = solve_for_margin(central, t, choose_solver(solver, sys.nstates))
    if failure is not None:
        return HinfCertificate(failure, delta, t_opt, stats=stats, form=Form.HINF)
    red = {"P": P.value, "Y": Y.value, "P2": P2.value, "P3": P3.value}
    return norm.restore(_verified(f, Bdn, norm.time(delta), gamma, red, t_opt, stats, margin), delta)


def hinf_min_gamma(
    sys: SampledDataSystem,
    delta: float,
    Bd: ArrayLike | None = None,
    *,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    slack: float = 1.01,
) -> HinfCertificate:
    """Smallest attenuation level of Prop. 4 at hold length `delta`, verified.

    ``gamma^2`` enters linearly, so its minimum is one SDP; the certificate is
    then taken at ``slack`` times that minimum (a margin-maximising solve), so
    that its matrices pass the numpy re-check.

    Returns
    -------
    HinfCertificate
        ``gamma`` is the verified level (``slack`` times the solver's minimum).
    """
    delta = as_positive(delta, "delta")
    slack = as_positive(slack, "slack")
    if slack <= 1:
        raise InvalidValueError(f"slack must be > 1; got {slack}")
    Bdm = _bd(sys, Bd)
    if continuous_abscissa(sys) >= 0:
        return HinfCertificate(Status.UNSTABLE_LOOP, delta, form=Form.HINF)
    norm = normalise(sys, balance=False, per_unit=1.0)
    Bdn = Bdm / norm.c
    minimum, central, s, g, *_ = _problems(norm.system, _key(Bdn), Bdn.shape[1])
    s.value = norm.time(delta) ** 2
    failure, stats = solve(minimum, choose_solver(solver, sys.nstates))
    if failure is not None:
        return HinfCertificate(failure, delta, stats=stats, form=Form.HINF)
    return hinf_certificate(sys, delta, slack * math.sqrt(max(float(g.value), 0.0)), Bdm, solver=solver, margin=margin)


def _key(Bd: NDArray[np.float64]) -> bytes:
    return np.ascontiguousarray(Bd, dtype=float).tobytes()


def _verified(f: Factored, Bd, delta, gamma, red, t_red, stats: SolverStats, margin) -> HinfCertificate:
    """Paper-form matrices (``U = delta Kt^T Y Kt + eps I``) re-checked at `gamma`.

    ``eps`` spends half the solver's margin `t_red`; it only shapes the
    candidate, the numpy check alone decides.
    """
    P, Y, P2, P3 = red["P"], red["Y"], red["P2"], red["P3"]
    n = f.n
    U = delta * (f.Kt.T @ Y @ f.Kt) + t_red / (2 * delta) * np.eye(n)
    mats = {"P": P, "U": U, "P2": P2, "P3": P3}
    scale = max(1.0, *(np.linalg.norm(m, 2) for m in mats.values()))
    M1, M2 = hinf_lmis(f.A, f.A1, Bd, delta, gamma, P, U, P2, P3)
    got = definiteness_margin([M1, M2], [P, U]) / scale
    status = Status.CERTIFIED if got >= margin else Status.NOT_VERIFIED
    return HinfCertificate(status, delta, got, mats, stats, form=Form.HINF,
                           gamma=gamma if status is Status.CERTIFIED else math.inf)


def hinf_hold_limit(
    sys: SampledDataSystem,
    gamma: float,
    Bd: ArrayLike | None = None,
    resolution: float | None = None,
    *,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    upper: float | None = None,
    h_max: float | None = None,
) -> HinfHoldLimit:
    """Largest grid delta at which Prop. 4 verifies attenuation level `gamma`.

    Parameters
    ----------
    sys : SampledDataSystem
    gamma : float
        Attenuation level, > 0.
    Bd : array_like, shape (nstates, nd), optional
        Disturbance input matrix (identity by default).
    resolution : float, optional
        Grid spacing; by default as in :func:`lk_hold_limit`.
    solver : {"auto", "CLARABEL", "SCS"}, optional
    margin : float, optional
        As in :func:`hinf_certificate`.
    upper : float, optional
        Upper bracket; by default the exact periodic limit.
    h_max : float, optional
        Scan range of the exact periodic limit.

    Returns
    -------
    HinfHoldLimit
        Bisects the grid below the bracket with :func:`hinf_certificate`; an
        empty bracket gives a certificate whose status says why
        (``UNSTABLE_LOOP`` or ``NO_STABLE_HOLD``), as for :func:`lk_hold_limit`.
    """
    start = time.perf_counter()
    gamma = as_positive(gamma, "gamma")
    Bdm = _bd(sys, Bd)
    upper, resolution, j_max = grid_bracket(sys, resolution, upper, h_max)
    probes: list[Probe] = []
    if j_max == 0:
        base = nothing_certifiable(sys, Form.HINF)
        best = HinfCertificate(base.status, 0.0, form=Form.HINF)
        return HinfHoldLimit(0.0, gamma, best, (), resolution, time.perf_counter() - start)
    lo, hi = 0, j_max + 1
    best = HinfCertificate(Status.NOT_FEASIBLE, 0.0, form=Form.HINF)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        cert = hinf_certificate(sys, grid_point(mid, resolution), gamma, Bdm, solver=solver, margin=margin)
        probes.append(Probe(cert.delta, "solve", cert.status, cert.margin, cert.stats))
        if cert.certified:
            lo, best = mid, cert
        else:
            hi = mid
    return HinfHoldLimit(best.delta, gamma, best, tuple(probes), resolution, time.perf_counter() - start)
