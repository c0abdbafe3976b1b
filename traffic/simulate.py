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
* Drivers who decide every ``T`` seconds (``road.action_step``, a multiple
  of `dt`): every driver computes its model's acceleration at the steps
  ``k T / dt`` and holds it in between, as SUMO's drivers do at their
  ``actionStepLength`` (measured: their acceleration is constant between
  action points, all of them deciding together from their insertion). A
  guided vehicle follows its instruction every step; emergency braking and
  magnitude errors still act every step.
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
from typing import Any
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sampledata.results import AnswerKind, Result

from ._kernel import Settings, run_road
from ._runs import PAPER_PERTURBATION, InitialOverlapWarning, default_perturbation, judge, plan
from .road import Road
from .verdict import Verdict, overall

__all__ = ["simulate", "Simulation", "InitialOverlapWarning", "PAPER_PERTURBATION", "default_perturbation", "A_MIN",
           "S_D"]


A_MIN = -5.0
S_D = 0.5
#: Growth rates (1/s) smaller than this in size are a standing wave: neither growing nor decaying.
STANDING = 1e-3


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
    engine : str
        What ran them: ``"numba"`` (:func:`simulate`) or ``"sumo"`` (:func:`traffic.sumo.simulate_sumo`).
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
    engine: str = "numba"

    def __post_init__(self) -> None:
        object.__setattr__(self, "verdicts", tuple(Verdict(v) for v in self.verdicts))
        for name in ("times", "positions", "velocities", "converged", "collided", "final_error",
                     "braking_steps", "clamped_steps", "head_velocity", "growth_rate"):
            if getattr(self, name) is None:
                continue
            arr = np.array(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def of(cls, run, positions, velocities, collided, settled, diverged, final, window, x0, steps, brakes, clamps,
           engine: str = "numba") -> "Simulation":
        """The outcome of an engine's runs of a checked plan (:func:`traffic._runs.plan`), judged.

        Parameters
        ----------
        run : traffic._runs.Plan
        positions, velocities : ndarray, shape (trajectories, R, n)
        collided, settled, diverged : ndarray of bool, shape (trajectories,)
        final, window, x0 : ndarray, shape (trajectories,)
            ``||x||`` at the end, its largest value over the last 10 % of the
            horizon and at the start.
        steps, brakes, clamps : ndarray of int, shape (trajectories,)
            Steps run, vehicle-steps braking and clipped at 0.
        engine : str, optional
            What ran them.

        Returns
        -------
        Simulation
        """
        converged, verdicts, rate, finished = judge(run, collided, settled, diverged, window, x0, steps)
        rec, nrec = run.rec, run.nrec
        times = np.arange(nrec, dtype=np.float64) * float(rec * run.dt)
        ub = float(window.max()) if np.any(finished) else math.nan
        head_rec = None if run.ring else run.head_v[::rec][:nrec] if rec else np.zeros(0)
        return cls(times, positions, velocities, converged, collided, final, ub, run.hold_steps * run.dt, run.dt,
                   run.horizon, brakes, clamps, head_rec, (run.s_star, run.v_star), verdicts, rate,
                   run.road.guided if run.controlled else None, engine)

    @property
    def stable(self) -> bool:
        """The paper's criterion: every trajectory converged and none collided."""
        return bool(np.all(self.converged) and not np.any(self.collided))

    @property
    def verdict(self) -> Verdict:
        """Diverging if any run diverges, converged if every run converges, inconclusive otherwise."""
        return overall(self.verdicts)

    @property
    def speed_spread(self) -> NDArray[np.float64]:
        """Each run's largest minus smallest velocity over its last 60 s (m/s).

        The last 60 s of the horizon, or of the run where it stopped early on
        converging (it settled: what it recorded until then); nan for a run
        that collided (no last 60 s to speak of) or recorded nothing. A standing
        wave keeps it at metres per second; a damped one takes it to 0.
        """
        out = np.full(len(self.verdicts), np.nan)
        for j, v in enumerate(self.velocities):
            seen = np.flatnonzero(np.isfinite(v).all(axis=1))
            if self.collided[j] or seen.size == 0:
                continue
            end = self.times[seen[-1]]
            if seen[-1] + 1 < self.times.size and not self.converged[j]:
                continue  # stopped early without converging: a blow-up, no last 60 s either
            last = seen[self.times[seen] >= min(end, self.horizon) - 60.0 - 1e-9]
            out[j] = v[last].max() - v[last].min()
        return out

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
        engine = "" if self.engine == "numba" else f" in {self.engine.upper()}"
        lines = [f"Simulation{engine}: {what}, {len(self.verdicts)} trajectories of {self.horizon:g} s "
                 f"(dt {self.dt:g} s)",
                 f"  verdict: {self.verdict.label} ({counts}; {int(self.collided.sum())} collided)"]
        rate = self.growth_rate
        if rate is not None and np.any(np.isfinite(rate)):
            lines.append(f"  growth rate of ||x(t_k)||: {np.nanmin(rate):+.3g} to {np.nanmax(rate):+.3g} 1/s")
        why = self.diverging_reasons()
        if why:
            lines.append(f"  diverging because: {why}")
        lines.append(f"  paper's criterion (all converge, none collide): {'stable' if self.stable else 'not stable'}")
        return "\n".join(lines)

    def diverging_reasons(self) -> str:
        """Why the runs judged diverging are (empty when none is): collided, growing, or not decaying.

        A growth rate near 0 (``|rate| < STANDING`` 1/s) is a standing wave:
        judged diverging because it did not decay within the horizon, not because it grows.

        Returns
        -------
        str
        """
        bad = [j for j, v in enumerate(self.verdicts) if v is Verdict.DIVERGING]
        if not bad:
            return ""
        rate = self.growth_rate if self.growth_rate is not None else np.full(len(self.verdicts), np.nan)
        collided = [j for j in bad if self.collided[j]]
        rest = [j for j in bad if not self.collided[j]]
        standing = [j for j in rest if np.isfinite(rate[j]) and abs(rate[j]) < STANDING]
        growing = [j for j in rest if np.isfinite(rate[j]) and rate[j] >= STANDING]
        other = [j for j in rest if j not in standing and j not in growing]
        parts = []
        if collided:
            parts.append(f"{len(collided)} collided")
        if growing:
            parts.append(f"{len(growing)} growing (rate {min(rate[growing]):+.3g} 1/s and up)")
        if standing:
            parts.append(f"{len(standing)} a standing wave (|rate| < {STANDING:g} 1/s, largest "
                         f"{max(abs(rate[standing])):.2g}) that did not decay within the horizon")
        if other:
            parts.append(f"{len(other)} ended no nearer equilibrium than they started (or blew up)")
        return "; ".join(parts)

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
    quantum: float | None = None,
    accel_bounds: tuple[float, float] | None = None,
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
    quantum : float, optional
        Rounded instructions: each one rounded to the nearest multiple of
        `quantum` (m/s^2 for acceleration guidance, m/s for velocity
        guidance) before it is held, as a driver reads "+0.5 m/s^2".
    accel_bounds : (float, float), optional
        Comfortable accelerations ``(lo, hi)``, ``lo < 0 < hi`` (m/s^2): each
        acceleration instruction saturated to them (after rounding).

    Returns
    -------
    Simulation
    """
    run = plan(road, K, hold, trajectories=trajectories, horizon=horizon, dt=dt, seed=seed,
               record_every=record_every, tol=tol, settle=settle, diverge=diverge, d_nv=d_nv, d_v=d_v,
               reaction_delay=reaction_delay, perturbation=perturbation, head=head, offsets=offsets, start=start,
               quantum=quantum, bounds=accel_bounds)
    n = road.n
    out_p = np.full((trajectories, run.nrec, n), np.nan)
    out_v = np.full((trajectories, run.nrec, n), np.nan)
    kinds = np.array([d.KERNEL for d in road.drivers], dtype=np.int64)
    params = np.zeros((n, 7))
    for i, d in enumerate(road.drivers):
        q = d.kernel_parameters()
        params[i, :len(q)] = q
    cfg = Settings(float(road.length) if run.ring else 0.0, float(run.v_star), run.mode, run.hold_steps,
                   run.nsteps, float(run.dt), A_MIN, S_D if emergency_braking else -math.inf,
                   run.d_nv, run.d_v, run.settle, run.diverge, bool(stop_on_failure), run.rec, run.window_start,
                   run.act_steps, run.quantum, *run.bounds)
    collided, settled, diverged, final, window, x0, steps, brakes, clamps = run_road(
        run.p0, run.v0, run.head_v, kinds, params, run.lengths, np.array(road.spacings, dtype=float), run.K,
        np.array(road.guided, dtype=np.int64) - 1, run.sigma, run.updates, run.acts, run.channels, cfg, out_p,
        out_v, run.sampled)
    return Simulation.of(run, out_p, out_v, collided, settled, diverged, final, window, x0, steps, brakes, clamps)
