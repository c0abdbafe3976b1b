"""Timing as it is: time responses for any sequence of holds, and holds drawn at random.

A held loop samples at ``t_k``, computes ``u_k = L z_k`` and holds it; with a
reaction delay ``tau_k`` the instruction acts from ``t_k + tau_k`` until a
later one acts. :func:`simulate` gives the exact response (intersample
included) for any holds and delays, as python-control's ``TimeResponseData``.

With holds drawn independently from a distribution the samples obey
``z_{k+1} = Phi(h_k) z_k`` with ``h_k`` random, and the second moment
``X_k = E[z_k z_k^T]`` obeys ``X_{k+1} = E[Phi(h) X_k Phi(h)^T]``. The loop is
*mean-square stable* iff that linear map (``E[Phi (x) Phi]``) has spectral
radius below 1. The map preserves the cone of positive semidefinite matrices,
so its spectral radius is the one of its restriction to symmetric matrices
(Krein-Rutman): it is computed on ``svec`` coordinates, ``n (n + 1) / 2`` of
them. The expectation is exact for a discrete distribution (values with
probabilities, or the equal-weight samples of an empirical one), and
Gauss-Legendre quadrature on panels between quantiles for a continuous
``scipy.stats`` distribution (:func:`hold_distribution`).

Mean-square stability is not the worst-case claim of the certificates: a loop
can be mean-square stable with holds that are unstable when repeated, and a
certified loop's second moment can still decay slowly. It promises that
``E |z_k|^2 -> 0`` for independent holds of that distribution, nothing about one
unlucky sequence.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Callable, cast

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .design import _block_weight, _delayed_step_cost, discretised_weights
from .errors import InvalidValueError
from .lmi.dense import _Svec
from .lmi.jitter import JitterFamily
from .lmi.lifted import delay_range
from .loop import HeldLoop, augmented_matrix
from .results import Summarised
from .validation import as_count, as_matrix, as_positive, as_real_array, sym

__all__ = ["simulate", "hold_distribution", "TimingModes", "mean_square_radius", "mean_square_hold_limit",
           "expected_cost", "HoldPattern", "destabilising_pattern"]

#: Gauss-Legendre nodes per panel for a continuous distribution.
DEFAULT_NODES = 6


def simulate(loop: HeldLoop, holds: ArrayLike, x0: ArrayLike, *, reaction_delay: ArrayLike = 0.0,
             points_per_hold: int = 16) -> control.TimeResponseData:
    """The exact response of a held loop to a sequence of holds and reaction delays.

    The loop samples at ``t_0 = 0`` and ``t_{k+1} = t_k + holds[k]``; the
    instruction ``u_k = L z(t_k)`` acts from ``t_k + reaction_delay[k]`` until
    a later instruction acts (the latest computed one that has acted); the
    input is zero before the first acts. A digital controller's state steps at
    every sample.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
        Built from a plant (its ``B`` is needed).
    holds : array_like, shape (K,)
        The holds, each > 0.
    x0 : array_like, shape (nstates,)
        The sampled state at ``t_0`` (plant states, then a controller's).
    reaction_delay : float or array_like, shape (K,), optional
        Each instruction's delay, >= 0.
    points_per_hold : int, optional
        Output instants per piece of constant input (at least 2).

    Returns
    -------
    control.TimeResponseData
        ``time``, ``outputs`` and ``states`` the plant's states, ``inputs`` the
        acting input; the samples ``t_k`` are among the instants.
    """
    h = as_real_array(holds, "holds").ravel()
    if h.size == 0 or not np.all(np.isfinite(h)) or np.any(h <= 0):
        raise InvalidValueError(f"holds must be a non-empty sequence of finite values > 0; got {holds!r}")
    K = h.size
    tau = as_real_array(reaction_delay, "reaction_delay").ravel()
    if np.ndim(reaction_delay) == 0:
        tau = np.full(K, tau[0])
    if tau.shape != (K,) or not np.all(np.isfinite(tau)) or np.any(tau < 0):
        raise InvalidValueError(f"reaction_delay must be >= 0, a scalar or one per hold (shape ({K},)); "
                                f"got shape {np.shape(reaction_delay)}")
    if isinstance(points_per_hold, bool) or not isinstance(points_per_hold, (int, np.integer)) or points_per_hold < 2:
        raise InvalidValueError(f"points_per_hold must be an integer >= 2; got {points_per_hold!r}")
    B, L = loop.held_input("a simulation")
    n, m = B.shape
    z = as_real_array(x0, "x0").ravel()
    if z.shape != (loop.nstates,):
        raise InvalidValueError(f"x0 has shape {np.shape(x0)}; expected ({loop.nstates},)")
    update = loop.closed_map(np.eye(n), np.zeros((n, m)))  # the controller's step at a sample; x unchanged
    samples = np.concatenate([[0.0], np.cumsum(h)])
    acts = samples[:K] + tau
    M = augmented_matrix(loop.A)
    events = np.unique(np.concatenate([samples, acts[acts < samples[-1]]]))
    instructions: list[NDArray[np.float64]] = []
    pending: list[int] = []  # computed, not yet acting
    u, acting = np.zeros(m), -1
    times, xs, us = [], [], []
    for t0, t1 in zip(events[:-1], events[1:]):
        if len(instructions) < K and samples[len(instructions)] == t0:  # a sample: the instruction, the step
            pending.append(len(instructions))
            instructions.append(L @ z)
            z = update @ z
        # the latest computed instruction whose action time has come acts; an overtaken one never does
        due = [j for j in pending if acts[j] <= t0]
        if due:
            pending = [j for j in pending if acts[j] > t0]
            if max(due) > acting:
                acting = max(due)
                u = instructions[acting]
        Bu = B @ u
        for s in np.linspace(0.0, t1 - t0, points_per_hold, endpoint=False):
            times.append(t0 + s)
            xs.append(_flow(M, s, z[:n], Bu))
            us.append(u)
        z = np.concatenate([_flow(M, t1 - t0, z[:n], Bu), z[n:]])
    times.append(samples[-1])
    xs.append(z[:n])
    us.append(u)
    X = np.array(xs).T
    names = list(getattr(loop, "state_labels", ()) or [])
    labels = names[:n] if len(names) >= n else [f"x[{i}]" for i in range(n)]
    return control.TimeResponseData(np.array(times), X, X, np.array(us).T, output_labels=labels,
                                    state_labels=labels, input_labels=[f"u[{i}]" for i in range(m)],
                                    title="held loop", sysname="held loop")


def _flow(M: NDArray[np.float64], s: float, x: NDArray[np.float64], Bu: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x(s)`` from ``x(0)`` under the constant input ``B u``: ``e^{As} x + int_0^s e^{At} dt B u``."""
    E = scipy.linalg.expm(M * s)
    n = x.size
    return E[:n, :n] @ x + E[:n, n:] @ Bu


def hold_distribution(holds: Any, *, nodes: int = DEFAULT_NODES) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Holds and probabilities that give the expectations over a hold distribution.

    Parameters
    ----------
    holds : scipy.stats frozen distribution, (values, probabilities), or array_like
        A continuous or discrete ``scipy.stats`` distribution (``.ppf`` is
        used); a pair of a sequence of holds and their probabilities (exact);
        or a 1-D array of observed holds, each with the same weight (the
        empirical distribution, exact). Holds must be > 0.
    nodes : int, optional
        Gauss-Legendre nodes per panel for a continuous ``scipy.stats``
        distribution: the panels lie between its quantiles (halving the
        probability towards an unbounded end, down to ``2^-44``), and each node
        weighs the density. A discrete ``scipy.stats`` distribution is summed
        over its support.

    Returns
    -------
    h : ndarray, shape (N,)
    w : ndarray, shape (N,)
        Holds and weights summing to 1.
    """
    return _distribution(holds, nodes, TAIL_PANELS)


def _distribution(holds: Any, nodes: int, tail_panels: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`hold_distribution` with ``2^-tail_panels`` of probability left out in each unbounded tail."""
    if hasattr(holds, "ppf") and hasattr(holds, "cdf"):
        if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)) or nodes < 2:
            raise InvalidValueError(f"nodes must be an integer >= 2; got {nodes!r}")
        h, w = _panels(holds, int(nodes), tail_panels) if hasattr(holds, "pdf") else _support(holds)
    elif isinstance(holds, tuple) and len(holds) == 2:
        h = as_real_array(holds[0], "holds[0]").ravel()
        w = as_real_array(holds[1], "holds[1]").ravel()
        if w.shape != h.shape or np.any(w < 0) or not math.isclose(float(w.sum()), 1.0, rel_tol=1e-9):
            raise InvalidValueError(f"holds[1] must be {h.size} probabilities >= 0 summing to 1; got {holds[1]!r}")
    else:
        h = as_real_array(holds, "holds").ravel()
        w = np.full(h.size, 1.0 / max(h.size, 1))
    if h.size == 0 or not np.all(np.isfinite(h)) or np.any(h <= 0):
        raise InvalidValueError("holds must be a distribution of finite holds > 0 (a scipy.stats distribution, "
                                "(values, probabilities) or an array of observed holds)")
    return h, w


#: Panels that halve the probability towards an unbounded end: ``2^-TAIL_PANELS`` is left out.
TAIL_PANELS = 44
#: Probability left out in each tail of a distribution on an unbounded support.
TAIL = 2.0**-TAIL_PANELS
#: Most points of a discrete scipy.stats distribution's support.
MAX_SUPPORT = 100_000


def _panels(dist: Any, nodes: int, tail_panels: int = TAIL_PANELS) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gauss-Legendre in the hold on panels between quantiles, weighted by the density.

    Towards an unbounded end the panels halve the probability (quantiles
    ``2^-j`` or ``1 - 2^-j``, j <= 44), so a long tail (an exponential's) gets
    panels about as wide as its own scale; a bounded side has four panels of
    equal probability.
    """
    lo, hi = dist.support()
    j = np.arange(1, tail_panels + 1)
    even = np.linspace(0.0, 0.5, 5)[1:-1]  # a bounded side needs no tail panels
    low = 2.0**-j if not np.isfinite(lo) else even
    high = 1 - 2.0**-j if not np.isfinite(hi) else 1 - even
    q = np.unique(np.concatenate([[0.0], low, [0.5], high, [1.0]]))
    edges = np.asarray(dist.ppf(q), dtype=float)
    edges[0] = lo if np.isfinite(lo) else float(dist.ppf(2.0**-tail_panels))
    edges[-1] = hi if np.isfinite(hi) else float(dist.ppf(1 - 2.0**-tail_panels))
    edges = np.unique(edges[np.isfinite(edges)])
    x, g = np.polynomial.legendre.leggauss(nodes)
    a, b = edges[:-1, None], edges[1:, None]
    h = ((b - a) * (x[None, :] + 1) / 2 + a).ravel()
    w = ((b - a) / 2 * g[None, :]).ravel() * np.asarray(dist.pdf(h), dtype=float)
    keep = w > 0
    return h[keep], w[keep] / w[keep].sum()


def _support(dist: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The support of a discrete distribution up to its ``1 - TAIL`` quantile, with its probabilities."""
    lo, hi = float(dist.support()[0]), float(dist.ppf(1 - TAIL))
    if not hi - lo <= MAX_SUPPORT:
        raise InvalidValueError(f"the discrete distribution's support has more than {MAX_SUPPORT} points")
    h = np.arange(lo, hi + 1)
    w = np.asarray(dist.pmf(h), dtype=float)
    return h, w / w.sum()


@dataclass(frozen=True, eq=False)
class TimingModes:
    """Holds driven by a Markov chain of timing modes (Jitterbug's model).

    In mode ``i`` the next hold is drawn from ``modes[i]``; then the chain moves
    to mode ``j`` with probability ``transition[i, j]``.

    Attributes
    ----------
    modes : tuple
        One hold distribution per mode, each as in :func:`hold_distribution`.
    transition : ndarray, shape (M, M)
        Row-stochastic.
    initial : ndarray, shape (M,)
        Mode probabilities at the first sample (equal by default).
    """

    modes: tuple
    transition: NDArray[np.float64]
    initial: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        M = len(self.modes)
        P = as_matrix(self.transition, "transition", rows=M, cols=M, context="(one row and column per mode)")
        if np.any(P < 0) or not np.allclose(P.sum(axis=1), 1.0, rtol=0, atol=1e-12):
            raise InvalidValueError("transition must have rows of probabilities >= 0 summing to 1")
        pi = np.full(M, 1.0 / M) if self.initial is None else as_real_array(self.initial, "initial").ravel()
        if pi.shape != (M,) or np.any(pi < 0) or not math.isclose(float(pi.sum()), 1.0, rel_tol=1e-12):
            raise InvalidValueError(f"initial must be {M} probabilities >= 0 summing to 1; got {self.initial!r}")
        object.__setattr__(self, "modes", tuple(self.modes))
        object.__setattr__(self, "transition", P)
        object.__setattr__(self, "initial", pi)


class _Nodes:
    """The quadrature of one timing model: per mode the holds, delays and weights, and the maps of the samples.

    Without a delay the samples are the loop's own (``Phi(h)``); with a
    reaction delay (constant or random, at most every hold: one pending
    instruction) they are ``(x_k, u_{k-1})`` of a static gain and the maps are
    the jitter family's ``Phi(h, tau)`` (:mod:`sampledata.lmi.jitter`).
    """

    def __init__(self, loop: HeldLoop, holds: Any, reaction_delay: Any, nodes: int, tail_panels: int = TAIL_PANELS):
        if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)) or nodes < 2:
            raise InvalidValueError(f"nodes must be an integer >= 2; got {nodes!r}")
        if isinstance(holds, TimingModes):
            assert holds.initial is not None
            dists, self.P, self.initial = list(holds.modes), holds.transition, holds.initial
        else:
            dists, self.P, self.initial = [holds], np.ones((1, 1)), np.ones(1)
        modes = [_distribution(d, nodes, tail_panels) for d in dists]
        self.exact = not any(hasattr(d, "pdf") for d in dists)
        self.loop = loop
        constant = np.ndim(reaction_delay) == 0 and not hasattr(reaction_delay, "ppf")
        self.delayed = not constant or as_positive(reaction_delay, "reaction_delay", allow_zero=True) > 0
        if not self.delayed:
            self.modes = [(h, np.zeros_like(h), w) for h, w in modes]
            return
        if hasattr(reaction_delay, "ppf"):
            tau, v = _panels(reaction_delay, nodes, tail_panels) if hasattr(reaction_delay, "pdf") else \
                _support(reaction_delay)
            if not np.all(np.isfinite(tau)) or np.any(tau < 0):
                raise InvalidValueError("reaction_delay as a distribution must have its support in [0, inf)")
            self.exact = self.exact and not hasattr(reaction_delay, "pdf")
        elif np.ndim(reaction_delay) > 0:
            tau, v = _delays(reaction_delay)
        else:
            tau, v = np.array([float(reaction_delay)]), np.ones(1)
        # the nodes, and the supports' ends where a distribution has them
        longest = max([float(tau.max())] + [float(d.support()[1]) for d in (reaction_delay,) if hasattr(d, "support")])
        shortest = min([float(h.min()) for h, _ in modes] + [float(d.support()[0]) for d in dists
                                                               if hasattr(d, "support")])
        if longest > shortest:
            raise InvalidValueError(f"every reaction delay must be at most every hold (one pending instruction): "
                                    f"delays reach {longest:g} s, holds start at {shortest:g} s")
        self.modes = [(np.repeat(h, tau.size), np.tile(tau, h.size), np.outer(w, v).ravel()) for h, w in modes]
        self.family = JitterFamily(loop)  # type: ignore[arg-type]

    @property
    def size(self) -> int:
        """Size of the sampled state."""
        return self.loop.nstates + (self.family.m if self.delayed else 0)

    def phi(self, h: float, tau: float) -> NDArray[np.float64]:
        return self.family.maps(h, tau)[0] if self.delayed else self.loop.lifted_matrix(h)

    def maps(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Each mode's maps at its nodes, shape (N, size, size), and their weights."""
        return [(np.array([self.phi(float(x), float(t)) for x, t in zip(h, tau)]), w) for h, tau, w in self.modes]


def _delays(delays: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Delays given as (values, probabilities) or observed samples, each >= 0."""
    if isinstance(delays, tuple) and len(delays) == 2:
        tau, v = as_real_array(delays[0], "reaction_delay[0]").ravel(), as_real_array(delays[1], "reaction_delay[1]")
        v = v.ravel()
        if v.shape != tau.shape or np.any(v < 0) or not math.isclose(float(v.sum()), 1.0, rel_tol=1e-9):
            raise InvalidValueError(f"reaction_delay[1] must be {tau.size} probabilities >= 0 summing to 1")
    else:
        tau = as_real_array(delays, "reaction_delay").ravel()
        v = np.full(tau.size, 1.0 / max(tau.size, 1))
    if tau.size == 0 or not np.all(np.isfinite(tau)) or np.any(tau < 0):
        raise InvalidValueError("reaction_delay must be delays >= 0: a number, a scipy.stats distribution, "
                                "(values, probabilities) or an array of observed delays")
    return tau, v


def _mode_map(maps: list[tuple[NDArray[np.float64], NDArray[np.float64]]], P: NDArray[np.float64]
              ) -> NDArray[np.float64]:
    """``(S_i) -> (E_i[Phi^T (sum_j P_ij S_j) Phi])`` in ``svec`` coordinates, one block per mode.

    `maps` holds each mode's lifted maps at its holds, shape (N, n, n), and their weights.
    """
    H = [_second_moment_map(Phis, w) for Phis, w in maps]
    return np.block([[P[i, j] * H[i] for j in range(len(H))] for i in range(len(H))])


def _second_moment_map(Phis: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
    """``X -> sum_i w_i Phi_i^T X Phi_i`` in ``svec`` coordinates (its transpose is the map of ``E[z z^T]``)."""
    Phit = Phis.transpose(0, 2, 1)
    return _Svec(Phis.shape[1]).kron_gather(Phit * w[:, None, None], Phit)


def mean_square_radius(loop: HeldLoop, holds: Any, *, reaction_delay: Any = 0.0, nodes: int = DEFAULT_NODES,
                       error: bool = False) -> float | tuple[float, float]:
    """Spectral radius of ``E[Phi(h) (x) Phi(h)]`` for independent holds from `holds`.

    Below 1 iff the loop is mean-square stable (``E |z_k|^2 -> 0``). For
    :class:`TimingModes` it is the radius of the coupled second moments of the
    modes (a Markov jump linear system's test).

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    holds
        The hold distribution, as in :func:`hold_distribution`, or :class:`TimingModes`.
    reaction_delay : float or distribution, optional
        Each instruction acts after this delay: a constant, or drawn
        independently per instruction from a distribution given as the holds
        are (static gain; every delay at most every hold, so that at most one
        instruction is pending). The samples are then ``(x_k, u_{k-1})``.
    nodes : int, optional
        Quadrature nodes for a ``scipy.stats`` distribution.
    error : bool, optional
        Also return an estimate of the quadrature's error, as
        ``scipy.integrate.quad`` does: 0 for discrete and empirical
        distributions (exact); for a continuous one the radius is computed
        with ``2 nodes`` (returned) and with `nodes`; an unbounded tail is
        cut 4 and 8 panels earlier too (``2^4``, ``2^8`` times more
        probability left out), and what the quadrature leaves out is
        extrapolated from the two differences as a geometric series. The
        estimate is the sum. It is an estimate, not a bound (a bound would
        need the density's derivatives and the tail's moments); a tail whose
        contributions do not decay (``E ||Phi||^2`` may be infinite) gives
        ``inf``.

    Returns
    -------
    float, or (float, float) with `error`
    """
    if not error:
        return _radius(_Nodes(loop, holds, reaction_delay, nodes))
    fine = _Nodes(loop, holds, reaction_delay, 2 * nodes)
    radius = _radius(fine)
    if fine.exact:
        return radius, 0.0
    coarse = _radius(_Nodes(loop, holds, reaction_delay, nodes))
    # the tails: cut 4 and 8 panels earlier; geometric decay of the 4-panel blocks extrapolates what is left out
    cut = [_radius(_Nodes(loop, holds, reaction_delay, 2 * nodes, TAIL_PANELS - k)) for k in (4, 8)]
    d1, d2 = abs(radius - cut[0]), abs(cut[0] - cut[1])
    tail = 0.0 if d1 == 0 else (math.inf if d2 <= d1 else d1 * (d1 / d2) / (1 - d1 / d2))
    return radius, abs(radius - coarse) + tail


def _radius(q: _Nodes) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(_mode_map(q.maps(), q.P)))))


def _family(family: Any, spread: float) -> Callable[[float], Any]:
    import scipy.stats

    if callable(family):
        return family
    if not isinstance(family, str):  # observed holds, scaled so that their mean is a
        samples = as_real_array(family, "family").ravel()
        if samples.size == 0 or not np.all(np.isfinite(samples)) or np.any(samples <= 0):
            raise InvalidValueError("family as observed holds must be a non-empty array of finite holds > 0")
        return lambda a: samples * (a / float(samples.mean()))
    if family == "uniform":  # on [(1 - spread) a, a]
        return lambda a: scipy.stats.uniform((1 - spread) * a, spread * a)
    if family == "exponential":  # mean a
        return lambda a: scipy.stats.expon(scale=a)
    raise InvalidValueError(f"family must be 'uniform', 'exponential', observed holds or a callable a -> "
                            f"distribution; got {family!r}")


def mean_square_hold_limit(loop: HeldLoop, family: Any = "uniform", *, spread: float = 1.0,
                           upper: float | None = None, scan: int = 40, rtol: float = 1e-6,
                           nodes: int = DEFAULT_NODES) -> float:
    """The first parameter ``a`` of a family of hold distributions where mean-square stability is lost.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    family : {"uniform", "exponential"}, array_like or callable, optional
        ``"uniform"``: holds uniform on ``[(1 - spread) a, a]``;
        ``"exponential"``: exponential holds of mean ``a`` (updates at the
        events of a Poisson process); an array of observed holds, scaled so
        that their mean is ``a`` (their empirical distribution); or any
        ``a -> distribution``.
    spread : float, optional
        The uniform family's relative width, in ``(0, 1]``.
    upper : float, optional
        The scan's end: 4 times the exact periodic limit by default.
    scan : int, optional
        Scan points on ``(0, upper]`` before the bisection of the first crossing.
    rtol : float, optional
        Relative accuracy of the bisection.
    nodes : int, optional
        Quadrature nodes per distribution.

    Returns
    -------
    float
        ``a`` where the mean-square radius first reaches 1 (``upper`` if it does not on the scan).
    """
    from .exact import periodic_hold_limit

    spread = as_positive(spread, "spread")
    if spread > 1:
        raise InvalidValueError(f"spread must be in (0, 1]; got {spread}")
    dist = _family(family, spread)
    if upper is None:
        upper = 4.0 * float(periodic_hold_limit(loop))
    upper = as_positive(upper, "upper")

    def unstable(a: float) -> bool:
        return _radius(_Nodes(loop, dist(a), 0.0, nodes)) >= 1.0

    grid = np.linspace(upper / scan, upper, scan)
    lo = 0.0
    for a in grid:  # a budget of `scan` points, then the bisection's log2(1 / rtol)
        if unstable(float(a)):
            hi = float(a)
            break
        lo = float(a)
    else:
        return float(upper)
    while hi - lo > rtol * hi:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return (lo + hi) / 2


def expected_cost(loop: HeldLoop, holds: Any, Q: ArrayLike, R: ArrayLike, X0: ArrayLike | None = None, *,
                  N: ArrayLike | None = None, reaction_delay: Any = 0.0, nodes: int = DEFAULT_NODES) -> float:
    """Expected infinite-horizon cost ``E int x^T Q x + 2 x^T N u + u^T R u dt`` under independent random holds.

    ``J = trace(S X0)`` with ``S = E[C(h) + Phi(h)^T S Phi(h)]``, ``C(h)`` the
    exact cost of one hold (:func:`held_cost`), since each hold is
    independent of the state it starts from; with :class:`TimingModes`, one
    ``S_i`` per mode, ``S_i = E_i[C(h) + Phi(h)^T (sum_j P_ij S_j) Phi(h)]``,
    and ``J = sum_i initial_i trace(S_i X0)``. For a point mass it is
    :func:`held_cost`.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    holds
        The hold distribution, as in :func:`hold_distribution`, or
        :class:`TimingModes`.
    Q, R, N
        The continuous cost, as in :func:`lqrd`.
    X0 : array_like, shape (nstates, nstates), optional
        Covariance of the initial state (identity by default).
    reaction_delay : float or distribution, optional
        As in :func:`mean_square_radius`; the input is zero until the first
        instruction acts (as in :func:`held_cost`).
    nodes : int, optional
        Quadrature nodes for a ``scipy.stats`` distribution.

    Returns
    -------
    float
        ``inf`` when the loop is not mean-square stable.
    """
    q = _Nodes(loop, holds, reaction_delay, nodes)
    B, L = loop.held_input("the expected cost")
    nz, n, size = loop.nstates, B.shape[0], q.size
    X = np.eye(nz) if X0 is None else sym(as_matrix(X0, "X0", rows=nz, cols=nz, context="(nstates, nstates)"))
    if q.delayed:  # (x_k, u_{k-1}): u_{k-1} acts until tau, then u_k = L x_k
        Ex, old = np.eye(n, size), np.eye(size - n, size, n)
        late = np.hstack([L, np.zeros((size - n, size - n))])
    else:
        E = np.vstack([np.eye(n, nz), L])
    sv = _Svec(size)
    c, maps = [], []
    for h, tau, w in q.modes:  # each mode's expected cost of one hold, and its lifted maps from the same exponentials
        C, Phis = np.zeros((size, size)), []
        for x, t, p in zip(h, tau, w):
            if q.delayed:
                step, x_next = _delayed_step_cost(loop.A, B, Q, R, N, float(x), float(t), Ex, old, late)
                C += p * step
                Phis.append(np.vstack([x_next, late]))  # (x_{k+1}, u_k)
            else:
                Phi, Gamma, Qd, Rd, Nd = discretised_weights(loop.A, B, Q, R, float(x), N)
                C += p * sym(E.T @ _block_weight(Qd, Rd, Nd) @ E)
                Phis.append(loop.closed_map(Phi, Gamma))
        c.append(sv.vec(C))
        maps.append((np.array(Phis), w))
    G = _mode_map(maps, q.P)
    if np.max(np.abs(np.linalg.eigvals(G))) >= 1:
        return math.inf
    S = np.asarray(np.linalg.solve(np.eye(G.shape[0]) - G, np.concatenate(c)), dtype=float).reshape(len(q.modes), -1)
    X_full = np.zeros((size, size))
    X_full[:nz, :nz] = X  # nothing pending at the start
    return float(sum(p * np.trace(sv.mat(S_i) @ X_full) for p, S_i in zip(q.initial, S)))


@dataclass(frozen=True, repr=False)
class HoldPattern(Summarised):
    """The most destabilising repeated pattern of holds (and delays) a search found (:func:`destabilising_pattern`).

    Attributes
    ----------
    holds : tuple of float
        One repetition of the pattern.
    radius : float
        Spectral radius of the lifted maps' product over one repetition.
    growth : float
        ``radius ** (1 / len(holds))``: the growth per sample when the pattern
        repeats; at least 1 means the repeated pattern is unstable.
    reaction_delay : float
        The constant delay of every instruction, or the shortest of a range.
    shortest, delta : float
        The holds searched, ``[shortest, delta]``.
    searched : int
        Products evaluated.
    delays : tuple of float
        Each instruction's delay in the pattern, when a range was searched (empty otherwise).
    longest_delay : float
        The longest delay of the range searched (``reaction_delay`` for a constant delay).
    """

    holds: tuple[float, ...]
    radius: float
    growth: float
    reaction_delay: float
    shortest: float
    delta: float
    searched: int
    delays: tuple[float, ...] = ()
    longest_delay: float = 0.0

    @property
    def destabilising(self) -> bool:
        """True when repeating the pattern makes the loop unstable (``growth >= 1``)."""
        return self.growth >= 1.0

    def summary(self) -> str:
        """The pattern, its growth per sample and the box searched.

        Returns
        -------
        str
        """
        verdict = "destabilising" if self.destabilising else "no destabilising pattern found"
        pattern = ", ".join(f"{h:.4g}" for h in self.holds)
        if self.delays:
            delay = f", delays in [{self.reaction_delay:g}, {self.longest_delay:g}]"
            pattern += "; delays " + ", ".join(f"{t:.4g}" for t in self.delays)
        else:
            delay = f", reaction delay {self.reaction_delay:g}" if self.reaction_delay else ""
        return (f"HoldPattern in [{self.shortest:g}, {self.delta:g}]{delay}: {verdict}\n"
                f"  repeated holds ({pattern}): growth {self.growth:.6g} per sample "
                f"(radius {self.radius:.6g} per repetition); {self.searched} products searched")


def destabilising_pattern(loop: HeldLoop, delta: float, *, shortest: float | None = None,
                          reaction_delay: float | tuple[float, float] = 0.0, length: int = 4, grid: int = 16,
                          delay_grid: int = 4, max_products: int = 100_000, refine: int = 3) -> HoldPattern:
    """Search for a repeated pattern of holds in ``[shortest, delta]`` (and delays) that makes the loop unstable.

    Every pattern of up to `length` holds from an equally spaced grid of the
    box is tried (one of each cyclic rotation), the one whose repetition grows
    fastest is refined by golden-section search on each hold (and delay) in
    turn, and it is returned with its growth per sample. A growth of 1 or
    more is a counterexample to any claim of stability for every pattern in
    the box: the periodic repetition of those holds is unstable. Below 1 it
    is only what the search found, not a proof.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    delta : float
        The longest hold, > 0.
    shortest : float, optional
        The shortest hold: the loop's own (a digital loop's period), the
        (longest) reaction delay, or ``delta / grid`` by default.
    reaction_delay : float or (float, float), optional
        A constant delay of every instruction, or a range ``(tau_min,
        tau_max)`` in which each instruction's delay varies (static gain);
        the holds must then be at least the longest delay (one pending
        instruction, as the lifted certificates).
    length : int, optional
        Longest pattern tried on the grid.
    grid : int, optional
        Grid holds in the box.
    delay_grid : int, optional
        Grid delays in a range of delays.
    max_products : int, optional
        Products of maps evaluated at most (the search's budget).
    refine : int, optional
        Sweeps of the golden-section refinement.

    Returns
    -------
    HoldPattern
    """
    delta = as_positive(delta, "delta")
    ranged = np.ndim(reaction_delay) > 0
    lo, hi = delay_range(reaction_delay) if ranged else (as_positive(cast(float, reaction_delay), "reaction_delay",
                                                                     allow_zero=True),) * 2
    for name, value, least in (("length", length, 1), ("grid", grid, 1), ("max_products", max_products, 1),
                               ("refine", refine, 0), ("delay_grid", delay_grid, 1)):
        as_count(value, name, least)
    if shortest is None:
        own = loop.shortest_hold()
        shortest = max(hi, own if own is not None else delta / grid)
    shortest = as_positive(shortest, "shortest")
    if shortest > delta or shortest < hi:
        raise InvalidValueError(f"shortest must be in [reaction_delay, delta] = [{hi:g}, {delta:g}]; "
                                f"got {shortest:g}")

    # with a delay, the maps of (x_k, u_{k-1}) for holds >= every delay, as the lifted delayed certificates'
    jitter = JitterFamily(loop) if hi > 0 else None  # type: ignore[arg-type]

    def phi(h: float, tau: float) -> NDArray[np.float64]:
        return jitter.maps(h, tau)[0] if jitter is not None else loop.lifted_matrix(h)

    taus = np.linspace(lo, hi, delay_grid) if ranged else np.array([lo])
    symbols = [(float(h), float(t)) for h in np.linspace(shortest, delta, grid) for t in taus]
    maps = [phi(*p) for p in symbols]

    def growth(pattern: list[tuple[float, float]]) -> float:
        product = np.eye(maps[0].shape[0])
        for p in pattern:
            product = phi(*p) @ product
        return float(np.max(np.abs(np.linalg.eigvals(product)))) ** (1.0 / len(pattern))

    best = [symbols[-1]]
    best_growth, searched = -1.0, 0
    for L in range(1, length + 1):
        for word in itertools.product(range(len(symbols)), repeat=L):
            if searched >= max_products:
                break
            if any(word[i:] + word[:i] < word for i in range(1, L)) or any(
                    L % p == 0 and word == word[:p] * (L // p) for p in range(1, L)):
                continue  # a rotation, or a repetition, of a pattern already tried
            product = maps[word[0]]
            for i in word[1:]:
                product = maps[i] @ product
            searched += 1
            g = float(np.max(np.abs(np.linalg.eigvals(product)))) ** (1.0 / L)
            if g > best_growth:
                best, best_growth = [symbols[i] for i in word], g
    pattern = list(best)
    steps: tuple[tuple[int, float, float, float], ...] = ((0, shortest, delta, (delta - shortest) / grid),
                                                          (1, lo, hi, (hi - lo) / delay_grid))
    for _ in range(refine):  # golden-section ascent on each hold (and delay) in turn
        for i in range(len(pattern)):
            for j, bottom, top, step in steps[:2 if ranged else 1]:
                def at(x: float, i: int = i, j: int = j) -> float:
                    p = list(pattern[i])
                    p[j] = x
                    return growth(pattern[:i] + [(p[0], p[1])] + pattern[i + 1:])
                x = _golden_max(at, max(bottom, pattern[i][j] - step), min(top, pattern[i][j] + step), pattern[i][j])
                pattern[i] = (x, pattern[i][1]) if j == 0 else (pattern[i][0], x)
                searched += 1
    g = growth(pattern)
    if g < best_growth:  # the refinement never loses what the grid found
        pattern, g = best, best_growth
    delays = tuple(p[1] for p in pattern) if ranged else ()
    return HoldPattern(tuple(p[0] for p in pattern), g ** len(pattern), g, lo, shortest, delta, searched, delays, hi)


def _golden_max(f: Callable[[float], float], lo: float, hi: float, start: float, iterations: int = 30) -> float:
    """A maximiser of `f` on ``[lo, hi]`` by golden-section search, never worse than `start`."""
    r = (math.sqrt(5) - 1) / 2
    a, b = lo, hi
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = f(d)
    x = c if fc >= fd else d
    return x if f(x) >= f(start) else start
