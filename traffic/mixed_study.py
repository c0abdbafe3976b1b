"""Mixed traffic: how long instructions may be held with several guided drivers, and with drivers who differ.

:func:`penetration_study` guides ``count`` evenly spaced vehicles of a ring
(or chosen positions of an open road) with the H2 gain over all their inputs,
and gives per count

* *synchronous* instructions (every guided driver at once): the exact
  periodic limit, the lifted certificate (every hold pattern), Prop. 2 and the
  simulated limit;
* *staggered* instructions (guided driver ``i`` at ``i / count`` of each
  period): the exact limit of the period, the certified period (every cycle
  in the same order whose consecutive updates are between half and one
  ``period / count`` apart, :func:`sampledata.staggered_hold_limit`; on a
  ring of alike drivers the rotation proposes the matrices) and the
  simulated limit.

:func:`drivers_study` keeps the nominal gain and draws populations of
drivers whose parameters each lie within ``spread`` of Table I's, and gives
per population the exact and the lifted limits, and per spread the robust
certificate: one Lyapunov function for every population drawn
(:func:`sampledata.robust_hold_limit`).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

import sampledata as sd

from .drivers import random_drivers
from .ring import RingRoad
from .road import Road
from .simulated_limit import simulation_hold_limit
from .sweep import resume

__all__ = ["PenetrationRow", "DriversRow", "RobustRow", "StaggeredLimits", "penetration_study", "drivers_study",
           "staggered_limits", "evenly_spaced", "COUNTS", "SPREADS"]

#: Guided vehicles of the default ring in the penetration study (each divides 20: evenly spaced).
COUNTS = (1, 2, 4, 5, 10, 20)
#: Relative spreads of the drivers' parameters in the drivers study.
SPREADS = (0.0, 0.05, 0.1, 0.2)


def evenly_spaced(n: int, count: int) -> tuple[int, ...]:
    """``count`` positions spread evenly over ``n`` vehicles, from vehicle 1.

    Parameters
    ----------
    n, count : int

    Returns
    -------
    tuple of int
    """
    if not isinstance(count, (int, np.integer)) or not 1 <= count <= n:
        raise sd.InvalidValueError(f"count must be an integer in [1, n={n}]; got {count!r}")
    return tuple(1 + (i * n) // count for i in range(count))


@dataclass(frozen=True)
class PenetrationRow:
    """One set of guided vehicles and one timing of their instructions.

    Attributes
    ----------
    guided : str
        The guided positions, comma-separated.
    count : int
        How many.
    timing : str
        "synchronous" (every guided driver at once) or "staggered" (each at its own phase).
    exact : float
        The exact limit (s): of the hold, or of the staggered period.
    certified : float
        Synchronous: the lifted certificate's hold (every hold pattern up to
        it). Staggered: ``count`` times the certified longest gap (every cycle
        in order with consecutive updates between half and all of it).
    prop2 : float
        Prop. 2's certified hold (synchronous; nan for staggered).
    simulated : float
        The nonlinear simulation's limit (the paper's search).
    seconds : float
    """

    guided: str
    count: int
    timing: str
    exact: float
    certified: float
    prop2: float
    simulated: float
    seconds: float


@dataclass(frozen=True)
class DriversRow:
    """One population of drivers under the nominal gain.

    Attributes
    ----------
    spread : float
        Each parameter within ``spread`` (relative) of the nominal driver's.
    population : int
        Its seed.
    exact, lifted : float
        The exact periodic limit and the lifted certificate's hold (s).
    seconds : float
    """

    spread: float
    population: int
    exact: float
    lifted: float
    seconds: float


@dataclass(frozen=True)
class RobustRow:
    """One spread: one certificate for every population drawn.

    Attributes
    ----------
    spread : float
    populations : int
        How many populations the certificate covers.
    robust : float
        The common lifted certificate's hold (s).
    least_exact : float
        The least exact periodic limit of the populations (s): no common certificate exceeds it.
    seconds : float
    """

    spread: float
    populations: int
    robust: float
    least_exact: float
    seconds: float


def _with(road: Road, guided=None, model=None) -> Road:
    """The same road with other guided vehicles or drivers."""
    return road.replace(guided=guided, model=model)


def _exact(loop) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        return float(sd.periodic_hold_limit(loop))


@dataclass(frozen=True)
class StaggeredLimits:
    """A road's limits when guided driver ``i`` is refreshed at ``i / count`` of each period.

    Attributes
    ----------
    exact : float
        The exact limit of the period (s).
    certified : float
        ``count`` times `gap`: every cycle in that order whose consecutive
        updates are between half and one ``period / count`` apart (s).
    gap : float
        The certified longest gap (:func:`sampledata.staggered_hold_limit`, s).
    simulated : float
        The nonlinear simulation's limit of the period (s; nan when not simulated).
    """

    exact: float
    certified: float
    gap: float
    simulated: float


def staggered_limits(road: Road, K, resolution: float = 0.01, *, simulate: bool = True,
                     **sim_options) -> StaggeredLimits:
    """The exact, certified and simulated limits of evenly staggered instructions.

    Parameters
    ----------
    road : RingRoad or OpenRoad
    K : array_like, shape (ninputs, 2n)
    resolution : float, optional
        Grid of the certified period and the simulated limit (s).
    simulate : bool, optional
        Also the simulated limit (:func:`traffic.simulation_hold_limit` with the phases).
    **sim_options
        Passed to the simulations.

    Returns
    -------
    StaggeredLimits
        On a ring of alike drivers with evenly spaced guided vehicles, the
        rotation proposes the certificate's matrices (:meth:`RingRoad.rotation`).
    """
    p = road.ninputs
    loop = sd.StaggeredLoop(road.sampled_data(K))
    exact = _exact(loop)
    rotation = road.rotation()
    gap = sd.staggered_hold_limit(loop, resolution / p, symmetry=rotation, upper=exact / p).delta
    simulated = simulation_hold_limit(road, K, resolution, bracket="exact", phases=np.arange(p) / p,
                                      **sim_options).delta if simulate else math.nan
    return StaggeredLimits(exact, round(p * gap, 12), gap, simulated)


def penetration_study(road: Road | None = None, counts: Sequence[int] = COUNTS, *,
                      positions: Sequence[Sequence[int]] | None = None, staggered: bool = True, prop2: bool = True,
                      checkpoint=None, trajectories: int = 50, seed: int = 0, horizon: float = 300.0,
                      resolution: float = 0.01) -> tuple[PenetrationRow, ...]:
    """The hold limits against the guided vehicles, synchronous and staggered.

    Parameters
    ----------
    road : RingRoad or OpenRoad, optional
        Its drivers and guidance; its own guided vehicles are replaced. Table
        I's ring by default.
    counts : sequence of int
        Numbers of evenly spaced guided vehicles (ignored with `positions`).
    positions : sequence of sequence of int, optional
        The guided positions of each row, chosen by the user (for the open road).
    staggered : bool, optional
        Also the staggered rows.
    prop2 : bool, optional
        Also Prop. 2's limit (the slowest part for many inputs).
    checkpoint : path, optional
        JSON-lines file of finished rows; a rerun resumes from it.
    trajectories, seed, horizon : optional
        The simulations' (:func:`traffic.simulate`).
    resolution : float, optional
        Grid of the certified and simulated limits (s).

    Returns
    -------
    tuple of PenetrationRow
    """
    road = road or RingRoad()
    sets = [tuple(sorted(p)) for p in positions] if positions is not None else [
        evenly_spaced(road.n, int(c)) for c in counts]
    timings = ("synchronous", "staggered") if staggered else ("synchronous",)
    sim = dict(trajectories=trajectories, seed=seed, horizon=horizon)

    def compute(key):
        guided, timing = key
        t0 = time.perf_counter()
        mixed = _with(road, list(guided))
        K = mixed.h2_controller()
        sys = mixed.sampled_data(K)
        p = len(guided)
        if timing == "synchronous":
            exact = _exact(sys)
            lifted = sd.lifted_hold_limit(sys, resolution, upper=exact).delta
            lk = sd.lk_hold_limit(sys, resolution, upper=exact).delta if prop2 else math.nan
            simulated = simulation_hold_limit(mixed, K, resolution, bracket="exact", **sim).delta
        else:
            limits = staggered_limits(mixed, K, resolution, **sim)
            exact, lifted, lk, simulated = limits.exact, limits.certified, math.nan, limits.simulated
        return PenetrationRow(",".join(map(str, guided)), p, timing, exact, lifted, lk, simulated,
                              round(time.perf_counter() - t0, 2))

    keys = [(g, t) for g in sets for t in timings]
    return resume(checkpoint, PenetrationRow, keys, lambda r: (tuple(int(x) for x in r.guided.split(",")), r.timing),
                  compute)


def drivers_study(road: Road | None = None, spreads: Sequence[float] = SPREADS, *, populations: int = 10,
                  robust: int | None = None, checkpoint=None, resolution: float = 0.01
                  ) -> tuple[tuple[DriversRow, ...], tuple[RobustRow, ...]]:
    """The limits of random populations of drivers under the nominal gain, and one certificate for them all.

    Parameters
    ----------
    road : RingRoad, optional
        The nominal road (its drivers must be alike); its H2 gain is kept for every population.
    spreads : sequence of float
        Relative spreads in ``[0, 1)`` (:func:`traffic.drivers.random_drivers`).
    populations : int, optional
        Populations per spread (seeds 0, 1, ...; one for spread 0).
    robust : int, optional
        How many of them the common certificate covers (all by default; 0: none).
    checkpoint : path, optional
        A path stem: rows go to ``<checkpoint>.populations.jsonl`` and ``<checkpoint>.robust.jsonl``.
    resolution : float, optional
        Grid of the certified limits (s).

    Returns
    -------
    rows : tuple of DriversRow
    robust_rows : tuple of RobustRow
    """
    road = road or RingRoad()
    if not road.homogeneous:
        raise sd.InvalidValueError("road must have alike drivers: the study draws populations around them")
    K = road.h2_controller()
    covered = populations if robust is None else robust

    def system(spread, seed):
        return _with(road, model=random_drivers(road.n, spread, seed=seed, model=road.drivers[0])).sampled_data(K)

    def population(key):
        spread, seed = key
        t0 = time.perf_counter()
        sys = system(spread, seed)
        exact = _exact(sys)
        lifted = sd.lifted_hold_limit(sys, resolution, upper=exact).delta
        return DriversRow(spread, seed, exact, lifted, round(time.perf_counter() - t0, 2))

    def common(spread):
        t0 = time.perf_counter()
        systems = [system(spread, s) for s in range(covered if spread > 0 else 1)]
        least = min(_exact(s) for s in systems)
        res = sd.robust_hold_limit(systems, resolution, upper=least)
        return RobustRow(spread, len(systems), res.delta, least, round(time.perf_counter() - t0, 2))

    stem = None if checkpoint is None else str(checkpoint)
    keys = [(float(w), s) for w in spreads for s in range(populations if w > 0 else 1)]
    rows = resume(None if stem is None else stem + ".populations.jsonl", DriversRow, keys,
                  lambda r: (r.spread, r.population), population)
    robust_rows = resume(None if stem is None else stem + ".robust.jsonl", RobustRow,
                         [float(w) for w in spreads] if covered else [], lambda r: r.spread, common)
    return rows, robust_rows
