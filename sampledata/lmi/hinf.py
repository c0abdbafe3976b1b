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

import dataclasses
import functools
import math
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..validation import as_matrix, as_positive
from ..errors import InvalidValueError
from ..digital import require_static
from ..exact import continuous_abscissa
from ..results import Certificate, CertifiedHoldLimit, Form, SolverStats, Status
from ..scaling import Normalisation, normalise
from ..search import GridSearch, Progress, grid_bracket, nothing_certifiable
from ..system import SampledDataSystem
from ._factor import Factored, bmat, descriptor_blocks, factor
from .solve import DEFAULT_MARGIN, HINF_EPS, choose_solver, neg_def, pos_def, solve, solve_for_margin, verify
from .._blas import one_blas_thread

__all__ = ["HinfCertificate", "HinfHoldLimit", "hinf_certificate", "hinf_min_gamma", "hinf_hold_limit", "hinf_lmis"]


@dataclass(frozen=True, repr=False)
class HinfCertificate(Certificate):
    """A Prop. 4 certificate: `gamma` is the verified attenuation level (inf if none).

    Attributes
    ----------
    gamma : float
        The verified attenuation level, inf when nothing is certified.
    disturbance : ndarray, shape (nstates, nd), or None
        The disturbance input ``Bd`` the level is for, in the user's
        coordinates (None when nothing is certified).
    """

    gamma: float = math.inf
    disturbance: NDArray[np.float64] | None = None

    def summary(self) -> str:
        """The certificate's summary with its attenuation level.

        Returns
        -------
        str
        """
        return super().summary() + f"\n  attenuation level gamma = {self.gamma:.4g}"


@dataclass(frozen=True, repr=False)
class HinfHoldLimit(CertifiedHoldLimit):
    """Largest grid delta with a verified Prop. 4 certificate at level `gamma`: a
    :class:`CertifiedHoldLimit` with the level."""

    gamma: float = math.nan

    def summary(self) -> str:
        """The limit's summary with the level it certifies.

        Returns
        -------
        str
        """
        return super().summary() + f"\n  at attenuation level gamma = {self.gamma:.4g}"


@one_blas_thread
def hinf_lmis(A, A1, Bd, delta, gamma, P, U, P2, P3):
    """The two matrices of Prop. 4 in numpy.

    Parameters
    ----------
    A, A1 : ndarray, shape (n, n)
        The loop.
    Bd : ndarray, shape (n, nd)
        Disturbance input matrix.
    delta, gamma : float
        Longest hold and attenuation level.
    P, U, P2, P3 : ndarray, shape (n, n)
        A certificate's matrices.

    Returns
    -------
    M1, M2 : ndarray
        Both must be negative definite.
    """
    n, nd = Bd.shape
    return _lmis(A + A1, Bd, P, P2, P3, delta * U, -delta * A1, delta * U, gamma**2, np.zeros((n, nd)))


def _lmis(Acl, Bd, P, P2, P3, corner, C, W, g, zero):
    """Prop. 4's two matrices: `corner` is ``delta U`` (or its reduced form), `C` the
    integral state's input (``-delta A1``, or ``Bt``), `W` its weight; numpy or cvxpy."""
    n, nd = Bd.shape
    Phi, X, Z = descriptor_blocks(Acl, P, P2, P3)
    Phi = Phi + np.eye(n)
    D1, D2 = P2.T @ Bd, P3.T @ Bd
    C1, C2 = P2.T @ C, P3.T @ C
    G = g * np.eye(nd)
    M1 = bmat([[Phi, X, D1], [X.T, Z + corner, D2], [D1.T, D2.T, -G]])
    M2 = bmat([[Phi, X, C1, D1], [X.T, Z, C2, D2], [C1.T, C2.T, -W, zero], [D1.T, D2.T, zero.T, -G]])
    return M1, M2


def _bd(sys: SampledDataSystem, Bd: ArrayLike | None) -> NDArray[np.float64]:
    # By default the plant's disturbance inputs (SampledDataSystem(..., inputs=...)), else every state.
    n = sys.nstates
    if Bd is None:
        Bw = getattr(sys, "Bw", None)  # a DigitalLoop has none: its refusal comes after
        return np.eye(n) if Bw is None else Bw
    return as_matrix(Bd, "Bd", rows=n, context="(nstates, nd)")


@dataclass(frozen=True)
class _Problems:
    """Prop. 4's two problems on shared variables at ``s = delta**2`` (both DPP).

    ``minimum`` minimises ``g = gamma^2``; ``central``, at a fixed ``g_fixed``,
    maximises the margin ``t`` (always feasible, bounded by ``gamma^2``), whose
    matrices sit inside the LMIs and survive the numpy re-check.
    """

    minimum: cp.Problem
    central: cp.Problem
    s: cp.Parameter
    g: cp.Variable
    g_fixed: cp.Parameter
    t: cp.Variable
    variables: dict[str, cp.Variable]
    factored: Factored


@functools.lru_cache(maxsize=16)
def _problems(sys: SampledDataSystem, Bd_key: bytes, nd: int) -> _Problems:
    f = factor(sys)
    Bd = np.frombuffer(Bd_key).reshape(f.n, nd)
    n, r = f.n, f.r
    v = {"P": cp.Variable((n, n), symmetric=True), "P2": cp.Variable((n, n)), "P3": cp.Variable((n, n)),
         "Y": cp.Variable((r, r), symmetric=True)}
    s = cp.Parameter(nonneg=True)

    def lmis(g):
        return _lmis(f.A + f.A1, Bd, v["P"], v["P2"], v["P3"], s * (f.Kt.T @ v["Y"] @ f.Kt), f.Bt, v["Y"], g,
                     np.zeros((r, nd)))

    g = cp.Variable(nonneg=True)
    eps = HINF_EPS
    M1, M2 = lmis(g)
    minimum = cp.Problem(cp.Minimize(g), [neg_def(M1, eps), neg_def(M2, eps), pos_def(v["P"], eps),
                                          pos_def(v["Y"], eps)])
    g_fixed = cp.Parameter(nonneg=True)
    t = cp.Variable()
    N1, N2 = lmis(g_fixed)
    central = cp.Problem(cp.Maximize(t), [neg_def(N1, t), neg_def(N2, t), pos_def(v["P"], t), pos_def(v["Y"], t)])
    return _Problems(minimum, central, s, g, g_fixed, t, v, f)


@one_blas_thread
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
        Disturbance input matrix: by default the plant's disturbance inputs
        ``sys.Bw`` (the inputs not named in ``inputs``), else the identity.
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
        return HinfCertificate(Status.UNSTABLE_LOOP, delta, form=HINF)
    norm, Bdn, pr = _normalised(sys, Bdm, delta)
    pr.g_fixed.value = gamma**2
    failure, stats, t_opt = solve_for_margin(pr.central, pr.t, choose_solver(solver, sys.nstates))
    if failure is not None:
        return HinfCertificate(failure, delta, t_opt, stats=stats, form=HINF)
    red = {k: var.value for k, var in pr.variables.items()}
    cert = norm.restore(_verified(pr.factored, Bdn, norm.time(delta), gamma, red, t_opt, stats, margin), delta)
    return dataclasses.replace(cert, disturbance=Bdm) if cert.certified else cert


@one_blas_thread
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

    Parameters
    ----------
    sys : SampledDataSystem
    delta : float
        Largest hold length, > 0.
    Bd : array_like, shape (nstates, nd), optional
        Disturbance input matrix: by default the plant's disturbance inputs
        ``sys.Bw`` (the inputs not named in ``inputs``), else the identity.
    solver : {"auto", "CLARABEL", "SCS"}, optional
    margin : float, optional
        As in :func:`hinf_certificate`.
    slack : float, optional
        Factor > 1 on the solver's minimum at which the level is certified.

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
        return HinfCertificate(Status.UNSTABLE_LOOP, delta, form=HINF)
    _, _, pr = _normalised(sys, Bdm, delta)
    failure, stats = solve(pr.minimum, choose_solver(solver, sys.nstates))
    if failure is not None:
        return HinfCertificate(failure, delta, stats=stats, form=HINF)
    gamma = slack * math.sqrt(max(float(pr.g.value), 0.0))
    return hinf_certificate(sys, delta, gamma, Bdm, solver=solver, margin=margin)


def _normalised(sys: SampledDataSystem, Bd: NDArray[np.float64], delta: float):
    """``(normalisation, Bd, problems)`` of the time-normalised loop with ``s`` set for `delta`."""
    norm = normalise(sys, balance=False, per_unit=1.0)
    Bdn = Bd / norm.c
    pr = _problems(norm.system, _key(Bdn), Bdn.shape[1])
    pr.s.value = norm.time(delta) ** 2
    return norm, Bdn, pr


def _key(Bd: NDArray[np.float64]) -> bytes:
    return np.ascontiguousarray(Bd, dtype=float).tobytes()


def _verified(f: Factored, Bd, delta, gamma, red, t_red, stats: SolverStats, margin) -> HinfCertificate:
    """Paper-form matrices (``U = delta Kt^T Y Kt + eps I``) re-checked at `gamma`.

    ``eps`` spends half the solver's margin `t_red`; it only shapes the
    candidate, the numpy check alone decides.
    """
    mats = {"P": red["P"], "U": f.expand(delta * red["Y"], t_red / (2 * delta)), "P2": red["P2"], "P3": red["P3"]}
    status, got = _check(f.A, f.A1, Bd, delta, gamma, mats, margin)
    return HinfCertificate(status, delta, got, mats, stats, form=HINF,
                           gamma=gamma if status is Status.CERTIFIED else math.inf)


def _check(A, A1, Bd, delta, gamma, mats, margin) -> tuple[Status, float]:
    """The paper's Prop. 4 LMIs at `gamma` in numpy, the margin relative to ``max(1, largest matrix norm)``."""
    scale = max(1.0, *(float(np.linalg.norm(m, 2)) for m in mats.values()))
    return verify(hinf_lmis(A, A1, Bd, delta, gamma, **mats), [mats["P"], mats["U"]], margin, scale)


def _verify(norm: Normalisation[SampledDataSystem], cert: Certificate, mats, margin: float,
            budget: int) -> tuple[Status, float]:
    gamma, Bd = getattr(cert, "gamma", math.inf), getattr(cert, "disturbance", None)
    if not math.isfinite(gamma) or Bd is None:
        return Status.NOT_VERIFIED, -math.inf
    Bdn = Bd / norm.d[:, None] / norm.c
    return _check(norm.system.A, norm.system.A1, Bdn, norm.time(cert.delta), gamma, dict(mats), margin)


#: Prop. 4 weighs |x|^2 and |d|^2 per unit time: its matrices carry one 1/c more than Prop. 2's.
HINF = Form.register(Form(
    "HINF",
    claim="Prop. 4: stability and L2 gain ||x||_2 <= gamma ||d||_2 for every sampling pattern with holds <= {delta}, "
          "no reaction delay",
    rate_powers={"P": -1, "U": -1, "P2": -1, "P3": -2},
    applies_to="a static gain (SampledDataSystem) without reaction delay, with a disturbance input Bd",
    certificate="hinf_certificate", search="hinf_hold_limit", verify=_verify,
    normalise=functools.partial(normalise, balance=False, per_unit=1.0)))


@one_blas_thread
def hinf_hold_limit(
    sys: SampledDataSystem,
    resolution: float | None = None,
    *,
    gamma: float,
    Bd: ArrayLike | None = None,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    upper: float | None = None,
    h_max: float | None = None,
    time_limit: float | None = None,
    progress: bool = False,
) -> HinfHoldLimit:
    """Largest grid delta at which Prop. 4 verifies attenuation level `gamma`.

    Parameters
    ----------
    sys : SampledDataSystem
    gamma : float
        Attenuation level, > 0 (keyword).
    Bd, solver, margin
        As in :func:`hinf_certificate`.
    resolution, upper, h_max, time_limit, progress
        The search's grid, bracket and budget, as in :func:`lk_hold_limit`.

    Returns
    -------
    HinfHoldLimit
        Bisects the grid below the bracket with :func:`hinf_certificate`; an
        empty bracket gives a certificate whose status says why
        (``UNSTABLE_LOOP`` or ``NO_STABLE_HOLD``), as for :func:`lk_hold_limit`.
    """
    require_static(sys, "Prop. 4 (hinf_hold_limit)")
    gamma = as_positive(gamma, "gamma")
    Bdm = _bd(sys, Bd)
    upper, resolution, j_max = grid_bracket(sys, resolution, upper, h_max)
    grid = GridSearch(resolution, time_limit, progress=Progress(progress, "H-infinity hold limit", time_limit))
    best = None
    if j_max > 0:
        best = grid.bisect(lambda j: hinf_certificate(sys, grid.delta(j), gamma, Bdm, solver=solver, margin=margin),
                           0, j_max + 1)
    if best is None and j_max == 0:
        best = HinfCertificate(nothing_certifiable(sys, HINF).status, 0.0, form=HINF)
    elif best is None:
        best = grid.nothing(HinfCertificate, form=HINF)
    res = grid.result(best, upper)
    return HinfHoldLimit(res.delta, res.certificate, res.probes, res.resolution, res.upper, res.supremum,
                         res.wall_time, gamma)
