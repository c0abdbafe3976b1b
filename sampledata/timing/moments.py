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
import scipy.linalg
import scipy.sparse.linalg
from numpy.typing import ArrayLike, NDArray

from .._symmetric import Svec
from ..cost import cost_weights
from ..errors import InvalidValueError
from ..exact import periodic_hold_limit
from ..loop import HeldLoop
from ..results import AnswerKind, Verdict
from ..validation import as_count, as_matrix, as_positive, sym
from .enclose import (
    BUDGET, EXP_MAX, Cost, Enclosure, Flow, Gram, Plain, _continuous_edges, _G, _X, combine, enclose, gramian,
)
from .flows import delayed_flow, loop_flow
from ..laws import Atoms, Continuous, Lattice, Law
from ..specs import Holds, HoldFamily, TimingModes, as_delay, as_family, as_holds

__all__ = ["MeanSquareRadius", "ExpectedCost", "MeanSquareLimit", "mean_square_radius", "expected_cost",
           "mean_square_hold_limit", "hold_distribution"]

#: Relative tolerance of every enclosure's quadrature by default.
RTOL = 1e-10
#: The point quadrature's tail quantile ``2^-DEPTH`` at least, ...
DEPTH = 40
#: ... and at most (where the map grows nearly as fast as the tail decays).
DEEPEST = 160
#: Steps of the power method on the enclosure's map that sharpen the Perron witness at most
#: (they stop once a step narrows the enclosure by less than a tenth).
POWER_STEPS = 8


def _split(S: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``S^(1/2)`` and ``S^(-1/2)`` of a symmetric positive definite matrix."""
    w, U = np.linalg.eigh(sym(S))
    return (U * np.sqrt(w)) @ U.T, (U / np.sqrt(w)) @ U.T


def _lmax(X: NDArray[np.float64]) -> float:
    return float(np.linalg.eigvalsh(sym(X))[-1])


def _lmin(X: NDArray[np.float64]) -> float:
    return float(np.linalg.eigvalsh(sym(X))[0])


class _Model:
    """A loop with its timing: per mode a hold law, the delays, the transition and the initial modes."""

    def __init__(self, loop: HeldLoop, holds: Any, reaction_delay: Any, purpose: str):
        spec = as_holds(holds)
        delay = as_delay(reaction_delay, kinds=("constant", "random"), purpose=purpose)
        if isinstance(spec, TimingModes):
            self.laws = [m.law() for m in spec.modes]
            assert spec.initial is not None
            self.P, self.initial = spec.transition, spec.initial
            self.describe = spec.describe()
        else:
            self.laws = [spec.law()]
            self.P, self.initial = np.ones((1, 1)), np.ones(1)
            self.describe = spec.describe()
        self.delay = delay
        self.delayed = delay.random_kind or delay.lo > 0
        if self.delayed:
            shortest = min(law.lo for law in self.laws)
            if not delay.hi <= shortest:
                raise InvalidValueError(f"every reaction delay must be at most every hold (one pending "
                                        f"instruction): delays reach {delay.hi:g} s, holds start at {shortest:g} s")
            self.describe += f", {delay.describe()}"
            self.flow = delayed_flow(loop, purpose)
            self.delay_law: Law = delay.law()
        else:
            self.flow = loop_flow(loop, purpose)
        self.loop = loop
        flow = self.flow
        self.growth = Gram(Flow(flow.F, flow.E, flow.N, flow.T, flow.growth)).growth()  # of Phi^T Phi
        self.M = len(self.laws)
        self.exact = all(law.exact for law in self.laws) and (not self.delayed or self.delay_law.exact)

    @property
    def nz(self) -> int:
        return self.flow.nz

    def starts(self) -> list[tuple[float, NDArray[np.float64]]] | None:
        """The flow's start ``T + e^{-N tau} T1`` per delay atom, with its probability (None: a continuous delay)."""
        if not self.delayed:
            return [(1.0, self.flow.T)]
        if isinstance(self.delay_law, Atoms):
            return [(float(p), self.flow.start(float(t))) for t, p in zip(self.delay_law.values,
                                                                          self.delay_law.probabilities)]
        return None

    def delay_nodes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if isinstance(self.delay_law, Atoms):
            return self.delay_law.values, self.delay_law.probabilities
        return _nodes(self.delay_law, self.flow.N)

    def nodes(self, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Holds, delays and weights of mode `i`'s point quadrature."""
        h, w = _nodes(self.laws[i], self.flow.N, self.growth)
        if not self.delayed:
            return h, np.zeros_like(h), w
        t, v = self.delay_nodes()
        return np.repeat(h, t.size), np.tile(t, h.size), np.outer(w, v).ravel()

    def maps(self, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        h, t, w = self.nodes(i)
        return np.array([self.flow.phi(float(x), float(s) if self.delayed else None) for x, s in zip(h, t)]), w

    def reachable(self) -> NDArray[np.bool_]:
        seen = self.initial > 0
        for _ in range(self.M):
            seen = seen | ((seen.astype(float) @ (self.P > 0)) > 0)
        return seen


def _depth(law: Law, growth: list | None) -> int:
    """The point quadrature's tail quantile ``2^-k``: from DEPTH on until the map's growth leaves ``2^-50`` beyond."""
    if growth is None or math.isfinite(law.hi) or isinstance(law, Atoms):
        return DEPTH
    assert isinstance(law, (Continuous, Lattice))
    total = min(g.tail(law, law.lo) for g in growth)
    k = DEPTH
    def beyond(k: int) -> float:
        return min(g.tail(law, law.isf(2.0**-k)) for g in growth)

    while k < DEEPEST and math.isfinite(total) and beyond(k) > 2.0**-50 * total:
        k += 8
    return k


def _nodes(law: Law, N: NDArray[np.float64], growth: list | None = None
           ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A point quadrature of a law: its atoms, or Gauss-Legendre on the enclosure's panels.

    ``growth`` bounds the integrand's norm: the tail is cut where it leaves little of its mean.
    """
    if isinstance(law, Atoms):
        return law.values, law.probabilities
    if isinstance(law, Lattice):
        k, p = law.atoms(law.isf(2.0**-_depth(law, growth)))
        return k.astype(float), p
    assert isinstance(law, Continuous)
    nN = float(np.linalg.norm(N, 2))
    edges, _ = _continuous_edges(law, 1.0 / nN if nN > 0 else math.inf, _depth(law, growth))
    a, b = np.array(edges[:-1])[:, None], np.array(edges[1:])[:, None]
    h = ((b - a) * (_X[None, :] + 1) / 2 + a).ravel()
    w = ((b - a) / 2 * _G[None, :]).ravel() * law.pdf(h)
    keep = np.isfinite(w) & (w > 0) & (h * nN <= EXP_MAX / 4)  # beyond, Phi (x) Phi overflows: the enclosure bounds it
    return h[keep], w[keep]


def _point_map(model: _Model) -> tuple[NDArray[np.float64], list]:
    """The matrix of ``T*`` on ``svec`` coordinates (one block per mode) and each mode's maps and weights."""
    sv = Svec(model.nz)
    maps = [model.maps(i) for i in range(model.M)]
    H = [sv.kron_gather(Phis.transpose(0, 2, 1) * w[:, None, None], Phis.transpose(0, 2, 1)) for Phis, w in maps]
    G = np.block([[model.P[i, j] * H[i] for j in range(model.M)] for i in range(model.M)])
    return G, maps


def _perron(G: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """The spectral radius of a cone-preserving map and its eigenvector."""
    if G.shape[0] <= 200:
        w, V = np.linalg.eig(G)
    else:
        try:
            w, V = scipy.sparse.linalg.eigs(G, k=min(6, G.shape[0] - 2), which="LM", tol=1e-13, maxiter=20000)
        except scipy.sparse.linalg.ArpackNoConvergence:
            w, V = np.linalg.eig(G)
    rho = float(np.max(np.abs(w)))
    real = np.abs(w.imag) <= 1e-9 * max(rho, 1e-300)
    k = int(np.argmax(np.where(real, w.real, -np.inf))) if np.any(real) else int(np.argmax(np.abs(w)))
    return rho, np.real(V[:, k])


def _test_matrices(v: NDArray[np.float64], nz: int, M: int, floor: float = 1e-12) -> list[NDArray[np.float64]]:
    """The Perron vector as positive definite matrices ``S_i`` (its sign fixed, a relative floor added)."""
    sv = Svec(nz)
    S = [sv.mat(v[i * sv.m:(i + 1) * sv.m]) for i in range(M)]
    if sum(np.trace(X) for X in S) < 0:
        S = [-X for X in S]
    top = max(max(float(np.linalg.eigvalsh(sym(X))[-1]) for X in S), 1e-300)
    out = []
    for X in S:
        w, U = np.linalg.eigh(sym(X))
        out.append((U * np.maximum(w, floor * top)) @ U.T)
    return out


def _sandwich(model: _Model, left: Sequence[NDArray[np.float64]], right: Sequence[NDArray[np.float64]],
              rtol: float, budget: int) -> list[Enclosure]:
    """Per mode ``i``: ``sum_j P_ij E_i[(left_j Phi right_i)^T (left_j Phi right_i)]``, enclosed."""
    flow = model.flow
    out = []
    for i in range(model.M):
        parts = []
        for j in range(model.M):
            if model.P[i, j] == 0:
                continue
            L, R = left[j], right[i]
            starts = model.starts()
            if starts is not None:
                for p, T in starts:
                    f = Gram(Flow(L @ flow.F @ R, L @ flow.E, flow.N, T @ R, flow.growth))
                    parts.append((model.P[i, j] * p, enclose(f, model.laws[i], rtol=rtol, budget=budget)))
            else:
                parts.append((model.P[i, j], _random_delay_gram(model, i, L, R, rtol, budget)))
        out.append(combine(parts))
    return out


def _psd_factor(C: NDArray[np.float64]) -> NDArray[np.float64]:
    w, U = np.linalg.eigh(sym(C))
    return (U * np.sqrt(np.maximum(w, 0.0))).T


def _random_delay_gram(model: _Model, i: int, L, R, rtol: float, budget: int) -> Enclosure:
    """``E_h E_tau[(L Phi(h, tau) R)^T (...)]`` for a continuous delay law: ``Xi(tau)^T C Xi(tau)``.

    ``L Phi(h, tau) R = A(h) Xi(tau)`` with ``A(h) = [L E e^{Nh}, L F R]`` and
    ``Xi(tau) = [(T + e^{-N tau} T1) R; I]``: ``C = E_h[A^T A]`` once, then the
    delay's expectation of ``(F Xi)^T (F Xi)`` for ``C = F^T F``; the error of ``C``
    enters times ``sup ||Xi||^2``.
    """
    flow = model.flow
    k, q = flow.N.shape[0], R.shape[1]
    zero = np.zeros((k, q))
    a = Gram(Flow(np.hstack([np.zeros((L.shape[0], k)), L @ flow.F @ R]), L @ flow.E, flow.N,
                  np.hstack([np.eye(k), zero]), flow.growth))
    C = enclose(a, model.laws[i], rtol=rtol, budget=budget)
    F = _psd_factor(C.value)
    assert flow.T1 is not None
    T0R, T1R = flow.T @ R, flow.T1 @ R
    xi = Gram(Flow(F @ np.vstack([T0R, np.eye(q)]), F[:, :k], -flow.N, T1R))
    D = enclose(xi, model.delay_law, rtol=rtol, budget=budget)
    top = model.delay_law.hi
    sup = (float(np.linalg.norm(T0R, 2)) + math.exp(min(float(np.linalg.norm(flow.N, 2)) * top, 700.0))
           * float(np.linalg.norm(T1R, 2))) ** 2 + 1.0
    return Enclosure(D.value, D.error + 2 * sup * C.below, D.tail + sup * (C.above - C.below), True,
                     C.panels + D.panels, exact=C.exact and D.exact, first_order=C.first_order or D.first_order)


def _diverges(model: _Model) -> bool:
    """Whether ``E |Phi(h) z|^2`` is proved infinite for some ``z`` in a reachable mode (module notes)."""
    flow = model.flow
    starts = model.starts()
    if starts is None:
        return False
    A, X, n = flow.A, flow.X, flow.n
    lam, W = scipy.linalg.eig(A, left=True, right=False)
    reach = model.reachable()
    for k in np.flatnonzero(lam.real > 0):
        if not any(reach[i] and model.laws[i].infinite(2 * float(lam[k].real)) for i in range(model.M)):
            continue
        w = W[:, k]
        for p, T in starts:
            if p <= 0:
                continue
            Tx, Tu = T[:n], T[n:]
            v = w.conj() @ (Tx + X @ Tu / lam[k])
            scale = float(np.linalg.norm(w)) * (float(np.linalg.norm(Tx, 2)) + float(np.linalg.norm(X @ Tu, 2))
                                               / abs(lam[k]))
            if float(np.linalg.norm(v)) > 1e-6 * scale:
                return True
    return False


def _verdict(lower: float, upper: float, infinite: bool) -> Verdict:
    if infinite or lower >= 1:
        return Verdict.UNSTABLE
    return Verdict.STABLE if upper < 1 else Verdict.UNDECIDED


class Enclosed(float):
    """A float (the point value) that carries its evidence: the base of the random-timing results.

    Immutable; ``str()`` is the summary, ``repr()`` one line, arithmetic is the float's.
    """

    __slots__ = ()

    @classmethod
    def _fields(cls) -> tuple[str, ...]:
        return tuple(name for k in reversed(cls.__mro__) for name in getattr(k, "__slots__", ()))

    def __new__(cls, value: float, **fields: Any):
        obj = super().__new__(cls, value)
        for name in cls._fields():
            object.__setattr__(obj, name, fields[name])
        return obj

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is immutable; cannot set {name!r}")

    def __reduce__(self):
        return (_rebuild, (type(self), float(self), {k: getattr(self, k) for k in self._fields()}))

    def summary(self) -> str:
        """What was asked, the answer and its evidence, in a few lines.

        Returns
        -------
        str
        """
        raise NotImplementedError

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        import html
        return f"<pre>{html.escape(self.summary())}</pre>"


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


def _rebuild(cls, value, fields):
    return cls(value, **fields)


def _resolvent(G: NDArray[np.float64], r: float, nz: int, M: int) -> list[NDArray[np.float64]]:
    """``X = (r I - T*)^-1 (I)`` per mode: positive definite for ``r > rho``, and ``T*(X) = r X - I``."""
    sv = Svec(nz)
    x = np.linalg.solve(r * np.eye(G.shape[0]) - G, np.concatenate([sv.vec(np.eye(nz))] * M))
    return [_clip(sv.mat(x[i * sv.m:(i + 1) * sv.m])) + 1e-300 * np.eye(nz) for i in range(M)]


def _radius(model: _Model, rtol: float, budget: int) -> tuple[MeanSquareRadius, NDArray[np.float64]]:
    """The enclosed radius and the point map (module notes).

    The upper end's witness is the resolvent ``X = (r I - T*)^-1 (I)`` of the
    point map at ``r`` just above its radius, for which ``S^-1/2 T*(S) S^-1/2 = r I - X^-1``:
    it is positive definite however the second moment concentrates. The lower
    end's is the point map's Perron vector, floored (it gives the upper end
    too where it is the tighter): where the second moment concentrates on a
    few directions (its Perron vector is nearly singular) the lower end is far
    below the radius.
    """
    t0 = time.perf_counter()
    G, _ = _point_map(model)
    rho_hat, v = _perron(G)
    if model.exact:  # an explicit finite map: its spectral radius is the answer
        lower = upper = rho_hat
        encs: list[Enclosure] = []
        witness = tuple(_test_matrices(v, model.nz, model.M))
        kind = AnswerKind.EXACT
    else:
        X = _resolvent(G, rho_hat * (1 + 1e-6) + 1e-300, model.nz, model.M)
        halves = [_split(Xi) for Xi in X]
        up = _sandwich(model, [a for a, _ in halves], [b for _, b in halves], rtol, budget)
        upper = max(_lmax(e.value) + e.above for e in up)
        S = _test_matrices(v, model.nz, model.M, 1e-10)
        for step in range(POWER_STEPS + 1):
            halves = [_split(Si) for Si in S]
            down = _sandwich(model, [a for a, _ in halves], [b for _, b in halves], rtol, budget)
            lower_s = max(0.0, min(_lmin(e.value) - e.below for e in down))
            upper_s = max(_lmax(e.value) + e.above for e in down)  # a well-conditioned Perron vector is the tighter
            before = upper - lower if step else math.inf
            if step == 0 or lower_s > lower:
                lower = lower_s
            if upper_s < upper:
                upper, X = upper_s, S
            spread = max(_lmax(e.value) - _lmin(e.value) for e in down)
            if (spread <= 4 * max(e.above for e in down) + 1e-12 * max(rho_hat, 1e-300)
                    or upper - lower > 0.9 * before):
                break
            # one step of the power method on the enclosure's own map: S_i <- T*(S)_i = S^1/2 N_i S^1/2
            S = _test_matrices(np.concatenate([Svec(model.nz).vec(a @ e.value @ a) for (a, _), e in
                                               zip(halves, down)]), model.nz, model.M, 1e-10)
        encs = up + down
        witness = tuple(X)
        kind = AnswerKind.EXACT if all(e.exact for e in encs) and model.exact else AnswerKind.BOUNDED
    infinite = not math.isfinite(upper) and _diverges(model)
    verdict = _verdict(lower, upper, infinite)
    point = math.inf if not math.isfinite(upper) else min(max(rho_hat, lower), upper)
    out = MeanSquareRadius(point, lower=lower, upper=upper, verdict=verdict, kind=kind, infinite=infinite,
                           estimate=rho_hat, timing=model.describe,
                           panels=sum(e.panels for e in encs) if encs else sum(law.values.size for law in
                                                                               model.laws),  # type: ignore
                           first_order=any(e.first_order for e in encs), certificate=witness,
                           seconds=time.perf_counter() - t0)
    return out, G


def _legacy(nodes: Any, error: Any) -> None:
    import warnings

    if nodes is not None:
        warnings.warn("nodes= is deprecated and ignored: the quadrature is refined to rtol with a proved error",
                      DeprecationWarning, stacklevel=3)
    if error is not None:
        warnings.warn("error= is deprecated: the result carries its enclosure (lower, upper)",
                      DeprecationWarning, stacklevel=3)


def _check_rtol(rtol: float) -> float:
    rtol = as_positive(rtol, "rtol")
    if rtol >= 1:
        raise InvalidValueError(f"rtol must be in (0, 1); got {rtol:g}")
    return rtol


@overload
def mean_square_radius(loop: HeldLoop, holds: Any, *, reaction_delay: Any = ..., rtol: float = ...,
                       budget: int = ..., nodes: Any = ..., error: None | Literal[False] = ...) -> MeanSquareRadius:
    ...


@overload
def mean_square_radius(loop: HeldLoop, holds: Any, *, reaction_delay: Any = ..., rtol: float = ...,
                       budget: int = ..., nodes: Any = ..., error: Literal[True]
                       ) -> tuple[MeanSquareRadius, float]:
    ...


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
    _legacy(nodes, error)
    rtol = _check_rtol(rtol)
    as_count(budget, "budget", 1)
    model = _Model(loop, holds, reaction_delay, "the mean-square radius")
    r, _ = _radius(model, rtol, budget)
    if error:
        return r, r.upper - r.lower
    return r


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
        h, w = _nodes(law, np.zeros((1, 1)))
        return h, w / w.sum()
    return _nodes(law, np.zeros((1, 1)))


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


def _step_costs(model: _Model, Qt: NDArray[np.float64]) -> list[NDArray[np.float64]]:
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


def _cost_enclosures(model: _Model, Qt: NDArray[np.float64], rtol: float, budget: int) -> list[Enclosure]:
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


def _random_delay_cost(model: _Model, i: int, Qt, rtol: float, budget: int) -> Enclosure:
    """``E_h E_tau C(h, tau)`` for a continuous delay law, each part a one-variable enclosure.

    ``C = T^T Y(tau) T - W^T Y(tau) W + W^T Y(h) W`` with ``W = T + e^{-N tau} T1``
    splits into ``W^T E_h[Y(h)] W`` (a Gram in ``tau`` of ``Yh^(1/2) W``),
    ``-2 sym(T^T [Y(tau) e^{-N tau}] T1)`` (a block of one exponential) and
    ``-T1^T Y_-(tau) T1`` (the cost of the flow ``-N``).
    """
    flow, k = model.flow, model.flow.N.shape[0]
    assert flow.T1 is not None
    Yh = enclose(Cost(np.eye(k), flow.N, Qt, flow.growth), model.laws[i], rtol=rtol, budget=budget)
    F = _psd_factor(Yh.value)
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
            top, slope = _lmax(Ai) + ai, _lmax(Bi) + bi
        else:  # lambda_min(A - eta B) - a - eta b >= 0
            top, slope = ai - _lmin(Ai), _lmax(Bi) + bi
        if top <= 0:
            continue
        if slope >= 0:
            return math.inf
        eta = max(eta, top / -slope)
    return eta


def expected_cost(loop: HeldLoop, holds: Any, Q: ArrayLike, R: ArrayLike, X0: ArrayLike | None = None, *,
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

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    holds : Holds, TimingModes or scipy.stats distribution
    Q, R, N
        The continuous cost, as in :func:`lqrd`.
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
    _legacy(nodes, None)
    t0 = time.perf_counter()
    rtol = _check_rtol(rtol)
    as_count(budget, "budget", 1)
    model = _Model(loop, holds, reaction_delay, "the expected cost")
    B, _ = loop.held_input("the expected cost")
    nz, m = loop.nstates, B.shape[1]
    X = np.eye(nz) if X0 is None else sym(as_matrix(X0, "X0", rows=nz, cols=nz, context="(nstates, nstates)"))
    if _lmin(X) < -1e-12 * max(1.0, _lmax(X)):
        raise InvalidValueError(f"X0 must be positive semidefinite (a covariance); its least eigenvalue is "
                                f"{_lmin(X):.3g}")
    Qt = model.flow.weight(cost_weights(B.shape[0], m, Q, R, N))
    size = model.nz
    X_full = np.zeros((size, size))
    X_full[:nz, :nz] = X  # nothing pending at the start
    radius, G = _radius(model, rtol, budget)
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
        S_hat = [_clip(sv.mat(s[i * sv.m:(i + 1) * sv.m])) for i in range(model.M)]
        Y = [_clip(sv.mat(y[i * sv.m:(i + 1) * sv.m])) for i in range(model.M)]
        estimate = float(sum(p * np.trace(Si @ X_full) for p, Si in zip(model.initial, S_hat)))
    ce = _cost_enclosures(model, Qt, rtol, budget)
    first = float(sum(p * max(0.0, np.trace(e.value @ X_full) - e.below * np.trace(X_full))
                      for p, e in zip(model.initial, ce)))
    if radius.verdict is Verdict.UNSTABLE:
        return result(math.inf, math.inf, math.inf, estimate)
    if radius.verdict is Verdict.UNDECIDED or not math.isfinite(estimate):
        return result(math.inf, first, math.inf, estimate)
    eye = [np.eye(size)] * model.M
    S_enc = _sandwich(model, [_split_psd(X) for X in S_hat], eye, rtol, budget)
    Y_enc = _sandwich(model, [_split_psd(X) for X in Y], eye, rtol, budget)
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


def _split_psd(X: NDArray[np.float64]) -> NDArray[np.float64]:
    """``L`` with ``L^T L = X`` for a positive semidefinite ``X``."""
    w, U = np.linalg.eigh(sym(X))
    return (U * np.sqrt(np.maximum(w, 0.0))).T


def _clip(X: NDArray[np.float64]) -> NDArray[np.float64]:
    """The positive semidefinite part of a symmetric matrix (the bounds hold for any symmetric ``Shat``)."""
    L = _split_psd(X)
    return L.T @ L


class MeanSquareLimit(Enclosed):
    """The parameter of a hold family where mean-square stability is lost: a float, proved stable there.

    ``float(limit)`` is the largest parameter found with mean-square stability
    proved (``upper < 1``), just below the crossing of the radius's point value.

    Parameters
    ----------
    value : float
        The point value.
    **fields
        The attributes below, by name (results are built by the package).

    Attributes
    ----------
    bracket : (float, float)
        The value and the least parameter above it found not proved stable.
    unstable_at : float
        The least parameter proved not mean-square stable (nan if none was).
    family : HoldFamily
    parameter : str
        What the parameter is ("longest hold", "mean hold", ...).
    mean_hold : float
        The family's mean hold at the value.
    bounded : bool
        True when the scan reached its end without a crossing: the value is then the scan's end.
    probes : tuple of (float, MeanSquareRadius)
        Every parameter whose radius was enclosed.
    kind : AnswerKind
        ``BOUNDED`` (proved stable at the value) or ``NONE`` (nothing proved: the value is 0).
    seconds : float
    """

    __slots__ = ("bracket", "unstable_at", "family", "parameter", "mean_hold", "bounded", "probes", "kind",
                 "seconds")
    bracket: tuple[float, float]
    unstable_at: float
    family: HoldFamily
    parameter: str
    mean_hold: float
    bounded: bool
    probes: tuple
    kind: AnswerKind
    seconds: float

    def summary(self) -> str:
        """The limit, its bracket and what it is, in a few lines.

        Returns
        -------
        str
        """
        top = "no crossing up to the scan's end" if self.bounded else (
            f"not proved stable from {self.bracket[1]:.6g}"
            + (f", proved unstable at {self.unstable_at:.6g}" if math.isfinite(self.unstable_at) else ""))
        return (f"MeanSquareLimit {float(self):.6g} ({self.parameter}, {self.family.name} holds; mean hold "
                f"{self.mean_hold:.4g}): mean-square stable there (proved)\n  {top}; {len(self.probes)} "
                f"enclosures, {self.seconds:.2g} s")

    def __repr__(self) -> str:
        return f"MeanSquareLimit({float(self)!r}, {self.parameter}, bracket {self.bracket})"


def mean_square_hold_limit(loop: HeldLoop, family: Any = "uniform", *, spread: float = 1.0,
                           upper: float | None = None, scan: int = 40, rtol: float = 1e-6,
                           budget: int = BUDGET, nodes: Any = None) -> MeanSquareLimit:
    """The parameter of a hold family where mean-square stability is lost, with its stable side proved.

    The scan evaluates the radius (its point value, which is ``inf`` where the
    tail cannot be bounded) on ``scan`` points of ``(0, upper]`` and bisects the
    first crossing of 1 to `rtol`; the result is then proved mean-square stable
    by its enclosure, moving down from the crossing where it is not (and the
    first point above that is not proved stable is the bracket's top). Between
    scan points nothing is proved: a narrow unstable window of parameters
    between them would be missed.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    family : HoldFamily, {"uniform", "exponential"} or callable, optional
        ``"uniform"`` is ``HoldFamily.uniform(spread)`` (the parameter is the
        longest hold), ``"exponential"`` ``HoldFamily.exponential()`` (the mean).
    spread : float, optional
        The uniform family's relative width, in ``(0, 1]``.
    upper : float, optional
        The scan's end: 4 times the exact periodic limit by default.
    scan : int, optional
        Scan points, at least 1.
    rtol : float, optional
        Relative accuracy of the bisection, in ``(0, 1)``.
    budget : int, optional
        Quadrature panels per enclosure.
    nodes
        Deprecated and ignored.

    Returns
    -------
    MeanSquareLimit
    """

    _legacy(nodes, None)
    t0 = time.perf_counter()
    fam = as_family(family, spread)
    as_count(scan, "scan", 1)
    rtol = _check_rtol(rtol)
    if upper is None:
        upper = 4.0 * float(periodic_hold_limit(loop))
    upper = as_positive(upper, "upper")
    probes: list[tuple[float, MeanSquareRadius]] = []

    def radius(a: float, tol: float = 1e-8) -> MeanSquareRadius:
        r = mean_square_radius(loop, fam.at(a), rtol=tol, budget=budget)
        probes.append((a, r))
        return r

    lo, hi = 0.0, None
    for a in np.linspace(upper / scan, upper, scan):
        if float(radius(float(a), 1e-6)) >= 1.0:
            hi = float(a)
            break
        lo = float(a)
    if hi is None:
        value, top, bounded = float(upper), float(upper), True
    else:
        bounded = False
        for _ in range(200):  # log2(1 / rtol) halvings at most
            if hi - lo <= rtol * hi:
                break
            mid = (lo + hi) / 2
            lo, hi = (lo, mid) if float(radius(mid, 1e-6)) >= 1.0 else (mid, hi)
        value, top = lo, hi
    # prove the stable side: step down from the crossing until the enclosure says stable
    step = max(rtol * value, 1e-12 * upper)
    proved = None
    for _ in range(60):
        if value <= 0:
            break
        r = radius(value)
        if r.stable:
            proved = value
            break
        top = value
        value -= step
        step *= 2
    unstable = [a for a, r in probes if r.unstable]
    value = 0.0 if proved is None else proved
    return MeanSquareLimit(value, bracket=(value, top), unstable_at=min(unstable) if unstable else math.nan,
                           family=fam, parameter=fam.parameter, mean_hold=fam.mean(value) if value > 0 else 0.0,
                           bounded=bounded, probes=tuple(probes),
                           kind=AnswerKind.BOUNDED if proved is not None else AnswerKind.NONE,
                           seconds=time.perf_counter() - t0)
