"""Mean-square stability and the expected cost under random holds, as proved enclosures.

With holds drawn independently (or by a Markov chain of timing modes) the
samples obey ``z_{k+1} = Phi(h_k) z_k``, and the second moment evolves by the
positive map ``T(X) = E[Phi X Phi^T]``; the loop is mean-square stable iff its
spectral radius is below 1. The radius is enclosed without truncating
anything (Collatz-Wielandt for maps that keep the cone of positive
semidefinite matrices): for any ``S > 0`` and the adjoint ``T*(S) = E[Phi^T S Phi]``,

    lambda_min(N) <= rho(T) <= lambda_max(N),   N = S^(-1/2) T*(S) S^(-1/2) = E[Psi^T Psi],  Psi = S^(1/2) Phi S^(-1/2),

and ``N`` is enclosed by :func:`~sampledata.timing.enclose.enclose` (exact sums
for atoms, closed forms for exponential and Erlang holds, quadrature with a
proved error and a proved tail otherwise). ``S`` is the Perron vector of a
quadrature of ``T*``, so both ends meet up to the enclosure's error. With
timing modes ``S = (S_1, ..., S_M)`` and ``N_i = sum_j P_ij S_i^(-1/2) E_i[Phi^T S_j Phi] S_i^(-1/2)``.

Where the law has no exponential moment at twice the rate of a growing mode
of the plant that the loop's map shows (``w^* Phi(h) z`` grows as ``e^{lambda h}``
for a left eigenvector ``w``), ``E |Phi(h) z|^2`` is infinite: the radius is
``inf`` (a log-normal, Pareto or Weibull-below-1 hold on an unstable plant;
exponential holds of a mean at least ``1 / (2 Re lambda)``).

The expected cost ``J = sum_i pi_i trace(S_i X0)`` solves
``S = c + T*(S)`` (``c`` the expected cost of one hold). For ``Shat`` of a
quadrature and ``Y = I + T*(Y)``, ``c + T*(Shat + eta Y) <= Shat + eta Y``
(enclosed, for the least such ``eta``) makes ``Shat + eta Y`` an upper bound of
``S`` (the iteration from it decreases to ``S`` when ``rho < 1``), and the
reverse inequality at ``Shat - eta Y`` a lower bound.
"""

from __future__ import annotations

import math
import time
from typing import Any, Literal, Sequence, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._symmetric import Svec
from ..cost import cost_weights, timing_last
from ..errors import InvalidValueError
from ..loop import HeldLoop
from ..results import AnswerKind, Verdict
from ..validation import as_count, as_matrix, sym
from .enclose import BUDGET, Cost, Enclosure, Flow, Gram, Plain, combine, enclose
from .growth import gramian
from .model import (
    RTOL, Enclosed, TimingModel, check_rtol, clip, diverges, legacy_options, lmax, lmin, nodes, perron, point_map,
    psd_factor, resolvent, sandwich, split, split_psd, test_matrices, verdict_of,
)
from ..laws import Continuous
from ..specs import Holds, as_holds
from .._blas import one_blas_thread

__all__ = ["MeanSquareRadius", "ExpectedCost", "mean_square_radius", "expected_cost", "hold_distribution"]

#: The ends are moved outward by this many ``nz eps`` of themselves.
EIG_ROUNDING = 8
#: Steps of the power method on the enclosure's map that sharpen the Perron witness at most
#: (they stop once a step narrows the enclosure by less than a tenth).
POWER_STEPS = 8


class MeanSquareRadius(Enclosed):
    """The mean-square radius ``rho(E[Phi (x) Phi])``: a float (the point value) with its proved enclosure.

    ``float(r)`` is the point value: the radius of a quadrature of the map,
    placed inside ``[lower, upper]``; ``inf`` when the second moment is proved
    infinite or the enclosure's upper end is not bounded.

    Parameters
    ----------
    value : float
        The point value.
    **fields
        The attributes below, by name (results are built by the package).

    Attributes
    ----------
    lower, upper : float
        The enclosure (``upper`` inf when the tail is not bounded).
    verdict : Verdict
        ``STABLE`` only when ``upper < 1``, ``UNSTABLE`` when ``lower >= 1`` or
        the second moment is infinite, ``UNDECIDED`` otherwise.
    kind : AnswerKind
        ``EXACT`` (atoms, closed forms) or ``BOUNDED``.
    infinite : bool
        ``E |Phi(h) z|^2`` proved infinite (module notes).
    estimate : float
        The quadrature's radius, whatever the enclosure.
    timing : str
        The holds (and delays) in words.
    panels : int
        Quadrature panels (or atoms) of the enclosures.
    first_order : bool
        Some panels were bounded from the distribution function alone (a law without a closed-form density).
    certificate : tuple of ndarray
        The upper end's witnesses ``S_i``: ``lambda_max(S^-1/2 T*(S) S^-1/2)`` re-checks it (the Perron
        vector for an exact answer).
    seconds : float
    """

    __slots__ = ("lower", "upper", "verdict", "kind", "infinite", "estimate", "timing", "panels", "first_order",
                 "certificate", "seconds")
    lower: float
    upper: float
    verdict: Verdict
    kind: AnswerKind
    infinite: bool
    estimate: float
    timing: str
    panels: int
    first_order: bool
    certificate: tuple
    seconds: float

    @property
    def stable(self) -> bool:
        """Mean-square stable, proved (``upper < 1``)."""
        return self.verdict is Verdict.STABLE

    @property
    def unstable(self) -> bool:
        """Not mean-square stable, proved."""
        return self.verdict is Verdict.UNSTABLE

    @property
    def width(self) -> float:
        return self.upper - self.lower

    def summary(self) -> str:
        """The verdict, the value and its enclosure, in a few lines.

        Returns
        -------
        str
        """
        what = {Verdict.STABLE: "mean-square stable (proved)", Verdict.UNSTABLE: "not mean-square stable (proved)",
                Verdict.UNDECIDED: "undecided"}[self.verdict]
        head = f"MeanSquareRadius {float(self):.6g}: {what}, {self.timing}"
        if self.infinite:
            body = "  E|Phi(h) z|^2 is infinite: the law has no exponential moment at twice a growing mode's rate"
        else:
            body = (f"  enclosure [{self.lower:.8g}, {self.upper:.8g}] ({self.kind.name.lower()}; "
                    f"{self.panels} panels{', some first order' if self.first_order else ''}; "
                    f"{self.seconds:.2g} s)")
        return head + "\n" + body

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({float(self)!r}, {self.verdict.name}, "
                f"[{self.lower:.6g}, {self.upper:.6g}])")


def enclosed_radius(model: TimingModel, rtol: float, budget: int) -> tuple[MeanSquareRadius, NDArray[np.float64]]:
    """The enclosed radius of a model and its point map (module notes).

    The upper end's witness is the resolvent ``X = (r I - T*)^-1 (I)`` of the
    point map at ``r`` just above its radius, for which ``S^-1/2 T*(S) S^-1/2 = r I - X^-1``:
    it is positive definite however the second moment concentrates. The lower
    end's is the point map's Perron vector, floored (it gives the upper end
    too where it is the tighter): where the second moment concentrates on a
    few directions (its Perron vector is nearly singular) the lower end is far
    below the radius.
    """
    t0 = time.perf_counter()
    G, _ = point_map(model)
    rho_hat, v = perron(G)
    if model.exact:  # an explicit finite map: its spectral radius is the answer
        lower = upper = rho_hat
        encs: list[Enclosure] = []
        witness = tuple(test_matrices(v, model.nz, model.M))
        kind = AnswerKind.EXACT
    else:
        X = resolvent(G, rho_hat, model.nz, model.M)
        halves = [split(Xi) for Xi in X]
        up = sandwich(model, [a for a, _ in halves], [b for _, b in halves], rtol, budget)
        upper = max(lmax(e.value) + e.above for e in up)
        S = test_matrices(v, model.nz, model.M, 1e-10)
        for step in range(POWER_STEPS + 1):
            halves = [split(Si) for Si in S]
            down = sandwich(model, [a for a, _ in halves], [b for _, b in halves], rtol, budget)
            lower_s = max(0.0, min(lmin(e.value) - e.below for e in down))
            upper_s = max(lmax(e.value) + e.above for e in down)  # a well-conditioned Perron vector is the tighter
            before = upper - lower if step else math.inf
            if step == 0 or lower_s > lower:
                lower = lower_s
            if upper_s < upper:
                upper, X = upper_s, S
            spread = max(lmax(e.value) - lmin(e.value) for e in down)
            if (spread <= 4 * max(e.above for e in down) + 1e-12 * max(rho_hat, 1e-300)
                    or upper - lower > 0.9 * before):
                break
            # one step of the power method on the enclosure's own map: S_i <- T*(S)_i = S^1/2 N_i S^1/2
            S = test_matrices(np.concatenate([Svec(model.nz).vec(a @ e.value @ a) for (a, _), e in
                                               zip(halves, down)]), model.nz, model.M, 1e-10)
        encs = up + down
        witness = tuple(X)
        kind = AnswerKind.BOUNDED
        # outward by the rounding of the eigenvalues and products that read the ends off the enclosures
        pad = EIG_ROUNDING * model.nz * np.finfo(float).eps
        lower, upper = max(0.0, lower * (1 - pad)), upper * (1 + pad)
    infinite = not math.isfinite(upper) and diverges(model)
    verdict = verdict_of(lower, upper, infinite)
    point = math.inf if not math.isfinite(upper) else min(max(rho_hat, lower), upper)
    out = MeanSquareRadius(point, lower=lower, upper=upper, verdict=verdict, kind=kind, infinite=infinite,
                           estimate=rho_hat, timing=model.describe,
                           panels=sum(e.panels for e in encs) if encs else sum(law.values.size for law in
                                                                               model.laws),  # type: ignore
                           first_order=any(e.first_order for e in encs), certificate=witness,
                           seconds=time.perf_counter() - t0)
    return out, G


@overload
def mean_square_radius(loop: HeldLoop, holds: Any, *, reaction_delay: Any = ..., rtol: float = ...,
                       budget: int = ..., nodes: Any = ..., error: None | Literal[False] = ...) -> MeanSquareRadius:
    ...


@overload
def mean_square_radius(loop: HeldLoop, holds: Any, *, reaction_delay: Any = ..., rtol: float = ...,
                       budget: int = ..., nodes: Any = ..., error: Literal[True]
                       ) -> tuple[MeanSquareRadius, float]:
    ...


@one_blas_thread
def mean_square_radius(loop: HeldLoop, holds: Any, *, reaction_delay: Any = 0.0, rtol: float = RTOL,
                       budget: int = BUDGET, nodes: Any = None, error: Any = None
                       ) -> MeanSquareRadius | tuple[MeanSquareRadius, float]:
    """The spectral radius of ``E[Phi(h) (x) Phi(h)]`` for independent holds, with a proved enclosure.

    Below 1 iff the loop is mean-square stable (``E |z_k|^2 -> 0``). For
    :class:`TimingModes` it is the radius of the modes' coupled second moments
    (a Markov jump linear system's test). Nothing is truncated: a tail that
    cannot be bounded leaves the upper end unbounded (module notes).

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    holds : Holds, TimingModes or scipy.stats distribution
        The hold law (:class:`Holds`; a number is a periodic hold).
    reaction_delay : float or Delay, optional
        ``Delay.constant`` (a number) or a random delay drawn per instruction
        (``Delay.discrete``, ``Delay.observed``, ``Delay.random``; static gain;
        every delay at most every hold). The samples are then ``(x_k, u_{k-1})``.
        A ``Delay.range`` is refused: it has no probabilities.
    rtol : float, optional
        Relative tolerance of the quadrature's proved error.
    budget : int, optional
        Quadrature panels at most per enclosure.
    nodes, error
        Deprecated and ignored (``error=True`` returns ``(result, upper - lower)``).

    Returns
    -------
    MeanSquareRadius
        A float (the point value) with ``lower``, ``upper``, ``verdict`` and ``kind``.
    """
    legacy_options(nodes, error)
    rtol = check_rtol(rtol)
    as_count(budget, "budget", 1)
    model = TimingModel(loop, holds, reaction_delay, "the mean-square radius")
    r, _ = enclosed_radius(model, rtol, budget)
    if error:
        return r, r.upper - r.lower
    return r


@one_blas_thread
def hold_distribution(holds: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Holds and probabilities of a point quadrature of a hold law (atoms exact; Gauss-Legendre on panels).

    An estimate for a continuous law (its tail beyond ``2^-40`` of probability
    left out): the analyses enclose what it leaves out, this function does not.

    Parameters
    ----------
    holds : Holds or scipy.stats distribution

    Returns
    -------
    h, w : ndarray, shape (N,)
        Holds and weights.
    """
    spec = as_holds(holds, modes=False)
    assert isinstance(spec, Holds)
    law = spec.law()
    if isinstance(law, Continuous):
        h, w = nodes(law, np.zeros((1, 1)))
        return h, w / w.sum()
    return nodes(law, np.zeros((1, 1)))


class ExpectedCost(Enclosed):
    """The expected cost ``E int x'Qx + 2x'Nu + u'Ru dt``: a float (the point value) with its proved enclosure.

    ``float(c)`` is ``inf`` unless mean-square stability is proved.

    Parameters
    ----------
    value : float
        The point value.
    **fields
        The attributes below, by name (results are built by the package).

    Attributes
    ----------
    lower, upper : float
        The enclosure (``lower`` inf when the loop is proved not mean-square stable).
    verdict : Verdict
        The mean-square radius's verdict.
    kind : AnswerKind
    radius : MeanSquareRadius
    estimate : float
        The quadrature's cost (inf when its radius is at least 1).
    seconds : float
    """

    __slots__ = ("lower", "upper", "verdict", "kind", "radius", "estimate", "seconds")
    lower: float
    upper: float
    verdict: Verdict
    kind: AnswerKind
    radius: MeanSquareRadius
    estimate: float
    seconds: float

    def summary(self) -> str:
        """The cost and its enclosure, in a few lines.

        Returns
        -------
        str
        """
        if self.verdict is Verdict.STABLE:
            head = f"ExpectedCost {float(self):.8g}: enclosure [{self.lower:.8g}, {self.upper:.8g}]"
        elif self.verdict is Verdict.UNSTABLE:
            head = "ExpectedCost unbounded: the loop is not mean-square stable (proved)"
        else:
            head = (f"ExpectedCost not bounded: mean-square stability is undecided (at least {self.lower:.6g}; "
                    f"the quadrature's estimate {self.estimate:.6g})")
        return f"{head} ({self.kind.name.lower()}; {self.seconds:.2g} s)\n  {self.radius.summary().splitlines()[0]}"

    def __repr__(self) -> str:
        return f"ExpectedCost({float(self)!r}, {self.verdict.name}, [{self.lower:.6g}, {self.upper:.6g}])"


def _step_costs(model: TimingModel, Qt: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """Each mode's expected cost of one hold on its point quadrature."""
    flow = model.flow
    out = []
    for i in range(model.M):
        h, t, w = model.nodes(i)
        C = np.zeros((model.nz, model.nz))
        for x, s, p in zip(h, t, w):
            Yh = gramian(flow.N, Qt, float(x))[0]
            if model.delayed:
                W = flow.start(float(s))
                Ys = gramian(flow.N, Qt, float(s))[0]
                C += p * sym(flow.T.T @ Ys @ flow.T + W.T @ (Yh - Ys) @ W)
            else:
                C += p * sym(flow.T.T @ Yh @ flow.T)
        out.append(C)
    return out


def _cost_enclosures(model: TimingModel, Qt: NDArray[np.float64], rtol: float, budget: int) -> list[Enclosure]:
    """Each mode's expected cost of one hold, enclosed (module notes of :mod:`.enclose`)."""
    flow = model.flow
    out = []
    for i in range(model.M):
        law = model.laws[i]
        if not model.delayed:
            out.append(enclose(Cost(flow.T, flow.N, Qt, flow.growth), law, rtol=rtol, budget=budget))
            continue
        starts = model.starts()
        if starts is not None:  # C(h, tau) = T^T Y(tau) T - W^T Y(tau) W + W^T Y(h) W, W = T + e^{-N tau} T1
            parts = []
            for (p, W), tau in zip(starts, model.delay_law.values):  # type: ignore[attr-defined]
                e = enclose(Cost(W, flow.N, Qt, flow.growth), law, rtol=rtol, budget=budget)
                Yt = gramian(flow.N, Qt, float(tau))[0]
                const = sym(flow.T.T @ Yt @ flow.T - W.T @ Yt @ W)
                parts.append((p, Enclosure(e.value + const, e.error, e.tail, False, e.panels, e.exact,
                                           e.first_order)))
            out.append(combine(parts))
            continue
        out.append(_random_delay_cost(model, i, Qt, rtol, budget))
    return out


def _random_delay_cost(model: TimingModel, i: int, Qt, rtol: float, budget: int) -> Enclosure:
    """``E_h E_tau C(h, tau)`` for a continuous delay law, each part a one-variable enclosure.

    ``C = T^T Y(tau) T - W^T Y(tau) W + W^T Y(h) W`` with ``W = T + e^{-N tau} T1``
    splits into ``W^T E_h[Y(h)] W`` (a Gram in ``tau`` of ``Yh^(1/2) W``),
    ``-2 sym(T^T [Y(tau) e^{-N tau}] T1)`` (a block of one exponential) and
    ``-T1^T Y_-(tau) T1`` (the cost of the flow ``-N``).
    """
    flow, k = model.flow, model.flow.N.shape[0]
    assert flow.T1 is not None
    Yh = enclose(Cost(np.eye(k), flow.N, Qt, flow.growth), model.laws[i], rtol=rtol, budget=budget)
    F = psd_factor(Yh.value)
    law = model.delay_law
    gram = enclose(Gram(Flow(F @ flow.T, F, -flow.N, flow.T1)), law, rtol=rtol, budget=budget)
    vl = np.block([[flow.N.T, Qt], [np.zeros((k, k)), -flow.N]])  # Y(tau) e^{-N tau}: its top right block
    lin = enclose(Plain(Flow(np.zeros((k, k)), np.eye(k, 2 * k), vl, np.eye(2 * k, k, -k))), law, rtol=rtol,
                  budget=budget)
    back = enclose(Cost(flow.T1, -flow.N, Qt), law, rtol=rtol, budget=budget)
    cross = flow.T.T @ lin.value @ flow.T1
    value = gram.value - cross - cross.T - back.value
    nT, nT1 = float(np.linalg.norm(flow.T, 2)), float(np.linalg.norm(flow.T1, 2))
    sup = (nT + math.exp(min(float(np.linalg.norm(flow.N, 2)) * law.hi, 700.0)) * nT1) ** 2
    error = gram.error + 2 * sup * Yh.below + 2 * nT * nT1 * lin.error + nT1**2 * back.error
    tail = gram.tail + sup * (Yh.above - Yh.below) + 2 * nT * nT1 * lin.tail + nT1**2 * back.tail
    return Enclosure(sym(value), error, tail, False, Yh.panels + gram.panels + lin.panels + back.panels,
                     first_order=Yh.first_order or gram.first_order)


def _eta(A: Sequence[NDArray[np.float64]], B: Sequence[NDArray[np.float64]], a: Sequence[float],
         b: Sequence[float], sign: int) -> float:
    """The least ``eta >= 0`` with ``sign (A_i + sign eta B_i) <= -(a_i + eta b_i)`` for every mode (inf: none)."""
    eta = 0.0
    for Ai, Bi, ai, bi in zip(A, B, a, b):
        if sign > 0:  # lambda_max(A + eta B) + a + eta b <= 0
            top, slope = lmax(Ai) + ai, lmax(Bi) + bi
        else:  # lambda_min(A - eta B) - a - eta b >= 0
            top, slope = ai - lmin(Ai), lmax(Bi) + bi
        if top <= 0:
            continue
        if slope >= 0:
            return math.inf
        eta = max(eta, top / -slope)
    return eta


@one_blas_thread
def expected_cost(loop: HeldLoop, Q: ArrayLike, R: ArrayLike, holds: Any, X0: ArrayLike | None = None, *,
                  N: ArrayLike | None = None, reaction_delay: Any = 0.0, rtol: float = RTOL, budget: int = BUDGET,
                  nodes: Any = None) -> ExpectedCost:
    """Expected infinite-horizon cost ``E int x^T Q x + 2 x^T N u + u^T R u dt`` under random holds, enclosed.

    ``J = trace(S X0)`` with ``S = E[C(h) + Phi(h)^T S Phi(h)]``, ``C(h)`` the
    exact cost of one hold (:func:`held_cost`), since each hold is
    independent of the state it starts from; with :class:`TimingModes`, one
    ``S_i`` per mode, ``S_i = E_i[C(h) + Phi(h)^T (sum_j P_ij S_j) Phi(h)]``,
    and ``J = sum_i initial_i trace(S_i X0)``. For a point mass it is
    :func:`held_cost`. The enclosure is proved (module notes); the cost is
    unbounded when the loop is not mean-square stable.

    The arguments are in :func:`held_cost`'s order, ``(loop, Q, R, holds)``;
    the order ``(loop, holds, Q, R)`` of 0.2 still works for one release with
    a :class:`DeprecationWarning` (a hold law where ``Q`` belongs).

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    Q, R, N
        The continuous cost, as in :func:`lqrd`.
    holds : Holds, TimingModes or scipy.stats distribution
    X0 : array_like, shape (nstates, nstates), optional
        Covariance of the initial state (positive semidefinite; identity by default).
    reaction_delay : float or Delay, optional
        As in :func:`mean_square_radius`; the input is zero until the first
        instruction acts (as in :func:`held_cost`).
    rtol, budget
        As in :func:`mean_square_radius`.
    nodes
        Deprecated and ignored.

    Returns
    -------
    ExpectedCost
        A float (the point value; inf unless mean-square stability is proved)
        with ``lower``, ``upper``, ``verdict`` and ``kind``.
    """
    legacy_options(nodes, None)
    Q, R, holds = timing_last("expected_cost", Q, R, holds)
    t0 = time.perf_counter()
    rtol = check_rtol(rtol)
    as_count(budget, "budget", 1)
    model = TimingModel(loop, holds, reaction_delay, "the expected cost")
    B, _ = loop.held_input("the expected cost")
    nz, m = loop.nstates, B.shape[1]
    X = np.eye(nz) if X0 is None else sym(as_matrix(X0, "X0", rows=nz, cols=nz, context="(nstates, nstates)"))
    if lmin(X) < -1e-12 * max(1.0, lmax(X)):
        raise InvalidValueError(f"X0 must be positive semidefinite (a covariance); its least eigenvalue is "
                                f"{lmin(X):.3g}")
    Qt = model.flow.weight(cost_weights(B.shape[0], m, Q, R, N))
    size = model.nz
    X_full = np.zeros((size, size))
    X_full[:nz, :nz] = X  # nothing pending at the start
    radius, G = enclosed_radius(model, rtol, budget)
    kind = radius.kind

    def result(value, lower, upper, estimate):
        return ExpectedCost(value, lower=lower, upper=upper, verdict=radius.verdict, kind=kind, radius=radius,
                            estimate=estimate, seconds=time.perf_counter() - t0)

    sv = Svec(size)
    c = _step_costs(model, Qt)
    estimate = math.inf
    if radius.estimate < 1:
        s = np.linalg.solve(np.eye(G.shape[0]) - G, np.concatenate([sv.vec(C) for C in c]))
        y = np.linalg.solve(np.eye(G.shape[0]) - G, np.concatenate([sv.vec(np.eye(size))] * model.M))
        S_hat = [clip(sv.mat(s[i * sv.m:(i + 1) * sv.m])) for i in range(model.M)]
        Y = [clip(sv.mat(y[i * sv.m:(i + 1) * sv.m])) for i in range(model.M)]
        estimate = float(sum(p * np.trace(Si @ X_full) for p, Si in zip(model.initial, S_hat)))
    ce = _cost_enclosures(model, Qt, rtol, budget)
    first = float(sum(p * max(0.0, np.trace(e.value @ X_full) - e.below * np.trace(X_full))
                      for p, e in zip(model.initial, ce)))
    if radius.verdict is Verdict.UNSTABLE:
        return result(math.inf, math.inf, math.inf, estimate)
    if radius.verdict is Verdict.UNDECIDED or not math.isfinite(estimate):
        return result(math.inf, first, math.inf, estimate)
    eye = [np.eye(size)] * model.M
    S_enc = sandwich(model, [split_psd(X) for X in S_hat], eye, rtol, budget)
    Y_enc = sandwich(model, [split_psd(X) for X in Y], eye, rtol, budget)
    A = [ce[i].value + S_enc[i].value - S_hat[i] for i in range(model.M)]
    Bm = [Y_enc[i].value - Y[i] for i in range(model.M)]
    up = _eta(A, Bm, [ce[i].above + S_enc[i].above for i in range(model.M)], [e.above for e in Y_enc], +1)
    lo = _eta(A, Bm, [ce[i].below + S_enc[i].below for i in range(model.M)], [e.above for e in Y_enc], -1)

    def J(eta: float) -> float:
        return float(sum(p * np.trace((Si + eta * Yi) @ X_full) for p, Si, Yi in zip(model.initial, S_hat, Y)))

    upper = J(up) if math.isfinite(up) else math.inf
    lower = max(first, J(-lo)) if math.isfinite(lo) else first
    value = min(max(estimate, lower), upper) if math.isfinite(upper) else math.inf
    return result(value, lower, upper, estimate)
