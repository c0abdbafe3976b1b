"""Nonlinear simulation of the OVM ring and open road under held guidance (the paper's experiments).

Modelling choices the paper leaves open, and what is done here:

* Forward Euler with step `dt`; a held instruction ``u_k = -K x(t_k)`` is
  recomputed every ``round(hold / dt)`` steps (holds are rounded to `dt`).
* Emergency braking on every vehicle: ``a = a_min`` when the vehicle closes
  in (``v_i > v_{i-1}``) and either ``s_i <= s_d`` or
  ``v_i^2 - v_{i-1}^2 >= 2 |a_min| (s_i - s_d)`` (the paper's test, rewritten
  so that it stays meaningful when ``s_i <= s_d``).
* Speeds are kept non-negative (no reversing); accelerations are otherwise
  not limited. ``braking_steps`` and ``clamped_steps`` count how often the two
  rules act; the tests check that the default verdicts (1.59, 1.66, 1.67,
  2.29 s) are the same with braking switched off and that no speed is ever
  clipped in a stable run.
* Three verdicts per trajectory (:class:`Verdict`): *converged* (the
  convergence test below, no collision), *diverging* (a collision, the early
  stop at ``diverge ||x(0)||``, or a run that misses the test and whose
  sampled state norm still grows over the second half of the run, measured
  growth rate > 0, or ends above ``||x(0)||``: a limit cycle) or *inconclusive*
  (neither within the horizon: decaying, but too slowly, or stopped because
  another trajectory failed). The paper's criterion, "stable" when every run
  converges without collision, is :attr:`Simulation.stable`, the same as the
  verdict *converged*; an inconclusive run is never counted as either.
* Growth rate: the sampled norms ``||x(t_k)||`` over the second half of a run,
  split in two windows; ``ln(max of the later / max of the earlier) / shift``
  (1/s), so an oscillating mode is measured by its envelope.
* Convergence: the largest ``||x||`` over the last 10 % of the horizon is at
  most ``tol`` times ``||x(0)||`` (default 0.01: with 0.1 the default ring
  at hold 1.67 s, linearly unstable with lifted spectral radius 1.0066,
  still passes, its growing mode being too weak to show in 300 s). A run
  stops early once
  ``||x|| <= settle ||x(0)||`` (counted as converged) or
  ``||x|| >= diverge ||x(0)||`` (counted as not converged); both shortcuts
  can be switched off (``settle=0``, ``diverge=0``) and the tests check that
  they do not change verdicts.
* Reaction delay ``Sigma``: instruction k, computed from ``x(t_k)``, is
  applied from ``t_k + Sigma``; before the first one arrives the guided
  vehicle holds zero acceleration (velocity guidance: ``v*``).
* Random timing: `hold` and `reaction_delay` may be ``scipy.stats``
  distributions. Each trajectory then draws its own holds (rounded to `dt`,
  at least one step) and each instruction its own delay (rounded to `dt`),
  from a random stream of their own (the same seed gives the same initial
  perturbations with or without random timing). The latest computed
  instruction whose delay has passed acts; one overtaken by a later one never
  does. The state norm is then recorded every mean hold for the growth rate.
* Magnitude errors: vehicle i errs when ``sigma_i = 1``, ``sigma_i ~
  Bernoulli(0.5)`` drawn once per trajectory and vehicle; it adds
  ``d_nv + d_v ||x(t)||`` to its acceleration.
* Open road: the same drivers, braking, clipping, collision and error rules
  (one compiled kernel, :func:`traffic._kernel.run_road`); vehicle 1 follows
  a head vehicle whose velocity is given (:class:`HeadBrake` by default, or
  any function of time), starting at 0 m with the platoon behind it, perturbed
  as on the ring by default (so that every mode is excited: a head's brake from
  equilibrium alone can miss a growing mode for the whole horizon, and call
  a linearly unstable hold stable). A run then always covers the whole horizon
  (no early stops: ``||x(0)||`` may be 0), and it converges when the largest
  ``||x||`` over the last 10 % of the horizon is at most ``tol`` times the
  larger of ``||x(0)||`` and the head's largest velocity deviation (``s*``
  when both are 0).
"""

from __future__ import annotations

import math
import warnings
from typing import Any
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sampledata.errors import InvalidValueError
from sampledata.results import AnswerKind, Result
from sampledata.validation import as_positive

from ._kernel import Settings, run_road
from .road import Road
from .scenarios import head_profile
from .verdict import Verdict, overall

__all__ = ["simulate", "Simulation", "InitialOverlapWarning", "PAPER_PERTURBATION", "default_perturbation", "A_MIN",
           "S_D"]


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


A_MIN = -5.0
S_D = 0.5



@dataclass(frozen=True, repr=False)
class Simulation(Result):
    """Outcome of `trajectories` nonlinear runs from random perturbations.

    Attributes
    ----------
    times : ndarray, shape (R,)
        Recorded times (every `record_every` seconds).
    positions, velocities : ndarray, shape (trajectories, R, n)
        Recorded states (NaN after a trajectory stopped).
    converged, collided : ndarray of bool, shape (trajectories,)
    final_error : ndarray, shape (trajectories,)
        ``||x||`` when each run stopped.
    ultimate_bound : float
        Largest ``||x||`` over the last 10 % of the horizon, all trajectories
        (meaningful with ``settle=0``, as :func:`simulate` sets it under
        magnitude errors).
    braking_steps, clamped_steps : ndarray of int, shape (trajectories,)
        Vehicle-steps with emergency braking, and with a speed clipped at 0:
        evidence of how much a verdict leans on these modelling choices.
    hold, dt, horizon : float
        ``hold`` is the instruction's hold (s), rounded to `dt`; for an
        uncontrolled road (`guided` None) it is only the interval at which
        the state norm is sampled.
    head_velocity : ndarray, shape (R,), or None
        The open road's head velocity at the recorded times (None on the ring).
    equilibrium : (float, float)
        ``(s*, v*)`` of the road.
    verdicts : tuple of Verdict
        Each trajectory's verdict (see the module notes).
    growth_rate : ndarray, shape (trajectories,)
        Measured growth rate (1/s) of each trajectory's sampled state norm
        over the second half of its run (nan when too short to measure).
    guided : tuple of int or None
        The guided vehicles (1..n), None on an uncontrolled road.
    """

    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    converged: NDArray[np.bool_]
    collided: NDArray[np.bool_]
    final_error: NDArray[np.float64]
    ultimate_bound: float
    hold: float
    dt: float
    horizon: float
    braking_steps: NDArray[np.int64]
    clamped_steps: NDArray[np.int64]
    head_velocity: NDArray[np.float64] | None = None
    equilibrium: tuple[float, float] = (math.nan, math.nan)
    verdicts: tuple[Verdict, ...] = ()
    growth_rate: NDArray[np.float64] | None = None
    guided: tuple[int, ...] | None = (1,)

    def __post_init__(self) -> None:
        object.__setattr__(self, "verdicts", tuple(Verdict(v) for v in self.verdicts))
        for name in ("times", "positions", "velocities", "converged", "collided", "final_error",
                     "braking_steps", "clamped_steps", "head_velocity", "growth_rate"):
            if getattr(self, name) is None:
                continue
            arr = np.array(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def stable(self) -> bool:
        """The paper's criterion: every trajectory converged and none collided."""
        return bool(np.all(self.converged) and not np.any(self.collided))

    @property
    def verdict(self) -> Verdict:
        """Diverging if any run diverges, converged if every run converges, inconclusive otherwise."""
        return overall(self.verdicts)

    @property
    def counts(self) -> dict[Verdict, int]:
        """How many trajectories have each verdict."""
        return {v: sum(1 for w in self.verdicts if w is v) for v in Verdict}

    @property
    def kind(self) -> AnswerKind:
        """``AnswerKind.SIMULATED``: what nonlinear simulations showed, not a proof."""
        return AnswerKind.SIMULATED

    def summary(self) -> str:
        """What was simulated and what it shows, in a few lines.

        Returns
        -------
        str
        """
        what = f"hold {self.hold:.2f} s" if self.controlled else "uncontrolled"
        counts = ", ".join(f"{n} {v.label}" for v, n in self.counts.items() if n)
        lines = [f"Simulation: {what}, {len(self.verdicts)} trajectories of {self.horizon:g} s (dt {self.dt:g} s)",
                 f"  verdict: {self.verdict.label} ({counts}; {int(self.collided.sum())} collided)"]
        rate = self.growth_rate
        if rate is not None and np.any(np.isfinite(rate)):
            lines.append(f"  growth rate of ||x(t_k)||: {np.nanmin(rate):+.3g} to {np.nanmax(rate):+.3g} 1/s")
        lines.append(f"  paper's criterion (all converge, none collide): {'stable' if self.stable else 'not stable'}")
        return "\n".join(lines)

    def plot(self, ax=None, *, trajectory: int = 0):
        """Velocities of one trajectory over time, the guided vehicles highlighted.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw there instead of a new figure.
        trajectory : int, optional
            Which simulated trajectory.

        Returns
        -------
        matplotlib Axes
        """
        from .plots import time_velocity

        return time_velocity(self, trajectory=trajectory, guided=self.guided, ax=ax)[1]

    @property
    def controlled(self) -> bool:
        """Whether held instructions drive the guided vehicles."""
        return self.guided is not None



def simulate(
    road: Road,
    K: ArrayLike | None,
    hold: float | Any,
    *,
    trajectories: int = 50,
    horizon: float = 300.0,
    dt: float = 0.01,
    seed: int = 0,
    record_every: float | None = 1.0,
    tol: float = 0.01,
    settle: float = 1e-4,
    diverge: float = 10.0,
    stop_on_failure: bool = False,
    d_nv: float = 0.0,
    d_v: float = 0.0,
    reaction_delay: float | Any = 0.0,
    perturbation: tuple[float, float] | None = None,
    emergency_braking: bool = True,
    head=None,
    offsets: ArrayLike | None = None,
    start: ArrayLike | None = None,
) -> Simulation:
    """Simulate the nonlinear road with the guided vehicle's instruction held for `hold` s.

    Parameters
    ----------
    road : RingRoad or OpenRoad
    K : array_like, shape (ninputs, 2n), or None
        Full-coordinate gain of ``u = -K x(t_k)``, one row per guided vehicle;
        None: the guided vehicles are ordinary OVM drivers (the uncontrolled road).
    hold : float, scipy.stats distribution or array_like
        Hold length (s), rounded to a multiple of `dt`; or a distribution of
        positive holds, drawn independently per trajectory and instruction
        (module notes); or every trajectory's own holds, shape
        (trajectories, nholds), the last repeated to the horizon.
    trajectories : int
        Number of random initial perturbations (vectorised, in parallel).
    horizon, dt : float
        Simulated time and Euler step (s).
    seed : int
        Seed of the perturbations and of the error signs; runs are reproducible.
    record_every : float or None
        Recording interval (s); None records nothing.
    tol, settle, diverge : float
        Convergence test and early stops; see the module notes.
    stop_on_failure : bool
        Stop every trajectory as soon as one collides or diverges (for searches).
    d_nv, d_v : float
        Non-vanishing and vanishing magnitude errors (m/s^2, 1/s^2).
    reaction_delay : float or scipy.stats distribution
        Delay Sigma (s) between an instruction and its execution; or a
        distribution of delays >= 0, drawn per instruction.
    perturbation : (float, float), optional
        Half-widths of the uniform position (m) and velocity (m/s)
        perturbations: by default :func:`default_perturbation` (the paper's
        (7.5, 4.5) for its point vehicles, on both roads: the open road's head
        brakes as well); ``(0, 0)`` starts at equilibrium.
    emergency_braking : bool
        Switch the braking rule off to see whether a verdict depends on it.
    head : HeadBrake or callable, optional
        The open road's head velocity: a :class:`HeadBrake` (the default
        one when None) or ``head(t)`` giving the velocity (m/s) at an array
        of times, finite and >= 0. Not used on the ring.
    offsets : array_like, shape (ninputs,), optional
        Staggered instructions: guided vehicle ``i`` gets its instruction at
        ``offsets[i] + k hold`` (s, each in ``[0, hold)``, rounded to `dt`)
        instead of every vehicle at ``k hold``; a periodic `hold` only.
    start : array_like, shape (trajectories, 2n), optional
        The initial perturbations ``(dp_1, dv_1, ..., dp_n, dv_n)`` (m, m/s)
        instead of random ones (:func:`traffic.safety.perturbation_map` maps them to the analysis state).

    Returns
    -------
    Simulation
    """
    if not isinstance(road, Road):
        raise InvalidValueError(f"road must be a Road (RingRoad or OpenRoad); got {type(road).__name__}")
    ring = road.closed
    if ring and head is not None:
        raise InvalidValueError("head is the open road's head vehicle; a RingRoad has none")
    if not isinstance(trajectories, (int, np.integer)) or trajectories < 1:
        raise InvalidValueError(f"trajectories must be an integer >= 1; got {trajectories!r}")
    dt = as_positive(dt, "dt")
    horizon = as_positive(horizon, "horizon")
    random_delay = _is_distribution(reaction_delay)
    if np.ndim(hold) == 2:
        hold = np.asarray(hold, dtype=float)
        if hold.shape[0] != trajectories or hold.shape[1] < 1 or not np.all(np.isfinite(hold)) or np.any(hold <= 0):
            raise InvalidValueError(f"hold as an array must hold positive holds, shape (trajectories={trajectories}, "
                                    f"nholds >= 1); got shape {hold.shape}")
        random_hold, mean_hold = True, float(hold.mean())
    else:
        random_hold = _is_distribution(hold)
        mean_hold = _mean(hold, "hold", positive=True) if random_hold else as_positive(hold, "hold")
    if mean_hold < dt:
        raise InvalidValueError(f"hold must be >= dt={dt}; got {mean_hold}")
    if not random_delay:
        as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    else:
        _mean(reaction_delay, "reaction_delay", positive=False)
    for name, val in (("tol", tol), ("settle", settle), ("diverge", diverge), ("d_nv", d_nv), ("d_v", d_v)):
        as_positive(val, name, allow_zero=True)
    n = road.n
    Kv = np.zeros((road.ninputs, 2 * n)) if K is None else np.array(road.check_gain(K), dtype=float)
    mode = 0 if K is None else (1 if road.guidance == "acceleration" else 2)
    s_star, v_star = road.equilibrium
    nsteps = int(round(horizon / dt))
    rng = np.random.default_rng(seed)
    ds, dv = default_perturbation(road) if perturbation is None else perturbation
    if road.homogeneous:
        offset = 0 if ring else 1  # the open road's head is at 0 m, vehicle 1 one spacing behind it
        places = -(np.arange(n) + offset) * s_star
    else:
        places = -np.cumsum(road.spacings) + (road.spacings[0] if ring else 0.0)
    p0 = places + rng.uniform(-ds, ds, size=(trajectories, n))
    v0 = v_star + rng.uniform(-dv, dv, size=(trajectories, n))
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
                      InitialOverlapWarning, stacklevel=2)
    sigma = rng.integers(0, 2, size=(trajectories, n)).astype(float)
    if d_nv == 0.0 and d_v == 0.0:
        sigma[:] = 0.0
    else:
        settle = 0.0  # errors never vanish entirely: keep the whole horizon for the ultimate bound
    head_v = np.zeros(0) if ring else head_profile(head, np.arange(nsteps + 1, dtype=np.float64) * float(dt), v_star)
    if not ring:
        settle = diverge = 0.0
    hold_steps = max(1, int(round(mean_hold / dt)))
    starts = _offsets(offsets, road, random_hold, hold_steps * dt, dt)
    updates, acts, channels = _timing(hold, reaction_delay, trajectories, nsteps, dt, hold_steps, seed, starts)
    rec = 0 if record_every is None else max(1, int(round(as_positive(record_every, "record_every") / dt)))
    nrec = nsteps // rec + 1 if rec else 0
    out_p = np.full((trajectories, nrec, n), np.nan)
    out_v = np.full((trajectories, nrec, n), np.nan)
    window_start = int(math.floor(0.9 * nsteps))
    sampled = np.full((trajectories, nsteps // hold_steps + 1), np.nan)
    kinds = np.array([d.KERNEL for d in road.drivers], dtype=np.int64)
    params = np.zeros((n, 7))
    for i, d in enumerate(road.drivers):
        q = d.kernel_parameters()
        params[i, :len(q)] = q
    cfg = Settings(float(road.length) if ring else 0.0, float(v_star), mode, hold_steps,
                   nsteps, float(dt), A_MIN, S_D if emergency_braking else -math.inf,
                   float(d_nv), float(d_v), float(settle), float(diverge), bool(stop_on_failure), rec, window_start)
    collided, settled, diverged, final, window, x0, steps, brakes, clamps = run_road(
        p0, v0, head_v, kinds, params, lengths, np.array(road.spacings, dtype=float), Kv,
        np.array(road.guided, dtype=np.int64) - 1, sigma, updates, acts, channels, cfg, out_p, out_v, sampled)
    if not ring:
        # the scale of the disturbance; with none at all, the spacing's
        x0 = np.maximum(x0, np.abs(head_v - v_star).max() or s_star)
    finished = steps >= nsteps
    converged = ~collided & ~diverged & (settled | (finished & (window <= tol * x0)))
    rate = _growth_rates(sampled, hold_steps * dt)
    diverging = collided | diverged | (finished & ~converged & ((rate > 0) | (window >= x0)))
    verdicts = tuple(Verdict.CONVERGED if c else Verdict.DIVERGING if d else Verdict.INCONCLUSIVE
                     for c, d in zip(converged, diverging))
    times = np.arange(nrec, dtype=np.float64) * float(rec * dt)
    ub = float(window.max()) if np.any(finished) else math.nan
    head_rec = None if ring else head_v[::rec][:nrec] if rec else np.zeros(0)
    return Simulation(times, out_p, out_v, converged, collided, final, ub, hold_steps * dt, dt, horizon,
                      brakes, clamps, head_rec, (s_star, v_star), verdicts, rate, None if K is None else road.guided)


def _is_distribution(x: Any) -> bool:
    return hasattr(x, "rvs") and hasattr(x, "mean")


def _mean(dist: Any, name: str, *, positive: bool) -> float:
    """The mean of a timing distribution, whose support must be >= 0 (> 0 for holds) and mean finite."""
    lo, mean = float(dist.support()[0]), float(dist.mean())
    if not math.isfinite(mean) or lo < 0 or (positive and mean <= 0):
        raise InvalidValueError(f"{name} as a distribution needs a support in [0, inf) and a finite mean "
                                f"{'> 0' if positive else '>= 0'}; got support from {lo:g}, mean {mean:g}")
    return mean


def _offsets(offsets: ArrayLike | None, road: Road, random_hold: bool, hold: float,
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


def _timing(hold: Any, delay: Any, trajectories: int, nsteps: int, dt: float, hold_steps: int,
            seed: int, starts: NDArray[np.int64] | None = None
            ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """The steps at which each trajectory's instructions are computed, from which each acts, and their inputs.

    Periodic: every `hold_steps` steps, each acting ``round(delay / dt)`` later;
    with `starts`, input ``c``'s instructions from step ``starts[c]`` on (the
    channel of each event; -1: every input at once).
    Random: holds drawn per trajectory until the horizon is covered (at least
    one step each), delays per instruction, from their own stream of `seed`.
    The rows are padded past the horizon.
    """
    rng = np.random.default_rng([seed, 1])
    if isinstance(hold, np.ndarray):  # every trajectory's own holds, the last repeated past the horizon
        steps = np.maximum(1, np.rint(hold / dt)).astype(np.int64)
        covered = int(steps.sum(axis=1).min())
        if covered <= nsteps:
            more = (nsteps - covered) // int(steps[:, -1].min()) + 2
            steps = np.concatenate([steps, np.repeat(steps[:, -1:], more, axis=1)], axis=1)
        updates = np.concatenate([np.zeros((trajectories, 1), dtype=np.int64), np.cumsum(steps, axis=1)], axis=1)
        chan = np.full(updates.shape[1], -1, dtype=np.int64)
    elif _is_distribution(hold):
        blocks, total = [], np.zeros(trajectories, dtype=np.int64)
        width = max(8, 2 * nsteps // hold_steps)
        while total.min() <= nsteps:  # each block covers the horizon on average twice
            h = np.maximum(1, np.rint(np.asarray(hold.rvs(size=(trajectories, width), random_state=rng)) / dt))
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
    if _is_distribution(delay):  # its support is in [0, inf) (checked by the caller)
        lags = np.rint(np.asarray(delay.rvs(size=updates.shape, random_state=rng)) / dt).astype(np.int64)
    else:
        lags = np.full(updates.shape, int(round(delay / dt)), dtype=np.int64)
    return updates, updates + lags, channels


def _growth_rates(sampled: NDArray[np.float64], interval: float) -> NDArray[np.float64]:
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
