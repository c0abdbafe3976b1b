"""Exact analysis of periodic holds: the spectral radius of the lifted map.

For a hold of fixed length ``h`` the sampled-data loop is stable exactly when
``rho(Phi(h)) < 1``. Grids are walked with the semigroup law
``expm(M (h + d)) = expm(M h) expm(M d)``, so a uniform grid costs two matrix
exponentials plus one matrix product per point (re-anchored every
``_REANCHOR`` points to bound rounding drift).
"""

from __future__ import annotations

import itertools
import math
from typing import Iterator

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from .validation import as_positive, as_real_array
from .errors import DimensionError, HoldLimitWarning, InvalidValueError, warn
from .results import LimitReason, PeriodicHoldLimit, StabilityMap
from .digital import static_only
from .loop import MAX_PENDING, HeldLoop, hold_exponential
from ._blas import one_blas_thread

__all__ = ["spectral_radius", "stability_map", "periodic_hold_limit", "continuous_abscissa"]

_REANCHOR = 256

#: Default scan range of :func:`periodic_hold_limit`, in the loop's own time units, and, past it, in
#: units of its slowest closed-loop mode (a stiff loop's time unit is set by its fastest mode).
SCAN_UNITS = 250.0

#: Past ``SCAN_UNITS`` time units the default scan steps by this factor (1 % of the hold).
SLOW_SCAN_RATIO = 1.01


@one_blas_thread
def spectral_radius(sys: HeldLoop, h: float, *, reaction_delay: float = 0.0) -> float:
    """Spectral radius of the lifted map ``Phi(h)`` of a periodic hold ``h``.

    Parameters
    ----------
    sys : SampledDataSystem or DigitalLoop
    h : float
        Hold length, > 0.
    reaction_delay : float, optional
        Constant delay ``sigma >= 0`` between an update and its action (any
        size, also ``>= h``); needs a system built from a plant and a gain.
        See :meth:`SampledDataSystem.delayed_lifted_matrix`.

    Returns
    -------
    float
        ``max |eig(Phi(h))|``; the periodic loop is stable iff it is < 1.
    """
    if reaction_delay:
        return _rho(sys.delayed_lifted_matrix(h, reaction_delay))
    return _rho(sys.lifted_matrix(h))


@one_blas_thread
def continuous_abscissa(sys: HeldLoop) -> float:
    """Largest real part of the eigenvalues of ``A + A1``, the loop under continuous feedback.

    Parameters
    ----------
    sys : SampledDataSystem

    Returns
    -------
    float
        Negative exactly when ``A + A1`` is Hurwitz.

    Raises
    ------
    InvalidValueError
        For a :class:`DigitalLoop`, which has no continuous loop; every
        analysis that needs one (the LK, lifted and H-infinity certificates,
        the Lyapunov bounds) stops here with that reason.
    """
    alpha = sys.continuous_abscissa()
    if alpha is None:
        raise static_only("this analysis")
    return alpha


def _rho(Phi: NDArray[np.float64]) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(Phi))))


def _walk(sys: HeldLoop, hs: NDArray[np.floating]) -> Iterator[float]:
    """Yield ``rho(Phi(h))`` for increasing ``hs`` by the semigroup law."""
    M = sys.augmented()
    steps: dict[float, NDArray[np.float64]] = {}
    E = None
    prev = 0.0
    for i, h in enumerate(hs):
        d = h - prev
        if E is None or i % _REANCHOR == 0:
            E = hold_exponential(M, h)
        else:
            key = round(d, 12)
            if key not in steps:
                steps[key] = hold_exponential(M, d)
            E = E @ steps[key]
        prev = h
        yield _rho(sys.phi_from_exp(E))


def _radii(sys: HeldLoop, hs: NDArray[np.floating], delay: float) -> Iterator[float]:
    """``rho(Phi(h))`` along increasing holds: the semigroup walk, or one map per hold with a delay."""
    if delay:  # a delayed map changes size with h: no semigroup walk then
        return (spectral_radius(sys, h, reaction_delay=delay) for h in hs)
    return _walk(sys, hs)


def _grid(hs: ArrayLike) -> NDArray[np.float64]:
    arr = as_real_array(hs, "hs")
    if arr.ndim != 1 or arr.size == 0:
        raise DimensionError(f"hs must be a non-empty 1-D array of hold lengths; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InvalidValueError("hs must contain finite hold lengths > 0")
    if np.any(np.diff(arr) <= 0):
        raise InvalidValueError("hs must be strictly increasing")
    return arr


def _crossing(sys: HeldLoop, lo: float, hi: float, rtol: float, delay: float = 0.0,
              tol: float | None = None) -> float:
    """Bisect ``rho(h) = 1`` between grid points of opposite stability, to ``tol + rtol * h``."""
    f = lambda h: spectral_radius(sys, h, reaction_delay=delay) - 1.0  # noqa: E731
    xtol = tol if tol is not None else rtol * lo
    return float(scipy.optimize.brentq(f, lo, hi, xtol=xtol, rtol=max(rtol, 4 * np.finfo(float).eps)))


@one_blas_thread
def stability_map(sys: HeldLoop, hs: ArrayLike, *, tol: float | None = None,
                  rtol: float = 1e-9, reaction_delay: float = 0.0) -> StabilityMap:
    """Stability of periodic holds over a grid, with every stable interval.

    Stability need not be monotone in ``h``: a loop may be unstable for small
    holds and stable for longer ones, and stable intervals may recur.

    Parameters
    ----------
    sys : SampledDataSystem or DigitalLoop
    hs : array_like, shape (N,)
        Strictly increasing hold lengths > 0 (uniform grids are fastest).
    tol : float, optional
        Absolute endpoint accuracy, if wanted on top of `rtol`.
    rtol : float, optional
        Relative endpoint accuracy of the intervals, refined by bisection.
    reaction_delay : float, optional
        Constant delay between an update and its action, as in
        :func:`spectral_radius` (needs a plant's ``B`` and ``K``).

    Returns
    -------
    StabilityMap
        ``hs``, ``radii`` and ``intervals``; an interval touching the grid's
        end keeps the grid point as its endpoint (it may extend further).
    """
    grid = _grid(hs)
    tol = None if tol is None else as_positive(tol, "tol")
    rtol = as_positive(rtol, "rtol")
    delay = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    radii = np.fromiter(_radii(sys, grid, delay), dtype=float, count=grid.size)
    stable = radii < 1.0
    intervals = []
    i = 0
    while i < grid.size:
        if not stable[i]:
            i += 1
            continue
        j = i
        while j + 1 < grid.size and stable[j + 1]:
            j += 1
        lo = grid[0] if i == 0 else _crossing(sys, grid[i - 1], grid[i], rtol, delay, tol=tol)
        hi = grid[-1] if j == grid.size - 1 else _crossing(sys, grid[j], grid[j + 1], rtol, delay, tol=tol)
        intervals.append((float(lo), float(hi)))
        i = j + 1
    return StabilityMap(hs=grid, radii=radii, intervals=tuple(intervals))


@one_blas_thread
def periodic_hold_limit(
    sys: HeldLoop,
    *,
    h_max: float | None = None,
    step: float | None = None,
    tol: float | None = None,
    rtol: float = 1e-9,
    full_output: bool = False,
    reaction_delay: float = 0.0,
) -> PeriodicHoldLimit:
    """Exact limit of periodic holds: the first ``h`` where ``rho(Phi(h)) = 1``.

    Parameters
    ----------
    sys : SampledDataSystem or DigitalLoop
        For a :class:`DigitalLoop` the scan starts at the controller's own
        period ``dt`` (a digital loop need not be stable for shorter holds)
        and the limit is the end of the stable interval that contains it.
    h_max : float, optional
        Scan up to this hold length. By default ``SCAN_UNITS`` (250) of the
        loop's own time unit (:func:`sampledata.scaling.time_unit`), so that
        the answer does not depend on the unit of time, and on a static loop
        further, to 250 times its slowest closed-loop mode ``1 / min |eig(A +
        A1)|`` (rounded up to a power of two of the time unit): a stiff loop's
        time unit is set by its fastest mode, and its slow modes cross later.
        If the radius stays below 1 up to it, `h_max` is returned as a lower
        bound (``reason is LimitReason.SCAN_CAP``), never infinity.
    step : float, optional
        Scan step; by default a fortieth of the loop's time unit, at least
        ``h_max / 1e5``, and past 250 time units of the default scan 1 % of the
        hold (:data:`SLOW_SCAN_RATIO`). A stable-unstable-stable excursion
        narrower than the step can be missed.
    tol : float, optional
        Absolute accuracy of a crossing, if wanted on top of `rtol`.
    rtol : float, optional
        Relative accuracy of a crossing (bisection on ``rho = 1``).
    full_output : bool, optional
        Deprecated, and ignored (a ``DeprecationWarning``): the result always
        carries its reason.
    reaction_delay : float, optional
        Constant delay between an update and its action (needs ``B`` and
        ``K``). The scan then starts at the larger of `step` and
        ``reaction_delay / MAX_PENDING`` and reports 0 if the loop is already
        unstable there (the delayed loop need not be stable for short holds
        even when ``A + A1`` is Hurwitz).

    Returns
    -------
    PeriodicHoldLimit
        A float with ``reason`` and ``detail``: 0 when ``A + A1`` is not
        Hurwitz or the delayed loop is unstable from the start, the crossing,
        or `h_max` as a bound. A :class:`HoldLimitWarning` accompanies 0 and
        bounds.

    Notes
    -----
    Any certificate valid for all (aperiodic) holds up to ``Delta`` implies
    periodic stability for every ``h <= Delta``, so this limit is a sound
    upper bracket for :func:`lk_hold_limit`.
    """
    if full_output:
        warn("full_output is deprecated and ignored: the limit always carries its reason "
             "(limit.reason, limit.detail)", DeprecationWarning)
    alpha = sys.continuous_abscissa()  # None: no continuous loop, the scan starts at the loop's shortest hold
    unit = sys.time_unit()
    default = h_max is None
    h_max = SCAN_UNITS * unit if h_max is None else as_positive(h_max, "h_max")
    tol = None if tol is None else as_positive(tol, "tol")
    rtol = as_positive(rtol, "rtol")
    if step is None:
        step = max(min(h_max / 200, 0.025 * unit), h_max / 1e5)
    step = as_positive(step, "step")
    delay = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    uniform = h_max
    if default and alpha is not None:
        h_max = max(h_max, _slow_horizon(sys, unit))

    def done(delta: float, reason: LimitReason, detail: str) -> PeriodicHoldLimit:
        if reason is not LimitReason.CROSSING:
            warn(detail, HoldLimitWarning)
        return PeriodicHoldLimit(delta, reason, detail, h_max, step)

    if alpha is None:
        return done(*_own_scan(sys, step, h_max, rtol, tol, delay))
    if alpha >= 0:
        return done(0.0, LimitReason.UNSTABLE_LOOP, f"the continuous closed loop A + A1 is not Hurwitz "
                    f"(max Re eig = {alpha:.3g}); holds of every small length are unstable")
    if delay > 0:
        return done(*_delayed_scan(sys, step, uniform, h_max, rtol, tol, delay))
    # The radius must be < 1 at the first grid point; if not, halve towards 0.
    if spectral_radius(sys, step) >= 1.0:
        hi, lo = step, step / 2
        while spectral_radius(sys, lo) >= 1.0:
            hi, lo = lo, lo / 2
            if lo < 1e-12 * step:
                return done(0.0, LimitReason.UNSTABLE_FROM_START,
                            "the lifted map is unstable for every hold length tried down to 1e-12 * step")
        return done(_crossing(sys, lo, hi, rtol, tol=tol), LimitReason.CROSSING,
                    "first crossing of rho = 1, below the scan step")
    return done(*_scan_from(sys, step, step, uniform, h_max, rtol, tol, 0.0, "", known_stable=True))


def _slow_horizon(sys: HeldLoop, unit: float) -> float:
    """``SCAN_UNITS`` slowest closed-loop time constants, as the time unit times a power of two."""
    eig = sys.continuous_eigenvalues()
    rates = np.abs(eig) if eig is not None else np.zeros(0)
    slowest = float(rates.min()) if rates.size else 0.0
    if not slowest > 0:
        return 0.0
    return unit * 2.0 ** math.ceil(math.log2(SCAN_UNITS / (slowest * unit)))


def _scan_from(sys, first: float, step: float, uniform: float, h_max: float, rtol: float, tol: float | None,
               delay: float, unstable: str, known_stable: bool = False) -> tuple[float, LimitReason, str]:
    """The first crossing of ``rho = 1`` scanning up from the hold `first`; `unstable` says why 0 if it is unstable.

    The grid steps by `step` up to `uniform`, then by :data:`SLOW_SCAN_RATIO` up to `h_max`.
    """
    if not known_stable and spectral_radius(sys, first, reaction_delay=delay) >= 1.0:
        return 0.0, LimitReason.UNSTABLE_FROM_START, unstable
    grid = first + np.arange(1, int(math.floor((min(uniform, h_max) - first) / step)) + 1) * step
    start = grid[-1] if grid.size else first
    count = math.ceil(math.log(h_max / start) / math.log(SLOW_SCAN_RATIO)) if h_max > start else 0
    slow = np.minimum(start * SLOW_SCAN_RATIO ** np.arange(1, count + 1), h_max)
    # no semigroup walk on the slow grid, whose steps all differ
    radii = itertools.chain(_radii(sys, grid, delay), (spectral_radius(sys, h, reaction_delay=delay) for h in slow))
    grid = np.concatenate([grid, slow])
    prev = first
    for h, r in zip(grid, radii):
        if r >= 1.0:
            return (_crossing(sys, prev, h, rtol, delay, tol), LimitReason.CROSSING,
                    "first hold length where the lifted spectral radius reaches 1")
        prev = h
    return h_max, LimitReason.SCAN_CAP, (f"the lifted spectral radius stays below 1 for every scanned hold from "
                                         f"{first:g} up to h_max={h_max:g}: the limit is at least h_max")


def _own_scan(sys: HeldLoop, step: float, h_max: float, rtol: float, tol: float | None,
              delay: float = 0.0) -> tuple[float, LimitReason, str]:
    """The scan of a loop without a continuous counterpart, from its own shortest hold."""
    own = sys.shortest_hold()
    first = step if own is None else own
    return _scan_from(sys, first, step, h_max, h_max, rtol, tol, delay,
                      f"the loop is unstable at its own shortest hold {first:g} (a digital loop: its "
                      "controller's period)")


def _delayed_scan(sys: HeldLoop, step: float, uniform: float, h_max: float, rtol: float,
                  tol: float | None, delay: float) -> tuple[float, LimitReason, str]:
    first = max(step, delay / MAX_PENDING)
    return _scan_from(sys, first, step, uniform, h_max, rtol, tol, delay,
                      f"with reaction delay {delay:g}, the loop is unstable already at the smallest scanned hold "
                      f"{first:.4g} (no stable periodic hold was found)")
