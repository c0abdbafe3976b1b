"""The paper's studies as tables: each returns frozen rows and can resume from a checkpoint.

Every study takes ``checkpoint=path``: finished rows are appended to that
JSON-lines file as soon as they are computed and read back on the next call,
so a long run that is interrupted loses nothing it had finished.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import warnings
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

import numpy as np

import sampledata as sd

from .ring import RingRoad
from .simulate import simulate, simulation_hold_limit

__all__ = [
    "PAPER_TABLE_III",
    "PAPER_K_MULT",
    "DesignRow",
    "KMultRow",
    "ErrorRow",
    "table_iii",
    "k_mult_curve",
    "magnitude_error_study",
    "vanishing_error_study",
    "reaction_delay_study",
]


#: Li, Dong & Wu, Table III: simulation hold limits (s) of Cor. 1 designs at Delta_in = 1, ..., 8.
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


@dataclass(frozen=True)
class KMultRow:
    """Hold limits of the H2 gain scaled by ``k_mult`` (Fig. 4, control parameters)."""

    k_mult: float
    exact: float
    lk: float
    lyapunov: float
    simulation: float


@dataclass(frozen=True)
class ErrorRow:
    """Fig. 8: one error level, simulation beside theory.

    ``simulated`` is the ultimate bound (non-vanishing error) or the
    simulation hold limit (vanishing error, reaction delay); ``theory`` the
    matching Lyapunov quantity (Prop. 3 or 5, c' = c'' = 1); ``exact`` the
    exact periodic limit and ``lk`` the Lyapunov-Krasovskii certificate where
    they exist (reaction delay), else nan.
    """

    level: float
    simulated: float
    theory: float
    exact: float = math.nan
    lk: float = math.nan


def _resume(checkpoint, row_type, keys: Iterable, key_of: Callable, compute: Callable) -> tuple:
    """Rows for `keys`, read from `checkpoint` where done, else computed and appended."""
    path = pathlib.Path(checkpoint) if checkpoint is not None else None
    done = {}
    if path is not None and path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                data = {k: tuple(v) if isinstance(v, list) else v for k, v in json.loads(line).items()}
                row = row_type(**data)
                done[key_of(row)] = row
    rows = []
    for key in keys:
        if key not in done:
            done[key] = compute(key)
            if path is not None:
                with path.open("a") as fh:
                    fh.write(json.dumps(dataclasses.asdict(done[key])) + "\n")
        rows.append(done[key])
    return tuple(rows)


def _exact(sys, reaction_delay: float = 0.0) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        return sd.periodic_hold_limit(sys, reaction_delay=reaction_delay)


def table_iii(
    road: RingRoad | None = None,
    deltas: Sequence[float] = (1, 2, 3, 4, 5, 6, 7, 8),
    objectives: Sequence[str] = ("feasibility", "max_margin"),
    *,
    epsilon: float = 1.0,
    checkpoint=None,
    **sim_options,
) -> tuple[DesignRow, ...]:
    """Cor. 1 designs at each ``Delta_in`` and their simulation hold limits (paper Table III)."""
    road = road or RingRoad()
    plant = road.plant(reduced=True)

    def compute(item):
        delta_in, objective = item
        res = sd.lk_state_feedback(plant, delta_in, epsilon, objective=objective)
        if not np.all(np.isfinite(res.K)):
            return DesignRow(float(delta_in), objective, False, 0.0, 0.0, ())
        K = road.full_gain(res.K)
        exact = _exact(road.sampled_data(K))
        sim = simulation_hold_limit(road, K, bracket="exact", **sim_options).delta
        return DesignRow(float(delta_in), objective, res.certified, exact, sim, tuple(float(v) for v in K[0]))

    keys = [(float(d), o) for d in deltas for o in objectives]
    return _resume(checkpoint, DesignRow, keys, lambda r: (r.delta_in, r.objective), compute)


def k_mult_curve(
    road: RingRoad | None = None,
    k_mults: Sequence[float] = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0),
    *,
    checkpoint=None,
    **sim_options,
) -> tuple[KMultRow, ...]:
    """Hold limits of the rescaled H2 controller versus ``k_mult`` (paper: 4.78 s at 0.2)."""
    road = road or RingRoad()
    K0 = road.h2_controller()

    def compute(k):
        K = k * K0
        sys = road.sampled_data(K)
        exact = _exact(sys)
        lk = sd.lk_hold_limit(sys, upper=exact if 0 < exact < math.inf else None).delta
        lyap = sd.lyapunov_hold_bound(sys).delta
        sim = simulation_hold_limit(road, K, bracket="exact", **sim_options).delta
        return KMultRow(float(k), exact, lk, lyap, sim)

    return _resume(checkpoint, KMultRow, [float(k) for k in k_mults], lambda r: r.k_mult, compute)


def _velocity_rows(road: RingRoad) -> np.ndarray:
    """``Bd`` of the paper, ``diag(0, 1, ..., 0, 1)``, in the ring's reduced coordinates."""
    full = np.diag(np.tile([0.0, 1.0], road.n))
    return road.S @ full @ road.T


def magnitude_error_study(road: RingRoad | None = None, levels: Sequence[float] = (0.0, 0.05, 0.1, 0.2, 0.3),
                          hold: float = 1.66, *, checkpoint=None, **sim_options) -> tuple[ErrorRow, ...]:
    """Ultimate bound versus non-vanishing error ``d_nv`` at a fixed hold (Fig. 8 top)."""
    road = road or RingRoad()
    K = road.h2_controller()
    sys = road.sampled_data(K)
    Bd = _velocity_rows(road)

    def compute(level):
        sim = simulate(road, K, hold, d_nv=level, record_every=None, **sim_options)
        return ErrorRow(float(level), sim.ultimate_bound, sd.lyapunov_ultimate_bound(sys, level, Bd=Bd).bound)

    return _resume(checkpoint, ErrorRow, [float(v) for v in levels], lambda r: r.level, compute)


def vanishing_error_study(road: RingRoad | None = None, levels: Sequence[float] = (0.0, 0.04, 0.08, 0.12, 0.13, 0.14),
                          *, checkpoint=None, **sim_options) -> tuple[ErrorRow, ...]:
    """Simulation hold limit versus vanishing error ``d_v`` beside Prop. 3 (Fig. 8 bottom left)."""
    road = road or RingRoad()
    K = road.h2_controller()
    sys = road.sampled_data(K)
    Bd = _velocity_rows(road)

    def compute(level):
        sim = simulation_hold_limit(road, K, bracket="exact", d_v=level, **sim_options).delta
        return ErrorRow(float(level), sim, sd.lyapunov_hold_bound(sys, d_v=level, Bd=Bd).delta)

    return _resume(checkpoint, ErrorRow, [float(v) for v in levels], lambda r: r.level, compute)


def reaction_delay_study(road: RingRoad | None = None, levels: Sequence[float] = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5),
                         *, D_v: float = 1.0, lk: bool = True, checkpoint=None, **sim_options) -> tuple[ErrorRow, ...]:
    """Simulation hold limit versus reaction delay, beside Prop. 5, the exact delayed limit
    and (``lk=True``, about a minute per level on the default ring) the LK certificate
    (Fig. 8 bottom right)."""
    road = road or RingRoad()
    K = road.h2_controller()
    sys = road.sampled_data(K)

    def compute(level):
        exact = _exact(sys, level)
        sim = simulation_hold_limit(road, K, bracket="exact", reaction_delay=level, **sim_options).delta
        theory = sd.lyapunov_hold_bound(sys, reaction_delay=level, D_v=D_v).delta
        cert = math.nan
        if lk:
            upper = exact if 0 < exact < math.inf else None
            cert = 0.0 if exact == 0 else sd.lk_hold_limit(sys, upper=upper, reaction_delay=level).delta
        return ErrorRow(float(level), sim, theory, exact, cert)

    return _resume(checkpoint, ErrorRow, [float(v) for v in levels], lambda r: r.level, compute)
