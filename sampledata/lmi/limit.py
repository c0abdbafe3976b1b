"""The largest certified hold on a grid: Prop. 2 (and its delay forms) searched efficiently.

For rank-1 ``A1`` one SDP gives the supremum of certifiable delta (see
:mod:`sampledata.lmi.krasovskii`); its matrices are re-checked on the grid and
fixed-delta solves move the answer up while the supremum allows. Otherwise,
and with a reaction delay, the grid is bisected, each certified solve's
matrices re-checked upward to skip grid points.
"""

from __future__ import annotations

import math
import time

from .._validation import as_positive
from ..errors import InvalidValueError
from ..exact import continuous_abscissa, periodic_hold_limit
from ..results import Certificate, CertifiedHoldLimit, Probe, Status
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

__all__ = ["lk_hold_limit"]


def grid_bracket(sys: SampledDataSystem, resolution: float, upper: float | None, h_max: float,
                 reaction_delay: float = 0.0) -> tuple[float, int]:
    """``(upper, j_max)``: the sound upper bracket (the exact periodic limit unless
    given, ``h_max`` if infinite) and its top grid index, 0 when nothing is certifiable."""
    if upper is None:
        exact = periodic_hold_limit(sys, h_max=h_max, reaction_delay=reaction_delay)
        upper = h_max if math.isinf(exact) else exact
    upper = as_positive(upper, "upper", allow_zero=True)
    if continuous_abscissa(sys) >= 0 or upper == 0.0:
        return upper, 0
    j_max = int(math.floor(upper / resolution * (1 + 1e-12)))
    if j_max < 1:
        raise InvalidValueError(f"resolution={resolution} exceeds the upper bracket {upper:.6g}")
    return upper, j_max


def lk_hold_limit(
    sys: SampledDataSystem,
    resolution: float = 0.01,
    *,
    solver: str | None = None,
    margin: float = DEFAULT_MARGIN,
    upper: float | None = None,
    h_max: float = 100.0,
    reaction_delay: float = 0.0,
) -> CertifiedHoldLimit:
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
        Sigma >= 0; see :func:`lk_certificate`. The grid is then bisected
        below the exact periodic limit with that delay, first with the
        sawtooth form, then (when Sigma is at least that limit) with the
        interval form above it. Without a plant's ``B`` and ``K`` (a system
        from matrices) pass `upper`: the exact delayed limit needs them.

    Returns
    -------
    CertifiedHoldLimit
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
    upper, j_max = grid_bracket(sys, resolution, upper, h_max, sigma)
    if j_max == 0:
        cert = Certificate(Status.UNSTABLE_LOOP, 0.0)
        return CertifiedHoldLimit(0.0, cert, (), resolution, upper, wall_time=time.perf_counter() - start)
    probes: list[Probe] = []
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
    return CertifiedHoldLimit(best.delta, best, tuple(probes), resolution, upper, supremum, time.perf_counter() - start)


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
        """Bisect with the sawtooth form; the interval form then tries above it.

        The interval form (5n x 5n, no rank reduction: ten times the sawtooth
        form's solve time on the 39-state ring) is tried only when the delay
        is at least the sawtooth limit: below that it has lost in every case
        measured (classic example, OVM ring), above it it can win.
        """
        self.forms = ("sawtooth",)
        best = self.bisect(0, j_max + 1)
        lo = 0 if best is None else int(round(best.delta / self.res))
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
