"""Design for a hold on a road: the operator's question, and every design family on one footing.

"Drivers can follow an instruction refreshed every ``hold`` seconds; which
controller settles the road best, certified for every hold up to that?"
:func:`design_for_hold` answers with :func:`sampledata.design_for_hold` on the
road's plant and the paper's H2 weights as the cost, and checks the answer in
the nonlinear simulation. :func:`design_study` sets the paper's designs (the
H2 gain times ``k_mult``, Cor. 1) beside the held-optimal ``lqrd`` gains: each
with its exact periodic limit, its certified limit, its simulation limit and
its held cost at its certified hold.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

import sampledata as sd
from sampledata.results import Result

from .limits import table_value
from .ring import RingRoad
from .road import Road
from .simulate import Simulation, simulate
from .simulated_limit import simulation_hold_limit
from .studies import PAPER_RESOLUTION, SCAN_CAP
from .sweep import resume

__all__ = ["RoadDesign", "FrontRow", "design_for_hold", "design_study", "PAPER_DESIGN_LIMITS"]

#: The paper's best simulated hold limits of designed gains: Table III's best
#: Cor. 1 design (4.55 s at Delta_in = 3) and the H2 gain scaled by 0.2 (4.78 s).
PAPER_DESIGN_LIMITS = {"Cor. 1, Delta_in = 3 (Table III)": 4.55, "H2 x 0.2 (Fig. 4)": 4.78}


@dataclass(frozen=True, repr=False)
class RoadDesign(Result):
    """The cheapest gain certified for every hold up to `hold`, checked in simulation.

    Attributes
    ----------
    hold : float
    K : ndarray, shape (1, 2n), or None
        Full-coordinate gain; None when nothing was certified.
    design : sampledata.HoldDesign
        The search and its certificate (analysis coordinates).
    simulation : Simulation or None
        The nonlinear check at the periodic hold `hold` (None without a gain).
    """

    hold: float
    K: NDArray[np.float64] | None
    design: sd.HoldDesign
    simulation: Simulation | None

    @property
    def certified(self) -> bool:
        return self.design.certified

    @property
    def delta(self) -> float:
        """The longest hold certified, as on a certificate (the field `hold`)."""
        return self.hold

    def summary(self) -> str:
        """The design, its certificate and the simulation check, in a few lines.

        Returns
        -------
        str
        """
        first, *rest = self.design.summary().splitlines()
        lines = [f"RoadDesign for every hold up to {self.hold:g} s: " + first.split(": ", 1)[1], *rest]
        if self.simulation is not None:
            lines.append(f"  simulation at the periodic hold {self.hold:g} s: {self.simulation.verdict.label} "
                         f"({int(self.simulation.collided.sum())} collided)")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        """The answer as plain data (the CLI's JSON).

        Returns
        -------
        dict
            ``gain`` (one list, or one per guided vehicle when there are
            several), ``certified``, ``certificate`` (the method),
            ``exact_periodic``, ``simulation`` (converged without collision),
            ``cost`` (held at the periodic hold), ``guaranteed_cost`` (the
            verified bound over every hold pattern up to `hold`), ``method``
            and the lqrd candidate (nan for the lifted design).
        """
        sim = self.simulation
        return {
            "hold": self.hold,
            "gain": None if self.K is None else (self.K[0] if self.K.shape[0] == 1 else self.K).tolist(),
            "certified": self.certified,
            "certificate": self.design.certificate.form.name if self.design.certificate.form else None,
            "margin": self.design.certificate.margin,
            "exact_periodic": self.design.exact_periodic,
            "simulation": None if sim is None else bool(sim.stable),
            "simulation_verdict": None if sim is None else sim.verdict.label,
            "collisions": None if sim is None else int(sim.collided.sum()),
            "cost": self.design.cost,
            "guaranteed_cost": self.design.guaranteed_cost,
            "method": self.design.method,
            "lqrd_design_hold": self.design.design_hold,
            "scale": self.design.scale,
        }


def design_for_hold(road: Road, delta: float | None = None, *, method: str = "lqrd", certificate: str = "lk",
                    weights: dict | None = None, check: bool = True, hold: float | None = None,
                    **sim_options) -> RoadDesign:
    """The operator's question: the cheapest gain certified for every hold up to `delta`.

    The road's :func:`sampledata.design_for_hold`, in the same order (the plant
    and weights come from the road), checked in simulation.

    Parameters
    ----------
    road : RingRoad or OpenRoad
    delta : float
        Longest hold (s), > 0.
    method : {"lqrd", "lifted"}, optional
        The design: the lqrd family, or the lifted guaranteed-cost synthesis
        (see :func:`sampledata.design_for_hold`).
    certificate : {"lk", "lifted"}, optional
        The certificate of the lqrd candidates.
    weights : dict, optional
        ``gamma_s``, ``gamma_v``, ``gamma_u`` of the cost (Table I by default).
    check : bool, optional
        Simulate the answer at the periodic hold `delta`.
    hold : float, optional
        Deprecated spelling of `delta`; warns.
    **sim_options
        Passed to :func:`traffic.simulate`.

    Returns
    -------
    RoadDesign
    """
    if hold is not None:
        warnings.warn("traffic.design_for_hold(..., hold=) is deprecated: the longest hold is delta, as in "
                      "sampledata.design_for_hold", DeprecationWarning, stacklevel=2)
        delta = hold if delta is None else delta
    if delta is None:
        raise sd.InvalidValueError("delta (the longest hold, s) is required")
    Q, R = road.cost_weights(**(weights or {}))
    design = sd.design_for_hold(road.analysis_plant(), Q, R, delta, method=method, certificate=certificate)
    if design.K is None:
        return RoadDesign(design.hold, None, design, None)
    K = road.full_gain(design.K)
    sim = simulate(road, K, design.hold, record_every=None, **sim_options) if check else None
    return RoadDesign(design.hold, K, design, sim)


@dataclass(frozen=True)
class FrontRow:
    """One design of :func:`design_study` and its hold limits and cost.

    Attributes
    ----------
    family : str
        ``"H2 x k_mult"``, ``"Cor. 1 feasibility"``, ``"Cor. 1 max_margin"`` or ``"lqrd"``.
    parameter : float
        ``k_mult``, ``Delta_in`` or the lqrd design hold (s).
    exact : float
        Exact periodic limit (s; inf: none up to 100 s).
    certified : float
        Prop. 2 limit (s), certified for aperiodic holds.
    simulation : float
        Simulation hold limit (s) in the paper's search range.
    cost : float
        Held cost at the certified hold (inf when nothing is certified).
    simulation_verdict : str
        What the simulation finds one grid step above `simulation` ("diverging", "inconclusive",
        "capped"; "" if not recorded).
    gain_norm : float
        Norm of the full-coordinate gain.
    """

    family: str
    parameter: float
    exact: float
    certified: float
    simulation: float
    cost: float
    gain_norm: float
    simulation_verdict: str = ""


def design_study(
    road: Road | None = None,
    k_mults: Sequence[float] = (1.0, 0.5, 0.2, 0.1, 0.05),
    deltas_in: Sequence[float] = (1.0, 3.0, 5.0, 8.0),
    lqrd_holds: Sequence[float] = (1.0, 2.0, 3.0, 5.0, 8.0, 10.0, 15.0, 20.0),
    *,
    checkpoint=None,
    **sim_options,
) -> tuple[FrontRow, ...]:
    """Every design family on one footing: limits and held cost at the certified hold.

    Parameters
    ----------
    road : RingRoad, optional
        Default: Table I's ring; the cost is the paper's H2 weights.
    k_mults : sequence of float
        Scales of the H2 gain.
    deltas_in : sequence of float
        Cor. 1 design holds (both objectives).
    lqrd_holds : sequence of float
        lqrd design holds.
    checkpoint : path, optional
        JSON-lines file of finished rows; a rerun resumes from it.
    **sim_options
        Passed to :func:`traffic.simulation_hold_limit`.

    Returns
    -------
    tuple of FrontRow
    """
    road = road or RingRoad()
    Q, R = road.cost_weights()
    plant = road.analysis_plant()
    K_h2 = road.h2_controller()

    def gain(family: str, parameter: float) -> NDArray[np.float64] | None:
        if family == "H2 x k_mult":
            return parameter * K_h2
        if family == "lqrd":
            return road.full_gain(sd.lqrd(plant, Q, R, parameter).K)
        res = sd.lk_state_feedback(plant, parameter, objective=family.split()[-1])
        return road.full_gain(res.K) if res.designed and res.K is not None else None

    def compute(key):
        family, parameter = key
        K = gain(family, parameter)
        if K is None:
            return FrontRow(family, parameter, 0.0, 0.0, 0.0, math.inf, math.nan, "not designed")
        sys = road.sampled_data(K)
        exact = sd.periodic_hold_limit(sys, h_max=SCAN_CAP)
        lk = sd.lk_hold_limit(sys, PAPER_RESOLUTION, upper=exact)
        cost = sd.held_cost(sys, Q, R, lk.delta) if lk.delta > 0 else math.inf
        sim = simulation_hold_limit(road, K, bracket="exact", **sim_options)
        return FrontRow(family, float(parameter), table_value(exact), lk.delta, sim.delta, cost,
                        float(np.linalg.norm(K)), sim.above)

    keys = [("H2 x k_mult", float(k)) for k in k_mults]
    keys += [(f"Cor. 1 {o}", float(d)) for o in ("feasibility", "max_margin") for d in deltas_in]
    keys += [("lqrd", float(h)) for h in lqrd_holds]
    return resume(checkpoint, FrontRow, keys, lambda r: (r.family, r.parameter), compute)
