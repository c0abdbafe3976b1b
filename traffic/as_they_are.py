"""Drivers as they are: the holds certified and exact against the drivers' action step, beside both simulators.

For each action step ``T`` (the human drivers deciding every ``T`` s, every
one at ``k T``): the exact periodic limit of the instruction's hold (every
driver in step with it from 0, :func:`sampledata.multirate_periodic_limit`),
the hold certified for every pattern of gaps from ``T`` and every offset of
the drivers' clock (:func:`sampledata.multirate_hold_limit`, on the 0.1 s
grid), and our simulator's and SUMO's verdicts at the hold run: 0.9 times the
certified one (on the grid) where one is certified, else 0.9 times the exact
one (then the runs are evidence of what the certificate could not promise).
Rows for the rounded instructions (:func:`traffic.instructions.rounded_band`)
and the comfortable accelerations (:func:`traffic.safety.safe_perturbation`)
are the study's two other tables.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

import sampledata as sd
from sampledata.errors import InvalidValueError

from .idm import IDM
from .instructions import rounded_band
from .ring import RingRoad
from .safety import paper_box, safe_perturbation
from .simulate import simulate
from .sweep import checkpoint_part, resume

__all__ = ["ActionStepRow", "QuantumRow", "BoundsRow", "action_step_study", "ACTION_STEPS", "GRID"]

#: The action steps (s) of the study.
ACTION_STEPS = (0.1, 0.5, 1.0, 1.5)
#: The grid of the certificate and the runs' holds (s): SUMO's step.
GRID = 0.1


@dataclass(frozen=True)
class ActionStepRow:
    """One action step: the exact and certified holds (s), the hold run and the verdicts of both simulators."""

    action_step: float
    exact: float
    certified: float
    hold: float
    ours: str
    ours_collided: int
    sumo: str
    sumo_collided: int
    trajectories: int
    seconds: float


@dataclass(frozen=True)
class QuantumRow:
    """Instructions rounded to `quantum`: the certified band, the exact periodic one and the runs' worst end."""

    quantum: float
    hold: float
    dv: float
    ds: float
    periodic_dv: float
    run_dv: float
    seconds: float


@dataclass(frozen=True)
class BoundsRow:
    """Instructions saturated to ``[lo, hi]``: the box never saturated, and the runs from its corners."""

    lo: float
    hi: float
    hold: float
    scale: float
    converged: int
    trajectories: int
    seconds: float


def _verdict(sim) -> tuple[str, int]:
    return sim.verdict.label, int(sim.collided.sum())


def action_step_study(
    road: RingRoad,
    K: ArrayLike | None = None,
    steps: Sequence[float] = ACTION_STEPS,
    *,
    quanta: Sequence[float] = (0.25, 0.5, 1.0),
    bounds: Sequence[tuple[float, float]] = ((-3.0, 2.0), (-1.0, 0.5)),
    hold: float = 1.0,
    trajectories: int = 5,
    sumo: bool = True,
    checkpoint=None,
) -> tuple[tuple[ActionStepRow, ...], tuple[QuantumRow, ...], tuple[BoundsRow, ...]]:
    """The three tables of the study (module notes), resumable.

    Parameters
    ----------
    road : RingRoad
        A ring of IDM drivers (SUMO runs its IDM).
    K : array_like, shape (ninputs, 2n), optional
        Full-coordinate gain (the road's H2 controller by default).
    steps : sequence of float, optional
        Action steps (s), multiples of 0.1 s.
    quanta : sequence of float, optional
        Quanta of the rounded instructions (m/s^2).
    bounds : sequence of (float, float), optional
        Comfortable accelerations (m/s^2).
    hold : float, optional
        The hold (s) of the rounded and saturated rows (drivers who react continuously).
    trajectories : int, optional
        Runs per row and simulator.
    sumo : bool, optional
        Also run SUMO (its verdict is "not run" otherwise).
    checkpoint : path, optional
        Base of three JSON-lines files (``.steps``, ``.quanta``, ``.bounds`` inserted before the suffix).

    Returns
    -------
    steps, quanta, bounds : tuples of ActionStepRow, QuantumRow, BoundsRow
    """
    if not isinstance(road, RingRoad) or not all(isinstance(d, IDM) for d in road.drivers):
        raise InvalidValueError("road must be a RingRoad of IDM drivers (SUMO runs its IDM)")
    steps = tuple(float(T) for T in steps)
    if not steps or any(not (T > 0 and abs(T / GRID - round(T / GRID)) < 1e-9) for T in steps):
        raise InvalidValueError(f"steps must be positive multiples of {GRID} s; got {steps!r}")
    gain = road.h2_controller() if K is None else road.check_gain(K)

    def step_row(T: float) -> ActionStepRow:
        from .sumo import simulate_sumo

        t0 = time.perf_counter()
        slow = road.with_action_step(T)
        loop = slow.multirate_loop(gain, GRID, step=GRID)
        exact = sd.multirate_periodic_limit(slow.multirate_loop(gain, 0.01, step=0.01), 1).delta
        cert = sd.multirate_hold_limit(loop)
        certified = cert.delta if cert.certified else 0.0
        held = round(math.floor(0.9 * (certified or exact) / GRID + 1e-9) * GRID, 9)
        if held <= 0:  # no periodic hold is stable: nothing to run
            return ActionStepRow(T, exact, certified, math.nan, "no stable hold", 0, "no stable hold", 0, 0,
                                 time.perf_counter() - t0)
        ours = _verdict(simulate(slow, gain, held, trajectories=trajectories))
        theirs = _verdict(simulate_sumo(slow, gain, held, trajectories=trajectories)) if sumo else ("not run", 0)
        return ActionStepRow(T, exact, certified, held, *ours, *theirs, trajectories, time.perf_counter() - t0)

    def quantum_row(q: float) -> QuantumRow:
        t0 = time.perf_counter()
        band = rounded_band(road, gain, hold, q)
        sim = simulate(road, gain, hold, trajectories=trajectories, quantum=q, settle=0.0)
        v = sim.velocities[:, -60:]
        worst = float(np.nanmax(np.abs(v - road.equilibrium[1])))
        return QuantumRow(q, hold, band.dv, band.ds, band.periodic_dv, worst, time.perf_counter() - t0)

    def bounds_row(b: tuple[float, float]) -> BoundsRow:
        t0 = time.perf_counter()
        res = safe_perturbation(road, gain, hold, accel_bounds=b)
        signs = np.random.default_rng(0).choice([-1.0, 1.0], size=(trajectories, 2 * road.n))
        corners = signs * paper_box(road)[1] * res.paper_scale
        sim = simulate(road, gain, hold, trajectories=trajectories, start=corners, accel_bounds=b)
        return BoundsRow(b[0], b[1], hold, res.paper_scale, int(sim.converged.sum()), trajectories,
                         time.perf_counter() - t0)

    a = resume(checkpoint_part(checkpoint, "steps"),
                  ActionStepRow, steps, lambda r: r.action_step, step_row)
    q = resume(checkpoint_part(checkpoint, "quanta"),
                  QuantumRow, [float(x) for x in quanta], lambda r: r.quantum, quantum_row)
    keyed = [(float(lo), float(hi)) for lo, hi in bounds]
    c = resume(checkpoint_part(checkpoint, "bounds"),
                  BoundsRow, keyed, lambda r: (r.lo, r.hi), bounds_row)
    return a, q, c
