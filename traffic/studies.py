"""The paper's studies as tables: each returns frozen rows and can resume from a checkpoint.

Every study takes ``checkpoint=path``: finished rows are appended to that
JSON-lines file as soon as they are computed and read back on the next call,
so a long run that is interrupted loses nothing it had finished.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Iterable, Sequence, cast

import numpy as np

import sampledata as sd
from sampledata.errors import InvalidValueError

from .limits import hold_limits, table_value
from .ovm import OVM
from .ring import RingRoad
from .road import Road
from .simulate import simulate
from .simulated_limit import simulation_hold_limit
from .sweep import resume

__all__ = [
    "PAPER_TABLE_III",
    "PAPER_K_MULT",
    "PAPER_TABLE_II",
    "SENSITIVITY_SWEEPS",
    "JOINT_SCENARIOS",
    "DesignRow",
    "SensitivityRow",
    "LyapunovPartsRow",
    "lyapunov_parts",
    "ErrorRow",
    "table_iii",
    "scenario",
    "sensitivity",
    "table_ii",
    "magnitude_error_study",
    "vanishing_error_study",
    "reaction_delay_study",
    "resume",
    "PAPER_RESOLUTION",
    "SCAN_CAP",
]


#: Li, Dong & Wu, Table III: simulation hold limits (s) of Cor. 1 designs at Delta_in = 1, ..., 8.
#: The paper's search granularity (T_step = 0.01 s) and the studies' exact scan range (s).
PAPER_RESOLUTION = 0.01
SCAN_CAP = 100.0

PAPER_TABLE_III = (2.71, 3.33, 4.55, 4.54, 4.3, 4.19, 4.09, 3.87)
#: Li, Dong & Wu, Sec. VI: simulation hold limits (s) of the rescaled H2 gain quoted in the text.
PAPER_K_MULT = {0.005: 2.84, 0.2: 4.78, 1.0: 1.66}


@dataclass(frozen=True)
class DesignRow:
    """Table III: a gain designed by Cor. 1 at ``delta_in`` and its hold limits."""

    delta_in: float
    objective: str
    certified: bool
    exact: float
    simulation: float
    gain: tuple[float, ...]
    #: What the simulation finds one grid step above `simulation`: "diverging", "inconclusive"
    #: (neither within the horizon) or "capped" (stable at the top of the search range); "" if not recorded.
    simulation_verdict: str = ""


#: Li, Dong & Wu, Table II: (min, max) of the Lyapunov bound (s) and of the OVM
#: string-stability criterion over each sweep of Fig. 4 (None: not reported).
PAPER_TABLE_II = {
    "length": ((1.07e-3, 1.81e-2), (-7.74e-1, -5.99e-2)),
    "n": ((7.70e-4, 3.19e-3), (-7.62e-1, 2.94e-2)),
    "s_st": ((6.82e-4, 1.68e-3), (-1.29, -1.67e-1)),
    "s_go": ((6.88e-4, 0.56e-3), (-1.28, -2.79e-1)),  # sic: the paper prints ".56e-3" as the maximum
    "v_max": ((6.79e-5, 1.72e-3), (-5.17, 1.76e-2)),
    "alpha": ((9.65e-4, 1.89e-3), (-1.30, -8.66e-2)),
    "beta": ((7.44e-5, 1.56e-3), (-2.45, -3.16e-2)),
    "k_mult": ((0.0, 3.02e-3), None),
    "gamma_s": ((1.08e-4, 1.47e-3), None),
    "gamma_v": ((5.60e-4, 1.17e-3), None),
}

#: Fig. 4: the ten parameters varied one at a time. The paper does not list its
#: values; these keep L / n inside (s_st, s_go) and bracket the defaults.
SENSITIVITY_SWEEPS = {
    "length": (280.0, 320.0, 360.0, 400.0, 440.0, 480.0, 520.0),
    "n": (16, 18, 20, 22, 25, 28),
    "s_st": (1.0, 3.0, 5.0, 7.0, 9.0),
    "s_go": (30.0, 33.0, 35.0, 38.0, 41.0),
    "v_max": (23.0, 26.0, 30.0, 34.0, 38.0),
    "alpha": (0.2, 0.4, 0.6, 0.8, 1.0),
    "beta": (0.5, 0.7, 0.9, 1.1, 1.2),
    "k_mult": (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0),
    "gamma_s": (0.005, 0.01, 0.03, 0.1, 0.3),
    "gamma_v": (0.05, 0.1, 0.15, 0.3, 0.5),
}

#: Fig. 4(b): seven joint (alpha, beta, s_st, s_go) scenarios. The paper's values are in an image we
#: do not have; these follow its text: s_st up, s_go down, alpha down, beta up, s* = 20 m kept inside.
JOINT_SCENARIOS = tuple(
    {"alpha": round(0.6 - 0.05 * k, 4), "beta": round(0.9 + 0.05 * k, 4), "s_st": 5.0 + k, "s_go": 35.0 - 1.5 * k}
    for k in range(7))

#: The sweeps that vary the paper's OVM (on alike OVM drivers only).
OVM_PARAMETERS = ("alpha", "beta", "s_st", "s_go", "v_max")


@dataclass(frozen=True)
class SensitivityRow:
    """Fig. 4: hold limits with one Table I parameter at `value`, the rest at their defaults."""

    parameter: str
    value: float
    simulation: float
    exact: float
    lk: float
    lyapunov: float
    string_stability: float
    #: What the simulation finds one grid step above `simulation` (see :class:`DesignRow`).
    simulation_verdict: str = ""


@dataclass(frozen=True)
class ErrorRow:
    """Fig. 8: one error level, simulation beside theory.

    ``simulated`` is the ultimate bound (non-vanishing error) or the
    simulation hold limit (vanishing error, reaction delay); ``theory`` the
    matching Lyapunov quantity (Prop. 3 or 5, c' = c'' = 1); ``exact`` the
    exact periodic limit and ``lk`` the Lyapunov-Krasovskii certificate where
    they exist (reaction delay), else nan. ``verdict`` is the verdict of the
    runs (ultimate bound) or what the simulation finds one grid step above the
    hold limit ("diverging", "inconclusive", "capped"); "" if not recorded.
    """

    level: float
    simulated: float
    theory: float
    exact: float = math.nan
    lk: float = math.nan
    verdict: str = ""


def _exact(sys, reaction_delay: float = 0.0) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        return table_value(sd.periodic_hold_limit(sys, h_max=SCAN_CAP, reaction_delay=reaction_delay))


def table_iii(
    road: Road | None = None,
    deltas: Sequence[float] = (1, 2, 3, 4, 5, 6, 7, 8),
    objectives: Sequence[str] = ("feasibility", "max_margin"),
    *,
    epsilon: float = 1.0,
    checkpoint=None,
    **sim_options,
) -> tuple[DesignRow, ...]:
    """Cor. 1 designs at each ``Delta_in`` and their simulation hold limits (paper Table III).

    Parameters
    ----------
    road : RingRoad, optional
        Default: Table I's ring.
    deltas : sequence of float
        Design hold lengths ``Delta_in`` (s).
    objectives : sequence of {"feasibility", "max_margin"}
        Cor. 1 objectives (see :func:`sampledata.lk_state_feedback`).
    epsilon : float, optional
        Cor. 1's tuning parameter (the paper: 1).
    checkpoint : path, optional
        JSON-lines file of finished rows; a rerun resumes from it.
    **sim_options
        Passed to :func:`traffic.simulation_hold_limit`.

    Returns
    -------
    tuple of DesignRow
        One row per ``(delta, objective)``.
    """
    road = road or RingRoad()
    plant = road.plant(reduced=True)

    def compute(item):
        delta_in, objective = item
        res = sd.lk_state_feedback(plant, delta_in, epsilon, objective=objective)
        if not res.designed:
            return DesignRow(float(delta_in), objective, False, 0.0, 0.0, (), "not designed")
        K = road.full_gain(res.K)
        exact = _exact(road.sampled_data(K))
        sim = simulation_hold_limit(road, K, bracket="exact", **sim_options)
        return DesignRow(float(delta_in), objective, res.certified, exact, sim.delta, tuple(float(v) for v in K[0]),
                         sim.above)

    keys = [(float(d), o) for d in deltas for o in objectives]
    return resume(checkpoint, DesignRow, keys, lambda r: (r.delta_in, r.objective), compute)


def check_parameter(parameter: str, road: Road | None = None) -> None:
    """Raise :class:`~sampledata.errors.InvalidValueError` unless `parameter` can be swept on `road`.

    Parameters
    ----------
    parameter : str
        A key of :data:`SENSITIVITY_SWEEPS` or ``"joint"``.
    road : Road, optional
        An OVM parameter needs alike OVM drivers.
    """
    if parameter not in SENSITIVITY_SWEEPS and parameter != "joint":
        raise InvalidValueError(f"parameter must be 'joint' or one of {sorted(SENSITIVITY_SWEEPS)}; "
                                f"got {parameter!r}")
    if road is None or not (parameter in OVM_PARAMETERS or parameter == "joint"):
        return
    if not road.homogeneous:
        raise InvalidValueError(f"varying {parameter} changes one driver model: road must have alike drivers")
    if not isinstance(road.drivers[0], OVM):
        raise InvalidValueError(f"{parameter} is a parameter of the paper's OVM; the drivers are "
                                f"{type(road.drivers[0]).__name__} (sweep length, n, k_mult, gamma_s or gamma_v)")


def scenario(parameter: str, value: float, road: RingRoad | None = None) -> tuple[RingRoad, np.ndarray]:
    """The ring and its H2 gain with one Table I parameter set to `value`.

    Parameters
    ----------
    parameter : str
        A key of :data:`SENSITIVITY_SWEEPS`: ``length``, ``n``, an OVM
        parameter, ``k_mult``, ``gamma_s`` or ``gamma_v``; or ``joint``, with
        `value` the number (1-7) of a :data:`JOINT_SCENARIOS` scenario.
    value : float
    road : RingRoad, optional
        The scenario the others keep (default: Table I).

    Returns
    -------
    ring : RingRoad
    K : ndarray, shape (1, 2n)
        Its H2 gain (full coordinates).
    """
    road = road or RingRoad()
    check_parameter(parameter, road)
    n, length, ovm = road.n, road.length, road.model
    driver = road.drivers[0]
    weights = {"k_mult": 1.0, "gamma_s": 0.03, "gamma_v": 0.15}
    if parameter == "n":
        if float(value) != int(value):
            raise InvalidValueError(f"n must be an integer; got {value!r}")
        n = int(value)
    elif parameter == "length":
        length = float(value)
    elif parameter in OVM_PARAMETERS:
        ovm = dataclasses.replace(cast(OVM, driver), **{parameter: float(value)})
    elif parameter == "joint":
        if value not in range(1, len(JOINT_SCENARIOS) + 1):
            raise InvalidValueError(f"a joint scenario is numbered 1..{len(JOINT_SCENARIOS)}; got {value!r}")
        ovm = dataclasses.replace(cast(OVM, driver), **JOINT_SCENARIOS[int(value) - 1])
    else:
        weights[parameter] = float(value)
    ring = RingRoad(n, length, ovm, road.guidance)
    return ring, ring.h2_controller(weights["gamma_s"], weights["gamma_v"], k_mult=weights["k_mult"])


def sensitivity(
    parameter: str,
    values: Sequence[float] | None = None,
    road: RingRoad | None = None,
    *,
    checkpoint=None,
    **sim_options,
) -> tuple[SensitivityRow, ...]:
    """Fig. 4: simulation, exact, LK and Lyapunov hold limits and the OVM criterion over one sweep.

    Parameters
    ----------
    parameter : str
        See :func:`scenario`.
    values : sequence of float, optional
        Default :data:`SENSITIVITY_SWEEPS[parameter]`.
    road : RingRoad, optional
        Base scenario (default: Table I).
    checkpoint : path, optional
        JSON-lines file of finished rows, keyed by ``(parameter, value)``.
    **sim_options
        Passed to :func:`traffic.simulation_hold_limit` (the paper: search
        in ``(0, 10]`` s).

    Returns
    -------
    tuple of SensitivityRow
        One row per value, in order.
    """
    check_parameter(parameter, road)
    if values is None:
        values = range(1, len(JOINT_SCENARIOS) + 1) if parameter == "joint" else SENSITIVITY_SWEEPS[parameter]

    def compute(key):
        ring, K = scenario(parameter, key[1], road)
        lim = hold_limits(ring, K, lifted=False)
        sim = simulation_hold_limit(ring, K, bracket="exact", **sim_options)
        return SensitivityRow(parameter, key[1], sim.delta, lim.exact, lim.lk, lim.lyapunov, lim.string_stability,
                              sim.above)

    keys = [(parameter, float(v)) for v in values]
    return resume(checkpoint, SensitivityRow, keys, lambda r: (r.parameter, r.value), compute)


@dataclass(frozen=True)
class LyapunovPartsRow:
    """Fig. 5: the parts of Prop. 1's bound with one Table I parameter at `value`."""

    parameter: str
    value: float
    sigma_max_P: float
    sigma_max_A: float
    sigma_max_A1: float
    bound: float


def lyapunov_parts(parameter: str, values: Sequence[float] | None = None, road: RingRoad | None = None,
                   *, checkpoint=None) -> tuple[LyapunovPartsRow, ...]:
    """The denominator parts of Prop. 1 and the bound along one parameter (Fig. 5: L, n, v_max, alpha).

    Parameters
    ----------
    parameter : str
        As in :func:`scenario`.
    values : sequence of float, optional
        Default: the parameter's sensitivity sweep.
    road : RingRoad, optional
        The scenario the others keep.
    checkpoint : path, optional
        JSON-lines file of finished rows.

    Returns
    -------
    tuple of LyapunovPartsRow
    """
    check_parameter(parameter)
    values = SENSITIVITY_SWEEPS[parameter] if values is None else values

    def compute(key):
        ring, K = scenario(parameter, key[1], road)
        b = sd.lyapunov_hold_bound(ring.sampled_data(K))
        return LyapunovPartsRow(parameter, key[1], b.sigma_max_P, b.sigma_max_A, b.sigma_max_A1, b.delta)

    keys = [(parameter, float(v)) for v in values]
    return resume(checkpoint, LyapunovPartsRow, keys, lambda r: (r.parameter, r.value), compute)


def table_ii(rows: Iterable[SensitivityRow]) -> dict[str, tuple[tuple[float, float], tuple[float, float]]]:
    """Table II from sensitivity rows.

    Parameters
    ----------
    rows : iterable of SensitivityRow

    Returns
    -------
    dict
        Per parameter, ``((min, max) of the Lyapunov bound, (min, max) of the OVM criterion)``.
    """
    out: dict[str, list] = {}
    for r in rows:
        out.setdefault(r.parameter, []).append((r.lyapunov, r.string_stability))
    return {k: ((min(a for a, _ in v), max(a for a, _ in v)), (min(b for _, b in v), max(b for _, b in v)))
            for k, v in out.items()}


def _velocity_rows(road: Road) -> np.ndarray:
    """``Bd`` of the paper, ``diag(0, 1, ..., 0, 1)``, in the ring's reduced coordinates."""
    full = np.diag(np.tile([0.0, 1.0], road.n))
    return road.S @ full @ road.T


def magnitude_error_study(road: Road | None = None, levels: Sequence[float] = (0.0, 0.05, 0.1, 0.2, 0.3),
                          hold: float = 1.66, *, checkpoint=None, **sim_options) -> tuple[ErrorRow, ...]:
    """Ultimate bound versus non-vanishing error ``d_nv`` at a fixed hold (Fig. 8 top).

    Parameters
    ----------
    road : RingRoad, optional
        Default: Table I's ring, with its H2 gain.
    levels : sequence of float
        Error sizes ``d_nv`` (m/s^2).
    hold : float
        The hold of every run (s).
    checkpoint : path, optional
        JSON-lines file of finished rows; a rerun resumes from it.
    **sim_options
        Passed to the simulator (``trajectories``, ``seed``, ``horizon``, ...).

    Returns
    -------
    tuple of ErrorRow
        One row per level, in order.
    """
    road = road or RingRoad()
    K = road.h2_controller()
    sys = road.sampled_data(K)
    Bd = _velocity_rows(road)

    def compute(level):
        sim = simulate(road, K, hold, d_nv=level, record_every=None, **sim_options)
        return ErrorRow(float(level), sim.ultimate_bound, sd.lyapunov_ultimate_bound(sys, level, Bd=Bd).bound,
                        verdict=sim.verdict.label)

    return resume(checkpoint, ErrorRow, [float(v) for v in levels], lambda r: r.level, compute)


def vanishing_error_study(road: Road | None = None, levels: Sequence[float] = (0.0, 0.04, 0.08, 0.12, 0.13, 0.14),
                          *, checkpoint=None, **sim_options) -> tuple[ErrorRow, ...]:
    """Simulation hold limit versus vanishing error ``d_v`` beside Prop. 3 (Fig. 8 bottom left).

    Parameters
    ----------
    road : RingRoad, optional
        Default: Table I's ring, with its H2 gain.
    levels : sequence of float
        Error sizes ``d_v`` (relative to ``||x||``).
    checkpoint : path, optional
        JSON-lines file of finished rows; a rerun resumes from it.
    **sim_options
        Passed to the simulator (``trajectories``, ``seed``, ``horizon``, ...).

    Returns
    -------
    tuple of ErrorRow
        One row per level, in order.
    """
    road = road or RingRoad()
    K = road.h2_controller()
    sys = road.sampled_data(K)
    Bd = _velocity_rows(road)

    def compute(level):
        sim = simulation_hold_limit(road, K, bracket="exact", d_v=level, **sim_options)
        return ErrorRow(float(level), sim.delta, sd.lyapunov_hold_bound(sys, d_v=level, Bd=Bd).delta,
                        verdict=sim.above)

    return resume(checkpoint, ErrorRow, [float(v) for v in levels], lambda r: r.level, compute)


def reaction_delay_study(road: Road | None = None, levels: Sequence[float] = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5),
                         *, D_v: float = 1.0, lk: bool = True, checkpoint=None, **sim_options) -> tuple[ErrorRow, ...]:
    """Simulation hold limit versus reaction delay, beside Prop. 5 and the exact delayed limit (Fig. 8 bottom right).

    Parameters
    ----------
    road : RingRoad, optional
        Default: Table I's ring, with its H2 gain.
    levels : sequence of float
        Reaction delays Sigma (s).
    D_v : float, optional
        Prop. 5's smoothness constant.
    lk : bool, optional
        Also the LK reaction-delay certificate (about a minute per level on
        the default ring).
    checkpoint : path, optional
        JSON-lines file of finished rows; a rerun resumes from it.
    **sim_options
        Passed to the simulator (``trajectories``, ``seed``, ``horizon``, ...).

    Returns
    -------
    tuple of ErrorRow
        One row per level, in order.
    """
    road = road or RingRoad()
    K = road.h2_controller()
    sys = road.sampled_data(K)

    def compute(level):
        exact = _exact(sys, level)
        sim = simulation_hold_limit(road, K, bracket="exact", reaction_delay=level, **sim_options)
        theory = sd.lyapunov_hold_bound(sys, reaction_delay=level, D_v=D_v).delta
        cert = math.nan
        if lk:
            upper = exact if 0 < exact < math.inf else None
            cert = 0.0 if exact == 0 else sd.lk_hold_limit(sys, PAPER_RESOLUTION, upper=upper,
                                                           reaction_delay=level).delta
        return ErrorRow(float(level), sim.delta, theory, exact, cert, sim.above)

    return resume(checkpoint, ErrorRow, [float(v) for v in levels], lambda r: r.level, compute)
