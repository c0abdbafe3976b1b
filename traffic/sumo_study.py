"""SUMO beside the certificates: each ring's limits, both simulators' verdicts at holds around them, and how
closely the two simulators' IDM drivers agree.

For each ring (by default the Sugiyama and Stern presets, IDM drivers): the
exact periodic, lifted and Prop. 2 limits of the H2-guided loop; our
simulator's and SUMO's verdicts and speed spreads without guidance and at
holds that are fractions of the exact limit; and, from one start without
guidance, the largest velocity and position differences between the two
simulators over the first seconds (before the wave's growth magnifies them).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from sampledata.errors import InvalidValueError

from .idm import IDM
from .limits import hold_limits
from .presets import PRESETS
from .ring import RingRoad
from .road import Road
from .simulate import simulate
from .sumo import simulate_sumo
from .sweep import checkpoint_part, resume

__all__ = ["SumoLimitRow", "SumoRunRow", "SumoAgreementRow", "sumo_study", "FRACTIONS", "ENGINES"]

#: The holds, as fractions of each ring's exact periodic limit (0: no guidance).
FRACTIONS = (0.0, 0.5, 0.8, 0.95, 1.05, 1.3)
#: The simulators.
ENGINES = ("numba", "sumo")


@dataclass(frozen=True)
class SumoLimitRow:
    """A ring's hold limits (s) and string criterion (1/s^2), with the seconds they took."""

    road: str
    exact: float
    lifted: float
    lk: float
    string_stability: float
    seconds: float


@dataclass(frozen=True)
class SumoRunRow:
    """One simulator's runs at one hold: the overall verdict, converged runs, the largest speed spread and growth."""

    road: str
    engine: str
    fraction: float
    hold: float
    verdict: str
    converged: int
    trajectories: int
    speed_spread: float
    growth_rate: float
    seconds: float


@dataclass(frozen=True)
class SumoAgreementRow:
    """The two simulators from one start without guidance: largest differences up to `horizon` s."""

    road: str
    horizon: float
    max_dv: float
    max_dp: float


def _largest(values) -> float:
    finite = [float(x) for x in values if math.isfinite(x)]
    return max(finite) if finite else math.nan


def sumo_study(
    roads: Mapping[str, Road] | None = None,
    fractions: Sequence[float] = FRACTIONS,
    *,
    trajectories: int = 5,
    horizon: float = 300.0,
    seed: int = 0,
    agreement: Sequence[float] = (10.0, 30.0),
    checkpoint=None,
) -> tuple[tuple[SumoLimitRow, ...], tuple[SumoRunRow, ...], tuple[SumoAgreementRow, ...]]:
    """Both simulators beside the exact and certified limits of each ring.

    Parameters
    ----------
    roads : mapping of str to RingRoad, optional
        Rings of IDM drivers by name (default: the Sugiyama and Stern presets).
    fractions : sequence of float, optional
        Holds as fractions of each ring's exact periodic limit; 0 is the ring without guidance.
    trajectories, horizon, seed : optional
        Runs per hold (each from its own random start, the same in both simulators), simulated time (s), seed.
    agreement : sequence of float, optional
        The horizons (s) over which the two simulators' uncontrolled runs from one start are compared.
    checkpoint : path, optional
        Base of three JSON-lines files (``.limits``, ``.runs``, ``.agreement`` inserted before the suffix).

    Returns
    -------
    limits : tuple of SumoLimitRow
    runs : tuple of SumoRunRow
    agreement : tuple of SumoAgreementRow
    """
    roads = {name: p.road() for name, p in PRESETS.items()} if roads is None else dict(roads)
    for name, road in roads.items():
        if not isinstance(road, RingRoad) or not all(isinstance(d, IDM) for d in road.drivers):
            raise InvalidValueError(f"roads[{name!r}] must be a RingRoad of IDM drivers (SUMO runs its IDM)")
    fractions = tuple(float(f) for f in fractions)
    if not fractions or any(not (math.isfinite(f) and f >= 0) for f in fractions):
        raise InvalidValueError(f"fractions must be numbers >= 0 (0: no guidance); got {fractions!r}")

    def limit(name: str) -> SumoLimitRow:
        t0 = time.perf_counter()
        road = roads[name]
        lim = hold_limits(road, gains[name])
        return SumoLimitRow(name, float(lim.exact), float(lim.lifted), float(lim.lk), float(lim.string_stability),
                            time.perf_counter() - t0)

    gains = {name: road.h2_controller() for name, road in roads.items()}
    limits = resume(checkpoint_part(checkpoint, "limits"),
                  SumoLimitRow, list(roads), lambda r: r.road, limit)
    exact = {r.road: r.exact for r in limits}

    def runs(key) -> SumoRunRow:
        name, engine, fraction = key
        road = roads[name]
        guided = fraction > 0
        hold = fraction * exact[name] if guided else 1.0
        K = gains[name] if guided else None
        engine_fn = simulate_sumo if engine == "sumo" else simulate
        t0 = time.perf_counter()
        sim = engine_fn(road, K, hold, trajectories=trajectories, horizon=horizon, seed=seed, settle=0.0,
                        record_every=0.5)
        return SumoRunRow(name, engine, fraction, sim.hold if guided else math.nan, sim.verdict.label,
                          int(sim.converged.sum()), trajectories, _largest(sim.speed_spread),
                          _largest(sim.growth_rate), time.perf_counter() - t0)

    keys = [(name, engine, f) for name in roads if name in exact for f in fractions for engine in ENGINES]
    rows = resume(checkpoint_part(checkpoint, "runs"),
                  SumoRunRow, keys, lambda r: (r.road, r.engine, r.fraction), runs)

    def agree(key) -> SumoAgreementRow:
        name, span = key
        opts = dict(trajectories=1, horizon=span, seed=seed, settle=0.0, diverge=0.0, record_every=0.1)
        theirs, ours = simulate_sumo(roads[name], None, 1.0, **opts), simulate(roads[name], None, 1.0, **opts)
        return SumoAgreementRow(name, span, float(np.abs(theirs.velocities - ours.velocities).max()),
                                float(np.abs(theirs.positions - ours.positions).max()))

    spans = [(name, float(s)) for name in roads for s in agreement]
    agreed = resume(checkpoint_part(checkpoint, "agreement"),
                  SumoAgreementRow, spans, lambda r: (r.road, r.horizon), agree)
    return limits, rows, agreed
