"""The open road's wave question: does a guided vehicle keep a braking head's wave from growing?

A head vehicle brakes (:class:`traffic.HeadBrake`); the platoon behind it
passes the velocity dip down. For each position of the guided vehicle and
each hold the study measures, in the nonlinear simulation at a small dip
(near-linear), how much the dip has grown at the tail (peak and L2 ratios of
``v_n - v*`` to ``v_0 - v*``), beside the level Prop. 4 certifies for every
hold pattern up to that hold: ``||x||_2 <= gamma ||v_0 - v*||_2`` from the
head's velocity to the whole state (``B_d`` the head's column). Since
``||v_n - v*||_2 <= ||x||_2``, the measured L2 ratio never exceeds gamma; the
level is a bound on every state, so it can sit far above the tail's ratio.
The uncontrolled platoon (the guided vehicle an ordinary OVM driver) is the
reference: with the default drivers it is string unstable and amplifies.

The gain is the road's H2 gain (:meth:`traffic.Road.h2_controller`): the LQR
gain of the continuous plant, which is also the H2-optimal state feedback
from the head's velocity (or any disturbance entering anywhere: with the
whole state measured the optimal H2 gain does not depend on ``B_d``) to
``z = [Q^(1/2) x; R^(1/2) u]`` with the paper's weights.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Sequence

import sampledata as sd
from sampledata.errors import InvalidValueError

from .open_road import OpenRoad
from .road import Road
from .scenarios import HeadBrake, wave_amplification
from .simulate import simulate
from .sweep import resume

__all__ = ["WaveRow", "wave_study", "wave_system"]


@dataclass(frozen=True)
class WaveRow:
    """One guided position and hold of the wave study (``position`` 0: the uncontrolled platoon).

    Attributes
    ----------
    position : int
        The guided vehicle (1..n), or 0 for the platoon without guidance.
    hold : float
        Hold (s); 0 for the uncontrolled platoon.
    peak, l2 : float
        Simulated amplification at the tail: ``max |v_n - v*| / max |v_0 - v*|``
        and the ratio of L2 norms (``inf`` after a collision).
    level : float
        Prop. 4's certified L2 gain from ``v_0 - v*`` to the state for every
        hold pattern up to `hold` (``inf``: not certified).
    exact : float
        Exact periodic hold limit of this position (nan without guidance).
    """

    position: int
    hold: float
    peak: float
    l2: float
    level: float
    exact: float


def wave_system(road: OpenRoad, K) -> sd.SampledDataSystem:
    """The held loop of an open road with the head's velocity as the disturbance ``d``.

    Parameters
    ----------
    road : OpenRoad
    K : array_like, shape (ninputs, 2n)

    Returns
    -------
    sampledata.SampledDataSystem
        ``sys.Bw`` is the head's input column.
    """
    plant = road.plant(disturbance=True)
    return sd.SampledDataSystem(plant, road.check_gain(K), inputs=list(plant.input_labels[:-1]))


def wave_study(
    road: Road | None = None,
    positions: Sequence[int] | None = None,
    holds: Sequence[float] = (0.25, 0.5, 1.0, 1.5, 2.0),
    *,
    brake: HeadBrake = HeadBrake(depth=0.5),
    horizon: float = 200.0,
    record_every: float = 0.05,
    checkpoint=None,
) -> tuple[WaveRow, ...]:
    """Wave amplification versus hold and guided position, simulation beside Prop. 4.

    Parameters
    ----------
    road : OpenRoad, optional
        The platoon (its own `guided` is replaced by each position); default
        10 vehicles at 20 m with the paper's drivers.
    positions : sequence of int, optional
        Guided positions; default near the head, in the middle and at the
        tail: ``(1, n // 2, n)``.
    holds : sequence of float
        Holds (s).
    brake : HeadBrake
        The head's braking event (small, so that the run is near-linear).
    horizon, record_every : float
        Simulated time and recording step (s): the wave must have passed.
    checkpoint : path, optional
        JSON-lines file of finished rows, keyed by ``(position, hold)``.

    Returns
    -------
    tuple of WaveRow
        The uncontrolled platoon first, then one row per position and hold.
    """
    road = OpenRoad(n=10) if road is None else road
    if road.closed:
        raise InvalidValueError(f"road must be an OpenRoad; got {type(road).__name__}")
    n = road.n
    positions = (1, n // 2, n) if positions is None else tuple(int(p) for p in positions)

    def placed(p: int) -> OpenRoad:
        return OpenRoad(n, road.equilibrium[0], p, road.model, road.guidance)

    roads = {p: placed(p) for p in positions}  # validates every position
    # from equilibrium: the wave is the head's alone, not a random start's
    sim_options: dict[str, Any] = dict(trajectories=1, horizon=horizon, record_every=record_every, head=brake,
                                       perturbation=(0.0, 0.0))

    def amplification(r: OpenRoad, K, hold: float) -> tuple[float, float]:
        sim = simulate(r, K, hold, **sim_options)
        return (math.inf, math.inf) if sim.collided.any() else wave_amplification(sim)

    def compute(key):
        p, hold = key
        if p == 0:
            return WaveRow(0, 0.0, *amplification(road, None, 1.0), math.inf, math.nan)
        r = roads[p]
        K = r.h2_controller()
        sys = wave_system(r, K)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sd.HoldLimitWarning)
            exact = float(sd.periodic_hold_limit(sys))
        # beyond the periodic limit no certificate exists: no solve
        level = sd.hinf_min_gamma(sys, hold).gamma if hold < exact else math.inf
        return WaveRow(p, float(hold), *amplification(r, K, hold), float(level), exact)

    keys = [(0, 0.0)] + [(p, float(h)) for p in positions for h in holds]
    return resume(checkpoint, WaveRow, keys, lambda row: (row.position, row.hold), compute)
