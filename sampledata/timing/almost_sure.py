"""Almost-sure stability under random holds: the top Lyapunov exponent, estimated and bounded.

For independent holds, ``z_{k+1} = Phi(h_k) z_k`` has the top Lyapunov exponent
``lambda = lim (1/k) log |z_k|`` (almost surely, Furstenberg and Kesten); the
loop is almost surely exponentially stable iff ``lambda < 0``. It is what one
trajectory sees: mean-square stability asks more, since the second moment can
be carried by rare long holds.

* :func:`lyapunov_exponent` estimates ``lambda`` per update by Monte Carlo
  (one long product, renormalised at every step; a confidence interval from
  batch means) and per second (``lambda / E[h]``, the renewal theorem), and
  bounds it: for any ``P > 0`` and ``k`` holds,
  ``lambda <= (1/k) E[log ||Phi(h_k) ... Phi(h_1)||_P]`` (subadditivity and the
  law of large numbers). ``P`` starts from the mean-square witness (for
  which the bound is at most half the log of the second moment's radius) and,
  on small loops, minimises a quadrature of the right side (L-BFGS on
  ``P = L^T L`` with the analytic gradient of ``log sigma_max(L Phi L^-1)``);
  the expectation is then enclosed from above: on a panel of
  probability ``m``, ``log ||Psi(h)|| <= log(||Psi(c)|| + sup ||Psi(c + s) - Psi(c)||)``
  with ``Psi = L Phi L^-1`` (the Taylor bounds of :mod:`.enclose`, first order in
  the panel's width), and beyond the last panel
  ``log ||Psi(h)|| <= log(sum c) + (j + t) h`` from the growth bound
  ``||Psi|| <= sum c h^j e^{t h}``, so only ``E[h; h > H]`` is needed: heavy
  tails with a mean are fine. On two-state loops the bound is also taken
  over directions, ``lambda <= sup_{|u| = 1} E log |Psi(h) u|`` (tighter: the
  supremum is outside the expectation). Why: with ``y_k = L z_k`` and
  ``u_k = y_k / |y_k|``, the hold ``h_k`` is independent of ``u_k``, so
  ``E log |y_K| <= log |y_0| + K sup_u E log |Psi u|``; and for ``y_0`` uniform on
  the sphere (independent of the holds) ``E log ||Psi_K ... Psi_1|| <= E log |y_K| - E log |<v, y_0>|``
  with a finite constant last. The supremum is bounded on a cover of the half
  circle by cells of half-width ``r``: ``|Psi(h) u| <= |Psi(c) u_j| + ||Psi(c)|| r + sup ||Psi(h) - Psi(c)||``.
  Mean-square stability implies almost-sure
  stability, ``lambda <= (1/2) log rho_ms``, so the bound is also at most half
  the log of the proved upper end of :func:`~sampledata.mean_square_radius`.
  ``upper < 0`` certifies almost-sure stability.
* :func:`almost_sure_hold_limit`: the largest parameter of a family of holds
  with a certified negative bound, found by a scan and a bisection.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.optimize
import scipy.stats
from numpy.typing import NDArray

from ..errors import InvalidValueError
from ..laws import Atoms, Continuous, Lattice, Law
from ..loop import HeldLoop
from ..results import AnswerKind, Result, Verdict
from ..search import Deadline, Progress, scan_and_bisect
from ..specs import HoldFamily, TimingModes, as_delay, as_family, as_holds
from ..exact import periodic_hold_limit
from ..validation import as_count, as_positive, sym
from .enclose import BUDGET, Flow, Plain, continuous_edges
from .model import TIME_LIMIT, Enclosed, TimingModel, check_rtol, resolvent
from .moments import enclosed_radius
from .flows import LoopFlow, delayed_flow, loop_flow
from .._blas import one_blas_thread

__all__ = ["LyapunovExponent", "AlmostSureLimit", "lyapunov_exponent", "almost_sure_hold_limit"]

#: Probability of the confidence interval by default.
CONFIDENCE = 0.99
#: Panels at most of the bound's quadrature (per hold), and for loops of more than SMALL states.
PANELS = 2000
LARGE_PANELS = 300
#: The bound's quadrature is refined until its first-order slack is below this (per update).
TOL = 1e-3
TINY = 1e-300


@dataclass(frozen=True, repr=False)
class LyapunovExponent(Result):
    """The top Lyapunov exponent of a loop under random holds (:func:`lyapunov_exponent`).

    Attributes
    ----------
    estimate, interval : float, (float, float)
        The Monte Carlo estimate per update and its confidence interval.
    per_second, interval_per_second : float, (float, float)
        The same per second (divided by the mean hold).
    upper, upper_per_second : float
        The certified upper bound (inf when it could not be bounded).
    verdict : Verdict
        ``STABLE`` when ``upper < 0`` (almost surely exponentially stable, certified), ``UNDECIDED`` otherwise.
    P : ndarray
        The norm ``||x||_P = sqrt(x^T P x)`` of the bound.
    products : int
        Holds per product of the bound.
    mean_hold : float
    confidence : float
    samples : int
        Updates of the Monte Carlo run (after its burn-in).
    timing : str
    seconds : float
    """

    estimate: float
    interval: tuple[float, float]
    per_second: float
    interval_per_second: tuple[float, float]
    upper: float
    upper_per_second: float
    verdict: Verdict
    P: NDArray[np.float64] = field(repr=False)
    products: int
    mean_hold: float
    confidence: float
    samples: int
    timing: str
    seconds: float

    @property
    def certified(self) -> bool:
        """Almost-sure stability certified (``upper < 0``)."""
        return self.verdict is Verdict.STABLE

    @property
    def kind(self) -> AnswerKind:
        """``CERTIFIED`` when ``upper < 0``; the estimate is ``ESTIMATED`` either way."""
        return AnswerKind.CERTIFIED if self.certified else AnswerKind.ESTIMATED

    def summary(self) -> str:
        """The verdict, the bound and the estimate, in a few lines.

        Returns
        -------
        str
        """
        what = ("almost surely stable (certified)" if self.certified else
                "not certified" + (" (the estimate is positive: almost surely unstable, estimated)"
                                   if self.interval[0] > 0 else ""))
        pct = f"{100 * self.confidence:g}%"
        return (f"LyapunovExponent: {what}, {self.timing}\n"
                f"  certified bound {self.upper:.4g} per update ({self.upper_per_second:.4g} per second; "
                f"{self.products} hold{'s' if self.products > 1 else ''} per product)\n"
                f"  Monte Carlo {self.estimate:.4g} per update, {pct} interval [{self.interval[0]:.4g}, "
                f"{self.interval[1]:.4g}] ({self.per_second:.4g} per second; {self.samples} updates; "
                f"{self.seconds:.2g} s)")


def _sampler(law: Law) -> Any:
    """``(rng, size) -> draws`` of a law."""
    if isinstance(law, Atoms):
        return lambda rng, size: rng.choice(law.values, size=size, p=law.probabilities)
    dist = law.dist  # type: ignore[attr-defined]
    return lambda rng, size: np.asarray(dist.rvs(size=size, random_state=rng), dtype=float)


class _Chain:
    """The loop's flow with its hold and delay laws (independent holds; a delay drawn per instruction)."""

    def __init__(self, loop: HeldLoop, holds: Any, reaction_delay: Any, purpose: str):
        spec = as_holds(holds)
        if isinstance(spec, TimingModes):
            raise InvalidValueError(f"{purpose} takes independent holds (sd.Holds); TimingModes are not supported")
        self.law = spec.law()
        self.delay = as_delay(reaction_delay, kinds=("constant", "random"), purpose=purpose)
        self.delayed = self.delay.random_kind or self.delay.lo > 0
        self.describe = spec.describe() + (f", {self.delay.describe()}" if self.delayed else "")
        if self.delayed:
            if not self.delay.hi <= self.law.lo:
                raise InvalidValueError(f"every reaction delay must be at most every hold (one pending "
                                        f"instruction): delays reach {self.delay.hi:g} s, holds start at "
                                        f"{self.law.lo:g} s")
            self.flow: LoopFlow = delayed_flow(loop, purpose)
            self.delay_law: Law | None = self.delay.law()
        else:
            self.flow = loop_flow(loop, purpose)
            self.delay_law = None
        self.mean = self.law.mean()

    def starts(self) -> list[tuple[float, float | None]] | None:
        """The delays with their probabilities (None: a continuous delay law)."""
        if self.delay_law is None:
            return [(1.0, None)]
        if isinstance(self.delay_law, Atoms):
            return [(float(p), float(t)) for t, p in zip(self.delay_law.values, self.delay_law.probabilities)]
        return None

    def phi(self, h: float, tau: float | None) -> NDArray[np.float64]:
        return self.flow.phi(h, tau)


def _monte_carlo(chain: _Chain, samples: int, batches: int, seed: Any, confidence: float
                 ) -> tuple[float, tuple[float, float]]:
    """The exponent per update from one long renormalised product, with a batch-means interval."""
    rng = np.random.default_rng(seed)
    burn = max(samples // 20, 10)
    total = samples + burn
    hs = _sampler(chain.law)(rng, total)
    taus = _sampler(chain.delay_law)(rng, total) if chain.delay_law is not None else None
    z = rng.standard_normal(chain.flow.nz)
    z /= np.linalg.norm(z)
    logs = np.empty(total)
    chunk = max(1, 2_000_000 // chain.flow.N.size)  # maps at a time
    for start in range(0, total, chunk):
        stop = min(total, start + chunk)
        maps = chain.flow.phis(hs[start:stop], None if taus is None else np.asarray(taus[start:stop]))
        for k, Phi in zip(range(start, stop), maps):
            z = Phi @ z
            norm = float(np.linalg.norm(z))
            if norm == 0 or not math.isfinite(norm):
                logs[k:] = -math.inf if norm == 0 else math.inf
                break
            logs[k] = math.log(norm)
            z /= norm
        else:
            continue
        break
    x = logs[burn:]
    if not np.all(np.isfinite(x)):
        v = float(x[~np.isfinite(x)][0])
        return v, (v, v)
    b = x[: (x.size // batches) * batches].reshape(batches, -1).mean(axis=1)
    half = float(scipy.stats.t.ppf(0.5 + confidence / 2, batches - 1) * b.std(ddof=1) / math.sqrt(batches))
    mean = float(x.mean())
    return mean, (mean - half, mean + half)


def _nodes(law: Law, N: NDArray[np.float64], count: int = 64) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A small equal-probability quadrature of a law, for the choice of ``P``."""
    if isinstance(law, Atoms):
        return law.values, law.probabilities
    q = (np.arange(count) + 0.5) / count
    if isinstance(law, Continuous):
        h = np.array([law.ppf(float(x)) for x in q])
    else:
        h = np.asarray(law.dist.ppf(q), dtype=float)  # type: ignore[attr-defined]
    return h, np.full(count, 1.0 / count)


def _objective(Phis: NDArray[np.float64], w: NDArray[np.float64], n: int):
    """``L -> (sum_i w_i log sigma_max(L Phi_i L^-1), gradient)``."""
    def f(x):
        L = x.reshape(n, n)
        try:
            Li = np.linalg.inv(L)
        except np.linalg.LinAlgError:
            return math.inf, np.zeros_like(x)
        M = L @ Phis @ Li
        U, s, Vt = np.linalg.svd(M)
        u, v, sig = U[:, :, 0], Vt[:, 0, :], s[:, 0]
        if np.any(sig <= 0):
            return math.inf, np.zeros_like(x)
        a = np.einsum("kij,jl,kl->ki", Phis, Li, v)  # Phi L^-1 v
        b = v @ Li.T  # L^-1 v
        grad = np.einsum("k,ki,kj->ij", w / sig, u, a) - np.einsum("k,ki,kj->ij", w, v, b)
        return float(w @ np.log(sig)), grad.ravel()
    return f


#: Loops up to this many states get the norm of the bound optimised (L-BFGS); larger ones use the mean-square one.
SMALL = 12
#: Loops of this many states also get the directional bound ``sup_u E log |Psi u|`` (a cover of the circle).
DIRECTIONAL = 2
#: Cells of that cover.
ANGLES = 1440


def _choose_norm(chain: _Chain, X: NDArray[np.float64]) -> NDArray[np.float64]:
    """``L`` of ``P = L^T L`` for the bound: the mean-square witness ``X``, refined by L-BFGS on small loops.

    ``E log ||Phi||_X <= (1/2) log E ||Phi||_X^2``, and for the resolvent witness
    ``X = (r I - T*)^-1 (I)`` the right side is at most ``(1/2) log r``: this
    norm is never worse than the second moment, and Jensen's gap makes it better.
    """
    n = chain.flow.nz
    w_, U = np.linalg.eigh(sym(X))
    start = (U * np.sqrt(np.maximum(w_, 1e-300))).T
    if n > SMALL:
        return start
    h, w = _nodes(chain.law, chain.flow.N)
    starts = chain.starts()
    pairs = [(x, t, p * q) for x, q in zip(h, w) for p, t in (starts or [(1.0, chain.delay.lo)])]
    Phis = np.array([chain.phi(float(x), t) for x, t, _ in pairs])
    weights = np.array([p for _, _, p in pairs])
    f = _objective(Phis, weights / weights.sum(), n)
    best, value = start, f(start.ravel())[0]
    for L0 in (start, np.eye(n)):
        res = scipy.optimize.minimize(f, L0.ravel(), jac=True, method="L-BFGS-B", options={"maxiter": 300})
        if res.fun < value and np.all(np.isfinite(res.x)):
            best, value = res.x.reshape(n, n), float(res.fun)
    return best


class _Panels:
    """First-order upper bounds of ``log ||Psi(h)||`` on panels of a law, refined where they are loose."""

    def __init__(self, chain: _Chain, L: NDArray[np.float64]):
        self.chain, self.L, self.Li = chain, L, np.linalg.inv(L)
        flow = chain.flow
        starts = chain.starts()
        if starts is None:
            raise InvalidValueError("the certified bound takes a constant or discrete reaction delay")
        self.flows = [(p, Plain(Flow(L @ flow.F @ self.Li, L @ flow.E, flow.N, flow.start(t) @ self.Li,
                                     flow.growth))) for p, t in starts]

    def cells(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> list[tuple[float, _Cells]]:
        """Per delay atom: its probability and ``(Psi(c), ||Psi(c)||, sup deviation)`` on every ``[a_i, b_i]``."""
        c, r = (a + b) / 2, (b - a) / 2
        return [(p, f.flow.panels(c, r)) for p, f in self.flows]


_Cells = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _take(cells: list[tuple[float, _Cells]], keep: NDArray[np.bool_]) -> list[tuple[float, _Cells]]:
    return [(p, (M[keep], n[keep], d[keep])) for p, (M, n, d) in cells]


def _join(x: list[tuple[float, _Cells]], y: list[tuple[float, _Cells]]) -> list[tuple[float, _Cells]]:
    return [(p, tuple(np.concatenate([u, v]) for u, v in zip(cx, cy))) for (p, cx), (_, cy) in zip(x, y)]  # type: ignore


#: Each refinement round halves the panels whose first-order slack is largest, this fraction of them at most.
SPLIT = 0.25


def _bound(chain: _Chain, L: NDArray[np.float64], budget: int, tol: float) -> float:
    """The certified upper bound of ``E log ||Phi(h)||_P`` (module notes)."""
    law = chain.law
    pan = _Panels(chain, L)
    if isinstance(law, (Atoms, Lattice)):
        values, m = (law.values, law.probabilities) if isinstance(law, Atoms) else law.atoms(law.isf(2.0**-40))
        a = b = np.asarray(values, dtype=float)
        m = np.asarray(m, dtype=float)
        cells = pan.cells(a, b)
        H = float(a[-1])
    else:
        assert isinstance(law, Continuous)
        nN = float(np.linalg.norm(chain.flow.N, 2))
        edges, H = continuous_edges(law, 4.0 / nN if nN > 0 else math.inf, 40)
        a, b = np.array(edges[:-1]), np.array(edges[1:])
        m, cells = law.masses(a, b), pan.cells(a, b)
        while True:  # halve the panels whose first-order slack is largest, a batch at a time
            slack = m * np.max([np.log1p(d / np.maximum(n, TINY)) for _, (_, n, d) in cells], axis=0)
            mid = (a + b) / 2
            room = budget - a.size
            if slack.sum() <= tol or room <= 0:
                break
            order = np.argsort(-slack)[:max(1, min(room, int(SPLIT * a.size)))]
            order = order[(a[order] < mid[order]) & (mid[order] < b[order]) & (slack[order] > 0)]
            if order.size == 0:
                break
            keep = np.ones(a.size, dtype=bool)
            keep[order] = False
            na = np.concatenate([a[order], mid[order]])
            nb = np.concatenate([mid[order], b[order]])
            a, b = np.concatenate([a[keep], na]), np.concatenate([b[keep], nb])
            m = np.concatenate([m[keep], law.masses(na, nb)])
            cells = _join(_take(cells, keep), pan.cells(na, nb))
    body = float(sum(p * (m @ np.log(np.maximum(n + d, TINY))) for p, (_, n, d) in cells))
    if chain.flow.nz == DIRECTIONAL:  # one state: |Psi u| is ||Psi|| already
        body = min(body, _directional(m, cells))
    if H >= law.hi:
        return body
    first = law.tail(0.0, H, 1)  # E[h; h > H]
    if not math.isfinite(first):  # E[h] - E[h; h <= H], the latter at least the panels' left ends
        first = max(law.mean() - float(m @ a), 0.0)
    assert not isinstance(law, Atoms)  # atoms have no tail
    return body + _log_tail(pan, law.sf(H), first)


def _directions(count: int) -> tuple[NDArray[np.float64], float]:
    """Unit vectors at the centres of `count` cells of ``[0, pi)`` (``u``, ``-u`` alike) and the cells' half-width."""
    theta = (np.arange(count) + 0.5) * math.pi / count
    return np.stack([np.cos(theta), np.sin(theta)]), math.pi / (2 * count)


def _directional(m: NDArray[np.float64], cells: list[tuple[float, _Cells]]) -> float:
    """``sup_u`` of the body's bound of ``E log |Psi(h) u|`` over unit ``u`` (two states; module notes).

    On a cell of directions within ``r`` of its centre ``u_j`` (``|u - u_j| <= r``, the arc),
    ``|Psi(h) u| <= |Psi(c) u_j| + ||Psi(c)|| r + sup ||Psi(h) - Psi(c)||`` on a panel of holds centred at ``c``.
    """
    U, r = _directions(ANGLES)
    total = np.zeros(U.shape[1])
    for p, (M, n, d) in cells:
        reach = np.linalg.norm(M @ U, axis=1) + (n * r + d)[:, None]  # (panels, directions)
        total += p * (m @ np.log(np.maximum(reach, TINY)))
    return float(total.max())


def _log_tail(pan: _Panels, sf: float, first: float) -> float:
    """``E[log ||Psi(h)||; h > H] <= log(sum c) P(h > H) + max(j + t+) E[h; h > H]`` (module notes)."""
    total = 0.0
    for p, f in pan.flows:
        best = math.inf
        for g in f.growth() or []:
            c = sum(t[0] for t in g.terms)
            slope = max([t[1] + max(t[2], 0.0) for t in g.terms] + [0.0])
            best = min(best, math.log(max(c, TINY)) * sf + slope * first)
        total += p * best
    return total


@one_blas_thread
def lyapunov_exponent(loop: HeldLoop, holds: Any, *, reaction_delay: Any = 0.0, samples: int = 10_000,
                      batches: int = 20, seed: Any = 0, confidence: float = CONFIDENCE, products: int = 1,
                      budget: int = PANELS) -> LyapunovExponent:
    """The top Lyapunov exponent under independent random holds: a Monte Carlo estimate and a certified bound.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    holds : Holds or scipy.stats distribution
        Independent holds (:class:`~sampledata.Holds`).
    reaction_delay : float or Delay, optional
        A constant delay or a random one per instruction (static gain; every
        delay at most every hold). The certified bound takes constant and
        discrete delays.
    samples : int, optional
        Updates of the Monte Carlo run.
    batches : int, optional
        Batches of the confidence interval (at least 2).
    seed : int or numpy Generator, optional
    confidence : float, optional
        Probability of the interval, in ``(0, 1)``.
    products : {1}, optional
        Holds per product of the bound (module notes); only 1 for now.
    budget : int, optional
        Panels at most of the bound's quadrature.

    Returns
    -------
    LyapunovExponent
        ``upper < 0`` certifies almost-sure exponential stability.
    """
    t0 = time.perf_counter()
    as_count(samples, "samples", 10)
    as_count(batches, "batches", 2)
    as_count(budget, "budget", 8)
    if products not in (1,):
        raise InvalidValueError(f"products must be 1; got {products!r}")
    confidence = as_positive(confidence, "confidence")
    if confidence >= 1:
        raise InvalidValueError(f"confidence must be in (0, 1); got {confidence:g}")
    chain = _Chain(loop, holds, reaction_delay, "the Lyapunov exponent")
    est, ci = _monte_carlo(chain, samples, batches, seed, confidence)
    upper, L = _certified_bound(chain, loop, holds, reaction_delay, budget)
    assert L is not None
    m = chain.mean
    verdict = Verdict.STABLE if upper < 0 else Verdict.UNDECIDED
    return LyapunovExponent(est, ci, est / m, (ci[0] / m, ci[1] / m), upper, upper / m, verdict, L.T @ L, products,
                            m, confidence, samples, chain.describe, time.perf_counter() - t0)


class AlmostSureLimit(Enclosed):
    """The largest parameter of a hold family with almost-sure stability certified: a float.

    Parameters
    ----------
    value : float
        The point value.
    **fields
        The attributes below, by name (results are built by the package).

    Attributes
    ----------
    bracket : (float, float)
        The value and the least parameter above it found not certified.
    estimated : float
        Where the Monte Carlo estimate of the exponent crosses 0 (nan when not asked for).
    family : HoldFamily
    parameter : str
        What the parameter is ("longest hold", "mean hold", ...).
    mean_hold : float
        The family's mean hold at the value.
    bounded : bool
        True when the scan reached its end with every point certified.
    probes : tuple of (float, float)
        Every parameter tried and its certified bound per update.
    kind : AnswerKind
        ``CERTIFIED`` (certified at the value) or ``NONE``.
    seconds : float
    spent : bool
        True when the time limit stopped the search: the bracket is then wider than asked.
    """

    __slots__ = ("bracket", "estimated", "family", "parameter", "mean_hold", "bounded", "probes", "kind", "seconds",
                 "spent")
    bracket: tuple[float, float]
    estimated: float
    family: HoldFamily
    parameter: str
    mean_hold: float
    bounded: bool
    probes: tuple
    kind: AnswerKind
    seconds: float
    spent: bool

    def summary(self) -> str:
        """The limit and what it is, in a few lines.

        Returns
        -------
        str
        """
        top = "every scan point certified" if self.bounded else f"not certified from {self.bracket[1]:.6g}"
        if self.spent:
            top += " (the time limit stopped the search)"
        est = "" if math.isnan(self.estimated) else f"; the Monte Carlo exponent crosses 0 at {self.estimated:.4g}"
        return (f"AlmostSureLimit {float(self):.6g} ({self.parameter}, {self.family.name} holds; mean hold "
                f"{self.mean_hold:.4g}): almost surely stable there (certified)\n  {top}{est}; "
                f"{len(self.probes)} bounds, {self.seconds:.2g} s")

    def __repr__(self) -> str:
        est = "" if math.isnan(self.estimated) else f", estimated {self.estimated:.6g}"
        return f"AlmostSureLimit({float(self)!r}, {self.parameter}, bracket {self.bracket}{est})"


def _certified_bound(chain: _Chain, loop: HeldLoop, holds: Any, reaction_delay: Any, budget: int,
                     sign: bool = False) -> tuple[float, NDArray[np.float64] | None]:
    """The least of the norm bound and the second moment's ``(1/2) log rho_ms``, and the norm's ``L``.

    With `sign`, a negative second-moment bound is returned at once (``L`` None): only its sign is asked.
    """
    model = TimingModel(loop, holds, reaction_delay, "the Lyapunov exponent")
    ms, G = enclosed_radius(model, 1e-8, BUDGET)  # its point map gives the norm's witness too
    moment = 0.5 * math.log(ms.upper) if 0 < ms.upper < math.inf else (-math.inf if ms.upper == 0 else math.inf)
    if sign and moment < 0:
        return moment, None
    X = resolvent(G, ms.estimate, model.nz, 1)[0]
    L = _choose_norm(chain, X)
    try:
        norm = _bound(chain, L, budget if chain.flow.nz <= SMALL else min(budget, LARGE_PANELS), TOL)
    except InvalidValueError:  # a continuous delay law: no norm bound
        norm = math.inf
    return min(norm, moment), L


@one_blas_thread
def almost_sure_hold_limit(loop: HeldLoop, family: Any = "exponential", *, spread: float = 1.0,
                           upper: float | None = None, scan: int = 24, rtol: float = 1e-3, budget: int = PANELS,
                           estimate: bool = False, samples: int = 10_000, seed: Any = 0,
                           time_limit: float | None = TIME_LIMIT, progress: bool = False) -> AlmostSureLimit:
    """The largest parameter of a hold family where almost-sure stability is certified (``upper < 0``).

    The scan bounds the exponent (:func:`lyapunov_exponent`'s certified bound,
    its norm chosen afresh at every parameter) on ``scan`` points of
    ``(0, upper]`` and bisects the first point not certified to `rtol`. As for
    :func:`mean_square_hold_limit`, nothing is proved between scan points.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    family : HoldFamily, {"uniform", "exponential"} or callable, optional
    spread : float, optional
        The uniform family's relative width.
    upper : float, optional
        The scan's end: 4 times the exact periodic limit by default.
    scan : int, optional
    rtol : float, optional
        Relative accuracy of the bisection, in ``(0, 1)``.
    budget : int, optional
        Panels of each bound.
    estimate : bool, optional
        Also bisect where the Monte Carlo estimate crosses 0 (common random numbers: one seed).
    samples, seed
        Of the Monte Carlo estimate.
    time_limit : float or None, optional
        Seconds after which no new bound (or estimate) starts; the answer is
        then what was certified by that time (``spent`` True); None: no limit.
    progress : bool, optional
        A line on stderr every few seconds once the search has taken 5 s.

    Returns
    -------
    AlmostSureLimit
    """
    t0 = time.perf_counter()
    fam = as_family(family, spread)
    as_count(scan, "scan", 1)
    rtol = check_rtol(rtol)
    if upper is None:
        upper = 4.0 * float(periodic_hold_limit(loop))
    upper = as_positive(upper, "upper")
    deadline = Deadline(time_limit)
    probes: list[tuple[float, float]] = []
    report = Progress(progress, "almost-sure hold limit", deadline.time_limit)

    def certified(a: float) -> bool:
        holds = fam.at(a)
        u, _ = _certified_bound(_Chain(loop, holds, 0.0, "the almost-sure hold limit"), loop, holds, 0.0, budget,
                                sign=True)
        probes.append((a, u))
        report.update(f"{len(probes)} bounds, certified up to {max([x for x, y in probes if y < 0], default=0.0):.4g}")
        return u < 0

    lo, hi = scan_and_bisect(certified, upper, scan, rtol, deadline)
    bounded = hi is None
    estimated = math.nan
    if estimate:
        def exponent(a: float) -> float:
            chain = _Chain(loop, fam.at(a), 0.0, "the almost-sure hold limit")
            return _monte_carlo(chain, samples, 2, seed, 0.5)[0]

        e_lo, e_hi = scan_and_bisect(lambda a: not exponent(a) >= 0, upper, scan, rtol, deadline)
        if e_hi is not None and not deadline.spent:  # a scan cut short estimates nothing
            estimated = (e_lo + e_hi) / 2
    top = upper if hi is None else hi
    return AlmostSureLimit(lo, bracket=(lo, top), estimated=estimated, family=fam, parameter=fam.parameter,
                           mean_hold=fam.mean(lo) if lo > 0 else 0.0, bounded=bounded, probes=tuple(probes),
                           kind=AnswerKind.CERTIFIED if lo > 0 else AnswerKind.NONE,
                           seconds=time.perf_counter() - t0, spent=deadline.spent)
