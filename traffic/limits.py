"""All theoretical hold limits of a road and gain in one call."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

from numpy.typing import ArrayLike

import sampledata as sd
from sampledata.results import Result

from .road import Road

__all__ = ["HoldLimits", "hold_limits", "table_value"]


def table_value(limit: sd.PeriodicHoldLimit) -> float:
    """An exact limit for a study table: ``inf`` for "no crossing up to the scan cap"."""
    return math.inf if limit.bounded else float(limit)


@dataclass(frozen=True, repr=False)
class HoldLimits(Result):
    """Hold limits (s) of one road and gain.

    Attributes
    ----------
    exact : float
        Exact limit of periodic holds (lifted spectral radius); ``inf`` in
        these tables means "no loss of stability up to `h_max`" (the library's
        :class:`sampledata.PeriodicHoldLimit` is then `h_max`, marked bounded).
    lk : float
        Prop. 2 limit on the resolution grid (certified for aperiodic holds).
    lifted : float
        Lifted-map limit on the same grid (certified for aperiodic holds,
        never below `lk`); ``nan`` when not computed.
    lyapunov : float
        Prop. 1 bound with ``c' = 1`` (a trend, not a certificate).
    string_stability : float
        OVM criterion of the uncontrolled road (negative: unstable).
    lk_result : sampledata.CertifiedHoldLimit
        The certificate and every probe behind `lk`.
    lifted_result : sampledata.CertifiedHoldLimit or None
        The same behind `lifted` (None when not computed).
    lyapunov_bound : sampledata.LyapunovBound or None
        The parts of `lyapunov` (None when the continuous loop is unstable).
    """

    exact: float
    lk: float
    lyapunov: float
    string_stability: float
    lk_result: sd.CertifiedHoldLimit
    lyapunov_bound: sd.LyapunovBound | None
    lifted: float = math.nan
    lifted_result: sd.CertifiedHoldLimit | None = None

    def summary(self) -> str:
        """Every method's limit, what it claims, and the time spent, in a few lines.

        Returns
        -------
        str
        """
        def cert(result) -> str:
            state = "certified" if result.certified else "not certified"
            return f"{state}, every hold pattern, {result.wall_time:.2g} s" if math.isfinite(result.wall_time) \
                else state

        exact = f"{self.exact:.4f} s" if math.isfinite(self.exact) else "none below the scan cap"
        lines = [f"HoldLimits: exact periodic {exact} (lifted spectral radius, periodic holds)",
                 f"  Prop. 2 (LK)      {self.lk:.2f} s ({cert(self.lk_result)})"]
        if self.lifted_result is not None:
            lines.append(f"  lifted maps       {self.lifted:.2f} s ({cert(self.lifted_result)})")
        lines += [f"  Prop. 1 bound     {self.lyapunov:.3e} s (c' = 1: a trend, not a certificate)",
                  f"  string stability  {self.string_stability:+.4f} (< 0: the uncontrolled road forms waves)"]
        return "\n".join(lines)


def hold_limits(road: Road, K: ArrayLike, *, resolution: float = 0.01, solver: str | None = None,
                h_max: float = 100.0, lifted: bool = True, progress: bool = False) -> HoldLimits:
    """Exact, lifted, LK (Prop. 2) and Lyapunov (Prop. 1) hold limits of ``u = -K x(t_k)``.

    Parameters
    ----------
    road : RingRoad or OpenRoad
    K : array_like, shape (1, 2n)
        Full-coordinate gain.
    resolution : float
        Grid of the LK limit.
    solver : str, optional
        LMI solver ("auto" by default).
    h_max : float
        Scan range of the exact periodic limit.
    lifted : bool
        Also the lifted-map certificate (:func:`sampledata.lifted_hold_limit`,
        seconds for the default ring's 39 states).
    progress : bool
        Progress lines on stderr from the searches that take more than 5 s (off by default).

    Returns
    -------
    HoldLimits
    """
    sys = road.sampled_data(K)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        exact = sd.periodic_hold_limit(sys, h_max=h_max)
    lk = sd.lk_hold_limit(sys, resolution, solver=solver, upper=exact, progress=progress)
    try:
        lyap = sd.lyapunov_hold_bound(sys)
    except sd.UnstableLoopError:
        lyap = None
    lift = None
    if lifted:
        lift = sd.lifted_hold_limit(sys, resolution, lower=lk.delta if lk.certified else None, upper=exact,
                                    progress=progress)
    return HoldLimits(table_value(exact), lk.delta, 0.0 if lyap is None else lyap.delta, road.string_stability,
                      lk, lyap, math.nan if lift is None else lift.delta, lift)
