"""What every simulation engine shares: checked inputs, random starts, instruction times and the verdicts.

The rules are those :mod:`traffic.simulate` documents; the compiled kernel and
Eclipse SUMO (:mod:`traffic.sumo`) both run a :class:`Plan` and hand what they
measured to :func:`judge`.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sampledata.errors import InvalidValueError
from sampledata.validation import as_positive

from .road import Road
from .scenarios import head_profile
from .verdict import Verdict

#: The paper's uniform initial perturbation: half-widths of position (m) and velocity (m/s).
PAPER_PERTURBATION = (7.5, 4.5)


def default_perturbation(road: Road) -> tuple[float, float]:
    """The initial perturbation's half-widths a road's runs start from by default (m, m/s).

    The paper's :data:`PAPER_PERTURBATION` for point vehicles (the OVM's); for
    vehicles of a length (the IDM's, the FVDM's) each half-width is at most a
    quarter of the smallest equilibrium gap and of ``v*``, so that no run
    starts with vehicles overlapping or standing (the paper's 7.5 m would on
    Sugiyama's ring, whose gaps are 5.45 m).

    Parameters
    ----------
    road : Road

    Returns
    -------
    (float, float)
    """
    if all(d.length == 0 for d in road.drivers):
        return PAPER_PERTURBATION
    gap = min(float(s) - d.length for d, s in zip(road.drivers, road.spacings))
    return min(PAPER_PERTURBATION[0], gap / 4), min(PAPER_PERTURBATION[1], road.equilibrium[1] / 4)


class InitialOverlapWarning(UserWarning):
    """Random initial positions put a vehicle on or behind its leader."""


class Plan(NamedTuple):
    """A checked run: the road, its gain and every array an engine reads (built by :func:`plan`)."""

    road: Road
    K: NDArray[np.float64]
    mode: int  # 0 uncontrolled, 1 acceleration, 2 velocity guidance
    ring: bool
    s_star: float
    v_star: float
    nsteps: int
    dt: float
    horizon: float
    p0: NDArray[np.float64]
    v0: NDArray[np.float64]
    sigma: NDArray[np.float64]
    head_v: NDArray[np.float64]
    hold_steps: int
    updates: NDArray[np.int64]
    acts: NDArray[np.int64]
    channels: NDArray[np.int64]
    rec: int
    nrec: int
    window_start: int
    tol: float
    settle: float
    diverge: float
    d_nv: float
    d_v: float
    lengths: NDArray[np.float64]
    sampled: NDArray[np.float64]
    controlled: bool
    act_steps: int  # the drivers' decision interval in steps (1: every step)
    quantum: float  # instructions rounded to its multiples (0: not rounded)
    bounds: tuple[float, float]  # then saturated to them ((-inf, inf): not)


def plan(road: Road, K: ArrayLike | None, hold: Any, *, trajectories: int, horizon: float, dt: float, seed: int,
         record_every: float | None, tol: float, settle: float, diverge: float, d_nv: float, d_v: float,
         reaction_delay: Any, perturbation: tuple[float, float] | None, head: Any, offsets: ArrayLike | None,
         start: ArrayLike | None, quantum: float | None = None,
         bounds: tuple[float, float] | None = None) -> Plan:
    """Every input of a run checked, and what an engine needs: starts, instruction steps, recording (see simulate)."""
    if not isinstance(road, Road):
        raise InvalidValueError(f"road must be a Road (RingRoad or OpenRoad); got {type(road).__name__}")
    ring = road.closed
    if ring and head is not None:
        raise InvalidValueError("head is the open road's head vehicle; a RingRoad has none")
    if not isinstance(trajectories, (int, np.integer)) or trajectories < 1:
        raise InvalidValueError(f"trajectories must be an integer >= 1; got {trajectories!r}")
    dt = as_positive(dt, "dt")
    act_steps = action_steps(road, dt)
    quantum = 0.0 if quantum is None else as_positive(quantum, "quantum")
    bounds = accel_bounds(bounds, road.guidance)
    horizon = as_positive(horizon, "horizon")
    random_delay = is_distribution(reaction_delay)
    if np.ndim(hold) == 2:
        hold = np.asarray(hold, dtype=float)
        if hold.shape[0] != trajectories or hold.shape[1] < 1 or not np.all(np.isfinite(hold)) or np.any(hold <= 0):
            raise InvalidValueError(f"hold as an array must hold positive holds, shape (trajectories={trajectories}, "
                                    f"nholds >= 1); got shape {hold.shape}")
        random_hold, mean_hold = True, float(hold.mean())
    else:
        random_hold = is_distribution(hold)
        mean_hold = mean_of(hold, "hold", positive=True) if random_hold else as_positive(hold, "hold")
    if mean_hold < dt:
        raise InvalidValueError(f"hold must be >= dt={dt}; got {mean_hold}")
    if not random_delay:
        as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    else:
        mean_of(reaction_delay, "reaction_delay", positive=False)
    for name, val in (("tol", tol), ("settle", settle), ("diverge", diverge), ("d_nv", d_nv), ("d_v", d_v)):
        as_positive(val, name, allow_zero=True)
    n = road.n
    Kv = np.zeros((road.ninputs, 2 * n)) if K is None else np.array(road.check_gain(K), dtype=float)
    mode = 0 if K is None else (1 if road.guidance == "acceleration" else 2)
    s_star, v_star = road.equilibrium
    nsteps = int(round(horizon / dt))
    ds, dv = default_perturbation(road) if perturbation is None else perturbation
    if road.homogeneous:
        offset = 0 if ring else 1  # the open road's head is at 0 m, vehicle 1 one spacing behind it
        places = -(np.arange(n) + offset) * s_star
    else:
        places = -np.cumsum(road.spacings) + (road.spacings[0] if ring else 0.0)
    # run j draws from its own stream: its start is the same however many runs are asked for
    streams = [np.random.default_rng([seed, 0, j]) for j in range(trajectories)]
    p0 = places + np.array([r.uniform(-ds, ds, size=n) for r in streams])
    v0 = v_star + np.array([r.uniform(-dv, dv, size=n) for r in streams])
    if start is not None:
        x0 = np.asarray(start, dtype=float)
        if x0.shape != (trajectories, 2 * n) or not np.all(np.isfinite(x0)):
            raise InvalidValueError(f"start must hold finite perturbations of shape (trajectories={trajectories}, "
                                    f"2n={2 * n}); got shape {x0.shape}")
        p0, v0 = places + x0[:, 0::2], v_star + x0[:, 1::2]
    first = (p0[:, -1:] + road.length) if ring else np.zeros((trajectories, 1))
    gaps = np.concatenate([first - p0[:, :1], p0[:, :-1] - p0[:, 1:]], axis=1)
    lengths = np.array([d.length for d in road.drivers], dtype=float)
    overlap = np.any(gaps <= lengths, axis=1)
    if np.any(overlap):
        # With s* < 2 * ds the paper's perturbation can start vehicles overlapping.
        how = "the given starts" if start is not None else f"position perturbation +-{ds:g} m"
        warnings.warn(f"{int(overlap.sum())} of {trajectories} trajectories start with a "
                      f"non-positive gap, vehicles overlapping (s* = {s_star:g} m, {how}); they count as collisions",
                      InitialOverlapWarning, stacklevel=3)
    sigma = np.array([r.integers(0, 2, size=n) for r in streams], dtype=float)
    if d_nv == 0.0 and d_v == 0.0:
        sigma[:] = 0.0
    else:
        settle = 0.0  # errors never vanish entirely: keep the whole horizon for the ultimate bound
    head_v = np.zeros(0) if ring else head_profile(head, np.arange(nsteps + 1, dtype=np.float64) * float(dt), v_star)
    if not ring:
        settle = diverge = 0.0
    hold_steps = max(1, int(round(mean_hold / dt)))
    starts = offset_steps(offsets, road, random_hold, hold_steps * dt, dt)
    updates, acts, channels = instruction_steps(hold, reaction_delay, trajectories, nsteps, dt, hold_steps, seed,
                                                starts)
    rec = 0 if record_every is None else max(1, int(round(as_positive(record_every, "record_every") / dt)))
    nrec = nsteps // rec + 1 if rec else 0
    window_start = int(math.floor(0.9 * nsteps))
    sampled = np.full((trajectories, nsteps // hold_steps + 1), np.nan)
    return Plan(road, Kv, mode, ring, s_star, v_star, nsteps, dt, horizon, p0, v0, sigma, head_v, hold_steps,
                updates, acts, channels, rec, nrec, window_start, float(tol), float(settle), float(diverge),
                float(d_nv), float(d_v), lengths, sampled, K is not None, act_steps, quantum, bounds)


def accel_bounds(bounds: tuple[float, float] | None, guidance: str = "acceleration") -> tuple[float, float]:
    """``(lo, hi)`` of the saturated instruction, checked: ``lo < 0 < hi``, acceleration guidance only."""
    if bounds is None:
        return -math.inf, math.inf
    try:
        lo, hi = (float(x) for x in bounds)
    except (TypeError, ValueError):
        raise InvalidValueError(f"accel_bounds must be two numbers (lo, hi) in m/s^2; got {bounds!r}") from None
    if not (lo < 0 < hi):
        raise InvalidValueError(f"accel_bounds must have lo < 0 < hi (m/s^2), the equilibrium's 0 inside; got "
                                f"({lo:g}, {hi:g})")
    if guidance != "acceleration":
        raise InvalidValueError("accel_bounds saturate an acceleration instruction: use guidance='acceleration'")
    return lo, hi


def action_steps(road: Road, dt: float) -> int:
    """``road.action_step`` in steps of `dt` (1 when the drivers react continuously), or an error naming it."""
    if road.action_step is None:
        return 1
    k = round(road.action_step / dt)
    if k < 1 or abs(road.action_step - k * dt) > 1e-9 * max(dt, road.action_step):
        raise InvalidValueError(f"the road's action_step must be a positive multiple of the step dt={dt:g} s; got "
                                f"{road.action_step:g} s")
    return int(k)


def is_distribution(x: Any) -> bool:
    return hasattr(x, "rvs") and hasattr(x, "mean")


def mean_of(dist: Any, name: str, *, positive: bool) -> float:
    """The mean of a timing distribution, whose support must be >= 0 (> 0 for holds) and mean finite."""
    lo, mean = float(dist.support()[0]), float(dist.mean())
    if not math.isfinite(mean) or lo < 0 or (positive and mean <= 0):
        raise InvalidValueError(f"{name} as a distribution needs a support in [0, inf) and a finite mean "
                                f"{'> 0' if positive else '>= 0'}; got support from {lo:g}, mean {mean:g}")
    return mean


def offset_steps(offsets: ArrayLike | None, road: Road, random_hold: bool, hold: float,
             dt: float) -> NDArray[np.int64] | None:
    """Staggered offsets in steps (None: every input at once), validated."""
    if offsets is None:
        return None
    if random_hold:
        raise InvalidValueError("offsets stagger a periodic hold; hold is a distribution or an array of holds")
    o = np.asarray(offsets, dtype=float) if np.ndim(offsets) else np.full(1, float(offsets))  # type: ignore[arg-type]
    if o.shape != (road.ninputs,) or not np.all(np.isfinite(o)) or np.any(o < 0) or np.any(o >= hold):
        raise InvalidValueError(f"offsets must be one time in [0, hold={hold:g}) s per guided vehicle, shape "
                                f"({road.ninputs},); got {offsets!r}")
    return np.rint(o / dt).astype(np.int64)


def instruction_steps(hold: Any, delay: Any, trajectories: int, nsteps: int, dt: float, hold_steps: int,
            seed: int, starts: NDArray[np.int64] | None = None
            ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """The steps at which each trajectory's instructions are computed, from which each acts, and their inputs.

    Periodic: every `hold_steps` steps, each acting ``round(delay / dt)`` later;
    with `starts`, input ``c``'s instructions from step ``starts[c]`` on (the
    channel of each event; -1: every input at once).
    Random: holds drawn per trajectory until the horizon is covered (at least
    one step each), delays per instruction, from each trajectory's own stream
    of `seed` (the same whatever the number of trajectories).
    The rows are padded past the horizon.
    """
    streams = [np.random.default_rng([seed, 1, j]) for j in range(trajectories)]
    if isinstance(hold, np.ndarray):  # every trajectory's own holds, the last repeated past the horizon
        steps = np.maximum(1, np.rint(hold / dt)).astype(np.int64)
        covered = int(steps.sum(axis=1).min())
        if covered <= nsteps:
            more = (nsteps - covered) // int(steps[:, -1].min()) + 2
            steps = np.concatenate([steps, np.repeat(steps[:, -1:], more, axis=1)], axis=1)
        updates = np.concatenate([np.zeros((trajectories, 1), dtype=np.int64), np.cumsum(steps, axis=1)], axis=1)
        chan = np.full(updates.shape[1], -1, dtype=np.int64)
    elif is_distribution(hold):
        blocks, total = [], np.zeros(trajectories, dtype=np.int64)
        width = max(8, 2 * nsteps // hold_steps)
        while total.min() <= nsteps:  # each block covers the horizon on average twice
            h = np.maximum(1, np.rint(np.array([hold.rvs(size=width, random_state=r) for r in streams]) / dt))
            blocks.append(h.astype(np.int64))
            total += blocks[-1].sum(axis=1)
        steps = np.concatenate(blocks, axis=1)
        updates = np.concatenate([np.zeros((trajectories, 1), dtype=np.int64), np.cumsum(steps, axis=1)], axis=1)
        count = int(np.max(np.sum(updates <= nsteps, axis=1)))
        updates = updates[:, :count + 1]
        chan = np.full(updates.shape[1], -1, dtype=np.int64)
    else:
        row = np.arange(nsteps // hold_steps + 2, dtype=np.int64) * hold_steps
        chan = np.full(row.size, -1, dtype=np.int64)
        if starts is not None:
            row = (starts[:, None] + row[None, :]).ravel()
            chan = np.repeat(np.arange(starts.size), chan.size)
            order = np.argsort(row, kind="stable")
            row, chan = row[order], chan[order]
        updates = np.broadcast_to(row, (trajectories, row.size)).copy()
    channels = np.broadcast_to(chan, updates.shape).copy()
    if is_distribution(delay):  # its support is in [0, inf) (checked by the caller)
        lags = np.rint(np.array([delay.rvs(size=updates.shape[1], random_state=r) for r in streams])
                       / dt).astype(np.int64)
    else:
        lags = np.full(updates.shape, int(round(delay / dt)), dtype=np.int64)
    return updates, updates + lags, channels


def growth_rates(sampled: NDArray[np.float64], interval: float) -> NDArray[np.float64]:
    """Growth rate (1/s) of each row of sampled norms over the second half of its samples.

    The second half is split into two windows of ``w`` samples; the rate is
    ``ln(max of the later window / max of the earlier) / (w interval)``, which
    an oscillation does not disturb as long as a window spans its period.
    Rows end at their first nan (a run stopped early); rows with fewer than 8
    samples, or all zero, give nan.

    Parameters
    ----------
    sampled : ndarray, shape (trajectories, samples)
    interval : float
        Time between samples (s).

    Returns
    -------
    ndarray, shape (trajectories,)
    """
    out = np.full(sampled.shape[0], np.nan)
    for j, row in enumerate(sampled):
        m = int(np.argmax(np.isnan(row))) if np.isnan(row).any() else row.size
        w = m // 4
        if w < 2:
            continue
        early, late = row[m - 2 * w:m - w].max(), row[m - w:m].max()
        if early > 0 and late > 0:
            out[j] = math.log(late / early) / (w * interval)
    return out


def judge(run: Plan, collided, settled, diverged, window, x0, steps):
    """Each trajectory's verdict from what an engine measured (the rules in :mod:`traffic.simulate`).

    Returns
    -------
    converged : ndarray of bool
    verdicts : tuple of Verdict
    rate : ndarray
        Growth rates of the sampled norms (1/s).
    finished : ndarray of bool
        The runs that covered the whole horizon.
    """
    if not run.ring:
        # the scale of the disturbance; with none at all, the spacing's
        x0 = np.maximum(x0, np.abs(run.head_v - run.v_star).max() or run.s_star)
    finished = steps >= run.nsteps
    converged = ~collided & ~diverged & (settled | (finished & (window <= run.tol * x0)))
    rate = growth_rates(run.sampled, run.hold_steps * run.dt)
    diverging = collided | diverged | (finished & ~converged & ((rate > 0) | (window >= x0)))
    verdicts = tuple(Verdict.CONVERGED if c else Verdict.DIVERGING if d else Verdict.INCONCLUSIVE
                     for c, d in zip(converged, diverging))
    return converged, verdicts, rate, finished
