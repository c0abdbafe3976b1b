"""Safe and stable against the hold: certified perturbations and braking depths beside what the simulator shows.

:func:`safety_study` gives per hold ``delta``

* on the ring (:class:`SafetyRow`): the paper's perturbation box scaled to
  the largest size certified collision-free (linear loop; nonlinear OVM on
  the smaller set of :func:`traffic.safety.nonlinear_level`), and the
  smallest scale at which the nonlinear simulator was seen to brake or
  collide (:func:`unsafe_scale`: random starts in the box, the periodic hold
  and holds chosen to push towards a face);
* on the open road (:class:`BrakingRow`), for each guided position: the
  certified head braking depth (linear, nonlinear) and the smallest
  :class:`~traffic.HeadBrake` depth seen to brake or collide (:func:`unsafe_depth`).

"Unsafe" in the simulator is an emergency brake or a collision: the brake
acts as soon as a spacing would reach the safe distance while closing in, so
a run without brake never came within ``s_d`` while closing. The certified
sets keep the brake untriggered (``brake=True`` rows).

:func:`boundary_validation` runs the nonlinear simulator from the boundary of
a certified set, each start with holds chosen one at a time on the
linearisation to push the barrier ``max_i (H z / b)_i`` up (:func:`adversarial_holds`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

import sampledata as sd

from .open_road import OpenRoad
from .ring import RingRoad
from .road import Road
from .safety import gain_and_loop, braking_depth, perturbation_map, safe_perturbation, safe_polytope
from .scenarios import HeadBrake
from .simulate import PAPER_PERTURBATION, simulate
from .sweep import resume

__all__ = ["SafetyRow", "BrakingRow", "Validation", "safety_study", "boundary_validation", "adversarial_holds",
           "unsafe_scale", "unsafe_depth", "SAFETY_HOLDS", "UNSAFE"]

#: Holds of the study (s): up to the default ring's periodic limit, 1.667 s.
SAFETY_HOLDS = (0.25, 0.5, 1.0, 1.5, 1.6, 1.65)


@dataclass(frozen=True)
class SafetyRow:
    """The ring at one hold: certified and simulated safe perturbations.

    Attributes
    ----------
    delta : float
        Longest hold (s).
    paper_scale : float
        The paper's box (+-7.5 m, +-4.5 m/s) scaled by this is certified, linear loop (0: none).
    radius : float
        The largest certified ball of ``(dp, dv)`` (m and m/s), linear loop.
    nonlinear_scale : float
        The paper box's certified scale for the nonlinear OVM.
    binding : str
        The constraint the linear set touches.
    unsafe_scale : float
        The least scale of the paper's box at which a simulated run braked or
        collided (inf: none up to the paper's box itself, scale 1).
    collision_scale : float
        The least scale at which a run collided, the emergency brake acting as
        it does in the simulator (inf: none up to scale 1).
    seconds : float
    """

    delta: float
    paper_scale: float
    radius: float
    nonlinear_scale: float
    binding: str
    unsafe_scale: float
    collision_scale: float
    seconds: float


@dataclass(frozen=True)
class BrakingRow:
    """The open road at one hold and guided position: certified and simulated braking depths (m/s).

    Attributes
    ----------
    guided : int
    delta : float
    depth, nonlinear_depth : float
        Certified head braking depth, linear loop and nonlinear OVM (:func:`traffic.safety.braking_depth`).
    unsafe_depth : float
        The least :class:`~traffic.HeadBrake` depth at which a simulated run
        braked or collided (inf: none up to ``v*``).
    collision_depth : float
        The least depth at which a run collided, the brake acting (inf: none up to ``v*``).
    seconds : float
    """

    guided: int
    delta: float
    depth: float
    nonlinear_depth: float
    unsafe_depth: float
    collision_depth: float
    seconds: float


@dataclass(frozen=True)
class Validation:
    """Nonlinear runs from the boundary of a certified set (:func:`boundary_validation`).

    Attributes
    ----------
    runs : int
    collisions, braked : int
        Runs that collided, runs in which an emergency brake acted.
    barrier : float
        The largest ``max_i (H z(t) / b)_i`` over the recorded nonlinear
        states (1: on a face of the safe polytope).
    predicted : float
        The same for the linear loop with the same holds, at the updates and between them.
    invariance : float
        The largest ``z'Pz / level`` over the recorded nonlinear states (at
        most 1 where the set is invariant for the nonlinear loop, up to the
        simulator's Euler error).
    seconds : float
    """

    runs: int
    collisions: int
    braked: int
    barrier: float
    predicted: float
    invariance: float
    seconds: float


def adversarial_holds(sys: sd.SampledDataSystem, H: NDArray[np.float64], b: NDArray[np.float64],
                      starts: NDArray[np.float64], delta: float, count: int = 30, choices: int = 8,
                      points: int = 6) -> tuple[NDArray[np.float64], float]:
    """Holds chosen one at a time, per start, to push ``max_i (H z / b)_i`` highest over the next hold (linear loop).

    Parameters
    ----------
    sys : SampledDataSystem
    H, b : ndarray
        The safe polytope (analysis coordinates).
    starts : ndarray, shape (runs, nstates)
    delta : float
        Longest hold; the choices are ``delta k / choices``.
    count : int
        Holds per start.
    choices, points : int
        Candidate holds, and points inside each at which the barrier is measured.

    Returns
    -------
    holds : ndarray, shape (runs, count)
    predicted : float
        The largest barrier of the linear loop along the chosen holds.
    """
    grid = delta * np.arange(1, choices + 1) / choices
    maps = [[sys.lifted_matrix(float(h * k / points)) for k in range(1, points + 1)] for h in grid]
    Z = starts.T.copy()
    holds = np.empty((starts.shape[0], count))
    top = float(np.max((H @ Z) / b[:, None]))
    cols = np.arange(Z.shape[1])
    for step in range(count):
        peaks = np.stack([np.max([np.max((H @ (Phi @ Z)) / b[:, None], axis=0) for Phi in inside], axis=0)
                          for inside in maps])  # (choices, runs)
        pick = np.argmax(peaks, axis=0)
        top = max(top, float(peaks[pick, cols].max()))
        holds[:, step] = grid[pick]
        ends = np.stack([inside[-1] @ Z for inside in maps])  # (choices, nstates, runs)
        Z = ends[pick, :, cols].T
    return holds, top


def _full_state(road: Road, sim) -> NDArray[np.float64]:
    """The analysis state of every recorded sample, shape (runs, samples, nstates)."""
    p, v = sim.positions, sim.velocities
    s_star, v_star = road.equilibrium
    lead = np.roll(p, 1, axis=2)
    if road.closed:
        lead[:, :, 0] += road.length
    s = lead - p
    x = np.empty(p.shape[:2] + (2 * road.n,))
    x[:, :, 0::2], x[:, :, 1::2] = s - road.spacings, v - v_star
    return x @ road.S.T


def boundary_validation(road: RingRoad, safe: sd.SafeSet, K=None, *, runs: int = 10_000,
                        batch: int = 1_000, horizon: float = 60.0, dt: float = 0.01, seed: int = 0,
                        level: float | None = None) -> Validation:
    """Nonlinear runs from the boundary of a certified set, holds chosen on the linearisation to push towards a face.

    Parameters
    ----------
    road : RingRoad
    safe : SafeSet
        Certified, in the road's analysis coordinates (``SafePerturbation.safe``
        of :func:`traffic.safety.safe_perturbation` with ``brake=True`` for the
        brake to stay off, or its ``nonlinear`` set with
        ``level=nonlinear_level(road, set)``); its holds up to ``safe.delta``.
    K : array_like, optional
        The gain it was certified for (default: the H2 controller).
    runs, batch : int
        Starts (on the boundary of ``{z'Pz <= level}``; the first ones where it
        touches each face) and how many are simulated at once.
    horizon, dt : float
        Simulated time and step (s); after its adversarial holds (30) each
        run keeps the longest hold.
    seed : int
    level : float, optional
        The set's level (default: ``safe.level``).

    Returns
    -------
    Validation
    """
    if not road.closed:
        raise sd.InvalidValueError("boundary_validation runs on a ring (a closed road)")
    if not safe.certified or safe.P is None:
        raise sd.InvalidValueError("safe must be a certified SafeSet")
    begin = time.perf_counter()
    Kf, sys = gain_and_loop(road, K)
    c = safe.level if level is None else float(level)
    H, b = safe.H, safe.b
    Pi = np.linalg.inv(safe.P)
    L = np.linalg.cholesky(Pi)
    faces = [math.sqrt(c) * Pi @ h / math.sqrt(h @ Pi @ h) for h in H]
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(max(0, runs - len(faces)), sys.nstates))
    Z = np.vstack(faces + [math.sqrt(c) * (u / np.linalg.norm(u, axis=1, keepdims=True)) @ L.T])[:runs]
    back = np.linalg.pinv(perturbation_map(road))  # the least-norm (dp, dv) of each state
    collisions = braked = 0
    barrier = predicted = invariance = -math.inf
    for first in range(0, runs, batch):
        z = Z[first:first + batch]
        holds, top = adversarial_holds(sys, H, b, z, safe.delta)
        predicted = max(predicted, top)
        sim = simulate(road, Kf, holds, trajectories=len(z), horizon=horizon, dt=dt, start=z @ back.T,
                       record_every=0.1, settle=0.0, diverge=0.0)
        collisions += int(sim.collided.sum())
        braked += int(np.count_nonzero(sim.braking_steps))
        states = _full_state(road, sim)
        barrier = max(barrier, float(np.nanmax(states @ (H / b[:, None]).T)))
        invariance = max(invariance, float(np.nanmax(np.einsum("rti,ij,rtj->rt", states, safe.P, states))) / c)
    return Validation(runs, collisions, braked, barrier, predicted, invariance, time.perf_counter() - begin)


#: What counts as unsafe in a simulated run: an emergency brake or a collision, or a collision alone.
UNSAFE = ("brake", "collision")


def _unsafe(sim, what: str) -> bool:
    return bool(sim.collided.any() or (what == "brake" and np.any(sim.braking_steps)))


def _what(what: str) -> str:
    if what not in UNSAFE:
        raise sd.InvalidValueError(f"what must be one of {UNSAFE}; got {what!r}")
    return what


def unsafe_scale(road: RingRoad, K, delta: float, *, what: str = "brake", low: float = 0.0, top: float = 1.0,
                 trajectories: int = 100, horizon: float = 60.0, seed: int = 0, resolution: float = 0.01) -> float:
    """The least scale of the paper's perturbation box at which a simulated run brakes or collides (bisection).

    At each scale, `trajectories` uniform starts in the scaled box are run with
    the periodic hold `delta` and as many with :func:`adversarial_holds`.

    Parameters
    ----------
    road : RingRoad
    K : array_like
    delta : float
    what : {"brake", "collision"}
        Unsafe: an emergency brake or a collision; or a collision alone (the brake acting).
    low, top : float
        The bracket (``low`` is taken as safe, a certified scale say); inf when `top` is safe (above
        about 1.3 the default ring's vehicles could start overlapping).
    trajectories, horizon, seed : optional
    resolution : float
        Width of the final bracket.

    Returns
    -------
    float
        The upper end of the final bracket.
    """
    what = _what(what)
    sys = road.sampled_data(K)
    H, b = safe_polytope(road, brake=True)
    M = perturbation_map(road)
    ds, dv = PAPER_PERTURBATION
    rng = np.random.default_rng(seed)
    unit = rng.uniform(-1, 1, size=(trajectories, 2 * road.n)) * np.tile([ds, dv], road.n)

    def unsafe(scale: float) -> bool:
        start = scale * unit
        periodic = simulate(road, K, delta, trajectories=trajectories, horizon=horizon, start=start,
                            record_every=None, settle=0.0, diverge=0.0)
        if _unsafe(periodic, what):
            return True
        holds, _ = adversarial_holds(sys, H, b, start @ M.T, delta)
        chosen = simulate(road, K, holds, trajectories=trajectories, horizon=horizon, start=start,
                          record_every=None, settle=0.0, diverge=0.0)
        return _unsafe(chosen, what)

    return _bisect(unsafe, low, top, resolution)


def unsafe_depth(road: OpenRoad, K, delta: float, *, what: str = "brake", low: float = 0.0, trajectories: int = 8,
                 horizon: float = 60.0, resolution: float = 0.01, duration: float = 10.0) -> float:
    """The least :class:`~traffic.HeadBrake` depth (m/s) at which a simulated run from equilibrium brakes or collides.

    The periodic hold `delta` with each guided vehicle's first update at
    ``k delta / trajectories`` (``k < trajectories``: the phase of the brake
    against the updates), bisected on ``[low, v*]``.

    Parameters
    ----------
    road : OpenRoad
    K : array_like
    delta : float
    what : {"brake", "collision"}
        As for :func:`unsafe_scale`.
    low : float
        Taken as safe (a certified depth, say).
    trajectories, horizon, resolution, duration : optional

    Returns
    -------
    float
        inf when even a brake to standstill is safe.
    """
    what = _what(what)
    v_star = road.equilibrium[1]
    phases = delta * np.arange(trajectories) / trajectories
    holds = np.column_stack([np.maximum(phases, 1e-2), np.full(trajectories, delta)])
    zero = np.zeros((trajectories, 2 * road.n))

    def unsafe(depth: float) -> bool:
        sim = simulate(road, K, holds, trajectories=trajectories, horizon=horizon, start=zero, record_every=None,
                       head=HeadBrake(depth, duration))
        return _unsafe(sim, what)

    return _bisect(unsafe, low, v_star, resolution)


def _bisect(unsafe, low: float, top: float, resolution: float) -> float:
    if not unsafe(top):
        return math.inf
    while top - low > resolution:
        mid = (low + top) / 2
        if unsafe(mid):
            top = mid
        else:
            low = mid
    return top


def safety_study(holds: Sequence[float] = SAFETY_HOLDS, positions: Sequence[int] | None = None, *,
                 ring: RingRoad | None = None, open_road: OpenRoad | None = None, checkpoint=None,
                 trajectories: int = 100, horizon: float = 60.0, seed: int = 0
                 ) -> tuple[tuple[SafetyRow, ...], tuple[BrakingRow, ...]]:
    """Certified and simulated safe perturbations (ring) and braking depths (open road) against the hold.

    Parameters
    ----------
    holds : sequence of float
        Longest holds (s).
    positions : sequence of int, optional
        Guided positions on the open road (default: 1, n / 2, n).
    ring, open_road : optional
        Default: Table I's ring and a 20-vehicle open road at 20 m.
    checkpoint : path, optional
        Stem of the JSON-lines files of finished rows (``.ring.jsonl``, ``.open.jsonl``); a rerun resumes.
    trajectories, horizon, seed : optional
        The simulated searches'.

    Returns
    -------
    ring_rows : tuple of SafetyRow
    open_rows : tuple of BrakingRow
    """
    ring = ring or RingRoad()
    open_road = open_road or OpenRoad()
    n = open_road.n
    positions = list(positions) if positions is not None else sorted({1, n // 2, n})
    stem = None if checkpoint is None else str(checkpoint)

    def ring_row(delta: float) -> SafetyRow:
        K = ring.h2_controller()
        got = safe_perturbation(ring, K, delta, brake=True, nonlinear=True)
        begin = time.perf_counter()
        unsafe, collision = (unsafe_scale(ring, K, delta, what=what, low=got.paper_scale, trajectories=trajectories,
                                          horizon=horizon, seed=seed) for what in UNSAFE)
        return SafetyRow(delta, got.paper_scale, got.radius, got.nonlinear_scale, got.binding, unsafe, collision,
                         round(got.seconds + time.perf_counter() - begin, 2))

    def open_row(key) -> BrakingRow:
        guided, delta = key
        road = OpenRoad(n, open_road.spacings[0], guided, open_road.drivers[0], open_road.guidance)
        K = road.h2_controller()
        got = braking_depth(road, K, delta, brake=True)
        begin = time.perf_counter()
        unsafe, collision = (unsafe_depth(road, K, delta, what=what, low=got.depth, horizon=horizon)
                             for what in UNSAFE)
        return BrakingRow(guided, delta, got.depth, got.nonlinear_depth, unsafe, collision,
                          round(got.seconds + time.perf_counter() - begin, 2))

    rings = resume(None if stem is None else stem + ".ring.jsonl", SafetyRow, [float(h) for h in holds],
                   lambda r: r.delta, ring_row)
    opens = resume(None if stem is None else stem + ".open.jsonl", BrakingRow,
                   [(int(g), float(h)) for g in positions for h in holds], lambda r: (r.guided, r.delta), open_row)
    return rings, opens
