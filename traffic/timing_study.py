"""Drivers at random moments: the ring under random holds, beside the worst-case certificate.

A driver reads the instruction when they look, so the holds are random. For
independent holds uniform on ``[(1 - w) a, a]`` (mean ``m = a (1 - w / 2)``,
spread ``w``) and exponential holds of mean ``m`` (updates at the events of a
Poisson process), the study gives, per mean hold:

* the mean-square radius of the linearised loop and its expected cost (the
  paper's H2 weights; ``inf`` when not mean-square stable),
* the share of nonlinear simulations with such random holds that converge,

and per family the mean-square limit (the mean hold where mean-square
stability is lost, proved stable at the value) and the almost-sure limit (the
mean hold up to which a certified bound of the top Lyapunov exponent is
negative: what one run sees, :func:`sampledata.almost_sure_hold_limit`),
beside the lifted certificate's hold (every pattern of holds up to it) and
the exact periodic limit. A uniform family is certified
for every pattern when its longest hold ``a`` is at most the certified hold,
so in the plane of mean hold and spread three regions meet: certified for
every pattern, mean-square stable, and mean-square unstable.

Drivers also react after a time that varies. :func:`jitter_study` gives the
ring's jitter margin ``J(L)`` at a period (every reaction delay in
``[L, L + J]``) by :func:`sampledata.jitter_margin`: the lifted certificate,
Kao and Lincoln's small-gain test and the exact constant-delay bound.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Sequence

import scipy.stats

import sampledata as sd

from .ring import RingRoad
from .road import Road
from .simulate import simulate
from .sweep import resume

__all__ = ["TimingLimitRow", "TimingRow", "JitterRow", "timing_study", "jitter_study", "hold_law",
           "mean_square_limit", "almost_sure_limit", "limit_of", "SPREADS"]

#: The spreads of the uniform family swept by default (the exponential family is always added).
SPREADS = (0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class TimingLimitRow:
    """One family of hold distributions: its mean-square limit.

    Attributes
    ----------
    family : str
        "uniform", "exponential", or "periodic" (the exact limit) and "certified" (the lifted certificate).
    spread : float
        The uniform family's spread ``w`` (0 otherwise).
    limit : float
        The mean hold (s) at which mean-square stability is lost; for "periodic"
        the exact periodic limit, for "certified" the lifted certificate's hold.
    almost_sure : float
        The mean hold (s) up to which almost-sure stability is certified (nan for
        "periodic" and "certified").
    """

    family: str
    spread: float
    limit: float
    almost_sure: float = math.nan


@dataclass(frozen=True)
class TimingRow:
    """One family and mean hold: the mean-square answer and the simulations.

    Attributes
    ----------
    family : str
        "uniform" or "exponential".
    spread : float
        The uniform family's spread (0 for exponential).
    mean : float
        The mean hold (s).
    radius : float
        Mean-square radius of the linearised loop (below 1: mean-square stable).
    cost : float
        Expected cost ``E int x'Qx + u'Ru dt`` from ``E[x0 x0'] = I`` (inf when not mean-square stable).
    converged : int
        Simulations with such random holds that converged.
    runs : int
        Simulations run.
    collided : int
        Simulations with a collision.
    """

    family: str
    spread: float
    mean: float
    radius: float
    cost: float
    converged: int
    runs: int
    collided: int


@dataclass(frozen=True)
class JitterRow:
    """The jitter margin at one shortest delay ``L`` (:func:`sampledata.jitter_margin`).

    Attributes
    ----------
    delay : float
        ``L`` (s).
    period : float
        The sampling period (s).
    lifted, frequency, upper : float
        The lifted certificate's ``J``, Kao and Lincoln's, and the exact bound (s).
    seconds : float
        Time spent.
    """

    delay: float
    period: float
    lifted: float
    frequency: float
    upper: float
    seconds: float


def jitter_study(road: Road | None = None, delays: Sequence[float] = (0.0, 0.1, 0.2, 0.3, 0.5), *,
                 period: float = 1.0, checkpoint=None) -> tuple[JitterRow, ...]:
    """The ring's jitter margin ``J(L)`` at a sampling period, by the three bounds.

    Parameters
    ----------
    road : RingRoad, optional
        Default: Table I's ring, with its H2 gain.
    delays : sequence of float
        Shortest delays ``L`` (s).
    period : float, optional
        The sampling period (s).
    checkpoint : path, optional
        JSON-lines file of finished rows; a rerun resumes from it.

    Returns
    -------
    tuple of JitterRow
    """
    road = road or RingRoad()
    sys = road.sampled_data(road.h2_controller())

    def compute(L):
        t0 = time.perf_counter()
        res = sd.jitter_margin(sys, L, period)
        return JitterRow(float(L), float(period), res.lifted, res.frequency, res.upper,
                         round(time.perf_counter() - t0, 2))

    return resume(checkpoint, JitterRow, [float(L) for L in delays], lambda r: r.delay, compute)


def hold_law(family: str, spread: float, mean: float):
    """The frozen ``scipy.stats`` distribution of a family at a mean hold.

    Parameters
    ----------
    family : {"uniform", "exponential"}
    spread : float
        The uniform family's spread in ``(0, 1]``.
    mean : float
        The mean hold (s).

    Returns
    -------
    scipy.stats frozen distribution
    """
    if family == "exponential":
        return scipy.stats.expon(scale=mean)
    a = mean / (1 - spread / 2)
    return scipy.stats.uniform((1 - spread) * a, spread * a)


def mean_square_limit(sys: sd.SampledDataSystem, family: str, spread: float, *, rtol: float = 1e-6) -> float:
    """The mean hold at which a family of :func:`hold_law` loses mean-square stability.

    Parameters
    ----------
    sys : sampledata.SampledDataSystem
    family : {"uniform", "exponential"}
    spread : float
        The uniform family's spread in ``(0, 1]``.
    rtol : float, optional
        As in :func:`sampledata.mean_square_hold_limit`.

    Returns
    -------
    float
        The ``mean_hold`` of :func:`sampledata.mean_square_hold_limit` (whose
        parameter is the longest hold for uniform holds).
    """
    return sd.mean_square_hold_limit(sys, family, rtol=rtol, **_spread(family, spread)).mean_hold


def _spread(family: str, spread: float) -> dict:
    """The library's keyword for a family's spread (the exponential family has none)."""
    return {} if family == "exponential" else {"spread": spread}


#: Panels of each exponent bound in :func:`almost_sure_limit` (fewer than the library's: a looser, faster bound).
ALMOST_SURE_PANELS = 300


def almost_sure_limit(sys: sd.SampledDataSystem, family: str, spread: float, *, rtol: float = 1e-2) -> float:
    """The mean hold up to which a family of :func:`hold_law` is certified almost surely stable.

    Parameters
    ----------
    sys : sampledata.SampledDataSystem
    family : {"uniform", "exponential"}
    spread : float
        The uniform family's spread in ``(0, 1]``.
    rtol : float, optional
        As in :func:`sampledata.almost_sure_hold_limit`.

    Returns
    -------
    float
        The ``mean_hold`` of :func:`sampledata.almost_sure_hold_limit` (0 when nothing is certified).
    """
    return sd.almost_sure_hold_limit(sys, family, rtol=rtol, budget=ALMOST_SURE_PANELS,
                                     **_spread(family, spread)).mean_hold


#: The mean holds of the study (s).
MEANS = tuple(0.25 * k for k in range(1, 11))


def timing_study(road: Road | None = None, means: Sequence[float] = MEANS,
                 spreads: Sequence[float] = SPREADS, *, checkpoint=None, trajectories: int = 20, seed: int = 0,
                 horizon: float = 300.0) -> tuple[tuple[TimingLimitRow, ...], tuple[TimingRow, ...]]:
    """The ring under random holds: mean-square limits, expected costs and simulations.

    Parameters
    ----------
    road : RingRoad, optional
        Default: Table I's ring, with its H2 gain.
    means : sequence of float
        Mean holds (s).
    spreads : sequence of float
        Spreads of the uniform family; the exponential family is always included.
    checkpoint : path, optional
        A path stem: the rows go to ``<checkpoint>.limits.jsonl`` and
        ``<checkpoint>.points.jsonl``, and a rerun resumes from them.
    trajectories, seed, horizon
        Simulations per point (each with its own random holds, seeded).

    Returns
    -------
    limits : tuple of TimingLimitRow
    points : tuple of TimingRow
    """
    road = road or RingRoad()
    K = road.h2_controller()
    sys = road.sampled_data(K)
    Q, R = road.cost_weights()
    families = [("uniform", float(w)) for w in spreads] + [("exponential", 0.0)]

    def limit(key):
        family, spread = key
        if family == "periodic":
            return TimingLimitRow(family, 0.0, float(sd.periodic_hold_limit(sys)))
        if family == "certified":
            return TimingLimitRow(family, 0.0, sd.lifted_hold_limit(sys).delta)
        return TimingLimitRow(family, spread, mean_square_limit(sys, family, spread, rtol=1e-4),
                              almost_sure_limit(sys, family, spread))

    def point(key):
        family, spread, mean = key
        dist = hold_law(family, spread, mean)
        sim = simulate(road, K, dist, trajectories=trajectories, seed=seed, horizon=horizon, record_every=None)
        return TimingRow(family, spread, mean, sd.mean_square_radius(sys, dist), sd.expected_cost(sys, Q, R, dist),
                         int(sim.converged.sum()), trajectories, int(sim.collided.sum()))

    stem = None if checkpoint is None else str(checkpoint)
    limits = resume(None if stem is None else stem + ".limits.jsonl", TimingLimitRow,
                    [("certified", 0.0), ("periodic", 0.0), *families], lambda r: (r.family, r.spread), limit)
    points = resume(None if stem is None else stem + ".points.jsonl", TimingRow,
                    [(f, w, float(m)) for f, w in families for m in means], lambda r: (r.family, r.spread, r.mean),
                    point)
    return limits, points


def limit_of(limits: Sequence[TimingLimitRow], family: str, spread: float = 0.0) -> float:
    """The limit of one family in the study's rows (nan when missing).

    Parameters
    ----------
    limits : sequence of TimingLimitRow
    family : str
    spread : float, optional

    Returns
    -------
    float
    """
    return next((r.limit for r in limits if r.family == family and math.isclose(r.spread, spread)), math.nan)


def __getattr__(name: str):
    # 0.2's hold_distribution shadowed sampledata.hold_distribution with other arguments
    if name == "hold_distribution":
        warnings.warn("traffic.timing_study.hold_distribution is deprecated: it is hold_law(family, spread, mean) "
                      "(sampledata.hold_distribution is another function)", DeprecationWarning, stacklevel=2)
        return hold_law
    raise AttributeError(f"module 'traffic.timing_study' has no attribute {name!r}")
