"""The probability law of a hold or a reaction delay, with what the enclosures of :mod:`.enclose` need.

A law is one of

* :class:`Atoms`: finitely many values with probabilities (observed holds, a
  point mass, a discrete law with a finite support); expectations over it are
  exact sums;
* :class:`Lattice`: a ``scipy.stats`` discrete law on an unbounded lattice
  (``geom``, ``poisson``, ``nbinom``): atoms up to a cut, and the rest bounded
  through the ratio of consecutive probabilities;
* :class:`Continuous`: a ``scipy.stats`` continuous law. For the families of
  :data:`FAMILIES` the density is known in closed form, so a quadrature panel
  has a proved error: the density's analytic continuation is bounded on a box
  around the panel (:meth:`Family.log_bound`) and its exponential moments are
  known (:meth:`Family.tail`). Any other law is enclosed through its
  distribution function alone (first order), and its tail is bounded only
  where the integrand does not grow.

Every tail bound is an upper bound of ``E[h^j e^{t h}; h > H]``, infinite where
it is not known to be finite; :meth:`Law.infinite` is True only where
``E[e^{t h}]`` is proved infinite (an exponential law with ``t >= 1 / scale``,
a log-normal, Pareto, Lomax or Weibull law below shape 1 with ``t > 0``).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
import scipy.special as sc
from numpy.typing import NDArray

from .errors import InvalidValueError

#: Most atoms of a discrete law that expectations sum exactly.
MAX_ATOMS = 100_000


def _radii(x0: float, x1: float, Y: float) -> tuple[float, float]:
    """The least and largest ``|y|`` on the box ``[x0, x1] x [-Y, Y]``."""
    return max(x0, -x1, 0.0), math.hypot(max(abs(x0), abs(x1)), Y)


def _integer(x: float) -> bool:
    return x >= 0 and float(x).is_integer()


def _power_log(p: float, rmin: float, rmax: float) -> float:
    """An upper bound of ``p log|y|`` for ``|y|`` in ``[rmin, rmax]`` (``rmin > 0`` when ``p < 0``)."""
    if p == 0:
        return 0.0
    return p * math.log(rmax) if p > 0 else p * math.log(rmin)


def _concave_tail(phi: float, slope: float) -> float:
    """``int_Y^inf e^{phi(y)} dy <= e^{phi(Y)} / -phi'(Y)`` for a concave ``phi`` decreasing at ``Y``."""
    return math.exp(min(phi, 700.0)) / -slope if slope < 0 else math.inf


class Family:
    """A family of densities in standard form ``p(y)``, ``h = loc + scale y`` (shape parameters fixed).

    Subclasses give the support, an upper bound of ``log |p|`` on a complex box,
    where the closed form is analytic, and the exponential moments of the tail.
    """

    support: tuple[float, float] = (0.0, math.inf)
    breaks: tuple[float, ...] = ()

    def log_bound(self, x0: float, x1: float, Y: float) -> float:
        """An upper bound of ``log |p(y)|`` on the box ``[x0, x1] x [-Y, Y]`` (where :meth:`analytic`)."""
        raise NotImplementedError

    def analytic(self, x0: float, x1: float) -> bool:
        """Whether the closed form is analytic on a neighbourhood of every box with real part in ``[x0, x1]``."""
        return True

    def singular(self) -> tuple[bool, bool]:
        """Whether the density is not analytic at the lower, upper end of the support."""
        return False, False

    def exponents(self) -> tuple[float, float]:
        """``e`` of the density's ``(distance to the end)^e`` behaviour at the lower, upper end."""
        return 0.0, 0.0

    def tail(self, i: int, u: float, Y: float) -> float:
        """An upper bound of ``E[y^i e^{u y}; y > Y]`` (inf when unknown or infinite)."""
        lo, hi = self.support
        if Y >= hi:
            return 0.0
        return math.inf

    def infinite(self, u: float) -> bool:
        """True when ``E[e^{u y}]`` is proved infinite."""
        return False


class _Uniform(Family):
    support = (0.0, 1.0)

    def log_bound(self, x0, x1, Y):
        return 0.0


class _Triangular(Family):
    support = (0.0, 1.0)

    def __init__(self, c: float):
        self.c = float(c)
        self.breaks = (self.c,) if 0 < self.c < 1 else ()

    def log_bound(self, x0, x1, Y):
        if (x0 + x1) / 2 < self.c:  # the rising side 2 y / c
            return math.log(2 * _radii(x0, x1, Y)[1] / self.c)
        return math.log(2 * math.hypot(max(abs(1 - x0), abs(1 - x1)), Y) / (1 - self.c))


class _TruncatedNormal(Family):
    def __init__(self, a: float, b: float):
        self.support = (float(a), float(b))
        self.logz = float(np.log(sc.ndtr(b) - sc.ndtr(a)))

    def log_bound(self, x0, x1, Y):
        m = 0.0 if x0 <= 0 <= x1 else min(x0 * x0, x1 * x1)
        return (Y * Y - m) / 2 - 0.5 * math.log(2 * math.pi) - self.logz


class _HalfNormal(Family):
    def log_bound(self, x0, x1, Y):
        m = 0.0 if x0 <= 0 <= x1 else min(x0 * x0, x1 * x1)
        return (Y * Y - m) / 2 + 0.5 * math.log(2 / math.pi)

    def tail(self, i, u, Y):
        if Y <= 0:
            return math.inf
        phi = i * math.log(Y) + u * Y - Y * Y / 2 + 0.5 * math.log(2 / math.pi)
        return _concave_tail(phi, i / Y + u - Y)


class _Beta(Family):
    support = (0.0, 1.0)

    def __init__(self, a: float, b: float):
        self.a, self.b = float(a), float(b)
        self.lognorm = float(sc.betaln(a, b))

    def singular(self):
        return not _integer(self.a - 1), not _integer(self.b - 1)

    def exponents(self):
        return self.a - 1, self.b - 1

    def analytic(self, x0, x1):
        lo, hi = self.singular()
        return (not lo or x0 > 0) and (not hi or x1 < 1)

    def log_bound(self, x0, x1, Y):
        r0, r1 = _radii(x0, x1, Y)
        s0, s1 = _radii(1 - x1, 1 - x0, Y)
        return _power_log(self.a - 1, r0, r1) + _power_log(self.b - 1, s0, s1) - self.lognorm


class _Gamma(Family):
    def __init__(self, a: float):
        self.a = float(a)

    def singular(self):
        return not _integer(self.a - 1), False

    def exponents(self):
        return self.a - 1, 0.0

    def analytic(self, x0, x1):
        return _integer(self.a - 1) or x0 > 0

    def log_bound(self, x0, x1, Y):
        r0, r1 = _radii(x0, x1, Y)
        return _power_log(self.a - 1, r0, r1) - x0 - float(sc.gammaln(self.a))

    def tail(self, i, u, Y):
        if u >= 1:
            return math.inf
        k, rate = self.a + i, 1 - u
        q = float(sc.gammaincc(k, rate * max(Y, 0.0)))
        if q == 0:
            return 0.0
        return math.exp(min(float(sc.gammaln(k) - sc.gammaln(self.a)) + math.log(q) - k * math.log(rate), 700.0))

    def infinite(self, u):
        return u >= 1


class _Weibull(Family):
    def __init__(self, c: float):
        self.c = float(c)

    def singular(self):
        return not (_integer(self.c - 1)), False

    def exponents(self):
        return self.c - 1, 0.0

    def analytic(self, x0, x1):
        return _integer(self.c - 1) or x0 > 0

    def log_bound(self, x0, x1, Y):
        c = self.c
        r0, r1 = _radii(x0, x1, Y)
        if x0 > 0 and c * math.atan2(Y, x0) <= math.pi / 2:
            least = r0**c * math.cos(c * math.atan2(Y, x0))  # Re y^c >= |y|^c cos(c arg y)
        else:
            least = -(r1**c)
        return math.log(c) + _power_log(c - 1, r0, r1) - least

    def tail(self, i, u, Y):
        c = self.c
        if u <= 0:  # e^{u y} <= e^{u Y}; E[y^i; y > Y] = Gamma(1 + i/c, Y^c)
            k = 1 + i / c
            q = float(sc.gammaincc(k, max(Y, 0.0) ** c))
            return 0.0 if q == 0 else math.exp(min(u * Y + float(sc.gammaln(k)) + math.log(q), 700.0))
        if c < 1 or Y <= 0:
            return math.inf
        phi = i * math.log(Y) + u * Y + math.log(c) + (c - 1) * math.log(Y) - Y**c  # concave for c >= 1
        return _concave_tail(phi, (i + c - 1) / Y + u - c * Y ** (c - 1))

    def infinite(self, u):
        return u > 0 and (self.c < 1 or (self.c == 1 and u >= 1))


class _LogNormal(Family):
    def __init__(self, s: float):
        self.s = float(s)

    def singular(self):
        return True, False

    def analytic(self, x0, x1):
        return x0 > 0

    def log_bound(self, x0, x1, Y):
        r0, r1 = _radii(x0, x1, Y)
        lo, hi = math.log(r0), math.log(r1)
        m = 0.0 if lo <= 0 <= hi else min(lo * lo, hi * hi)
        phi = math.atan2(Y, x0)  # Re (log y)^2 = log|y|^2 - arg(y)^2
        return (phi * phi - m) / (2 * self.s**2) - lo - math.log(self.s * math.sqrt(2 * math.pi))

    def tail(self, i, u, Y):
        if u > 0:
            return math.inf
        if Y <= 0:
            return math.exp(i * i * self.s**2 / 2)
        return math.exp(u * Y + i * i * self.s**2 / 2) * float(sc.ndtr((i * self.s**2 - math.log(Y)) / self.s))

    def infinite(self, u):
        return u > 0


class _Pareto(Family):
    support = (1.0, math.inf)

    def __init__(self, b: float):
        self.b = float(b)

    def analytic(self, x0, x1):
        return x0 > 0

    def log_bound(self, x0, x1, Y):
        return math.log(self.b) - (self.b + 1) * math.log(_radii(x0, x1, Y)[0])

    def tail(self, i, u, Y):
        if u > 0 or i >= self.b:
            return math.inf
        Y = max(Y, 1.0)
        return math.exp(u * Y) * self.b / (self.b - i) * Y ** (i - self.b)

    def infinite(self, u):
        return u > 0


class _Lomax(Family):
    def __init__(self, c: float):
        self.c = float(c)

    def analytic(self, x0, x1):
        return x0 > -1

    def log_bound(self, x0, x1, Y):
        return math.log(self.c) - (self.c + 1) * math.log(1 + x0)

    def tail(self, i, u, Y):  # y^i <= (1 + y)^i
        if u > 0 or i >= self.c:
            return math.inf
        Y = max(Y, 0.0)
        return math.exp(u * Y) * self.c / (self.c - i) * (1 + Y) ** (i - self.c)

    def infinite(self, u):
        return u > 0


class _Exponential(_Gamma):
    def __init__(self):
        super().__init__(1.0)


#: scipy.stats names with a closed-form density: its quadrature errors are proved.
FAMILIES: dict[str, Any] = {
    "uniform": _Uniform, "triang": _Triangular, "truncnorm": _TruncatedNormal, "halfnorm": _HalfNormal,
    "beta": _Beta, "expon": _Exponential, "gamma": _Gamma, "erlang": _Gamma, "weibull_min": _Weibull,
    "lognorm": _LogNormal, "pareto": _Pareto, "lomax": _Lomax,
}


class Law:
    """The law of a nonnegative random time (a hold or a delay), as :mod:`.enclose` uses it.

    Attributes
    ----------
    lo, hi : float
        Its support.
    exact : bool
        True when expectations over it are finite sums (atoms).
    """

    lo: float
    hi: float
    exact = False

    def mean(self) -> float:
        raise NotImplementedError

    def tail(self, t: float, H: float, j: int) -> float:
        """An upper bound of ``E[h^j e^{t h}; h > H]`` (inf when not known to be finite)."""
        raise NotImplementedError

    def infinite(self, t: float) -> bool:
        """True when ``E[e^{t h}]`` is proved infinite."""
        return False


class Atoms(Law):
    """Finitely many values with probabilities: expectations are exact sums."""

    exact = True

    def __init__(self, values: NDArray[np.float64], probabilities: NDArray[np.float64]):
        keep = probabilities > 0
        self.values, self.probabilities = values[keep], probabilities[keep] / probabilities[keep].sum()
        self.lo, self.hi = float(self.values.min()), float(self.values.max())

    def mean(self) -> float:
        return float(self.values @ self.probabilities)

    def tail(self, t, H, j):
        return 0.0 if H >= self.hi else math.inf


def _bounded_tail(law: Any, t: float, H: float, j: int) -> float:
    """``P(h > H) max_{[H, hi]} h^j e^{th}`` on a bounded support."""
    if H >= law.hi:
        return 0.0
    ends = [max(H, 0.0), law.hi]
    return float(law.sf(H)) * max(x**j * math.exp(min(t * x, 700.0)) for x in ends)


class Continuous(Law):
    """A ``scipy.stats`` continuous law; :attr:`family` is its closed form when known (else None)."""

    def __init__(self, dist: Any):
        self.dist = dist
        lo, hi = (float(x) for x in dist.support())
        self.lo, self.hi = lo, hi
        name = getattr(getattr(dist, "dist", None), "name", None)
        self.family: Family | None = None
        self.loc, self.scale = 0.0, 1.0
        if name in FAMILIES:
            try:
                shapes, loc, scale = dist.dist._parse_args(*dist.args, **dist.kwds)
            except (AttributeError, TypeError):
                shapes = None
            if shapes is not None:
                self.family = FAMILIES[name](*shapes)
                self.loc, self.scale = float(loc), float(scale)

    @property
    def erlang(self) -> int | None:
        """``k`` when the law is Erlang (a sum of ``k`` exponentials, shifted by ``loc``), else None."""
        fam = self.family
        if isinstance(fam, _Gamma) and fam.a.is_integer() and fam.a >= 1:
            return int(fam.a)
        return None

    @functools.cached_property
    def median(self) -> float:
        return self.ppf(0.5)

    def to_h(self, y: float) -> float:
        return self.loc + self.scale * y

    def to_y(self, h: float) -> float:
        return (h - self.loc) / self.scale

    def breaks(self) -> tuple[float, ...]:
        if self.family is None:
            return ()
        return tuple(self.to_h(b) for b in self.family.breaks)

    def pdf(self, h: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self.dist.pdf(h), dtype=float)

    def cdf(self, h: float) -> float:
        return float(self.dist.cdf(h))

    def sf(self, h: float) -> float:
        return float(self.dist.sf(h))

    def ppf(self, q: float) -> float:
        return float(self.dist.ppf(q))

    def isf(self, q: float) -> float:
        return float(self.dist.isf(q))

    def mass(self, a: float, b: float) -> float:
        """``P(a < h <= b)``, from the side where it is accurate."""
        if b <= a:
            return 0.0
        if b <= self.median:
            return max(self.cdf(b) - self.cdf(a), 0.0)
        return max(self.sf(a) - self.sf(b), 0.0)

    def masses(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`mass` of every ``(a_i, b_i]`` at once."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        low = b <= self.median
        out = np.where(low, np.asarray(self.dist.cdf(b)) - np.asarray(self.dist.cdf(a)),
                       np.asarray(self.dist.sf(a)) - np.asarray(self.dist.sf(b)))
        return np.where(b > a, np.maximum(out, 0.0), 0.0)

    def mean(self) -> float:
        return float(self.dist.mean())

    def tail(self, t, H, j):
        if H >= self.hi:
            return 0.0
        if self.family is None:
            if math.isfinite(self.hi):
                return _bounded_tail(self, t, H, j)
            if t <= 0 and j == 0:
                return math.exp(t * max(H, 0.0)) * self.sf(H)
            return math.inf
        # h^j = (loc + scale y)^j <= sum_i binom(j, i) |loc|^(j-i) scale^i y^i
        Y, u = self.to_y(H), t * self.scale
        total = 0.0
        for i in range(j + 1):
            term = self.family.tail(i, u, Y)
            if term == 0.0:
                continue
            try:
                total += math.comb(j, i) * abs(self.loc) ** (j - i) * self.scale**i * term
            except OverflowError:  # a scale near the largest float: no finite bound
                return math.inf
        return total * math.exp(min(t * self.loc, 700.0)) if total else 0.0

    def infinite(self, t):
        return self.family is not None and t > 0 and self.family.infinite(t * self.scale)


class Lattice(Law):
    """A ``scipy.stats`` discrete law on an unbounded lattice ``loc + k``; its tail bounded by probability ratios."""

    #: Laws whose ratio ``pmf(k + 1) / pmf(k)`` has a known supremum beyond a cut.
    RATIOS = ("geom", "poisson", "nbinom")

    def __init__(self, dist: Any):
        self.dist = dist
        self.lo, self.hi = float(dist.support()[0]), math.inf
        self.name = getattr(getattr(dist, "dist", None), "name", None)
        try:
            self.shapes, self.loc = dist.dist._parse_args(*dist.args, **dist.kwds)[:2]
        except (AttributeError, TypeError):
            self.shapes, self.loc = (), 0.0

    def atoms(self, upto: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The support up to `upto` and its probabilities (not renormalised)."""
        if not upto - self.lo <= MAX_ATOMS:
            raise InvalidValueError(f"the discrete distribution's support up to its tail cut has more than "
                                    f"{MAX_ATOMS} points")
        k = np.arange(self.lo, math.floor(upto) + 1)
        return k, np.asarray(self.dist.pmf(k), dtype=float)

    def mean(self) -> float:
        return float(self.dist.mean())

    def sf(self, h: float) -> float:
        return float(self.dist.sf(h))

    def isf(self, q: float) -> float:
        with np.errstate(divide="ignore"):
            x = float(self.dist.isf(q))
        if math.isfinite(x) and q > 1e-14:
            return x
        # scipy's isf goes through ppf(1 - q), which rounds to inf below 1e-16: search the log survival function
        log_q, hi = math.log(q), max(self.lo, 1.0)
        while float(self.dist.logsf(hi)) > log_q and hi < 2.0 * MAX_ATOMS:
            hi *= 2
        lo = self.lo
        while hi - lo > 1:
            mid = math.floor((lo + hi) / 2)
            lo, hi = (mid, hi) if float(self.dist.logsf(mid)) > log_q else (lo, mid)
        return float(hi)

    def _ratio(self, K: float) -> float:
        """A supremum of ``pmf(k + 1) / pmf(k)`` over lattice points ``k > K`` (inf when unknown)."""
        k = K - self.loc + 1  # the first standard lattice point beyond the cut
        if self.name == "geom":
            return 1 - float(self.shapes[0])
        if self.name == "poisson":
            return float(self.shapes[0]) / (k + 1)
        if self.name == "nbinom":
            n, p = (float(x) for x in self.shapes)
            return (1 - p) * max((k + n) / (k + 1), 1.0)
        return math.inf

    def tail(self, t, H, j):
        K = math.floor(H)  # the lattice points beyond H: K + 1, K + 2, ...
        first = K + 1
        a = first**j * math.exp(min(t * first, 700.0)) * float(self.dist.pmf(first))
        growth = ((first + 1) / first) ** j * math.exp(t) if first > 0 else math.inf
        q = growth * self._ratio(K)
        if q < 1:
            return a / (1 - q)
        if t <= 0 and j == 0:
            return self.sf(H)
        return math.inf

    def infinite(self, t):
        if t <= 0:
            return False
        if self.name == "geom":
            return math.exp(t) * (1 - float(self.shapes[0])) >= 1
        if self.name == "nbinom":
            return math.exp(t) * (1 - float(self.shapes[1])) >= 1
        return False


def law_of(dist: Any) -> Law:
    """The :class:`Law` of a ``scipy.stats`` frozen distribution (finite discrete supports become atoms).

    Parameters
    ----------
    dist : scipy.stats frozen distribution

    Returns
    -------
    Law
    """
    lo, hi = (float(x) for x in dist.support())
    if not hasattr(dist, "pdf"):  # discrete
        if math.isfinite(hi):
            if not hi - lo <= MAX_ATOMS:
                raise InvalidValueError(f"the discrete distribution's support has more than {MAX_ATOMS} points")
            k = np.arange(lo, hi + 1)
            return Atoms(k, np.asarray(dist.pmf(k), dtype=float))
        return Lattice(dist)
    return Continuous(dist)
