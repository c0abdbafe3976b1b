"""A loop with its random timing as one model: its laws, its point quadrature and the enclosed sandwiches.

The pieces :mod:`~sampledata.timing.moments` and :mod:`~sampledata.timing.almost_sure`
share: :class:`TimingModel` (per timing mode a hold law, the delays, the
transition matrix and the initial modes), the point map of ``T*(S) = E[Phi^T S Phi]``
on ``svec`` coordinates and its Perron vector, the resolvent witness,
:func:`sandwich` (the enclosures of ``E[(L Phi R)^T (L Phi R)]``), the proof
that a second moment is infinite (:func:`diverges`), and :class:`Enclosed`,
the float that carries its evidence.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import scipy.linalg
import scipy.sparse.linalg
from numpy.typing import NDArray

from .._symmetric import Svec
from ..errors import InvalidValueError, warn
from ..laws import Atoms, Continuous, Lattice, Law
from ..loop import HeldLoop
from ..results import Verdict
from ..specs import TimingModes, as_delay, as_holds
from ..validation import as_positive, sym
from .enclose import GAUSS_NODES, GAUSS_WEIGHTS, Enclosure, Flow, Gram, combine, continuous_edges, enclose
from .growth import EXP_MAX
from .flows import delayed_flow, loop_flow

#: Relative tolerance of every enclosure's quadrature by default.
RTOL = 1e-10
#: Seconds a random-timing limit search may take by default.
TIME_LIMIT = 300.0
#: The point quadrature's tail quantile ``2^-DEPTH`` at least, ...
DEPTH = 40
#: ... and at most (where the map grows nearly as fast as the tail decays).
DEEPEST = 160
#: The point quadrature's tail edges at every this many halvings of the tail (the enclosures' at every one):
#: it only proposes the witnesses.
NODE_STRIDE = 4
#: Eigenvalues of a witness floored at this much of its largest: any positive definite witness proves its
#: bound, and a nearly singular one (a resolvent a rounding below the radius) would overflow its inverse root.
WITNESS_FLOOR = 1e-14


def split(S: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``S^(1/2)`` and ``S^(-1/2)`` of a symmetric matrix, its eigenvalues floored (``WITNESS_FLOOR``).

    Both halves are of the same floored matrix, so a sandwich built from them is exact for it.
    """
    w, U = np.linalg.eigh(sym(S))
    top = float(w[-1]) if w.size and w[-1] > 0 else 1.0
    w = np.maximum(w, WITNESS_FLOOR * top)
    return (U * np.sqrt(w)) @ U.T, (U / np.sqrt(w)) @ U.T


def lmax(X: NDArray[np.float64]) -> float:
    return float(np.linalg.eigvalsh(sym(X))[-1])


def lmin(X: NDArray[np.float64]) -> float:
    return float(np.linalg.eigvalsh(sym(X))[0])


class TimingModel:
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
        return nodes(self.delay_law, self.flow.N)

    def nodes(self, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Holds, delays and weights of mode `i`'s point quadrature."""
        h, w = nodes(self.laws[i], self.flow.N, self.growth)
        if not self.delayed:
            return h, np.zeros_like(h), w
        t, v = self.delay_nodes()
        return np.repeat(h, t.size), np.tile(t, h.size), np.outer(w, v).ravel()

    def maps(self, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        h, t, w = self.nodes(i)
        return self.flow.phis(h, t if self.delayed else None), w

    def reachable(self) -> NDArray[np.bool_]:
        seen = self.initial > 0
        for _ in range(self.M):
            seen = seen | ((seen.astype(float) @ (self.P > 0)) > 0)
        return seen


def tail_depth(law: Law, growth: list | None) -> int:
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


def nodes(law: Law, N: NDArray[np.float64], growth: list | None = None
           ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A point quadrature of a law: its atoms, or Gauss-Legendre on the enclosure's panels.

    ``growth`` bounds the integrand's norm: the tail is cut where it leaves little of its mean.
    """
    if isinstance(law, Atoms):
        return law.values, law.probabilities
    if isinstance(law, Lattice):
        k, p = law.atoms(law.isf(2.0**-tail_depth(law, growth)))
        return k.astype(float), p
    assert isinstance(law, Continuous)
    nN = float(np.linalg.norm(N, 2))
    edges, _ = continuous_edges(law, 1.0 / nN if nN > 0 else math.inf, tail_depth(law, growth), NODE_STRIDE)
    a, b = np.array(edges[:-1])[:, None], np.array(edges[1:])[:, None]
    h = ((b - a) * (GAUSS_NODES[None, :] + 1) / 2 + a).ravel()
    w = ((b - a) / 2 * GAUSS_WEIGHTS[None, :]).ravel() * law.pdf(h)
    keep = np.isfinite(w) & (w > 0) & (h * nN <= EXP_MAX / 4)  # beyond, Phi (x) Phi overflows: the enclosure bounds it
    return h[keep], w[keep]


def point_map(model: TimingModel) -> tuple[NDArray[np.float64], list]:
    """The matrix of ``T*`` on ``svec`` coordinates (one block per mode) and each mode's maps and weights."""
    sv = Svec(model.nz)
    maps = [model.maps(i) for i in range(model.M)]
    H = [sv.kron_gather(Phis.transpose(0, 2, 1) * w[:, None, None], Phis.transpose(0, 2, 1)) for Phis, w in maps]
    G = np.block([[model.P[i, j] * H[i] for j in range(model.M)] for i in range(model.M)])
    return G, maps


#: Point maps up to this size get a dense eigendecomposition (about a second at 1200); larger ones ARPACK.
DENSE_EIG_MAX = 1200
#: ARPACK's Lanczos vectors: with the default 2k + 1 it returned 0.92139 for the 39-state ring's uniform holds
#: (w = 0.5, a = 0.278) where the radius is 0.92189, two eigenvalues 5e-4 apart, on one BLAS thread.
ARPACK_NCV = 40


def perron(G: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """The spectral radius of a cone-preserving map and its eigenvector."""
    if G.shape[0] <= DENSE_EIG_MAX:
        w, V = np.linalg.eig(G)
    else:
        try:
            w, V = scipy.sparse.linalg.eigs(G, k=6, ncv=ARPACK_NCV, which="LM", tol=1e-13, maxiter=20000,
                                            v0=np.ones(G.shape[0]))  # a fixed start: the same answer every run
        except scipy.sparse.linalg.ArpackNoConvergence:
            w, V = np.linalg.eig(G)
    rho = float(np.max(np.abs(w)))
    real = np.abs(w.imag) <= 1e-9 * max(rho, 1e-300)
    k = int(np.argmax(np.where(real, w.real, -np.inf))) if np.any(real) else int(np.argmax(np.abs(w)))
    return rho, np.real(V[:, k])


def test_matrices(v: NDArray[np.float64], nz: int, M: int, floor: float = 1e-12) -> list[NDArray[np.float64]]:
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


def sandwich(model: TimingModel, left: Sequence[NDArray[np.float64]], right: Sequence[NDArray[np.float64]],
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
                parts.append((model.P[i, j], random_delay_gram(model, i, L, R, rtol, budget)))
        out.append(combine(parts))
    return out


def psd_factor(C: NDArray[np.float64]) -> NDArray[np.float64]:
    w, U = np.linalg.eigh(sym(C))
    return (U * np.sqrt(np.maximum(w, 0.0))).T


def random_delay_gram(model: TimingModel, i: int, L, R, rtol: float, budget: int) -> Enclosure:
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
    F = psd_factor(C.value)
    assert flow.T1 is not None
    T0R, T1R = flow.T @ R, flow.T1 @ R
    xi = Gram(Flow(F @ np.vstack([T0R, np.eye(q)]), F[:, :k], -flow.N, T1R))
    D = enclose(xi, model.delay_law, rtol=rtol, budget=budget)
    top = model.delay_law.hi
    sup = (float(np.linalg.norm(T0R, 2)) + math.exp(min(float(np.linalg.norm(flow.N, 2)) * top, 700.0))
           * float(np.linalg.norm(T1R, 2))) ** 2 + 1.0
    return Enclosure(D.value, D.error + 2 * sup * C.below, D.tail + sup * (C.above - C.below), True,
                     C.panels + D.panels, exact=C.exact and D.exact, first_order=C.first_order or D.first_order)


def diverges(model: TimingModel) -> bool:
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


def verdict_of(lower: float, upper: float, infinite: bool) -> Verdict:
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


def _rebuild(cls, value, fields):
    return cls(value, **fields)


def resolvent(G: NDArray[np.float64], rho: float, nz: int, M: int) -> list[NDArray[np.float64]]:
    """``X = (r I - T*)^-1 (I)`` per mode at ``r`` just above ``rho`` (the point map's radius).

    Positive definite for ``r > rho(T*)``, and ``T*(X) = r X - I``.
    """
    r = rho * (1 + 1e-6) + 1e-300
    sv = Svec(nz)
    x = np.linalg.solve(r * np.eye(G.shape[0]) - G, np.concatenate([sv.vec(np.eye(nz))] * M))
    return [clip(sv.mat(x[i * sv.m:(i + 1) * sv.m])) + 1e-300 * np.eye(nz) for i in range(M)]


def legacy_options(nodes: Any, error: Any) -> None:
    """The deprecation warnings of the random-timing calls' old options (``nodes=``, ``error=``)."""
    if nodes is not None:
        warn("nodes= is deprecated and ignored: the quadrature is refined to rtol with a proved error",
             DeprecationWarning)
    if error is not None:
        warn("error= is deprecated: the result carries its enclosure (lower, upper)", DeprecationWarning)


def check_rtol(rtol: float) -> float:
    rtol = as_positive(rtol, "rtol")
    if rtol >= 1:
        raise InvalidValueError(f"rtol must be in (0, 1); got {rtol:g}")
    return rtol


def split_psd(X: NDArray[np.float64]) -> NDArray[np.float64]:
    """``L`` with ``L^T L = X`` for a positive semidefinite ``X``."""
    w, U = np.linalg.eigh(sym(X))
    return (U * np.sqrt(np.maximum(w, 0.0))).T


def clip(X: NDArray[np.float64]) -> NDArray[np.float64]:
    """The positive semidefinite part of a symmetric matrix (the bounds hold for any symmetric ``Shat``)."""
    L = split_psd(X)
    return L.T @ L


