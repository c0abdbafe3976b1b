"""The largest certified hold on a grid: Prop. 2 (and its delay forms) searched efficiently.

For rank-1 ``A1`` one SDP gives the supremum of certifiable delta (see
:mod:`sampledata.lmi.krasovskii`); its matrices are re-checked on the grid and
fixed-delta solves bisect up to the supremum. Otherwise, and with a reaction
delay, the grid is bisected, each certified solve's matrices re-checked upward
to skip grid points. The grid, the budget and the probes are
:class:`sampledata.search.GridSearch`'s.
"""

from __future__ import annotations

import math
from typing import Any

from ..digital import require_static
from ..results import Certificate, CertifiedHoldLimit, Form, Probe, ProbeKind, Status
from ..scaling import Normalisation, normalise
from ..search import GridSearch, Progress, grid_bracket, nothing_certifiable
from ..system import SampledDataSystem
from ..validation import as_positive
from ._factor import factor
from .delay import FORMS as DELAY_FORMS
from .delay import delay_certificate
from .krasovskii import (
    SUPREMUM_SCS_ITERS,
    delta_free_margin,
    paper_certificate,
    solve_fixed_reduced,
    supremum_problem,
)
from .solve import DEFAULT_MARGIN, choose_solver, solve
from .._blas import one_blas_thread

__all__ = ["lk_hold_limit"]


@one_blas_thread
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
    progress: bool = False,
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
        is returned and a ``ProbeKind.BUDGET`` probe records the stop.
    progress : bool, optional
        A line on stderr every few seconds once the search has taken 5 s.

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
    require_static(sys, "Prop. 2 (lk_hold_limit)")
    margin = as_positive(margin, "margin")
    name = choose_solver(solver, sys.nstates)
    sigma = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    form = Form.PROP2 if sigma == 0 else None
    upper, resolution, j_max = grid_bracket(sys, resolution, upper, h_max, sigma)
    grid = GridSearch(resolution, time_limit, progress=Progress(progress, "Prop. 2 hold limit", time_limit))
    if j_max == 0:
        return grid.result(nothing_certifiable(sys, form, sigma), upper)
    search = _Search(normalise(sys), grid, name, margin, sigma)
    supremum, best = search.from_supremum(upper) if search.f.r == 1 and sigma == 0 else (math.nan, None)
    if sigma > 0:
        best = search.delayed(j_max)
    elif math.isnan(supremum):
        best = search.bisect(0, j_max + 1)
    elif best is not None:
        best = search.bisect(grid.index(best.delta), min(grid.top(supremum), j_max) + 1) or best
    if best is None:
        best = grid.nothing(form=form, reaction_delay=sigma)
    return grid.result(best, upper, supremum)


class _Search:
    """Prop. 2's search: the user's units outside, the normalised loop inside."""

    def __init__(self, norm: Normalisation, grid: GridSearch, solver: str, margin: float, sigma: float = 0.0):
        self.norm, self.sys, self.grid = norm, norm.system, grid
        self.solver, self.margin, self.sigma = solver, margin, sigma
        self.f = factor(self.sys)
        # the reduced matrices of each certified fixed-delta solve, by grid index (for re-checks above it)
        self.reduced: dict[int, dict] = {}

    def _user(self, cert: Certificate) -> Certificate:
        return self.norm.restore(cert, cert.delta / self.norm.c, self.sigma)

    def certify(self, j: int, forms: tuple[Form, ...] = DELAY_FORMS) -> Certificate:
        """A solve at grid index `j` (not recorded; :meth:`GridSearch.bisect` records).

        Without a delay, one fixed-delta Prop. 2 solve; with one, the delay `forms` tried in order.
        """
        delta = self.norm.time(self.grid.delta(j))
        if self.sigma > 0:
            return self._user(delay_certificate(self.sys, delta, self.norm.time(self.sigma), self.solver,
                                                self.margin, forms))
        cert, red = solve_fixed_reduced(self.sys, delta, self.solver, self.margin)
        if cert.certified and red is not None:
            self.reduced[j] = red
        return self._user(cert)

    def recheck(self, j: int, red: dict, stats) -> Certificate:
        delta = self.norm.time(self.grid.delta(j))
        return self.grid.record(self._user(paper_certificate(self.f, delta, red, stats, self.margin)),
                                ProbeKind.RECHECK)

    def extend(self, j: int, cert: Certificate, j_hi: int, red: dict | None = None) -> tuple[int, Certificate]:
        """Largest grid point in ``[j, j_hi]`` where the reduced matrices (of the solve at `j`) still verify."""
        red = self.reduced.get(j) if red is None else red
        if red is None:
            return j, cert
        lo, hi = j, j_hi + 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            c = self.recheck(mid, red, cert.stats)
            if c.certified:
                lo, cert = mid, c
            else:
                hi = mid
        return lo, cert

    def bisect(self, lo: int, hi: int, forms: tuple[Form, ...] = DELAY_FORMS) -> Certificate | None:
        return self.grid.bisect(lambda j: self.certify(j, forms), lo, hi, self.extend)

    def delayed(self, j_max: int) -> Certificate | None:
        """Bisect with the sawtooth form; the interval form then tries above it.

        The interval form (5n x 5n, no rank reduction: ten times the sawtooth
        form's solve time on the 39-state ring) is tried only when the delay
        is at least the sawtooth limit: below that it has lost in every case
        measured (classic example, OVM ring), above it it can win.
        """
        best = self.bisect(0, j_max + 1, (Form.SAWTOOTH_DELAY,))
        lo = 0 if best is None else self.grid.index(best.delta)
        if lo < j_max and (best is None or self.sigma >= best.delta):
            interval = (Form.INTERVAL_DELAY,)
            if lo == 0:
                best = self.bisect(0, j_max + 1, interval)
            elif not self.grid.expired():
                cert = self.grid.record(self.certify(lo + 1, interval))
                if cert.certified:
                    best = self.bisect(lo + 1, j_max + 1, interval) or cert
        return best

    def from_supremum(self, upper: float) -> tuple[float, Certificate | None]:
        """Solve the supremum SDP, then certify on the grid just below it."""
        sp = supremum_problem(self.f, self.norm.time(upper) ** 2, self.solver)
        cap: dict[str, Any] = {"max_iters": SUPREMUM_SCS_ITERS} if self.solver == "SCS" else {}
        failure, stats = solve(sp.problem, self.solver, **cap)
        probes = self.grid.probes
        if failure is not None or sp.s.value is None:
            probes.append(Probe(math.nan, ProbeKind.SUPREMUM, failure or Status.SOLVER_FAILED, stats=stats))
            return math.nan, None
        sup = math.sqrt(max(float(sp.s.value), 0.0)) / self.norm.c
        probes.append(Probe(sup, ProbeKind.SUPREMUM, Status.NOT_VERIFIED, stats=stats))
        j_hi = self.grid.top(sup)
        red = sp.variables.values()
        if j_hi < 1 or red is None:
            return sup, None
        if delta_free_margin(self.f, red) > 0:
            j, cert = self.extend(0, Certificate(Status.NOT_VERIFIED, 0.0, stats=stats, form=Form.PROP2), j_hi, red)
            if j > 0:
                return sup, cert
        # The solver's matrices sit on the boundary; a margin-maximising solve
        # just below the supremum gives central ones.
        for j in (j_hi, j_hi - 1):
            if j >= 1 and not self.grid.expired():
                cert = self.grid.record(self.certify(j))
                if cert.certified:
                    return sup, cert
        return sup, self.bisect(0, j_hi - 1) if j_hi > 2 else None
