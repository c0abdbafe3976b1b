"""The largest certified hold on a grid: Prop. 2 (and its delay forms) searched efficiently.

For rank-1 ``A1`` one SDP gives the supremum of certifiable delta (see
:mod:`sampledata.lmi.krasovskii`); its matrices are re-checked on the grid and
fixed-delta solves bisect up to the supremum. Otherwise,
and with a reaction delay, the grid is bisected, each certified solve's
matrices re-checked upward to skip grid points.
"""

from __future__ import annotations

import math
import time

from ..validation import as_positive
from ..errors import InvalidValueError
from ..exact import continuous_abscissa, periodic_hold_limit
from ..results import Certificate, CertifiedHoldLimit, Form, Probe, Status
from ..scaling import Normalisation, normalise, time_unit
from ..system import SampledDataSystem
from ._factor import factor
from .delay import FORMS as DELAY_FORMS
from .krasovskii import (
    _SUPREMUM_SCS_ITERS,
    DEFAULT_MARGIN,
    _delayed,
    _delta_free_margin,
    _fixed_delta_problem,
    _paper_certificate,
    _solve_fixed,
    _supremum_problem,
)
from .solve import choose_solver, solve

__all__ = ["lk_hold_limit", "grid_bracket", "grid_point", "default_resolution", "nothing_certifiable"]


def grid_point(j: int, resolution: float) -> float:
    """``j * resolution`` to 12 significant digits (0.01 * 161 is 1.61, not 1.6100000000000001)."""
    return float(f"{j * resolution:.12g}")


def default_resolution(upper: float, sys: SampledDataSystem) -> float:
    """A hundredth of the decade of `upper` (0.01 s for limits of 1-10 s); of the
    loop's time unit when there is no bracket. Scales with the unit of time."""
    ref = upper if upper > 0 else time_unit(sys)
    return 10.0 ** math.floor(math.log10(ref)) / 100


def grid_bracket(sys: SampledDataSystem, resolution: float | None, upper: float | None, h_max: float | None,
                 reaction_delay: float = 0.0) -> tuple[float, float, int]:
    """``(upper, resolution, j_max)``: the sound upper bracket (the exact periodic limit
    unless given; a scan cap is a bound, used as such), the grid spacing (by default
    :func:`default_resolution`) and the top grid index, 0 when nothing is certifiable."""
    if upper is None:
        upper = float(periodic_hold_limit(sys, h_max=h_max, reaction_delay=reaction_delay))
    upper = as_positive(upper, "upper", allow_zero=True)
    resolution = default_resolution(upper, sys) if resolution is None else as_positive(resolution, "resolution")
    if continuous_abscissa(sys) >= 0 or upper == 0.0:
        return upper, resolution, 0
    j_max = int(math.floor(upper / resolution * (1 + 1e-12)))
    if j_max < 1:
        raise InvalidValueError(f"resolution={resolution:g} exceeds the upper bracket {upper:.6g}")
    return upper, resolution, j_max


def nothing_certifiable(sys: SampledDataSystem, form: Form | None, reaction_delay: float = 0.0) -> Certificate:
    """The certificate of a search with an empty bracket, saying why it is empty."""
    status = Status.UNSTABLE_LOOP if continuous_abscissa(sys) >= 0 else Status.NO_STABLE_HOLD
    return Certificate(status, 0.0, form=form, reaction_delay=reaction_delay)


def lk_hold_limit(
    sys: SampledDataSystem,
    resolution: float | None = None,
    *,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    upper: float | None = None,
    h_max: float | None = None,
    reaction_delay: float = 0.0,
    time_limit: float | None = None,
) -> CertifiedHoldLimit:
    """Largest hold length certified by Prop. 2 on the grid ``k * resolution``.

    Parameters
    ----------
    sys : SampledDataSystem
    resolution : float, optional
        Grid spacing of the answer; by default a hundredth of the decade of
        the upper bracket (0.01 s for limits between 1 and 10 s, as in the
        paper), so that it follows the unit of time.
    solver : {"auto", "CLARABEL", "SCS"}, optional
    margin : float, optional
        Verified margin, as in :func:`lk_certificate`.
    upper : float, optional
        Upper bracket; by default the exact periodic hold limit, which no
        certificate for aperiodic holds can exceed (at most its scan cap).
    h_max : float, optional
        Scan range of the exact periodic limit (see :func:`periodic_hold_limit`).
    reaction_delay : float, optional
        Sigma >= 0; see :func:`lk_certificate`. The grid is then bisected
        below the exact periodic limit with that delay, first with the
        sawtooth form, then (when Sigma is at least that limit) with the
        interval form above it. Without a plant's ``B`` and ``K`` (a system
        from matrices) pass `upper`: the exact delayed limit needs them.
    time_limit : float, optional
        Seconds after which no new solve starts; the best certificate so far
        is returned and a ``Status.BUDGET_SPENT`` probe records the stop.

    Returns
    -------
    CertifiedHoldLimit
        ``delta`` with the certificate at it and every probe. With an empty
        bracket the certificate's status says why: ``UNSTABLE_LOOP`` (``A +
        A1`` not Hurwitz) or ``NO_STABLE_HOLD`` (no stable periodic hold, as
        with a long reaction delay).

    Notes
    -----
    For rank-1 ``A1`` (one input) the supremum of certifiable delta is one
    SDP (see the module notes); its matrices are re-checked on the grid, and
    fixed-delta solves bisect between the certified point and the solver's
    supremum. Otherwise the grid is bisected with fixed-delta solves, each
    certified solve's matrices re-checked upward to skip grid points. Every
    solve runs on the normalised loop of :mod:`sampledata.scaling`.
    """
    start = time.perf_counter()
    margin = as_positive(margin, "margin")
    name = choose_solver(solver, sys.nstates)
    sigma = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    deadline = None if time_limit is None else start + as_positive(time_limit, "time_limit")
    upper, resolution, j_max = grid_bracket(sys, resolution, upper, h_max, sigma)
    if j_max == 0:
        cert = nothing_certifiable(sys, Form.PROP2 if sigma == 0 else None, sigma)
        return CertifiedHoldLimit(0.0, cert, (), resolution, upper, wall_time=time.perf_counter() - start)
    probes: list[Probe] = []
    search = _Search(normalise(sys), resolution, name, margin, probes, sigma, deadline)
    supremum, best = search.from_supremum(upper) if search.f.r == 1 and sigma == 0 else (math.nan, None)
    if sigma > 0:
        best = search.delayed(j_max)
    elif math.isnan(supremum):
        best = search.bisect(0, j_max + 1)
    elif best is not None:
        j_sup = int(math.floor(supremum / resolution * (1 + 1e-12)))
        best = search.bisect(search.index(best), min(j_sup, j_max) + 1) or best
    if best is None:
        best = Certificate(Status.NOT_FEASIBLE, 0.0, form=Form.PROP2 if sigma == 0 else None, reaction_delay=sigma)
    return CertifiedHoldLimit(best.delta, best, tuple(probes), resolution, upper, supremum, time.perf_counter() - start)


class _Search:
    """Grid search state: every solve and re-check is appended to `probes`."""

    def __init__(self, norm: Normalisation, resolution, solver, margin, probes, sigma=0.0, deadline=None):
        # The interface is in the user's units; every solve runs on the normalised loop.
        self.norm, self.sys = norm, norm.system
        self.res, self.solver, self.margin, self.probes = resolution, solver, margin, probes
        self.sigma, self.forms, self.deadline = sigma, DELAY_FORMS, deadline
        self.f = factor(self.sys)

    def index(self, cert: Certificate) -> int:
        return int(round(cert.delta / self.res))

    def expired(self) -> bool:
        """True (once recorded as a probe) when the time budget is spent."""
        if self.deadline is None or time.perf_counter() < self.deadline:
            return False
        if not self.probes or self.probes[-1].status is not Status.BUDGET_SPENT:
            self.probes.append(Probe(math.nan, "budget", Status.BUDGET_SPENT))
        return True

    def _record(self, cert: Certificate, kind: str) -> Certificate:
        cert = self.norm.restore(cert, cert.delta / self.norm.c, self.sigma)
        self.probes.append(Probe(cert.delta, kind, cert.status, cert.margin, cert.stats))
        return cert

    def solve(self, j: int) -> tuple[Certificate, dict | None]:
        delta = self.norm.time(grid_point(j, self.res))
        if self.sigma > 0:
            cert = _delayed(self.sys, delta, self.norm.time(self.sigma), self.solver, self.margin, self.forms)
            return self._record(cert, "solve"), None
        v = _fixed_delta_problem(self.sys)[3]
        cert = _solve_fixed(self.sys, delta, self.solver, self.margin)
        return self._record(cert, "solve"), (v.values() if cert.certified else None)

    def recheck(self, j: int, red: dict, stats) -> Certificate:
        delta = self.norm.time(grid_point(j, self.res))
        return self._record(_paper_certificate(self.f, delta, red, stats, self.margin), "recheck")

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
        while hi - lo > 1 and not self.expired():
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
        """Bisect with the sawtooth form; the interval form then tries above it.

        The interval form (5n x 5n, no rank reduction: ten times the sawtooth
        form's solve time on the 39-state ring) is tried only when the delay
        is at least the sawtooth limit: below that it has lost in every case
        measured (classic example, OVM ring), above it it can win.
        """
        self.forms = ("sawtooth",)
        best = self.bisect(0, j_max + 1)
        lo = 0 if best is None else self.index(best)
        if lo < j_max and (best is None or self.sigma >= best.delta):
            self.forms = ("interval",)
            if lo == 0:
                best = self.bisect(0, j_max + 1)
            else:
                cert, _ = self.solve(lo + 1)
                if cert.certified:
                    best = self.bisect(lo + 1, j_max + 1) or cert
        self.forms = DELAY_FORMS
        return best

    def from_supremum(self, upper: float) -> tuple[float, Certificate | None]:
        """Solve the supremum SDP, then certify on the grid just below it."""
        problem, s, v = _supremum_problem(self.f, self.norm.time(upper) ** 2, self.solver)
        # The default ring needs about 2,000 SCS iterations here; a supremum
        # that needs far more (small gains, long holds) is left to bisection.
        cap = {"max_iters": _SUPREMUM_SCS_ITERS} if self.solver == "SCS" else {}
        failure, stats = solve(problem, self.solver, **cap)
        if failure is not None or s.value is None:
            self.probes.append(Probe(math.nan, "supremum", failure or Status.SOLVER_FAILED, stats=stats))
            return math.nan, None
        sup = math.sqrt(max(float(s.value), 0.0)) / self.norm.c
        self.probes.append(Probe(sup, "supremum", Status.NOT_VERIFIED, stats=stats))
        j_hi = int(math.floor(sup / self.res * (1 + 1e-12)))
        red = v.values()
        if j_hi < 1 or red is None:
            return sup, None
        if _delta_free_margin(self.f, red) > 0:
            j, cert = self.extend(0, Certificate(Status.NOT_VERIFIED, 0.0, stats=stats, form=Form.PROP2), red, j_hi)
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
