"""Designs for a hold side by side: H2, Cor. 1, lqrd and the lifted guaranteed cost (Table III redone).

For each hold ``Delta`` an operator can afford, each design family gives one
gain meant for every hold up to it:

* ``"H2"``: the paper's H2 gain scaled by the largest factor of :data:`H2_SCALES`
  whose lifted certificate holds at ``Delta``;
* ``"Cor. 1 feasibility"``, ``"Cor. 1 max_margin"``: Cor. 1 at ``Delta_in = Delta``
  (the paper's Table III);
* ``"lqrd"``: :func:`sampledata.design_for_hold`, the cheapest certified gain of the lqrd family;
* ``"lifted"``: the gain of least guaranteed cost, designed by the lifted maps
  (:func:`sampledata.lifted_state_feedback`).

Every gain is then measured the same way: its certified hold (the lifted
limit, every pattern of holds up to it), its exact periodic limit, its
simulated limit, its held cost at the periodic hold ``Delta`` and its
guaranteed cost, the verified bound of the cost over every hold pattern up to
``Delta`` (inf when it is not certified there).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

import sampledata as sd
from sampledata.errors import InvalidValueError

from .limits import table_value
from .ring import RingRoad
from .road import Road
from .simulated_limit import simulation_hold_limit
from .studies import PAPER_RESOLUTION, SCAN_CAP
from .sweep import resume

__all__ = ["HoldDesignRow", "hold_designs", "FAMILIES", "H2_SCALES", "CERTIFY_SECONDS"]

#: The design families, in the order of the table.
FAMILIES = ("H2", "Cor. 1 feasibility", "Cor. 1 max_margin", "lqrd", "lifted")

#: Time budget of each gain's certified-hold search (s): a search cut short keeps the longest hold it certified.
CERTIFY_SECONDS = 120.0

#: Scales of the H2 gain tried, largest first.
H2_SCALES = (1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.12, 0.08, 0.05, 0.03, 0.02, 0.01)


@dataclass(frozen=True)
class HoldDesignRow:
    """One design for the hold `hold` and its measurements (:func:`hold_designs`).

    Attributes
    ----------
    hold : float
        The hold designed for (s).
    family : str
        One of :data:`FAMILIES`.
    designed : bool
        The family gave a gain (Cor. 1 may be infeasible, a search may find nothing certified).
    certified : float
        The gain's lifted hold limit (s, to 0.01 s): every hold pattern up to
        it is stable. Searched from the exact limit down within
        :data:`CERTIFY_SECONDS`; a search cut short keeps the longest hold it
        certified (so it is a certified hold, not always the longest).
    exact : float
        Its exact periodic limit (s; inf: none up to 100 s).
    simulation : float
        Its simulated hold limit (s; nan when not simulated).
    cost : float
        Held cost at the periodic hold `hold` (the paper's H2 weights; inf if unstable there).
    guaranteed_cost : float
        Verified bound of the cost over every hold pattern up to `hold` (inf when not certified).
    seconds : float
        Wall time of the design alone.
    gain_norm : float
        Norm of the full-coordinate gain (nan without one).
    simulation_verdict : str
        What the simulation finds one grid step above `simulation` ("" if not recorded).
    """

    hold: float
    family: str
    designed: bool
    certified: float
    exact: float
    simulation: float
    cost: float
    guaranteed_cost: float
    seconds: float
    gain_norm: float
    simulation_verdict: str = ""


def _design(road: Road, family: str, hold: float) -> NDArray[np.float64] | None:
    """The analysis-coordinate gain of `family` for `hold`, or None."""
    plant = road.analysis_plant()
    Q, R = road.cost_weights()
    if family == "H2":
        K = road.analysis_gain(road.h2_controller())
        for s in H2_SCALES:
            if sd.lifted_certificate(sd.SampledDataSystem(plant, s * K), hold).certified:
                return s * K
        return None
    if family.startswith("Cor. 1"):
        res = sd.lk_state_feedback(plant, hold, objective=family.split()[-1])
        return res.K if res.designed else None
    design = sd.design_for_hold(plant, Q, R, hold, method=family)
    return design.K


def hold_designs(
    road: Road | None = None,
    holds: Sequence[float] = (1, 2, 3, 4, 5, 6, 7, 8),
    families: Sequence[str] = FAMILIES,
    *,
    simulate: bool = True,
    checkpoint=None,
    **sim_options,
) -> tuple[HoldDesignRow, ...]:
    """Each family's design for each hold, measured alike (module notes).

    Parameters
    ----------
    road : RingRoad or OpenRoad, optional
        Default: Table I's ring; the cost is the paper's H2 weights.
    holds : sequence of float
        Holds designed for (s).
    families : sequence of str
        A selection of :data:`FAMILIES`.
    simulate : bool, optional
        Also the simulated hold limit of each gain (the slowest part).
    checkpoint : path, optional
        JSON-lines file of finished rows; a rerun resumes from it.
    **sim_options
        Passed to :func:`traffic.simulation_hold_limit`.

    Returns
    -------
    tuple of HoldDesignRow
        One row per ``(hold, family)``.
    """
    road = road or RingRoad()
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        raise InvalidValueError(f"families must be among {FAMILIES}; got {unknown}")
    Q, R = road.cost_weights()
    plant = road.analysis_plant()

    def compute(key):
        hold, family = key
        start = time.perf_counter()
        K = _design(road, family, hold)
        seconds = time.perf_counter() - start
        if K is None:
            return HoldDesignRow(hold, family, False, 0.0, 0.0, math.nan, math.inf, math.inf, seconds, math.nan,
                                 "not designed")
        sys = sd.SampledDataSystem(plant, K)
        exact = sd.periodic_hold_limit(sys, h_max=SCAN_CAP)
        # from the exact limit down, the hold itself as the fallback (not Prop. 2: minutes on a soft gain)
        lifted = sd.lifted_hold_limit(sys, PAPER_RESOLUTION, upper=float(exact), lower=hold,
                                      time_limit=CERTIFY_SECONDS)
        bound = sd.guaranteed_cost(sys, Q, R, hold)
        full = road.full_gain(K)
        sim = simulation_hold_limit(road, full, bracket="exact", **sim_options) if simulate else None
        return HoldDesignRow(hold, family, True, lifted.delta, table_value(exact),
                             math.nan if sim is None else sim.delta, sd.held_cost(sys, Q, R, hold), bound.bound,
                             seconds, float(np.linalg.norm(full)), "" if sim is None else sim.above)

    keys = [(float(h), f) for h in holds for f in families]
    return resume(checkpoint, HoldDesignRow, keys, lambda r: (r.hold, r.family), compute)
