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

import enum
import math
import warnings
from typing import Any
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

import sampledata as sd
from sampledata.errors import InvalidValueError
from sampledata.results import AnswerKind, Result, Summarised
from sampledata.validation import as_positive

from ._kernel import Settings, run_road
from .open_road import OpenRoad
from .ring import RingRoad
from .road import Road

__all__ = ["simulate", "Simulation", "Verdict", "HeadBrake", "wave_amplification", "simulation_hold_limit",
           "SimulationHoldLimit", "SimulationProbe", "InitialOverlapWarning", "PAPER_PERTURBATION"]


class Verdict(enum.Enum):
    """What a simulated run (or a set of runs) shows; ``verdict.message`` explains it."""

    CONVERGED = "converged: within the convergence tolerance by the end of the horizon, without collision"
    DIVERGING = ("diverging: a collision, or a run that misses the tolerance and whose sampled state norm "
                 "still grows at its end (growth rate > 0) or ends above where it started")
    INCONCLUSIVE = ("inconclusive: neither converged nor diverging within the horizon (decaying too slowly "
                    "to meet the tolerance, or stopped early because another run failed)")

    @property
    def message(self) -> str:
        return self.value

    @property
    def label(self) -> str:
        """The verdict in one word."""
        return self.name.lower()


#: The paper's uniform initial perturbation: half-widths of position (m) and velocity (m/s).
PAPER_PERTURBATION = (7.5, 4.5)


class InitialOverlapWarning(UserWarning):
    """Random initial positions put a vehicle on or behind its leader."""


#: The paper searches hold lengths in (0, 10] s.
SEARCH_UPPER = 10.0

A_MIN = -5.0
S_D = 0.5


@dataclass(frozen=True)
class HeadBrake:
    """The head vehicle of an open road brakes and recovers: ``v0(t) = v* - depth (1 - cos(2 pi tau)) / 2``.

    With ``tau = (t - start) / duration`` in ``[0, 1]`` (``v0 = v*`` outside):
    a smooth dip of `depth` m/s lasting `duration` s.

    Attributes
    ----------
    depth : float
        Largest velocity drop (m/s), >= 0 and at most ``v*``.
    duration : float
        Length of the event (s), > 0.
    start : float
        When it begins (s), >= 0.
    """

    depth: float = 2.0
    duration: float = 10.0
    start: float = 5.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth", as_positive(self.depth, "depth", allow_zero=True))
        object.__setattr__(self, "duration", as_positive(self.duration, "duration"))
        object.__setattr__(self, "start", as_positive(self.start, "start", allow_zero=True))

    def velocity(self, t: ArrayLike, v_star: float) -> NDArray[np.float64]:
        """The head's velocity at times `t`.

        Parameters
        ----------
        t : array_like
            Times (s).
        v_star : float
            Equilibrium velocity (m/s).

        Returns
        -------
        ndarray
        """
        tau = (np.asarray(t, dtype=float) - self.start) / self.duration
        dip = np.where((tau >= 0) & (tau <= 1), (1 - np.cos(2 * np.pi * tau)) / 2, 0.0)
        return v_star - self.depth * dip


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
        return _overall(self.verdicts)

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


def _overall(verdicts) -> Verdict:
    if any(v is Verdict.DIVERGING for v in verdicts):
        return Verdict.DIVERGING
    if verdicts and all(v is Verdict.CONVERGED for v in verdicts):
        return Verdict.CONVERGED
    return Verdict.INCONCLUSIVE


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
        perturbations: the paper's (7.5, 4.5) by default on both roads (the
        open road's head brakes as well); ``(0, 0)`` starts at equilibrium.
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
    ring = isinstance(road, RingRoad)
    if not ring and not isinstance(road, OpenRoad):
        raise InvalidValueError(f"simulate supports RingRoad and OpenRoad; got {type(road).__name__}")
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
    ds, dv = PAPER_PERTURBATION if perturbation is None else perturbation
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
    if np.any(gaps <= 0):
        # With s* < 2 * ds the paper's perturbation can start vehicles overlapping.
        how = "the given starts" if start is not None else f"position perturbation +-{ds:g} m"
        warnings.warn(f"{int(np.any(gaps <= 0, axis=1).sum())} of {trajectories} trajectories start with a "
                      f"non-positive spacing (s* = {s_star:g} m, {how}); they count as collisions",
                      InitialOverlapWarning, stacklevel=2)
    sigma = rng.integers(0, 2, size=(trajectories, n)).astype(float)
    if d_nv == 0.0 and d_v == 0.0:
        sigma[:] = 0.0
    else:
        settle = 0.0  # errors never vanish entirely: keep the whole horizon for the ultimate bound
    head_v = np.zeros(0) if ring else _head_profile(head, np.arange(nsteps + 1) * dt, v_star)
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
    drivers = np.array([[d.alpha, d.beta, d.s_st, d.s_go, d.v_max] for d in road.drivers])
    cfg = Settings(float(road.length) if ring else 0.0, float(v_star), mode, hold_steps,
                   nsteps, float(dt), A_MIN, S_D if emergency_braking else -math.inf,
                   float(d_nv), float(d_v), float(settle), float(diverge), bool(stop_on_failure), rec, window_start)
    collided, settled, diverged, final, window, x0, steps, brakes, clamps = run_road(
        p0, v0, head_v, drivers, np.array(road.spacings, dtype=float), Kv,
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
    times = np.arange(nrec) * rec * dt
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


def _head_profile(head, t: NDArray[np.float64], v_star: float) -> NDArray[np.float64]:
    """The head's velocity at every step, validated."""
    if head is None:
        head = HeadBrake()
    if isinstance(head, HeadBrake):
        if head.depth > v_star:
            raise InvalidValueError(f"head brake depth {head.depth:g} m/s exceeds v* = {v_star:g} m/s")
        return head.velocity(t, v_star)
    if not callable(head):
        raise InvalidValueError(f"head must be a HeadBrake or a function of time; got {type(head).__name__}")
    v = np.asarray(head(t))
    if v.shape != t.shape or not np.issubdtype(v.dtype, np.number) or np.iscomplexobj(v):
        raise InvalidValueError(f"head(t) must return real velocities of shape {t.shape}; got {v.shape}, {v.dtype}")
    v = v.astype(float)
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        raise InvalidValueError("head(t) must be finite and >= 0 at every time step")
    return v


def wave_amplification(sim: Simulation, vehicle: int | None = None) -> tuple[float, float]:
    """How much the head's velocity perturbation grows down an open-road platoon.

    Parameters
    ----------
    sim : Simulation
        Of an :class:`OpenRoad`, recorded (finely: peaks are read off the record).
    vehicle : int, optional
        Vehicle 1..n (default the tail, n).

    Returns
    -------
    peak, l2 : float
        ``max |v_i - v*| / max |v_0 - v*|`` and the ratio of the L2 norms
        (trapezoidal rule on the record), worst over the trajectories.
    """
    if sim.head_velocity is None:
        raise InvalidValueError("wave_amplification needs an open-road simulation (a head vehicle)")
    if sim.times.size < 2:
        raise InvalidValueError("wave_amplification needs a recorded simulation (record_every)")
    n = sim.velocities.shape[2]
    i = n if vehicle is None else int(vehicle)
    if not 1 <= i <= n:
        raise InvalidValueError(f"vehicle must be in 1..{n}; got {vehicle!r}")
    v_star = sim.equilibrium[1]
    d0 = sim.head_velocity - v_star
    di = sim.velocities[:, :, i - 1] - v_star
    peak0, l20 = np.abs(d0).max(), np.sqrt(np.trapezoid(d0**2, sim.times))
    if peak0 == 0:
        raise InvalidValueError("the head's velocity never leaves v*: no wave to amplify")
    peak = np.nanmax(np.abs(di), axis=1).max() / peak0
    l2 = np.sqrt(np.trapezoid(np.nan_to_num(di) ** 2, sim.times, axis=1)).max() / l20
    return float(peak), float(l2)


@dataclass(frozen=True, repr=False)
class SimulationProbe(Summarised):
    """One simulated hold of a search.

    Attributes
    ----------
    hold : float
    stable : bool
        The paper's criterion (every run converged, none collided).
    collided : bool
    final_error : float
        Largest ``||x||`` when the runs stopped.
    verdict : Verdict
        Of the runs together (:attr:`Simulation.verdict`).
    converged, diverging, inconclusive : int
        How many runs have each verdict.
    growth_rate : float
        The largest measured growth rate (1/s) of the runs' sampled norms
        (nan when none could be measured).
    """

    hold: float
    stable: bool
    collided: bool
    final_error: float
    verdict: Verdict = Verdict.INCONCLUSIVE
    converged: int = 0
    diverging: int = 0
    inconclusive: int = 0
    growth_rate: float = math.nan

    def __post_init__(self) -> None:
        object.__setattr__(self, "verdict", Verdict(self.verdict))

    def describe(self) -> str:
        """The probe in a phrase: its verdict, counts and growth rate.

        Returns
        -------
        str
        """
        counts = f"{self.converged} converged, {self.diverging} diverging, {self.inconclusive} inconclusive"
        rate = "" if math.isnan(self.growth_rate) else f", growth rate up to {self.growth_rate:+.2g} 1/s"
        hit = ", collision" if self.collided else ""
        return f"{self.hold:.2f} s {self.verdict.label} ({counts}{rate}{hit})"

    def summary(self) -> str:
        """The probe in one line.

        Returns
        -------
        str
        """
        return f"SimulationProbe({self.describe()})"


@dataclass(frozen=True, repr=False)
class SimulationHoldLimit(Result):
    """Longest hold whose runs all converge in simulation, on the grid ``k * resolution``.

    The search counts a hold as stable by the paper's criterion (every run
    converges within the horizon without collision); what failed one grid
    step above is :attr:`limiting`, whose verdict says whether the runs there
    diverge (the limit is where stability is lost) or are inconclusive (they
    neither converge nor diverge within the horizon: the simulation cannot
    place the limit, and `delta` is only where it stopped deciding).

    Attributes
    ----------
    delta : float
        The longest such hold (0 when even the shortest fails).
    probes : tuple of SimulationProbe
        Every simulated hold, in order.
    resolution : float
        Grid spacing (s).
    upper : float
        The top of the search range (s); ``delta == upper`` means no failure was found.
    """

    delta: float
    probes: tuple[SimulationProbe, ...] = field(default=())
    resolution: float = 0.01
    upper: float = SEARCH_UPPER

    @property
    def capped(self) -> bool:
        """True when the top of the search range is stable (the limit lies beyond it)."""
        return self.delta >= self.upper - self.resolution / 2

    @property
    def limiting(self) -> SimulationProbe | None:
        """The shortest failing probe above `delta` (None when capped)."""
        above = [p for p in self.probes if p.hold > self.delta + self.resolution / 2 and not p.stable]
        return min(above, key=lambda p: p.hold, default=None)

    @property
    def verdict(self) -> Verdict | None:
        """The verdict just above the limit: diverging or inconclusive (None when capped)."""
        probe = self.limiting
        return None if probe is None else probe.verdict

    @property
    def above(self) -> str:
        """What is just above the limit in a word: ``capped``, ``diverging`` or ``inconclusive``."""
        verdict = self.verdict
        return "capped" if verdict is None else verdict.label

    @property
    def kind(self) -> AnswerKind:
        """``AnswerKind.SIMULATED``: what nonlinear simulations showed, not a proof."""
        return AnswerKind.SIMULATED

    def summary(self) -> str:
        """The limit, what fails above it and how the search went, in a few lines.

        Returns
        -------
        str
        """
        if self.capped:
            head = f"stable at the top of the search range ({self.upper:g} s): the limit is beyond it"
        else:
            head = f"{self.delta:.2f} s (the longest hold on the {self.resolution:g} s grid whose runs all converge)"
        lines = [f"SimulationHoldLimit: {head}"]
        probe = self.limiting
        if probe is not None:
            lines.append(f"  above it: {probe.describe()}")
            if probe.verdict is Verdict.INCONCLUSIVE:
                lines.append("  the simulation cannot place the limit: the runs above neither converge nor diverge")
        lines.append(f"  {len(self.probes)} simulated holds")
        return "\n".join(lines)

    def plot(self, ax=None):
        """Every probe of the search: hold against its verdict.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw there instead of a new figure.

        Returns
        -------
        matplotlib Axes
        """
        from .plots import search_figure

        return search_figure(self, ax=ax)[1]


def simulation_hold_limit(
    road: Road,
    K: ArrayLike,
    resolution: float = 0.01,
    *,
    upper: float = SEARCH_UPPER,
    bracket: tuple[float, float] | str | None = None,
    phases: ArrayLike | None = None,
    **sim_options,
) -> SimulationHoldLimit:
    """The paper's binary search for the longest hold stable in simulation.

    Parameters
    ----------
    road, K
        As for :func:`simulate`.
    resolution : float
        Grid spacing of holds (the paper: 0.01 s = T_step).
    upper : float
        Search range ``(0, upper]`` (the paper: 10 s).
    bracket : (float, float) or "exact", optional
        A guess ``(lo, hi)``; it is verified (``lo`` stable, ``hi`` not) and
        widened to ``(0, upper]`` when wrong, so the answer never depends on
        it. ``"exact"`` starts at ``(h* - 0.1, h* + 0.1)`` around the exact
        periodic limit ``h*`` (with the same reaction delay) and, while ``lo``
        is unstable, moves it down by widths 0.3, 0.9, ... (nonlinear effects
        put the simulated limit below ``h*``; staggered: the staggered loop's).
    phases : array_like, shape (ninputs,), optional
        Staggered instructions: guided vehicle ``i`` at ``phases[i]`` times
        the hold into each period (fractions in ``[0, 1)``; ``simulate``'s
        `offsets` at every probed hold).
    **sim_options
        Passed to :func:`simulate` (``stop_on_failure`` defaults to True).

    Returns
    -------
    SimulationHoldLimit
        ``delta`` (0 when even the shortest hold fails) and every probe.
    """
    resolution = as_positive(resolution, "resolution")
    upper = as_positive(upper, "upper")
    sim_options.setdefault("stop_on_failure", True)
    sim_options.setdefault("record_every", None)
    probes: list[SimulationProbe] = []
    cache: dict[int, bool] = {}

    fractions = None if phases is None else np.asarray(phases, dtype=float)

    def stable(j: int) -> bool:
        if j not in cache:
            hold = round(j * resolution, 12)
            offsets = None if fractions is None else fractions * hold
            sim = simulate(road, K, hold, offsets=offsets, **sim_options)
            cache[j] = sim.stable
            counts = sim.counts
            rates = sim.growth_rate
            probes.append(SimulationProbe(
                round(j * resolution, 12), sim.stable, bool(sim.collided.any()), float(sim.final_error.max()),
                sim.verdict, counts[Verdict.CONVERGED], counts[Verdict.DIVERGING], counts[Verdict.INCONCLUSIVE],
                float(np.nanmax(rates)) if np.any(np.isfinite(rates)) else math.nan))
        return cache[j]

    j_top = int(math.floor(upper / resolution + 1e-9))
    lo, hi = 0, j_top + 1
    if isinstance(bracket, str):
        if bracket != "exact":
            raise InvalidValueError(f"bracket must be (lo, hi), 'exact' or None; got {bracket!r}")
        lo, hi = _exact_bracket(road, K, resolution, j_top, stable, sim_options.get("reaction_delay", 0.0), phases)
    elif bracket is not None:
        a = max(1, int(math.floor(bracket[0] / resolution)))
        b = min(j_top, int(math.ceil(bracket[1] / resolution)))
        if a < b and stable(a) and not stable(b):
            lo, hi = a, b
    top = round(j_top * resolution, 12)
    if hi == j_top + 1 and stable(j_top):
        return SimulationHoldLimit(top, tuple(probes), resolution, top)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return SimulationHoldLimit(round(lo * resolution, 12), tuple(probes), resolution, top)


def _exact_bracket(road, K, resolution, j_top, stable, reaction_delay, phases=None) -> tuple[int, int]:
    """Grid bracket ``(lo, hi)`` around the exact periodic limit; ``(0, j_top + 1)`` if it fails."""
    loop = road.sampled_data(K) if phases is None else sd.StaggeredLoop(road.sampled_data(K), phases)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        exact = sd.periodic_hold_limit(loop, reaction_delay=reaction_delay)
    full = (0, j_top + 1)
    if exact == 0 or exact.bounded or exact - 0.1 >= j_top * resolution:
        return full  # no bracket inside the search range (0, upper]
    hi = min(j_top, int(math.ceil((exact + 0.1) / resolution)))
    if stable(hi):
        return full
    width = 0.1
    while True:
        lo = int(math.floor((exact - width) / resolution))
        if lo < 1:
            return 0, hi
        if stable(lo):
            return lo, hi
        hi, width = lo, 3 * width
