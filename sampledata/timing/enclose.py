"""Proved enclosures of ``E[f(h)]`` for the analytic matrix functions of a held flow and a law of ``h``.

Every expectation of the random-timing analyses is one of

* :class:`Gram`: ``Psi(t)^T Psi(t)`` with ``Psi(t) = C + L e^{N t} R`` (the second
  moment of a lifted map, in any coordinates);
* :class:`Plain`: ``Psi(t)`` itself;
* :class:`Cost`: ``W^T Y(t) W`` with ``Y(t) = int_0^t e^{N^T s} Qt e^{N s} ds`` (the
  cost of one hold),

each an entire function of ``t``. :func:`enclose` returns an estimate ``V`` and
numbers ``error`` and ``tail`` with ``||E f - V|| <= error + tail`` in the
spectral norm; for a positive semidefinite ``f`` the tail only adds, so
``V - error I <= E f <= V + (error + tail) I``.

* Atoms are summed exactly (``error = 0``).
* A continuous law's support is cut into panels: between quantiles, graded
  geometrically towards an end where the density is singular (the last few
  ``2^-64`` of probability left as a lump), at most ``4 / ||N||`` wide.
  On a panel ``[a, b]`` of width ``w`` the estimate is Gauss-Legendre with
  ``n`` nodes, weighted by the density ``p``. For a closed-form density
  (:data:`~sampledata.laws.FAMILIES`) its error is at most
  ``4 w K rho^(1 - 2n) / (rho - 1)``, where ``K`` bounds ``|p(z)| ||f(z)||`` on
  the Bernstein ellipse ``E_rho`` of the panel: Gauss-Legendre integrates the
  Chebyshev truncation of degree ``2n - 1`` exactly, and that truncation is
  within ``2 K rho^(1 - 2n) / (rho - 1)`` of ``f p`` (Trefethen, *Approximation
  Theory and Approximation Practice*, Thm. 8.2; it holds for vector-valued
  functions). ``|p|`` is bounded by :meth:`~sampledata.laws.Family.log_bound`
  on a box containing the ellipse, ``||f||`` by the Taylor series of
  ``e^{N (c + s)}`` at the panel's centre, its coefficients exact and its
  remainder at most ``||L N^J|| ||e^{Nc} R|| R^J e^{||N|| R} / J!``. ``rho`` is
  the best of a few values whose ellipse keeps clear of the density's
  singularities. For any other law, and on the lumps, the bound is first
  order: ``|E[f; panel] - m f(c)| <= m sup ||f(c + s) - f(c)||`` with the
  panel's probability ``m`` from the distribution function.
* Panels are halved where the error is largest until it is below the
  tolerance or the budget is spent.
* Beyond the last panel ``H`` of an unbounded support, ``||f(h)|| <= sum_k c_k h^j_k e^{t_k h}``
  (:class:`~sampledata.timing.growth.Growth`, from bounds of ``||e^{A h}||`` in a
  Lyapunov norm and, for small plants, Van Loan's bound on the Schur form) and the law's
  exponential moments bound the tail (:meth:`~sampledata.laws.Law.tail`).
  Where that is infinite the support is extended (up to ``2^-TAIL_DEPTH`` of
  probability or where the flow overflows) and the tail stays unbounded.

Floating point enters every step; the bounds are proved for the computed
matrices, not in interval arithmetic.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..errors import MapOverflowError
from ..validation import sym
from ..laws import Atoms, Continuous, Lattice, Law
from .growth import EXP_MAX, Growth, capped_exp, checked_expm, gramian, norm2

#: Gauss-Legendre nodes per panel.
NODES = 8
#: Taylor terms of ``e^{N s}`` at a panel's centre.
TERMS = 24
#: Panels at most ``WIDTH / ||N||`` wide: the Taylor series of ``e^{Ns}`` converges fast on them.
WIDTH = 4.0
#: Ellipse parameters tried for a panel's error bound.
RHOS = (8.0, 5.0, 3.0, 2.0, 1.4)
#: Probability left in a lump at a singular end.
LUMP = 2.0**-64
#: Panels towards a singular end stop ``FLOOR * max(|end|, scale)`` from it: nearer, ``end - h`` loses
#: digits in floating point, and the density computed from it with them (the lump that is left is
#: bounded from its mass, and every panel's rounding is added to its error).
FLOOR = 2.0**-30
#: The relative error of a density ``~ (distance to the end)^e`` within ``s`` of the end,
#: per ``(1 + |e|) ulp(end) / s``.
ROUNDING = 2.0
#: The deepest tail quantile ``2^-k`` a support is extended to.
TAIL_DEPTH = 200
#: ... and when the tail is not bounded at all (only the body's lower end is then improved).
UNBOUNDED_DEPTH = 64
#: Atoms of a discrete law at most.
LATTICE_ATOMS = 4096
#: Panels at most, by default.
BUDGET = 3000
#: The closed forms of exponential and Erlang holds are taken up to this mean times ``||N||``, ...
CLOSED_FORM_MAX = 1e8
#: ... with a rounding error of this many ``eps (1 + theta ||N||)^2`` of their norm per exponential.
CLOSED_FORM_ROUNDING = 1e3
#: Panels of the full width at most, from the start of the support; beyond, each twice the last: a support of a
#: million widths is refined where it matters instead of cut into a million panels up front.
FINE_PANELS = 512

GAUSS_NODES, GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(NODES)


class Flow:
    """``Psi(t) = C + L e^{N t} R`` and its Taylor series at a point.

    Parameters
    ----------
    C : ndarray, shape (p, q)
    L : ndarray, shape (p, k)
    N : ndarray, shape (k, k)
    R : ndarray, shape (k, q)
    growth : list of Growth, optional
        Bounds of ``||e^{N t}||`` for ``t >= 0`` (needed only on an unbounded support).
    """

    def __init__(self, C, L, N, R, growth: list[Growth] | None = None):
        self.C, self.L, self.N, self.R = (np.asarray(x, dtype=float) for x in (C, L, N, R))
        self.nN = norm2(self.N)
        self.LN = [self.L]
        for _ in range(TERMS):
            self.LN.append(self.LN[-1] @ self.N)
        self.growth = None if growth is None else [g.scaled(norm2(self.L) * norm2(self.R)) + Growth(
            [(norm2(self.C), 0, 0.0)]) for g in growth]
        self.step = 1.0 / self.nN if self.nN > 0 else math.inf
        self.anchors: dict[int, NDArray[np.float64]] = {}

    def exp(self, t: float) -> NDArray[np.float64]:
        """``e^{N t}``: a cached exponential at the nearest multiple of ``1 / ||N||``, times a short one."""
        if not math.isfinite(self.step) or abs(t) * self.nN > 1e6:
            return checked_expm(self.N * t)
        k = round(t / self.step)
        if k not in self.anchors:
            self.anchors[k] = checked_expm(self.N * (k * self.step))
        return self.anchors[k] @ checked_expm(self.N * (t - k * self.step))

    def at(self, t: float) -> NDArray[np.float64]:
        return self.C + self.L @ self.exp(t) @ self.R

    def exps(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`exp` at every ``t``, shape (len(t), k, k): the anchors once each, the short ones batched."""
        t = np.asarray(t, dtype=float)
        if not math.isfinite(self.step) or np.any(np.abs(t) * self.nN > 1e6):
            return np.array([self.exp(float(x)) for x in t])
        k = np.round(t / self.step).astype(int)
        for j in np.unique(k):
            if int(j) not in self.anchors:
                self.anchors[int(j)] = checked_expm(self.N * (int(j) * self.step))
        anchors = np.array([self.anchors[int(j)] for j in k])
        return anchors @ checked_expm(self.N[None] * (t - k * self.step)[:, None, None])

    def panels(self, c: NDArray[np.float64], r: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``Psi(c_i)``, ``||Psi(c_i)||`` and ``sup_{|s| <= r_i} ||Psi(c_i + s) - Psi(c_i)||`` for every panel.

        The Taylor bound of :meth:`bound` (``skip=1``), batched over panels.
        """
        coef, rem = self._coefficients(np.asarray(c, dtype=float))
        norms = _batched_norms(coef)
        return coef[:, 0], norms[:, 0], self._taylor(norms, rem, np.asarray(r, dtype=float), 1)

    def _coefficients(self, c: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The Taylor coefficients at every ``c_i``, shape (len(c), TERMS, p, q), and ``||L N^J|| ||e^{N c_i} R||``."""
        ER = self.exps(c) @ self.R
        fact = np.array([math.factorial(j) for j in range(TERMS)], dtype=float)
        coef = np.matmul(np.array(self.LN[:TERMS])[None], ER[:, None]) / fact[None, :, None, None]
        coef[:, 0] += self.C
        return coef, norm2(self.LN[TERMS]) * np.linalg.norm(ER, ord=2, axis=(-2, -1))

    def coefficients(self, c: float) -> tuple[list[NDArray[np.float64]], float]:
        """The Taylor coefficients ``Psi_j`` at `c` (``j < TERMS``) and ``||L N^J|| ||e^{Nc} R||``."""
        coef, rem = self._coefficients(np.array([float(c)]))
        return list(coef[0]), float(rem[0])

    def _taylor(self, norms: NDArray[np.float64], rem: NDArray[np.float64], R: NDArray[np.float64],
                skip: int) -> NDArray[np.float64]:
        """:meth:`bound` of every row of coefficient norms; inf where it overflows."""
        with np.errstate(over="ignore", invalid="ignore"):
            poly = np.zeros_like(R)
            for j in range(TERMS - 1, skip - 1, -1):  # Horner on sum_{j >= skip} norms_j R^(j - skip)
                poly = poly * R + norms[:, j]
            out = poly * R**skip + rem * R**TERMS * np.exp(np.minimum(self.nN * R, EXP_MAX)) / math.factorial(TERMS)
        return np.where(np.isnan(out), np.inf, out)

    def bound(self, norms: NDArray[np.float64], rem: float, R: float, skip: int = 0) -> float:
        """``sup_{|s| <= R} ||Psi(c + s) - sum_{j < skip} Psi_j s^j||`` (complex ``s``) from the coefficients' norms."""
        return float(self._taylor(np.asarray(norms)[None], np.array([rem]), np.array([float(R)]), skip)[0])


def _batched_norms(coef: NDArray[np.float64]) -> NDArray[np.float64]:
    """Upper bounds of the coefficients' spectral norms, per row of (rows, terms, p, q): exact for the first two,
    Frobenius beyond."""
    first = coef[:, :2]
    spectral = np.linalg.norm(first, ord=2, axis=(-2, -1)) if first.size else np.zeros(first.shape[:2])
    fro = np.sqrt(np.einsum("rjaq,rjaq->rj", coef[:, 2:], coef[:, 2:]))
    return np.concatenate([spectral, fro], axis=1)


def _norms(coef: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    """:func:`_batched_norms` of one list of coefficients."""
    return _batched_norms(np.array(coef)[None])[0]


def _poly(coef: Sequence[NDArray[np.float64]], s: NDArray[np.float64]) -> NDArray[np.float64]:
    """``sum_j coef_j s^j`` at every ``s``, shape (len(s), ...)."""
    out = np.zeros((s.size,) + coef[0].shape)
    for X in reversed(coef):
        out = out * s.reshape(-1, *([1] * X.ndim)) + X
    return out


class Integrand:
    """An entire matrix function of ``t`` whose norm :func:`enclose` can bound on a panel."""

    psd: bool = False
    nN: float = 0.0
    #: The shape of ``f(t)``.
    shape: tuple[int, int] = (0, 0)

    def expand(self, c: float) -> "Expansion":
        raise NotImplementedError

    def growth(self) -> list[Growth] | None:
        return None

    def at(self, t: float) -> NDArray[np.float64]:
        return self.expand(t).values(np.zeros(1))[0]


class Expansion:
    """An integrand near a point ``c``: its values at ``c + s``, and bounds of its norm and its change."""

    def values(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        raise NotImplementedError

    def disk(self, R: float) -> float:
        """``sup_{|s| <= R} ||f(c + s)||`` over complex ``s``."""
        raise NotImplementedError

    def deviation(self, r: float) -> float:
        """``sup_{|s| <= r} ||f(c + s) - f(c)||``."""
        raise NotImplementedError


class _FlowExpansion(Expansion):
    def __init__(self, flow: Flow, c: float, gram: bool):
        self.flow, self.gram = flow, gram
        self.coef, self.rem = flow.coefficients(c)
        self.norms = _norms(self.coef)
        self.n0 = self.norms[0]

    def values(self, s):
        P = _poly(self.coef, s)
        return np.einsum("kji,kjl->kil", P, P) if self.gram else P

    def disk(self, R):
        b = self.flow.bound(self.norms, self.rem, R)
        return b * b if self.gram else b

    def deviation(self, r):
        d = self.flow.bound(self.norms, self.rem, r, skip=1)
        return 2 * self.n0 * d + d * d if self.gram else d


class Gram(Integrand):
    """``Psi(t)^T Psi(t)`` for a :class:`Flow` (positive semidefinite)."""

    psd = True

    def __init__(self, flow: Flow):
        self.flow, self.nN = flow, flow.nN
        self.shape = (flow.R.shape[1], flow.R.shape[1])

    def expand(self, c):
        return _FlowExpansion(self.flow, c, True)

    def growth(self):
        return None if self.flow.growth is None else [g * g for g in self.flow.growth]


class Plain(Integrand):
    """``Psi(t)`` of a :class:`Flow`."""

    def __init__(self, flow: Flow):
        self.flow, self.nN = flow, flow.nN
        self.shape = flow.C.shape

    def expand(self, c):
        return _FlowExpansion(self.flow, c, False)

    def growth(self):
        return self.flow.growth


class Cost(Integrand):
    """``W^T Y(t) W``, ``Y(t) = int_0^t e^{N^T s} Qt e^{N s} ds`` (the cost of one hold; positive semidefinite).

    ``Y(c + s) = Y(c) + e^{N^T c} Y(s) e^{N c}`` and ``Y(s) = sum_k s^(k+1) / (k+1)! D_k``
    with ``D_0 = Qt``, ``D_(k+1) = N^T D_k + D_k N`` (``||D_k|| <= (2 ||N||)^k ||Qt||``).

    Parameters
    ----------
    W : ndarray, shape (k, q)
    N, Qt : ndarray, shape (k, k)
    growth : list of Growth, optional
        Bounds of ``||e^{N t}||``.
    """

    psd = True

    def __init__(self, W, N, Qt, growth: list[Growth] | None = None):
        self.W, self.N, self.Qt = (np.asarray(x, dtype=float) for x in (W, N, Qt))
        self.nN, self.nQ = norm2(self.N), norm2(self.Qt)
        self.shape = (self.W.shape[1], self.W.shape[1])
        self.D = [sym(self.Qt)]
        for _ in range(TERMS - 1):
            self.D.append(sym(self.N.T @ self.D[-1] + self.D[-1] @ self.N))
        self._growth = growth

    def expand(self, c):
        return _CostExpansion(self, c)

    def growth(self):
        if self._growth is None:
            return None
        k = norm2(self.W) ** 2 * self.nQ
        return [(g * g).integral().scaled(k) for g in self._growth]


class _CostExpansion(Expansion):
    def __init__(self, cost: Cost, c: float):
        Yc, E = gramian(cost.N, cost.Qt, c)
        self.cost = cost
        self.Y0 = sym(cost.W.T @ Yc @ cost.W)
        EW = E @ cost.W
        self.G = [EW.T @ D @ EW / math.factorial(j + 1) for j, D in enumerate(cost.D)]
        self.norms = _norms(self.G)
        self.n0 = norm2(self.Y0)
        self.rem = norm2(EW) ** 2 * cost.nQ

    def values(self, s):
        out = np.broadcast_to(self.Y0, (s.size,) + self.Y0.shape).copy()
        for j, G in enumerate(self.G):
            out += s.reshape(-1, 1, 1) ** (j + 1) * G
        return out

    def _change(self, R):
        x = 2 * self.cost.nN * R
        rem = self.rem * R * x**TERMS / math.factorial(TERMS) * capped_exp(x)
        return R * float(np.polynomial.polynomial.polyval(R, self.norms)) + rem

    def disk(self, R):
        return self.n0 + self._change(R)

    def deviation(self, r):
        return self._change(r)


@dataclass(frozen=True)
class Enclosure:
    """``E f`` enclosed: ``||E f - value|| <= error + tail`` (spectral norm); for a psd ``f`` the tail only adds.

    Attributes
    ----------
    value : ndarray
        The estimate.
    error : float
        Proved bound of the quadrature's error on the body (0 for atoms).
    tail : float
        Proved bound of what lies beyond the body (inf when not known to be finite).
    psd : bool
    panels : int
        Panels (or atoms) used.
    exact : bool
        Finitely many atoms, summed exactly.
    first_order : bool
        Some panels were bounded from the distribution function alone.
    """

    value: NDArray[np.float64]
    error: float
    tail: float
    psd: bool
    panels: int
    exact: bool = False
    first_order: bool = False

    @property
    def below(self) -> float:
        """What may lie below ``value``: ``E f >= value - below I`` (psd)."""
        return self.error if self.psd else self.error + self.tail

    @property
    def above(self) -> float:
        """What may lie above ``value``: ``E f <= value + above I``."""
        return self.error + self.tail


@dataclass
class _Panel:
    a: float
    b: float
    value: NDArray[np.float64]
    error: float
    gauss: bool


class _Quadrature:
    """The panels of one continuous law for one integrand, refined where the error is largest."""

    def __init__(self, f: Integrand, law: Continuous, deadline: float):
        self.f, self.law, self.deadline = f, law, deadline
        self.first_order = False

    def panel(self, a: float, b: float) -> _Panel:
        with np.errstate(over="ignore", invalid="ignore"):
            out = self._panel(a, b)
        if not (np.all(np.isfinite(out.value)) and out.error < math.inf):
            raise MapOverflowError("the held flow overflows in floating point on this panel")
        return out

    def _panel(self, a: float, b: float) -> _Panel:
        law, f = self.law, self.f
        w, c = b - a, (a + b) / 2
        ex = f.expand(c)
        h = c + w / 2 * GAUSS_NODES
        p = law.pdf(h)
        F = ex.values(h - c)
        if not np.all(np.isfinite(F)):
            raise MapOverflowError("the held flow overflows in floating point on this panel")
        gl = np.einsum("k,k...->...", w / 2 * GAUSS_WEIGHTS * p, F) if np.all(np.isfinite(p)) else None
        if law.family is not None and gl is not None:
            best = math.inf
            for rho in RHOS:
                Rx, Ry = w / 2 * (rho + 1 / rho) / 2, w / 2 * (rho - 1 / rho) / 2
                y0, y1 = law.to_y(c - Rx), law.to_y(c + Rx)
                if not law.family.analytic(y0, y1):
                    continue
                try:
                    K = capped_exp(law.family.log_bound(y0, y1, Ry / law.scale)) / law.scale * ex.disk(Rx)
                except (ValueError, OverflowError, ZeroDivisionError):
                    continue
                best = min(best, 4 * w * K * rho ** (1 - 2 * NODES) / (rho - 1))
            if math.isfinite(best):
                return _Panel(a, b, gl, best + _rounding(law, a, b) * norm2(gl), True)
        assert gl is None or isinstance(gl, np.ndarray)
        self.first_order = True
        m = law.mass(a, b)
        center = m * ex.values(np.zeros(1))[0]
        dev = m * ex.deviation(w / 2) + _rounding(law, a, b) * norm2(center)
        off = math.inf if gl is None else norm2(gl - center)
        if gl is not None and off <= dev:  # Gauss-Legendre on the density is the better estimate where it agrees
            return _Panel(a, b, gl, off + dev, False)
        return _Panel(a, b, center, dev, False)


def _floor(law: Continuous, end: float) -> float:
    return 1e-300 if end == 0 else FLOOR * max(abs(end), law.scale)  # at 0 the distance is exact


def _rounding(law: Continuous, a: float, b: float) -> float:
    """The relative error of the density and the mass computed on ``[a, b]`` from rounded ``end - h``."""
    if law.family is None:
        return 0.0
    low, high = law.family.singular()
    e0, e1 = law.family.exponents()
    out = 0.0
    if low and law.lo != 0:  # at 0 the distance is the hold itself, exact
        out += ROUNDING * (1 + abs(e0)) * math.ulp(law.lo) / max(b - law.lo, 1e-300)
    if high and math.isfinite(law.hi):
        out += ROUNDING * (1 + abs(e1)) * math.ulp(law.hi) / max(law.hi - a, 1e-300)
    return out


def _end_lump(law: Continuous, a: float, b: float) -> bool:
    """A panel at a singular end no wider than the floor: splitting it only adds rounding."""
    if law.family is None:
        return False
    low, high = law.family.singular()
    return ((low and a == law.lo and b - a <= 2 * _floor(law, law.lo))
            or (high and b == law.hi and b - a <= 2 * _floor(law, law.hi)))


def continuous_edges(law: Continuous, width: float, depth: int, stride: int = 1) -> tuple[list[float], float]:
    """Panel edges of the body ``[lo, H]`` and ``H`` (``hi`` when bounded); the tail's ``2^-k`` every `stride`."""
    lo, hi = law.lo, law.hi
    edges = [lo]
    if math.isfinite(hi):
        edges += [law.ppf(q) for q in np.linspace(0, 1, 9)[1:-1]] + [hi]
    else:
        edges += [law.ppf(q) for q in (0.125, 0.25, 0.375, 0.5)]
        edges += [law.isf(2.0**-k) for k in list(range(2, depth + 1, stride)) + [depth]]
    edges += [b for b in law.breaks() if lo < b < edges[-1]]
    edges = sorted(set(e for e in edges if math.isfinite(e)))
    low, high = (True, True) if law.family is None else law.family.singular()
    grade = []
    if low and len(edges) > 1:  # towards a singular lower end: halve the distance until a lump is left
        d, floor = edges[1] - lo, _floor(law, lo)
        while d > floor and law.mass(lo, lo + d) > LUMP:
            d /= 2
            grade.append(lo + d)
    if high and math.isfinite(hi) and len(edges) > 1:
        d, floor = hi - edges[-2], _floor(law, hi)
        while d > floor and law.mass(hi - d, hi) > LUMP:
            d /= 2
            grade.append(hi - d)
    edges = sorted(set(edges + grade))
    out, fine = [edges[0]], FINE_PANELS
    for b in edges[1:]:  # at most `width` wide, FINE_PANELS of them in all; then each twice the last
        k = max(1, math.ceil((b - out[-1]) / width)) if math.isfinite(width) else 1
        if k <= fine:
            out += list(np.linspace(out[-1], b, k + 1)[1:])
            fine -= k
            continue
        step, x = width, out[-1]
        while b - x > step:
            x += step
            out.append(x)
            fine -= 1
            step *= 2 if fine < 0 else 1
        out.append(b)
    return out, edges[-1]


def enclose(f: Integrand, law: Law, *, rtol: float = 1e-10, budget: int = BUDGET,
            deadline: float | None = None) -> Enclosure:
    """A proved enclosure of ``E[f(h)]`` for ``h`` of `law` (module notes).

    Parameters
    ----------
    f : Integrand
    law : Law
    rtol : float, optional
        The body's error is refined to ``rtol`` times the estimate's norm (while the budget lasts).
    budget : int, optional
        Panels at most.
    deadline : float, optional
        ``time.perf_counter()`` past which no panel is refined.

    Returns
    -------
    Enclosure
    """
    deadline = math.inf if deadline is None else deadline
    if isinstance(law, Atoms):
        V = sum(p * f.at(float(h)) for h, p in zip(law.values, law.probabilities))
        return Enclosure(np.asarray(V, dtype=float), 0.0, 0.0, f.psd, law.values.size, exact=True)
    if isinstance(law, Lattice):
        return _lattice(f, law, rtol)
    assert isinstance(law, Continuous)
    closed = _erlang(f, law)
    if closed is not None:
        return closed
    width = WIDTH / f.nN if f.nN > 0 else math.inf
    depth = 16
    q = _Quadrature(f, law, deadline)
    growth = f.growth()
    while True:
        edges, H = continuous_edges(law, width, depth)
        panels, overflow = [], False
        for a, b in zip(edges[:-1], edges[1:]):
            try:
                panels.append(q.panel(a, b))
            except MapOverflowError:
                overflow = True
                H = a
                break
        value = sum((p.value for p in panels), np.zeros(f.shape))
        scale = max(norm2(value), 1e-300)
        tail = 0.0 if H >= law.hi else (math.inf if growth is None else min(g.tail(law, H) for g in growth))
        cap = TAIL_DEPTH if math.isfinite(tail) else UNBOUNDED_DEPTH
        if tail <= rtol * scale or depth >= cap or overflow or math.isfinite(law.hi):
            break
        depth = min(cap, depth * 2)
    heap = [(-p.error, i) for i, p in enumerate(panels)]
    heapq.heapify(heap)
    error = sum(p.error for p in panels)
    fixed = sum(p.error for p in panels if _end_lump(law, p.a, p.b))  # what no split reduces
    while error - fixed > rtol * scale and len(panels) < budget and heap and time.perf_counter() < deadline:
        _, i = heapq.heappop(heap)
        old = panels[i]
        mid = (old.a + old.b) / 2
        if not old.a < mid < old.b or _end_lump(law, old.a, old.b):
            continue
        try:
            left, right = q.panel(old.a, mid), q.panel(mid, old.b)
        except MapOverflowError:
            continue
        panels[i] = left
        panels.append(right)
        value = value - old.value + left.value + right.value
        error += left.error + right.error - old.error
        heapq.heappush(heap, (-left.error, i))
        heapq.heappush(heap, (-right.error, len(panels) - 1))
    error = sum(p.error for p in panels)  # summed afresh: no drift from the updates
    value = sum((p.value for p in panels), np.zeros(f.shape))
    return Enclosure(value, error, tail, f.psd, len(panels),
                     first_order=q.first_order)


def _erlang(f: Integrand, law: Continuous) -> Enclosure | None:
    """The closed form of an exponential or Erlang law (``h = loc + y``, ``y`` a sum of ``k`` exponentials).

    With ``R(G) = E[e^{N^T y} G e^{N y}]`` for one exponential of mean ``theta``,
    the solution of ``(I/2 - theta N^T) Z + Z (I/2 - theta N) = G`` when
    ``2 alpha(N) < 1 / theta`` (the integral converges), ``E[e^{N y}] = (I - theta N)^-k``,
    ``E[e^{N^T y} G e^{N y}] = R^k(G)`` and ``E[Y(y)] = theta sum_{i=1..k} R^i(Qt)``
    (Fubini: ``E int_0^y = int_0^inf P(y > s)``). None where it does not apply.
    """
    k = law.erlang
    if k is None or not isinstance(f, (Gram, Plain, Cost)):
        return None
    theta, loc = law.scale, law.loc
    N = f.flow.N if isinstance(f, (Gram, Plain)) else f.N
    n = N.shape[0]
    alpha = float(np.linalg.eigvals(N).real.max()) if n else 0.0
    if not 2 * alpha * theta < 1 - 1e-9:
        return None  # the second moment's integral may diverge: the quadrature bounds it
    if not theta * norm2(N) <= CLOSED_FORM_MAX:
        return None  # the resolvent's solve would lose every digit (a mean of 1e300 on a nilpotent flow gave 1e-253)
    a = np.eye(n) / 2 - theta * N.T

    def R(G):
        return sym(scipy.linalg.solve_continuous_lyapunov(a, G))

    try:
        if isinstance(f, Cost):
            acc, total = sym(f.Qt), np.zeros((n, n))
            for _ in range(k):
                acc = R(acc)
                total += acc
            Y0, E = gramian(N, f.Qt, loc)
            value = sym(f.W.T @ (Y0 + E.T @ (theta * total) @ E) @ f.W)
        else:
            fl = f.flow
            Rl = checked_expm(N * loc) @ fl.R if loc else fl.R
            M1 = np.linalg.matrix_power(np.linalg.inv(np.eye(n) - theta * N), k)
            if isinstance(f, Plain):
                value = fl.C + fl.L @ M1 @ Rl
            else:
                Z = fl.L.T @ fl.L
                for _ in range(k):
                    Z = R(Z)
                cross = fl.C.T @ fl.L @ M1 @ Rl
                value = sym(fl.C.T @ fl.C + cross + cross.T + Rl.T @ Z @ Rl)
    except (np.linalg.LinAlgError, ValueError, MapOverflowError):
        return None
    if not np.all(np.isfinite(value)):
        return None
    # exact up to rounding, which the solves amplify by about the condition of I/2 - theta N (an enclosure rounds
    # outward: without it a radius came back 3e-14 below itself at both ends)
    rounding = CLOSED_FORM_ROUNDING * np.finfo(float).eps * k * (1 + theta * norm2(N)) ** 2 * norm2(value)
    return Enclosure(np.asarray(value, dtype=float), rounding, 0.0, f.psd, 1, exact=True)


def _lattice(f: Integrand, law: Lattice, rtol: float) -> Enclosure:
    """Atoms up to a cut where the tail bound is small, the rest by the tail bound."""
    growth = f.growth()
    k, upto = 16, law.isf(2.0**-16)
    while True:
        values, probs = law.atoms(upto)
        V = np.asarray(sum(p * f.at(float(h)) for h, p in zip(values, probs)), dtype=float)
        scale = max(norm2(V), 1e-300)
        tail = math.inf if growth is None else min(g.tail(law, float(values[-1])) for g in growth)
        if tail <= rtol * scale or not math.isfinite(tail) and k >= TAIL_DEPTH or values.size >= LATTICE_ATOMS:
            return Enclosure(np.asarray(V, dtype=float), 0.0, tail, f.psd, values.size)
        if k < TAIL_DEPTH:
            k = min(2 * k, TAIL_DEPTH)
            upto = law.isf(2.0**-k)
        else:  # the map grows nearly as fast as the probabilities fall: more atoms
            upto = law.lo + 2 * (upto - law.lo) + 1


def combine(parts: Sequence[tuple[float, Enclosure]]) -> Enclosure:
    """``sum_i w_i E_i`` for weights ``w_i >= 0``, enclosed.

    Parameters
    ----------
    parts : sequence of (float, Enclosure)

    Returns
    -------
    Enclosure
    """
    value = sum(w * e.value for w, e in parts)
    return Enclosure(np.asarray(value, dtype=float), sum(w * e.error for w, e in parts),
                     sum(w * e.tail for w, e in parts if w > 0), all(e.psd for _, e in parts),
                     sum(e.panels for _, e in parts), exact=all(e.exact for _, e in parts),
                     first_order=any(e.first_order for _, e in parts))

