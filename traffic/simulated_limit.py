"""The paper's simulated hold limit: a binary search over holds, each probed by nonlinear simulation."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

import sampledata as sd
from sampledata.errors import InvalidValueError
from sampledata.results import AnswerKind, Result, Summarised
from sampledata.search import Deadline
from sampledata.validation import as_positive

from .road import Road
from .simulate import simulate
from .verdict import Verdict

__all__ = ["simulation_hold_limit", "SimulationHoldLimit", "SimulationProbe", "SEARCH_UPPER"]

#: The paper searches hold lengths in (0, 10] s.
SEARCH_UPPER = 10.0


@dataclass(frozen=True, repr=False)
class SimulationProbe(Summarised):
    """One simulated hold of a search.

    Attributes
    ----------
    hold : float
    stable : bool
        The paper's criterion (every run converged, none collided).
    collided : bool
    final_error : float
        Largest ``||x||`` when the runs stopped.
    verdict : Verdict
        Of the runs together (:attr:`Simulation.verdict`).
    converged, diverging, inconclusive : int
        How many runs have each verdict.
    growth_rate : float
        The largest measured growth rate (1/s) of the runs' sampled norms
        (nan when none could be measured).
    """

    hold: float
    stable: bool
    collided: bool
    final_error: float
    verdict: Verdict = Verdict.INCONCLUSIVE
    converged: int = 0
    diverging: int = 0
    inconclusive: int = 0
    growth_rate: float = math.nan

    def __post_init__(self) -> None:
        object.__setattr__(self, "verdict", Verdict(self.verdict))

    def describe(self) -> str:
        """The probe in a phrase: its verdict, counts and growth rate.

        Returns
        -------
        str
        """
        counts = f"{self.converged} converged, {self.diverging} diverging, {self.inconclusive} inconclusive"
        rate = "" if math.isnan(self.growth_rate) else f", growth rate up to {self.growth_rate:+.2g} 1/s"
        hit = ", collision" if self.collided else ""
        return f"{self.hold:.2f} s {self.verdict.label} ({counts}{rate}{hit})"

    def summary(self) -> str:
        """The probe in one line.

        Returns
        -------
        str
        """
        return f"SimulationProbe({self.describe()})"


@dataclass(frozen=True, repr=False)
class SimulationHoldLimit(Result):
    """Longest hold whose runs all converge in simulation, on the grid ``k * resolution``.

    The search counts a hold as stable by the paper's criterion (every run
    converges within the horizon without collision); what failed one grid
    step above is :attr:`limiting`, whose verdict says whether the runs there
    diverge (the limit is where stability is lost) or are inconclusive (they
    neither converge nor diverge within the horizon: the simulation cannot
    place the limit, and `delta` is only where it stopped deciding).

    Attributes
    ----------
    delta : float
        The longest such hold (0 when even the shortest fails).
    probes : tuple of SimulationProbe
        Every simulated hold, in order.
    resolution : float
        Grid spacing (s).
    upper : float
        The top of the search range (s); ``delta == upper`` means no failure was found.
    spent : bool
        True when the time limit stopped the search: holds not simulated count as not stable.
    """

    delta: float
    probes: tuple[SimulationProbe, ...] = field(default=())
    resolution: float = 0.01
    upper: float = SEARCH_UPPER
    spent: bool = False

    @property
    def capped(self) -> bool:
        """True when the top of the search range is stable (the limit lies beyond it)."""
        return self.delta >= self.upper - self.resolution / 2

    @property
    def limiting(self) -> SimulationProbe | None:
        """The shortest failing probe above `delta` (None when capped)."""
        above = [p for p in self.probes if p.hold > self.delta + self.resolution / 2 and not p.stable]
        return min(above, key=lambda p: p.hold, default=None)

    @property
    def verdict(self) -> Verdict | None:
        """The verdict just above the limit: diverging or inconclusive (None when capped)."""
        probe = self.limiting
        return None if probe is None else probe.verdict

    @property
    def above(self) -> str:
        """What is just above the limit in a word: ``capped``, ``diverging``, ``inconclusive`` or ``spent``."""
        verdict = self.verdict
        if verdict is None:
            return "spent" if self.spent and not self.capped else "capped"
        return verdict.label

    @property
    def kind(self) -> AnswerKind:
        """``AnswerKind.SIMULATED``: what nonlinear simulations showed, not a proof."""
        return AnswerKind.SIMULATED

    def summary(self) -> str:
        """The limit, what fails above it and how the search went, in a few lines.

        Returns
        -------
        str
        """
        if self.capped:
            head = f"stable at the top of the search range ({self.upper:g} s): the limit is beyond it"
        else:
            head = f"{self.delta:.2f} s (the longest hold on the {self.resolution:g} s grid whose runs all converge)"
        lines = [f"SimulationHoldLimit: {head}"]
        probe = self.limiting
        if probe is not None:
            lines.append(f"  above it: {probe.describe()}")
            if probe.verdict is Verdict.INCONCLUSIVE:
                lines.append("  the simulation cannot place the limit: the runs above neither converge nor diverge")
        lines.append(f"  {len(self.probes)} simulated holds"
                     + ("; the time limit stopped the search" if self.spent else ""))
        return "\n".join(lines)

    def plot(self, ax=None):
        """Every probe of the search: hold against its verdict.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw there instead of a new figure.

        Returns
        -------
        matplotlib Axes
        """
        from .plots import search_figure

        return search_figure(self, ax=ax)[1]


def simulation_hold_limit(
    road: Road,
    K: ArrayLike,
    resolution: float = 0.01,
    *,
    upper: float = SEARCH_UPPER,
    bracket: tuple[float, float] | str | None = None,
    phases: ArrayLike | None = None,
    time_limit: float | None = None,
    **sim_options,
) -> SimulationHoldLimit:
    """The paper's binary search for the longest hold stable in simulation.

    Parameters
    ----------
    road, K
        As for :func:`simulate`.
    resolution : float
        Grid spacing of holds (the paper: 0.01 s = T_step).
    upper : float
        Search range ``(0, upper]`` (the paper: 10 s).
    bracket : (float, float) or "exact", optional
        A guess ``(lo, hi)``; it is verified (``lo`` stable, ``hi`` not) and
        widened to ``(0, upper]`` when wrong, so the answer never depends on
        it. ``"exact"`` starts at ``(h* - 0.1, h* + 0.1)`` around the exact
        periodic limit ``h*`` (with the same reaction delay) and, while ``lo``
        is unstable, moves it down by widths 0.3, 0.9, ... (nonlinear effects
        put the simulated limit below ``h*``; staggered: the staggered loop's).
    phases : array_like, shape (ninputs,), optional
        Staggered instructions: guided vehicle ``i`` at ``phases[i]`` times
        the hold into each period (fractions in ``[0, 1)``; ``simulate``'s
        `offsets` at every probed hold).
    time_limit : float, optional
        Seconds after which no new hold is simulated; holds not simulated count
        as not stable, so `delta` is still a hold whose runs all converged.
    **sim_options
        Passed to :func:`simulate` (``stop_on_failure`` defaults to True).

    Returns
    -------
    SimulationHoldLimit
        ``delta`` (0 when even the shortest hold fails) and every probe.
    """
    resolution = as_positive(resolution, "resolution")
    upper = as_positive(upper, "upper")
    sim_options.setdefault("stop_on_failure", True)
    sim_options.setdefault("record_every", None)
    probes: list[SimulationProbe] = []
    cache: dict[int, bool] = {}
    deadline = Deadline(time_limit)

    fractions = None if phases is None else np.asarray(phases, dtype=float)

    def stable(j: int) -> bool:
        if j not in cache:
            if deadline.expired():
                return False  # not simulated: not shown stable
            hold = round(j * resolution, 12)
            offsets = None if fractions is None else fractions * hold
            sim = simulate(road, K, hold, offsets=offsets, **sim_options)
            cache[j] = sim.stable
            counts = sim.counts
            rates = np.full(1, math.nan) if sim.growth_rate is None else sim.growth_rate
            probes.append(SimulationProbe(
                round(j * resolution, 12), sim.stable, bool(sim.collided.any()), float(sim.final_error.max()),
                sim.verdict, counts[Verdict.CONVERGED], counts[Verdict.DIVERGING], counts[Verdict.INCONCLUSIVE],
                float(np.nanmax(rates)) if np.any(np.isfinite(rates)) else math.nan))
        return cache[j]

    j_top = int(math.floor(upper / resolution + 1e-9))
    lo, hi = 0, j_top + 1
    if isinstance(bracket, str):
        if bracket != "exact":
            raise InvalidValueError(f"bracket must be (lo, hi), 'exact' or None; got {bracket!r}")
        lo, hi = _exact_bracket(road, K, resolution, j_top, stable, sim_options.get("reaction_delay", 0.0), phases)
    elif bracket is not None:
        a = max(1, int(math.floor(bracket[0] / resolution)))
        b = min(j_top, int(math.ceil(bracket[1] / resolution)))
        if a < b and stable(a) and not stable(b):
            lo, hi = a, b
    top = round(j_top * resolution, 12)
    if hi == j_top + 1 and stable(j_top):
        return SimulationHoldLimit(top, tuple(probes), resolution, top, deadline.spent)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return SimulationHoldLimit(round(lo * resolution, 12), tuple(probes), resolution, top, deadline.spent)


def _exact_bracket(road, K, resolution, j_top, stable, reaction_delay, phases=None) -> tuple[int, int]:
    """Grid bracket ``(lo, hi)`` around the exact periodic limit; ``(0, j_top + 1)`` if it fails."""
    loop = road.sampled_data(K) if phases is None else sd.StaggeredLoop(road.sampled_data(K), phases)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        exact = sd.periodic_hold_limit(loop, reaction_delay=reaction_delay)
    full = (0, j_top + 1)
    if exact == 0 or exact.bounded or exact - 0.1 >= j_top * resolution:
        return full  # no bracket inside the search range (0, upper]
    hi = min(j_top, int(math.ceil((exact + 0.1) / resolution)))
    if stable(hi):
        return full
    width = 0.1
    while True:
        lo = int(math.floor((exact - width) / resolution))
        if lo < 1:
            return 0, hi
        if stable(lo):
            return lo, hi
        hi, width = lo, 3 * width
