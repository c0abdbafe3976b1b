"""One grid search for every certified hold limit: bracket, grid, budget, probes.

A certificate for every hold up to ``delta`` covers every shorter hold too, so
certifiability is monotone in ``delta`` and the largest certified point of the
grid ``j * resolution`` below a sound upper bracket is found by bisection.
:func:`sampledata.lk_hold_limit`, :func:`sampledata.lifted_hold_limit` and
:func:`sampledata.hinf_hold_limit` each give :class:`GridSearch` a "certify at
grid index j" callable; it records every probe and stops when its time budget
is spent.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .exact import periodic_hold_limit
from .errors import InvalidValueError
from .results import Certificate, CertifiedHoldLimit, Form, Probe, ProbeKind, Spent, Status
from .scaling import time_unit
from .system import SampledDataSystem
from .validation import as_positive

__all__ = ["GridSearch", "Deadline", "Progress", "scan_and_bisect", "grid_bracket", "grid_point", "default_resolution",
           "nothing_certifiable", "descending_search"]

#: Halvings a bisection may take at most (far more than any rtol a float resolves).
BISECTIONS = 200


@dataclass
class Deadline:
    """Seconds a search may take: once they are spent no new evaluation starts.

    Parameters
    ----------
    time_limit : float, optional
        Seconds from now (``None``: no limit), > 0.

    Examples
    --------
    >>> from sampledata.search import Deadline
    >>> Deadline(None).expired()
    False
    """

    time_limit: float | None = None
    start: float = field(default_factory=time.perf_counter)
    spent: bool = False

    def __post_init__(self) -> None:
        if self.time_limit is not None:
            self.time_limit = as_positive(self.time_limit, "time_limit")

    def expired(self) -> bool:
        """Whether the time is spent (then `spent` stays True).

        Returns
        -------
        bool
        """
        if self.time_limit is not None and time.perf_counter() - self.start >= self.time_limit:
            self.spent = True
        return self.spent

    def remaining(self) -> float | None:
        """Seconds left, for a nested search: one deadline for both.

        Returns
        -------
        float or None
            None without a limit; at most 0 once spent.
        """
        if self.time_limit is None:
            return None
        return self.time_limit - (time.perf_counter() - self.start)


def scan_and_bisect(ok: Callable[[float], bool], upper: float, scan: int, rtol: float,
                    deadline: Deadline | None = None) -> tuple[float, float | None]:
    """The last point of ``(0, upper]`` where `ok` holds before the first where it fails, to a relative `rtol`.

    `ok` is evaluated on `scan` equally spaced points up to the first failure,
    then the bracket is bisected until ``hi - lo <= rtol hi``. Nothing is
    learnt between scan points: a narrow failing window there is missed.

    Parameters
    ----------
    ok : callable
        ``ok(a) -> bool``.
    upper : float
        The scan's end, > 0.
    scan : int
        Scan points, >= 1.
    rtol : float
        Relative width of the final bracket.
    deadline : Deadline, optional
        No evaluation starts once it is spent; the bracket is then what was reached
        (``hi`` the first point not evaluated when the scan was cut short).

    Returns
    -------
    lo : float
        The last point where `ok` held (0 when none did).
    hi : float or None
        The first where it failed or was not evaluated; None when it held at every scan point.
    """
    deadline = deadline or Deadline()
    lo, hi = 0.0, None
    for a in np.linspace(upper / scan, upper, scan):
        if deadline.expired() or not ok(float(a)):
            hi = float(a)
            break
        lo = float(a)
    if hi is None:
        return lo, None
    for _ in range(BISECTIONS):
        if hi - lo <= rtol * hi or deadline.expired():
            break
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo, hi


def grid_point(j: int, resolution: float) -> float:
    """A grid point, to 12 significant digits (0.01 * 161 is 1.61, not 1.6100000000000001).

    Parameters
    ----------
    j : int
        Grid index.
    resolution : float
        Grid spacing.

    Returns
    -------
    float
        ``j * resolution``.
    """
    return float(f"{j * resolution:.12g}")


def default_resolution(upper: float, sys: SampledDataSystem) -> float:
    """The default grid spacing of a search; it scales with the unit of time.

    Parameters
    ----------
    upper : float
        The search's upper bracket.
    sys : SampledDataSystem
        The loop, whose time unit serves when ``upper`` is 0.

    Returns
    -------
    float
        A hundredth of the decade of `upper` (0.01 s for limits of 1-10 s).
    """
    ref = upper if upper > 0 else time_unit(sys)
    return 10.0 ** math.floor(math.log10(ref)) / 100


def grid_bracket(sys: SampledDataSystem, resolution: float | None, upper: float | None, h_max: float | None,
                 reaction_delay: float = 0.0) -> tuple[float, float, int]:
    """The bracket of a search.

    Parameters
    ----------
    sys : SampledDataSystem
    resolution : float or None
        Grid spacing; None for :func:`default_resolution`.
    upper : float or None
        Upper bracket; None for the exact periodic limit (a scan cap is a
        bound and used as such).
    h_max : float or None
        Scan range of the exact periodic limit.
    reaction_delay : float, optional
        The delay of the exact periodic limit.

    Returns
    -------
    upper, resolution : float
    j_max : int
        The top grid index, 0 when nothing is certifiable.
    """
    if upper is None:
        upper = float(periodic_hold_limit(sys, h_max=h_max, reaction_delay=reaction_delay))
    upper = as_positive(upper, "upper", allow_zero=True)
    resolution = default_resolution(upper, sys) if resolution is None else as_positive(resolution, "resolution")
    alpha = sys.continuous_abscissa()
    if upper == 0.0 or (alpha is not None and alpha >= 0):
        return upper, resolution, 0
    j_max = int(math.floor(upper / resolution * (1 + 1e-12)))
    if j_max < 1:
        raise InvalidValueError(f"resolution={resolution:g} exceeds the upper bracket {upper:.6g}")
    return upper, resolution, j_max


def nothing_certifiable(sys: SampledDataSystem, form: Form | None, reaction_delay: float = 0.0) -> Certificate:
    """The certificate of a search with an empty bracket, saying why it is empty.

    Parameters
    ----------
    sys : SampledDataSystem
    form : Form or None
        The form the search was for.
    reaction_delay : float, optional

    Returns
    -------
    Certificate
        ``UNSTABLE_LOOP`` when ``A + A1`` is not Hurwitz, ``NO_STABLE_HOLD`` when
        it is but no periodic hold is stable (as with a long reaction delay):
        one policy for every search.
    """
    alpha = sys.continuous_abscissa()
    status = Status.UNSTABLE_LOOP if alpha is not None and alpha >= 0 else Status.NO_STABLE_HOLD
    return Certificate(status, 0.0, form=form, reaction_delay=reaction_delay)


class Progress:
    """Progress lines on stderr for a search that waits: none in its first `after` s, then one every `every` s at most.

    Parameters
    ----------
    enabled : bool
        Off (the library's default) prints nothing.
    what : str
        What is searched, at the head of each line.
    time_limit : float, optional
        Shown as the most the search may take.
    after, every : float, optional
        Seconds before the first line and between lines.

    Examples
    --------
    >>> from sampledata.search import Progress
    >>> Progress(False, "a search").update("3 probes")  # prints nothing
    """

    def __init__(self, enabled: bool, what: str, time_limit: float | None = None, *, after: float = 5.0,
                 every: float = 5.0):
        self.enabled, self.what, self.time_limit = bool(enabled), what, time_limit
        self.start = time.perf_counter()
        self.after, self.every, self.last = after, every, -math.inf

    def update(self, state: str) -> None:
        """A line saying `state`, the time so far and the time left, if one is due.

        Parameters
        ----------
        state : str
        """
        if not self.enabled:
            return
        now = time.perf_counter()
        elapsed = now - self.start
        if elapsed < self.after or now - self.last < self.every:
            return
        self.last = now
        left = "" if self.time_limit is None else f", at most {max(self.time_limit - elapsed, 0.0):.0f} s left"
        print(f"  {self.what}: {state} ({elapsed:.0f} s{left})", file=sys.stderr, flush=True)


@dataclass
class GridSearch:
    """The state of one search on the grid ``j * resolution``: its budget and every probe.

    Parameters
    ----------
    resolution : float
        Grid spacing.
    time_limit : float, optional
        Seconds after which no new probe starts (``None``: no limit).
    """

    resolution: float
    time_limit: float | None = None
    probes: list[Probe] = field(default_factory=list)
    progress: Progress | None = None

    def __post_init__(self) -> None:
        self.resolution = as_positive(self.resolution, "resolution")
        self.deadline = Deadline(self.time_limit)
        self.time_limit = self.deadline.time_limit

    @property
    def start(self) -> float:
        """When the search began (``time.perf_counter``)."""
        return self.deadline.start

    def delta(self, j: int) -> float:
        """The hold length of a grid index.

        Parameters
        ----------
        j : int

        Returns
        -------
        float
        """
        return grid_point(j, self.resolution)

    def index(self, delta: float) -> int:
        """The grid index of a grid point.

        Parameters
        ----------
        delta : float

        Returns
        -------
        int
        """
        return int(round(delta / self.resolution))

    def top(self, delta: float) -> int:
        """The largest grid index at or below a hold length.

        Parameters
        ----------
        delta : float

        Returns
        -------
        int
        """
        return int(math.floor(delta / self.resolution * (1 + 1e-12)))

    def expired(self) -> bool:
        """Whether the time budget is spent (recorded once as a ``BUDGET`` probe).

        Returns
        -------
        bool
        """
        if not self.deadline.expired():
            return False
        if not self.probes or self.probes[-1].kind is not ProbeKind.BUDGET:
            self.probes.append(Probe(math.nan, ProbeKind.BUDGET, Status.BUDGET_SPENT))
        return True

    @property
    def spent(self) -> bool:
        """Whether the budget stopped the search (a ``BUDGET`` probe is recorded)."""
        return any(p.kind is ProbeKind.BUDGET for p in self.probes)

    def remaining(self) -> float | None:
        """Seconds left of the budget, for a nested search: one deadline for both.

        Returns
        -------
        float or None
            None without a limit; at most 0 once spent.
        """
        return self.deadline.remaining()

    def nothing(self, cls: type[Certificate] = Certificate, **fields) -> Certificate:
        """The certificate of a search that certified nothing, saying whether its budget stopped it.

        Parameters
        ----------
        cls : type, optional
            The certificate class (a subclass for Prop. 4).
        **fields
            Its other fields (``form``, ``reaction_delay``, ...).

        Returns
        -------
        Certificate
            ``BUDGET_SPENT`` when the budget stopped the search, ``NOT_FEASIBLE`` otherwise.
        """
        if self.spent:
            return cls(Status.BUDGET_SPENT, 0.0, spent=Spent.TIME, **fields)
        return cls(Status.NOT_FEASIBLE, 0.0, **fields)

    def record(self, cert: Certificate, kind: ProbeKind = ProbeKind.SOLVE) -> Certificate:
        """Append a certificate attempt as a probe.

        Parameters
        ----------
        cert : Certificate
        kind : ProbeKind, optional

        Returns
        -------
        Certificate
            `cert` itself.
        """
        self.probes.append(Probe(cert.delta, kind, cert.status, cert.margin, cert.stats))
        if self.progress is not None:
            done = [p.delta for p in self.probes if p.status is Status.CERTIFIED]
            best = f"certified up to {max(done):.4g}" if done else "nothing certified yet"
            self.progress.update(f"{len(self.probes)} probes, {best}, last {cert.delta:.4g} {cert.status.name.lower()}")
        return cert

    def bisect(self, certify: Callable[[int], Certificate], lo: int, hi: int,
               extend: Callable[[int, Certificate, int], tuple[int, Certificate]] | None = None
               ) -> Certificate | None:
        """The largest grid index in ``(lo, hi)`` that `certify` certifies.

        Parameters
        ----------
        certify : callable
            ``certify(j)`` returns the certificate at grid index ``j``
            (recorded here as a ``SOLVE`` probe).
        lo, hi : int
            Open bracket: ``lo`` known certified (or 0), ``hi`` known not.
        extend : callable, optional
            ``extend(j, cert, j_hi)`` may move a certified point up to ``j_hi``
            from the certificate's own matrices; it returns the new ``(j, cert)``.

        Returns
        -------
        Certificate or None
            The best certificate found; None if none was (or the budget ran out first).
        """
        best = None
        while hi - lo > 1 and not self.expired():
            mid = (lo + hi) // 2
            cert = self.record(certify(mid))
            if not cert.certified:
                hi = mid
            elif extend is None:
                lo, best = mid, cert
            else:
                lo, best = extend(mid, cert, hi - 1)
        return best

    def descend(self, certify: Callable[[int], Certificate], top: int, floor: int, probes: int
                ) -> tuple[int, Certificate | None, int]:
        """Probe ``top``, then 1, 3, 7, ... grid steps below it, until one certifies.

        Parameters
        ----------
        certify : callable
            ``certify(j)`` as in :meth:`bisect` (recorded here).
        top : int
            The first index probed.
        floor : int
            No index at or below it is probed.
        probes : int
            Probes at most (gaps 1, 2, 4, ...).

        Returns
        -------
        lo : int
            The certified index, or `floor` if none was.
        best : Certificate or None
        hi : int
            The lowest index that failed (``top + 1`` if none did): a bracket ``(lo, hi)`` for :meth:`bisect`.
        """
        hi, j, gap = top + 1, top, 1
        while j > floor and gap <= 2 ** (probes - 1) and not self.expired():
            cert = self.record(certify(j))
            if cert.certified:
                return j, cert, hi
            hi, j, gap = j, j - gap, 2 * gap
        return floor, None, hi

    def result(self, best: Certificate, upper: float, supremum: float = math.nan) -> CertifiedHoldLimit:
        """The search's result.

        Parameters
        ----------
        best : Certificate
            The best certificate found (not certified: ``delta`` 0).
        upper : float
            The bracket used.
        supremum : float, optional
            A solver's supremum, if one was solved.

        Returns
        -------
        CertifiedHoldLimit
        """
        delta = best.delta if best.certified else 0.0
        return CertifiedHoldLimit(delta, best, tuple(self.probes), self.resolution, upper, supremum,
                                  time.perf_counter() - self.start)


def descending_search(certify: Callable[[float], Certificate], upper: float, resolution: float | None,
                      sys: SampledDataSystem, *, unstable: bool, empty: Callable[[Status], Certificate],
                      probes: int, time_limit: float | None = None) -> CertifiedHoldLimit:
    """The search of a family with no cheaper certificate to fall back on: down from the bracket's top, then bisection.

    Parameters
    ----------
    certify : callable
        ``certify(delta)`` returns the certificate at a hold.
    upper : float
        A sound upper bracket.
    resolution : float or None
        Grid spacing (:func:`default_resolution` of `sys` when None).
    sys : SampledDataSystem
        The loop whose time unit sets the default resolution.
    unstable : bool
        Whether the continuous loop is unstable (nothing is then certifiable).
    empty : callable
        ``empty(status)`` is the certificate of a search that certified nothing.
    probes : int
        Probes of the descent from the top (gaps 1, 2, 4, ... grid steps).
    time_limit : float, optional
        Seconds after which no new probe starts.

    Returns
    -------
    CertifiedHoldLimit
    """
    upper = as_positive(upper, "upper", allow_zero=True)
    resolution = default_resolution(upper, sys) if resolution is None else as_positive(resolution, "resolution")
    grid = GridSearch(resolution, time_limit)
    j_max = grid.top(upper)
    if unstable or j_max == 0:
        return grid.result(empty(Status.UNSTABLE_LOOP if unstable else Status.NO_STABLE_HOLD), upper)

    def probe(j: int) -> Certificate:
        return certify(grid.delta(j))

    lo, best, hi = grid.descend(probe, j_max, 0, probes)
    best = grid.bisect(probe, lo, hi) or best
    if best is None:
        best = dataclasses.replace(empty(Status.BUDGET_SPENT), spent=Spent.TIME) if grid.spent else \
            empty(Status.NOT_FEASIBLE)
    return grid.result(best, upper)
