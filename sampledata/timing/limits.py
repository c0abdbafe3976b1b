"""The mean-square hold limit: the largest parameter of a hold family proved mean-square stable.

:func:`mean_square_hold_limit` scans a family of hold laws with
:func:`~sampledata.timing.moments.mean_square_radius` and bisects the first
crossing of 1; :class:`MeanSquareLimit` is the float it returns, with its
bracket and every enclosure it took.
"""

from __future__ import annotations

import math
import time
from typing import Any

from .._blas import one_blas_thread
from ..exact import periodic_hold_limit
from ..loop import HeldLoop
from ..results import AnswerKind
from ..search import Deadline, Progress, scan_and_bisect
from ..specs import HoldFamily, as_family
from ..validation import as_count, as_positive
from .enclose import BUDGET
from .model import TIME_LIMIT, Enclosed, check_rtol, legacy_options
from .moments import MeanSquareRadius, mean_square_radius

__all__ = ["MeanSquareLimit", "mean_square_hold_limit"]


def distinct_digits(a: float, b: float) -> tuple[str, str]:
    """`a` and `b` printed with the fewest significant digits (6 at least) that tell them apart."""
    for digits in range(6, 18):
        x, y = f"{a:.{digits}g}", f"{b:.{digits}g}"
        if x != y:
            return x, y
    return repr(a), repr(b)



class MeanSquareLimit(Enclosed):
    """The parameter of a hold family where mean-square stability is lost: a float, proved stable there.

    ``float(limit)`` is the largest parameter found with mean-square stability
    proved (``upper < 1``), just below the crossing of the radius's point value.

    Parameters
    ----------
    value : float
        The point value.
    **fields
        The attributes below, by name (results are built by the package).

    Attributes
    ----------
    bracket : (float, float)
        The value and the least parameter above it found not proved stable.
    unstable_at : float
        The least parameter proved not mean-square stable (nan if none was).
    family : HoldFamily
    parameter : str
        What the parameter is ("longest hold", "mean hold", ...).
    mean_hold : float
        The family's mean hold at the value.
    bounded : bool
        True when the scan reached its end without a crossing: the value is then the scan's end.
    probes : tuple of (float, MeanSquareRadius)
        Every parameter whose radius was enclosed.
    kind : AnswerKind
        ``BOUNDED`` (proved stable at the value) or ``NONE`` (nothing proved: the value is 0).
    seconds : float
    spent : bool
        True when the time limit stopped the search: the bracket is then wider than asked.
    """

    __slots__ = ("bracket", "unstable_at", "family", "parameter", "mean_hold", "bounded", "probes", "kind",
                 "seconds", "spent")
    bracket: tuple[float, float]
    unstable_at: float
    family: HoldFamily
    parameter: str
    mean_hold: float
    bounded: bool
    probes: tuple
    kind: AnswerKind
    seconds: float
    spent: bool

    def summary(self) -> str:
        """The limit, its bracket and what it is, in a few lines.

        Returns
        -------
        str
        """
        if self.bounded:
            top = "no crossing up to the scan's end"
        elif not math.isfinite(self.unstable_at):
            top = f"not proved stable from {self.bracket[1]:.6g}"
        elif self.unstable_at == self.bracket[1]:
            top = f"proved unstable from {self.bracket[1]:.6g}"
        else:
            a, b = distinct_digits(self.bracket[1], self.unstable_at)
            top = f"not proved stable from {a}, proved unstable at {b}"
        if self.spent:
            top += " (the time limit stopped the search)"
        return (f"MeanSquareLimit {float(self):.6g} ({self.parameter}, {self.family.name} holds; mean hold "
                f"{self.mean_hold:.4g}): mean-square stable there (proved)\n  {top}; {len(self.probes)} "
                f"enclosures, {self.seconds:.2g} s")

    def __repr__(self) -> str:
        return f"MeanSquareLimit({float(self)!r}, {self.parameter}, bracket {self.bracket})"


@one_blas_thread
def mean_square_hold_limit(loop: HeldLoop, family: Any = "uniform", *, spread: float = 1.0,
                           upper: float | None = None, scan: int = 40, rtol: float = 1e-6,
                           budget: int = BUDGET, time_limit: float | None = TIME_LIMIT, progress: bool = False,
                           nodes: Any = None) -> MeanSquareLimit:
    """The parameter of a hold family where mean-square stability is lost, with its stable side proved.

    The scan evaluates the radius (its point value, which is ``inf`` where the
    tail cannot be bounded) on ``scan`` points of ``(0, upper]`` and bisects the
    first crossing of 1 to `rtol`; the result is then proved mean-square stable
    by its enclosure, moving down from the crossing where it is not (and the
    first point above that is not proved stable is the bracket's top). Between
    scan points nothing is proved: a narrow unstable window of parameters
    between them would be missed.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    family : HoldFamily, {"uniform", "exponential"} or callable, optional
        ``"uniform"`` is ``HoldFamily.uniform(spread)`` (the parameter is the
        longest hold), ``"exponential"`` ``HoldFamily.exponential()`` (the mean).
    spread : float, optional
        The uniform family's relative width, in ``(0, 1]``.
    upper : float, optional
        The scan's end: 4 times the exact periodic limit by default.
    scan : int, optional
        Scan points, at least 1.
    rtol : float, optional
        Relative accuracy of the bisection, in ``(0, 1)``.
    budget : int, optional
        Quadrature panels per enclosure.
    time_limit : float or None, optional
        Seconds after which no new enclosure starts (the answer is then what
        was proved by that time, ``spent`` True); None: no limit.
    progress : bool, optional
        A line on stderr every few seconds once the search has taken 5 s.
    nodes
        Deprecated and ignored.

    Returns
    -------
    MeanSquareLimit
    """

    legacy_options(nodes, None)
    t0 = time.perf_counter()
    fam = as_family(family, spread)
    as_count(scan, "scan", 1)
    rtol = check_rtol(rtol)
    if upper is None:
        upper = 4.0 * float(periodic_hold_limit(loop))
    upper = as_positive(upper, "upper")
    deadline = Deadline(time_limit)
    probes: list[tuple[float, MeanSquareRadius]] = []
    report = Progress(progress, "mean-square hold limit", deadline.time_limit)

    def radius(a: float, tol: float = 1e-8) -> MeanSquareRadius:
        r = mean_square_radius(loop, fam.at(a), rtol=tol, budget=budget)
        probes.append((a, r))
        stable = [x for x, y in probes if y.stable]
        report.update(f"{len(probes)} enclosures, proved stable up to {max(stable, default=0.0):.4g}")
        return r

    lo, hi = scan_and_bisect(lambda a: not float(radius(a, 1e-6)) >= 1.0, upper, scan, rtol, deadline)
    bounded = hi is None
    value, top = (float(upper), float(upper)) if hi is None else (lo, hi)
    # prove the stable side: step down from the crossing until the enclosure says stable
    step = max(rtol * value, 1e-12 * upper)
    proved = None
    for _ in range(60):
        if value <= 0 or deadline.expired():
            break
        r = radius(value)
        if r.stable:
            proved = value
            break
        top = value
        value -= step
        step *= 2
    unstable = [a for a, r in probes if r.unstable]
    value = 0.0 if proved is None else proved
    return MeanSquareLimit(value, bracket=(value, top), unstable_at=min(unstable) if unstable else math.nan,
                           family=fam, parameter=fam.parameter, mean_hold=fam.mean(value) if value > 0 else 0.0,
                           bounded=bounded, probes=tuple(probes),
                           kind=AnswerKind.BOUNDED if proved is not None else AnswerKind.NONE,
                           seconds=time.perf_counter() - t0, spent=deadline.spent)
